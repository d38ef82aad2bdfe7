"""examples/: controllers written as a user would write them (plain rclpy, nothing imported from
the project) drive the plant through the interface of docs/interface.md alone."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ros_env, start_node, stop_nodes
from rrc_bringup.iso_run import run_iso
from rrc_description.drive_params import load_drives
from trajectory_node.iso_path import PathSpec
from trajectory_node.joint_path import plan

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

pytestmark = pytest.mark.hang_guard(
    300, "a lockstep graph driven by an example controller to end and be scored"
)


def test_a_users_velocity_pd_drives_the_plant_and_scores_as_the_built_in_pd(tmp_path):
    source = (EXAMPLES / "velocity_pd.py").read_text()
    assert "rrc_" not in source and "_node import" not in source  # nothing of the project
    env = ros_env()
    duration = plan(PathSpec(repetitions=1), load_drives()).duration_s
    metrics_json = tmp_path / "metrics.json"
    procs = [
        start_node(
            env,
            "trajectory_node.trajectory_node",
            "repetitions:=1",
            "controller:=user_velocity_pd",
            "require_pose_subscriber:=true",
        ),
        start_node(env, "metrics_node.metrics_node", f"json_path:={metrics_json}"),
        subprocess.Popen(
            [sys.executable, str(EXAMPLES / "velocity_pd.py")],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        ),
    ]
    try:
        plant = start_node(
            env,
            "arm_sim_node.arm_sim_node",
            "scheme:=pd",
            f"duration_s:={duration}",
            "require_pose_subscriber:=true",
        )
        procs.append(plant)
        try:
            plant.wait(timeout=240)  # hang guard: the plant's own run
            procs[1].wait(timeout=60)  # hang guard: the metrics node's result after it
        except subprocess.TimeoutExpired:
            pytest.fail("hang guard: the graph with the example controller did not end")
        log = plant.stdout.read()
    finally:
        stop_nodes(procs)
    assert plant.returncode == 0, log
    assert procs[1].returncode == 0, procs[1].stdout.read()
    got = json.loads(metrics_json.read_text())
    ref = run_iso("pd", "baseline", repetitions=1).record()["metrics"]
    for key, value in ref.items():  # the same law on the same plant: the built-in PD's numbers
        assert got[key] == pytest.approx(value, rel=1e-9), key


def _bringup_with(example: str, tmp_path, *args) -> tuple[dict, str]:
    """`rrcsim bringup --controller none ARGS` with examples/EXAMPLE started beside it: (the
    JSON record, bring-up's stderr)."""
    env = ros_env()
    bringup = subprocess.Popen(
        [sys.executable, "-m", "rrc_bringup.cli", "bringup", "--controller", "none", *args]
        + ["--repetitions", "1", "--json", "-", "--logs", str(tmp_path / "logs")],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    user = subprocess.Popen(
        [sys.executable, str(EXAMPLES / example)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        try:
            out, err = bringup.communicate(timeout=240)  # hang guard: the run and its scoring
        except subprocess.TimeoutExpired:
            pytest.fail(f"hang guard: bring-up with {example} did not end in 240 s")
    finally:
        stop_nodes([bringup, user])
    assert bringup.returncode == 0, err
    nodes = sorted(p.name.split(".")[0] for p in (tmp_path / "logs").glob("*_node*.log"))
    assert not any(n.startswith(("ct_controller", "torque_loop")) for n in nodes), nodes
    return json.loads(out), err


def test_bringup_with_no_controller_waits_for_the_users_and_scores_it(tmp_path):
    """`rrcsim bringup --controller none`: plant, trajectory and metrics nodes only; the user's
    controller, started beside it, drives the arm, and bring-up scores the run as the built-in
    PD's."""
    record, err = _bringup_with("velocity_pd.py", tmp_path)
    assert record["controller"] == "none" and record["interface"] == "pd", record
    assert "waiting up to 120 s for your controller on /velocity_command" in err, err
    ref = run_iso("pd", "baseline", repetitions=1).record()["metrics"]
    for key, value in ref.items():
        assert record["metrics"][key] == pytest.approx(value, rel=1e-9), key


def test_a_users_gravity_compensating_pd_drives_the_torque_loops_between_pd_and_ect(tmp_path):
    """examples/gravity_pd.py, its model from /robot_description (Pinocchio), sends Td to the
    analog torque loops (--interface ect). A PD with gravity compensation and the joints'
    inertias, but no model of the coupling or the acceleration: on every ISO measure it tracks
    better than the thesis's velocity PD and worse than computed torque (ECT)."""
    source = (EXAMPLES / "gravity_pd.py").read_text()
    assert "rrc_" not in source and "_node import" not in source  # nothing of the project
    record, err = _bringup_with("gravity_pd.py", tmp_path, "--interface", "ect")
    assert "waiting up to 120 s for your controller on /torque_command" in err, err
    assert record["faults"] == [], record["faults"]
    pd = run_iso("pd", "baseline", repetitions=1).record()["metrics"]
    ect = run_iso("ect", "baseline", repetitions=1).record()["metrics"]
    for key, value in record["metrics"].items():
        assert ect[key] < value < pd[key], (key, ect[key], value, pd[key])


@pytest.mark.parametrize(
    "args, says",
    [
        (["--controller", "none", "--standby", "ect"], "no --standby or --swap"),
        (["--controller", "none", "--compose"], "with --controller none there is none to host"),
        (["--controller", "ect", "--interface", "pd"], "--interface goes with --controller none"),
        (["--controller", "none", "--interface", "xyz"], "invalid choice: 'xyz'"),
    ],
)
def test_bringup_refuses_what_a_graph_without_a_controller_cannot_do(args, says):
    run = subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "bringup", *args],
        env=ros_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode != 0 and says in run.stderr, run.stderr
