"""Replaying bags (issue 5): a recorded run's desired path replayed into a fresh plant and
controller in lockstep gives the recorded run's metrics; its poses replayed into a metrics node
alone give its score; a replay recorded again carries the same bytes."""

import json
import subprocess
import sys
import time

import pytest

from conftest import ros_env
from rrc_bags.bag_tools import bag_messages, score
from rrc_bringup.bringup import Graph, graph_nodes

pytestmark = pytest.mark.hang_guard(
    600,
    "rrcsim replay of a recorded bag into live nodes "
    "(the recorded-run fixture runs a graph first)",
)


def _replay(env, bag, *args):
    return subprocess.Popen(
        [sys.executable, "-m", "rrc_bringup.cli", "replay", str(bag), *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def _wait(proc, timeout=240):
    out, _ = proc.communicate(timeout=timeout)
    return out


def test_replayed_path_into_a_fresh_plant_and_controller_reproduces_the_run(recorded, tmp_path):
    record, bag = recorded
    env = ros_env()
    nodes, _ = graph_nodes("ect", "baseline", 1, str(tmp_path / "metrics.json"))
    graph = Graph(env)
    try:
        for module, params in nodes:
            if not module.startswith("trajectory_node"):  # the bag stands in for the path
                graph.start(module, params, tmp_path)
        player = _replay(
            env,
            bag,
            "--topics",
            "/run_info",
            "/desired_joint_states",
            "/desired_pose",
            "--follow-clock",
            "--wait-for-subscribers",
            "60",
        )
        out = _wait(player)
        assert player.returncode == 0, out
        plant = next(p for m, p in graph.procs if m.startswith("arm_sim_node"))
        assert plant.wait(timeout=60) == 0, (tmp_path / "arm_sim_node.log").read_text()[-2000:]
        metrics_proc = next(p for m, p in graph.procs if m.startswith("metrics_node"))
        metrics_proc.wait(timeout=30)
        replayed = json.loads((tmp_path / "metrics.json").read_text())
    finally:
        graph.teardown()
    for key, value in record["metrics"].items():
        assert replayed[key] == pytest.approx(value, rel=1e-9), key


def test_replayed_poses_into_a_metrics_node_alone_reproduce_its_score(recorded, tmp_path):
    _, bag = recorded
    env = ros_env()
    graph = Graph(env)
    try:
        metrics = graph.start(
            "metrics_node.metrics_node", [f"json_path:={tmp_path / 'metrics.json'}"], tmp_path
        )
        player = _replay(
            env,
            bag,
            "--topics",
            "/run_info",
            "/desired_pose",
            "/tool_pose",
            "--rate",
            "20",
            "--wait-for-subscribers",
            "60",
        )
        out = _wait(player)
        assert player.returncode == 0 and "replayed " in out, out
        assert metrics.wait(timeout=60) == 0
    finally:
        graph.teardown()
    replayed = json.loads((tmp_path / "metrics.json").read_text())
    for key, value in score(bag).items():
        assert replayed[key] == pytest.approx(value, rel=1e-12), key


def test_a_recorded_replay_carries_the_same_bytes_and_clock_follows_the_bag(recorded, tmp_path):
    _, bag = recorded
    env = ros_env()
    topics = ["/run_info", "/desired_pose", "/tool_pose", "/diagnostics"]
    again = tmp_path / "again"
    rec = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rrc_bringup.cli",
            "record",
            "--out",
            str(again),
            "--topics",
            *topics,
            "/clock",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        time.sleep(2.0)
        player = _replay(
            env,
            bag,
            "--topics",
            *topics,
            "--rate",
            "20",
            "--clock",
            "100",
            "--wait-for-subscribers",
            "60",
        )
        out = _wait(player)
        assert player.returncode == 0, out
        time.sleep(1.0)
        rec.send_signal(2)
        rec_out, _ = rec.communicate(timeout=30)
    finally:
        if rec.poll() is None:
            rec.kill()
    original, _, _ = bag_messages(bag, topics)
    replayed, _, _ = bag_messages(again, topics)
    assert sorted(original) == sorted(replayed)  # same topics, stamps and serialized bytes
    clock, _, _ = bag_messages(again, ["/clock"])
    stamps = [m[1] for m in clock]
    assert (
        stamps == sorted(stamps)
        and stamps[0] == 0
        and len(stamps) == pytest.approx(21.6 * 100, abs=2)
    ), rec_out


def test_replay_errors_are_clear(tmp_path):
    env = ros_env()
    run = lambda *a: subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "replay", *a],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )  # noqa: E731
    missing = run(str(tmp_path / "nope"))
    assert (
        missing.returncode == 2
        and "no such bag" in missing.stderr
        and "Traceback" not in missing.stderr
    )
    both = run(str(tmp_path), "--clock", "--follow-clock")
    assert both.returncode == 2 and "exclude each other" in both.stderr
