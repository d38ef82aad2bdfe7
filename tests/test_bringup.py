"""`rrcsim bringup`: the five-node lockstep graph gives the headless run's numbers, and is torn
down completely when it is told to stop."""
import os
import signal
import subprocess
import sys
import time

import pytest

from rrc_bringup.iso_run import run_iso

_DOMAIN = [140 + os.getpid() % 50]


def _env():
    _DOMAIN[0] += 1
    return dict(os.environ, ROS_DOMAIN_ID=str(_DOMAIN[0] % 200 + 20), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                AMENT_PREFIX_PATH=sys.prefix, OPENBLAS_NUM_THREADS="1")


def _bringup(env, *args, timeout=240):
    return subprocess.run([sys.executable, "-m", "rrc_bringup.cli", "bringup", *args], env=env, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("controller", ["pd", "ect", "ctcmf", "ctdmf"])
def test_lockstep_graph_matches_headless_run(controller, tmp_path):
    import json

    run = _bringup(_env(), "--controller", controller, "--repetitions", "1", "--json", "-", "--logs", str(tmp_path))
    graph = json.loads(run.stdout)
    ref = run_iso(controller, "baseline", repetitions=1).record()
    if ref["metrics"] is None:   # the model-following schemes trip at the wrist (README): the same fault
        assert run.returncode == 1 and graph["metrics"] is None
        assert graph["faults"][0]["message"] == ref["faults"][0]["message"]
        return
    assert run.returncode == 0, run.stderr
    for key, value in ref["metrics"].items():
        assert graph["metrics"][key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
    assert graph["lockstep_speed"] > 0


def _children_of(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-eo", "pid,ppid"], capture_output=True, text=True).stdout
    return [int(a) for a, b in (line.split() for line in out.splitlines()[1:]) if int(b) == pid]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    state = subprocess.run(["ps", "-o", "stat=", "-p", str(pid)], capture_output=True, text=True).stdout.strip()
    return bool(state) and not state.startswith("Z")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_bringup_leaves_no_orphans_on_signal(tmp_path, sig):
    env = _env()
    logs = tmp_path / f"graphtest{os.getpid()}"
    proc = subprocess.Popen([sys.executable, "-m", "rrc_bringup.cli", "bringup", "--controller", "ect", "--repetitions", "1",
                             "--logs", str(logs)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (logs / "arm_sim_node.log").exists():
        time.sleep(0.2)
    time.sleep(2.0)  # the graph is running
    nodes = _children_of(proc.pid)
    assert len(nodes) == 4  # trajectory, metrics, controller, plant
    proc.send_signal(sig)
    proc.wait(timeout=30)
    time.sleep(0.5)
    assert [p for p in nodes if _alive(p)] == []
    assert proc.returncode != 0
