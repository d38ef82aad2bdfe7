"""Shared fixtures: the packaged drive set and inertia envelope (computed once per session)."""

import collections
import os
import tempfile

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
# One path cache per suite run (trajectory_node.path_cache), shared by its xdist workers (set
# here in the controlling process, which they inherit it from) and the nodes they start: the
# suite starts cold, whatever ~/.cache holds, and removes it at the end (pytest_sessionfinish).
_OWN_CACHE = "RRCSIM_CACHE_DIR" not in os.environ
if _OWN_CACHE:
    os.environ["RRCSIM_CACHE_DIR"] = tempfile.mkdtemp(prefix="rrcsim-test-cache-")
# What the suite's workers build once and share (built_once), in one directory per suite run,
# made the same way
_OWN_SHARED = "RRCSIM_TEST_SHARED" not in os.environ
if _OWN_SHARED:
    os.environ["RRCSIM_TEST_SHARED"] = tempfile.mkdtemp(prefix="rrcsim-test-shared-")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

from rrc_description.drive_params import load_drives  # noqa: E402
from rrc_description.inertia_range import inertia_envelope  # noqa: E402

# Property tests are deterministic: the same examples on every run and host (no example database,
# derandomized), no deadline (a loaded 2-core host must not fail them); sizes are set per test.
settings.register_profile("ci", derandomize=True, database=None, deadline=None, print_blob=True)
settings.load_profile("ci")


def pytest_collection_modifyitems(items):
    """hang_guard(seconds, awaits) marker -> pytest-timeout's timeout for that test; the xdist
    group of each test (`make test` runs its workers with --dist loadgroup): the real-time runs
    (marker realtime) share one group and so never run beside one another (their SCHED_FIFO
    processes would compete; beside a lockstep test they only take its CPU, which lockstep never
    depends on); a test that uses a module's (or a class's) fixture is in its module's group, so
    that fixture is built once; any other test is a group of its own, run by whichever worker is
    free (a module of graph runs is not one worker's queue)."""
    for item in items:
        guard = item.get_closest_marker("hang_guard")
        if guard is not None:
            item.add_marker(pytest.mark.timeout(guard.args[0]))
        if item.get_closest_marker("realtime"):
            group = "realtime"
        elif _uses_shared_fixture(item):
            group = item.module.__name__
        else:
            group = item.nodeid
        item.add_marker(pytest.mark.xdist_group(group))


def _uses_shared_fixture(item) -> bool:
    """Whether the test uses a fixture built once for its module or class (not one per test,
    nor a session's, which each worker builds for itself)."""
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return True
    return any(
        d.scope in ("module", "class", "package")
        for defs in info.name2fixturedefs.values()
        for d in defs
    )


def pytest_sessionfinish(session):
    import shutil

    for own, var in ((_OWN_CACHE, "RRCSIM_CACHE_DIR"), (_OWN_SHARED, "RRCSIM_TEST_SHARED")):
        if own:
            shutil.rmtree(os.environ[var], ignore_errors=True)


