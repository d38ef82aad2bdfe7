# rrcsim: `make demo` and `make test` set everything up on a fresh machine (Python 3.11).
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
PACKAGES := rrc_description rrc_control rrc_ros torque_loop_node arm_sim_node ct_controller_node trajectory_node metrics_node rrc_bringup
STAMP := $(VENV)/.rrcsim-setup
# One BLAS thread per process: the plant's matrices are small, and threads only add overhead.
export OPENBLAS_NUM_THREADS := 1
export OMP_NUM_THREADS := 1
export MPLBACKEND := Agg

.PHONY: setup test demo bench analyze check reproduce clean

setup: $(STAMP)

$(STAMP): requirements.txt $(foreach p,$(PACKAGES),src/$(p)/setup.py src/$(p)/package.xml)
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation $(foreach p,$(PACKAGES),-e src/$(p))
	@touch $(STAMP)

test: setup
	$(BIN)/python -m pytest -q tests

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
