# rrcsim: `make demo` and `make test` set everything up on a fresh machine (Python 3.11).
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
PACKAGES := rrc_description rrc_control rrc_ros torque_loop_node arm_sim_node ct_controller_node trajectory_node metrics_node rrc_sim rrc_bags rrc_studies rrc_bringup
STAMP := $(VENV)/.rrcsim-setup
# tf2_msgs and controller_manager_msgs have no wheel on PyPI: built here with rosidl (cmake, gcc,
# the generator wheels of requirements.txt) into the venv's prefix, where the ROS 2 wheels keep
# their own interfaces; in this order (each log: .venv/build/<package>.log).
INTERFACES := tf2_msgs controller_manager_msgs
PREFIX = $(abspath $(VENV))
# Foxglove's own client (npm, exact versions in its package-lock.json) for tests/test_foxglove_live.py
JS_CLIENT := tests/js
JS_STAMP := $(JS_CLIENT)/node_modules/.package-lock.json
# One BLAS thread per process: the plant's matrices are small, and threads only add overhead.
export OPENBLAS_NUM_THREADS := 1
export OMP_NUM_THREADS := 1
export MPLBACKEND := Agg

.PHONY: setup lint test demo bench analyze check reproduce clean

setup: $(STAMP) $(JS_STAMP)

$(JS_STAMP): $(JS_CLIENT)/package.json $(JS_CLIENT)/package-lock.json
	@command -v npm >/dev/null || { echo "make setup: the Foxglove client test needs Node.js 20 and npm (apt-get install nodejs npm)"; exit 1; }
	npm ci --prefix $(JS_CLIENT) --no-audit --no-fund --loglevel=error
	@touch $(JS_STAMP)

$(STAMP): requirements.txt $(foreach p,$(PACKAGES),src/$(p)/setup.py src/$(p)/package.xml) $(wildcard $(foreach i,$(INTERFACES),interfaces/$(i)/*.* interfaces/$(i)/*/*))
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt
	@command -v cmake >/dev/null && command -v gcc >/dev/null && command -v g++ >/dev/null || \
	  { echo "make setup: building $(INTERFACES) needs cmake, gcc and g++ (apt-get install cmake build-essential)"; exit 1; }
	@mkdir -p $(VENV)/build && for i in $(INTERFACES); do \
	  build=$(VENV)/build/$$i; rm -rf $$build; \
	  echo "building interfaces/$$i with rosidl into $(VENV) (log: $$build.log)"; \
	  { PATH="$(PREFIX)/bin:$$PATH" AMENT_PREFIX_PATH="$(PREFIX)" cmake -S interfaces/$$i -B $$build \
	      -DCMAKE_INSTALL_PREFIX="$(PREFIX)" -DCMAKE_PREFIX_PATH="$(PREFIX)" -DPython3_EXECUTABLE="$(PREFIX)/bin/python" \
	      -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF && \
	    PATH="$(PREFIX)/bin:$$PATH" cmake --build $$build -j 2 && cmake --install $$build; } > $$build.log 2>&1 || \
	    { tail -40 $$build.log; echo "make setup: the $$i build failed (log: $$build.log)"; exit 1; }; \
	done
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation $(foreach p,$(PACKAGES),-e src/$(p))
	@$(BIN)/python -c "from rrc_studies.bench import warm_up; print(f'compiled kernels built and cached ({warm_up():.0f} s)')"
	@touch $(STAMP)

test: setup lint
	$(BIN)/python -m pytest -q -n 3 --dist loadgroup --durations=15 tests

lint: setup
	$(BIN)/ruff check src tests examples
	$(BIN)/ruff format --check src tests examples

demo: setup
	$(BIN)/rrcsim model
	$(BIN)/rrcsim analyze --out out/analysis
	$(BIN)/rrcsim demo
	ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-42} $(BIN)/rrcsim bringup --controller ect --logs out/graph

bench: setup
	$(BIN)/rrcsim bench

analyze: setup
	$(BIN)/rrcsim analyze --out out/analysis

reproduce: setup
	$(BIN)/rrcsim reproduce --out out/reproduce

check: setup
	$(BIN)/rrcsim model --check

clean:
	rm -rf $(VENV) out ros_ws/build ros_ws/install ros_ws/log