def built_once(name: str, build) -> "os.PathLike":
    """The directory `name` that build(directory) fills once per suite run, whichever xdist
    worker asks first (an exclusive lock; the others wait for it and read the same files): a
    session fixture is otherwise built again by every worker that runs one of its tests. A build
    that raised is tried again by the next test that asks (and fails there with its own error)."""
    import fcntl
    import shutil
    from pathlib import Path

    root = Path(os.environ["RRCSIM_TEST_SHARED"])
    out, done = root / name, root / f"{name}.done"
    with open(root / f"{name}.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if not done.exists():
            shutil.rmtree(out, ignore_errors=True)  # what a failed build left
            out.mkdir()
            build(out)
            done.touch()
    return out


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A test stopped by its hang guard says what it was waiting for (the marker's `awaits`)."""
    outcome = yield
    report = outcome.get_result()
    guard = item.get_closest_marker("hang_guard")
    if (
        report.failed
        and guard is not None
        and "Timeout" in str(report.longrepr)
        and "pytest-timeout" in str(report.longrepr)
    ):
        report.sections.append(
            (
                "hang guard",
                f"{item.nodeid}: no result within its hang guard of {guard.args[0]:g} s of wall "
                f"time; it was waiting for {guard.args[1]}",
            )
        )


@pytest.fixture(scope="session")
def drives():
    return load_drives()


@pytest.fixture(scope="session")
def envelope():
    return inertia_envelope()


@pytest.fixture
def rng():
    return np.random.default_rng(1)


# DDS domains (1..100: safe ports on Linux) are claimed with an exclusive flock on a file in the
# temp directory, so concurrent pytest sessions on one host (CI beside a developer) never share
# one. A domain claimed during a test is held until COOL_DOWN_TESTS more tests have ended, so a
# straggler of one test cannot talk to the next, and a session holds ~COOL_DOWN_TESTS domains, not
# one per ROS test (the suite has more ROS tests than there are domains). The free domain used
# longest ago (lock file's mtime, across sessions) is taken first.
COOL_DOWN_TESTS = 20
_THIS_TEST: list = []  # lock files claimed during the running test
_COOLING: collections.deque = collections.deque()  # per ended test, its lock files, oldest first


def _lock_path(domain: int) -> str:
    return os.path.join(tempfile.gettempdir(), f"rrcsim-ros-domain-{domain}.lock")


def _claim_domain() -> int:
    """A DDS domain no test of this or any concurrent pytest session holds (see
    COOL_DOWN_TESTS)."""
    import fcntl

    def last_used(domain: int) -> float:
        try:
            return os.stat(_lock_path(domain)).st_mtime
        except OSError:
            return 0.0

    for domain in sorted(range(1, 101), key=last_used):
        handle = open(_lock_path(domain), "a")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        os.utime(_lock_path(domain))
        _THIS_TEST.append(handle)
        return domain
    raise RuntimeError(
        "all 100 ROS domains are held by running pytest sessions (files rrcsim-ros-domain-*.lock "
        "in the temp dir)"
    )


@pytest.fixture(autouse=True)
def _domains_cool_down():
    yield
    _COOLING.append(list(_THIS_TEST))
    _THIS_TEST.clear()
    while len(_COOLING) > COOL_DOWN_TESTS:
        for handle in _COOLING.popleft():
            handle.close()  # releases the flock


def _graph_profile() -> None:
    # this process's own probes (rclpy_in_test) take the graph's Fast DDS profile, as its nodes do
    from rrc_ros.ros_main import use_graph_profile

    use_graph_profile()


_graph_profile()


def ros_env() -> dict:
    """Environment for one ROS 2 test: its own DDS domain (see `_claim_domain`), discovery on
    localhost only, the venv as ament prefix."""
    import sys

    return dict(
        os.environ,
        ROS_DOMAIN_ID=str(_claim_domain()),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        AMENT_PREFIX_PATH=sys.prefix,
        OPENBLAS_NUM_THREADS="1",
    )


def stop_nodes(procs, grace_s: float = 10.0) -> None:
    """End node processes a test started: SIGTERM to all, then SIGKILL what has not ended within
    grace_s (a hang guard: nodes end on SIGTERM at any moment, ros_main.shutdown_on_signals)."""
    import subprocess

    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def stop_bringup(proc, grace_s: float = 60.0) -> None:
    """End a `rrcsim bringup` the test started, if still running: SIGTERM first, so it tears its
    nodes down (they run in sessions of their own: a SIGKILLed bring-up leaves them orphaned),
    SIGKILL only if it has not ended within grace_s (a hang guard)."""
    import signal
    import subprocess

    if proc.poll() is not None:
        return
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def rclpy_in_test(env: dict):
    """rclpy initialised in this (the test's) process on the DDS domain of `env` (ros_env());
    returns the function that shuts it down and restores the environment, for the test's finally.
    """
    import rclpy

    keys = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")
    old = {k: os.environ.get(k) for k in keys}
    os.environ.update({k: env[k] for k in keys})
    rclpy.init()

    def done() -> None:
        rclpy.try_shutdown()
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v

    return done


def start_node(env, module, *params, name=None):
    """One node's process as `ros2 run` starts it: `python -m module --ros-args [-r
    __node:=name] -p param ...` in `env`, its output piped."""
    import subprocess
    import sys

    args = [sys.executable, "-m", module, "--ros-args"]
    if name:
        args += ["-r", f"__node:={name}"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(
        args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def run_bringup(tmp, *args, timeout=400):
    """`rrcsim bringup --repetitions 1 --logs tmp/logs --json - *args` in its own DDS domain:
    (the finished process, its JSON record or None)."""
    import json
    import subprocess
    import sys

    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "rrc_bringup.cli",
            "bringup",
            "--repetitions",
            "1",
            "--logs",
            str(tmp / "logs"),
            "--json",
            "-",
            *args,
        ],
        env=ros_env(),
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    return run, (json.loads(run.stdout) if run.stdout.strip().startswith("{") else None)


def headless_record(controller: str, case: str = "baseline") -> dict:
    """run_iso(controller, case, repetitions=1).record(), the headless reference a graph run is
    compared with, computed once per suite run for every worker (built_once; the JSON keeps each
    float exactly)."""
    import json

    def run(tmp):
        from rrc_sim.iso_run import run_iso

        record = run_iso(controller, case, repetitions=1).record()
        (tmp / "record.json").write_text(json.dumps(record))

    out = built_once(f"headless-{controller}-{case}", run)
    return json.loads((out / "record.json").read_text())


@pytest.fixture(scope="session")
def recorded():
    """A recorded lockstep graph run (ECT, baseline, 1 repetition): (bring-up record, bag path),
    recorded once per suite run for every worker (read only: a test that changes a bag copies
    it)."""
    import json

    def record(tmp):
        run, record = run_bringup(
            tmp, "--controller", "ect", "--record", str(tmp / "bag"), timeout=300
        )
        assert run.returncode == 0, run.stderr[-3000:]
        (tmp / "record.json").write_text(json.dumps(record))

    tmp = built_once("recorded", record)
    return json.loads((tmp / "record.json").read_text()), tmp / "bag"
