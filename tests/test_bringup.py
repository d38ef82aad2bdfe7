"""`rrcsim bringup`: the five-node lockstep graph gives the headless run's numbers, and is torn
down completely when it is told to stop."""

import os
import signal
import subprocess
import sys
import time

import psutil
import pytest

from conftest import headless_record
from conftest import ros_env as _env  # noqa: E402  every test its own DDS domain
from rrc_sim.iso_run import run_iso

pytestmark = pytest.mark.hang_guard(
    600, "rrcsim bringup's processes to end (a full graph run, or the teardown after a signal)"
)


def _bringup(env, *args, timeout=240):
    return subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "bringup", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


# every controller on the baseline, and every other case of the matrix under a controller in turn
GRAPH_RUNS = [
    ("pd", "baseline"),
    ("ect", "baseline"),
    ("ctcmf", "baseline"),
    ("ctdmf", "baseline"),
    ("pd", "rate100"),
    ("ctcmf", "payload"),
    ("ctdmf", "payload_under"),
    ("ect", "payload_over"),
    ("ctcmf", "no_acc"),
    ("ctdmf", "no_acc_vel"),
    ("ect", "hardware"),
    ("ctdmf", "hardware_payload"),
    ("ect", "hardware_payload"),
]


def test_the_graph_runs_cover_every_case_and_controller():
    from rrc_control.case import CASES
    from rrc_control.schemes import SCHEMES

    assert {c for _, c in GRAPH_RUNS} == set(CASES) and {s for s, _ in GRAPH_RUNS} == set(SCHEMES)


@pytest.mark.parametrize(
    "controller, case, compose",
    # and with the controllers in the plant's process (bring-up's --compose): CTDMF's 1 kHz loop
    # hosted, a motion controller on the plant's executor
    [(c, k, False) for c, k in GRAPH_RUNS]
    + [("ctdmf", "payload_under", True), ("ctcmf", "payload", True)],
)
def test_lockstep_graph_matches_headless_run(controller, case, compose, tmp_path):
    import json

    run = _bringup(
        _env(),
        "--controller",
        controller,
        "--case",
        case,
        "--repetitions",
        "1",
        "--json",
        "-",
        "--logs",
        str(tmp_path),
        *(["--compose"] if compose else []),
    )
    graph = json.loads(run.stdout)
    ref = headless_record(controller, case)
    assert ref["faults"] == [] and graph["faults"] == [], (ref["faults"], graph["faults"])
    assert run.returncode == 0, run.stderr
    for key, value in ref["metrics"].items():
        assert graph["metrics"][key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
    assert graph["lockstep_speed"] > 0


def _nodes_under(pid: int) -> list[int]:
    """The node processes under bring-up `pid`: its children (--spawn exec) or its zygote's
    (--spawn zygote), by the command line each shows (`python -m MODULE --ros-args ...`)."""
    return [
        p.pid for p in psutil.Process(pid).children(recursive=True) if "--ros-args" in p.cmdline()
    ]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    state = subprocess.run(
        ["ps", "-o", "stat=", "-p", str(pid)], capture_output=True, text=True
    ).stdout.strip()
    return bool(state) and not state.startswith("Z")


@pytest.mark.parametrize(
    "sig, spawn",
    [(signal.SIGTERM, "zygote"), (signal.SIGINT, "zygote"), (signal.SIGTERM, "exec")],
)
def test_bringup_leaves_no_orphans_on_signal(tmp_path, sig, spawn):
    env = _env()
    logs = tmp_path / f"graphtest{os.getpid()}"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rrc_bringup.cli",
            "bringup",
            "--controller",
            "ect",
            "--repetitions",
            "1",
            "--logs",
            str(logs),
            "--spawn",
            spawn,
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (logs / "arm_sim_node.log").exists():
        time.sleep(0.2)
    time.sleep(2.0)  # the graph is running
    nodes = _nodes_under(proc.pid)
    everyone = [p.pid for p in psutil.Process(proc.pid).children(recursive=True)]
    assert len(nodes) == 4  # trajectory, metrics, controller, plant
    proc.send_signal(sig)
    proc.wait(timeout=30)
    time.sleep(0.5)
    assert [p for p in everyone if _alive(p)] == []  # the nodes, and the zygote with them
    assert proc.returncode != 0


def test_config_files_are_current_and_valid(tmp_path):
    import yaml

    from rrc_bringup.bringup import CONFIG_DIR, GRAPH_CASES, case_parameters

    for case in GRAPH_CASES:
        committed = yaml.safe_load((CONFIG_DIR / f"{case}.yaml").read_text())
        assert committed == case_parameters(case), case
        for node, body in committed.items():
            assert set(body) == {"ros__parameters"}, node


def test_params_file_wins_and_graph_timing_is_refused(tmp_path):
    from rrc_bringup.bringup import apply_params_file

    nodes = [("arm_sim_node.arm_sim_node", ["watchdog_timeout_s:=2.0", "payload_scale:=0.0"])]
    f = tmp_path / "p.yaml"
    f.write_text("arm_sim_node:\n  ros__parameters:\n    watchdog_timeout_s: 0.5\n")
    ((module, params),) = apply_params_file(nodes, str(f))
    assert params == ["payload_scale:=0.0", f"__params_file:={f}"]
    f.write_text("trajectory_node:\n  ros__parameters:\n    hc_s: 0.01\n")
    with pytest.raises(
        ValueError, match="trajectory_node sets hc_s: the graph's timing comes from --case"
    ):
        apply_params_file([("trajectory_node.trajectory_node", [])], str(f))


def test_params_file_reaches_the_nodes(tmp_path):
    """Gains from the file win over the case's: kp = -5 makes the controller refuse to configure,
    and bring-up stops the whole graph with the node named."""
    f = tmp_path / "p.yaml"
    f.write_text("ct_controller_node:\n  ros__parameters:\n    kp: -5.0\n")
    logs = tmp_path / "logs"
    run = _bringup(
        _env(),
        "--controller",
        "ect",
        "--repetitions",
        "1",
        "--params",
        str(f),
        "--logs",
        str(logs),
        timeout=120,
    )
    assert run.returncode == 2
    assert "node ct_controller_node exited" in run.stderr
    assert (
        "configure refused: ect: kp must be positive and finite, got -5.0"
        in (logs / "ct_controller_node.log").read_text()
    )


def test_a_case_a_user_writes_runs_in_the_graph_as_headless(tmp_path, monkeypatch):
    """Any Case value (here: off-nominal Kc, a lighter beam mis-estimated, friction) goes to the
    nodes whole (run_graph takes the value) and scores as its headless run."""
    from dataclasses import replace

    from rrc_bringup.bringup import run_graph
    from rrc_control.case import case

    mine = replace(
        case("baseline", "ctcmf"),
        name="mine",
        kc_scale=(1.1, 0.9, 1.05, 0.95, 1.1, 0.9, 1.0),
        payload_scale=0.5,
        payload_estimate_scale=0.6,
        friction_scale=0.5,
        model_kc_scale=(1.05,) * 7,
    )
    for k, v in _env().items():
        monkeypatch.setenv(k, v)
    graph = run_graph("ctcmf", mine, repetitions=1, log_dir=str(tmp_path))
    ref = run_iso(mine, repetitions=1).record()
    assert ref["faults"] == [] and graph["faults"] == [], (ref["faults"], graph["faults"])
    assert graph["case"] == "mine"
    for key, value in ref["metrics"].items():
        assert graph["metrics"][key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
