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
