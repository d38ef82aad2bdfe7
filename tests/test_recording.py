"""The live recorder (issue 5): a recorded lockstep graph loses no message (sent == written ==
what an independent MCAP reader finds), its bag scores like the live run, and the recorder
closes its bag on SIGTERM and SIGINT; a bag cut short by SIGKILL is reported by name."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from conftest import headless_record, ros_env, run_bringup
from rrc_bags.bag_tools import BagError, info, recover, score
from rrc_bringup.bringup import RECORD_HISTORY

pytestmark = pytest.mark.hang_guard(
    600,
    "a recorded graph run (session fixture) or the recorder process to close its bag after a "
    "signal",
)


def _mcap_counts(bag: Path) -> dict:
    from mcap.reader import make_reader

    counts = {}
    with open(next(bag.glob("*.mcap")), "rb") as f:
        for _, channel, _ in make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def _mcap_stamps(bag: Path, topic: str) -> set:
    from mcap.reader import make_reader

    with open(next(bag.glob("*.mcap")), "rb") as f:
        return {m.log_time for _, c, m in make_reader(f).iter_messages(topics=[topic])}


def test_recorded_graph_loses_no_message(recorded):
    record, bag = recorded
    sent, written = record["bag"]["sent"], record["bag"]["written"]
    # 21.6 s at 1 kHz, t = 0 included; a state re-sent while the plant waited counts twice
    assert sent["/joint_states"] >= 21601
    for topic in ("/clock", "/joint_states", "/tool_pose"):
        assert written[topic] == sent[topic], topic
    # the plant's final "done" is its last diagnostic; the trajectory adds its own "done"
    assert written["/diagnostics"] >= sent["/diagnostics"]
    found = _mcap_counts(bag)
    assert found == {t: n for t, n in written.items() if n}
    assert len(_mcap_stamps(bag, "/joint_states")) == 21601
    # every control instant, 0 .. 21.6 s every 25 ms (a point re-sent while the plant waited counts
    # once)
    for topic in ("/desired_joint_states", "/desired_pose", "/torque_command"):
        assert len(_mcap_stamps(bag, topic)) == 865, topic
    assert (
        len(_mcap_stamps(bag, "/tool_pose")) == 864
    )  # the plant stops at 21.6 s, before that instant's pose
    # every topic from its first instant: t = 0 starts only once the recorder has matched every
    # publisher (a late match lost the first second of commands, issue 22)
    for topic in ("/clock", "/joint_states", "/desired_joint_states", "/desired_pose"):
        assert min(_mcap_stamps(bag, topic)) == 0, topic
    assert (
        min(_mcap_stamps(bag, "/torque_command")) == 0
        and min(_mcap_stamps(bag, "/tool_pose")) == 0
    )
    described = info(bag)  # and the bag itself says nothing was lost
    assert (
        described["gaps"] == {}
        and described["recording"]["lost"] == {}
        and described["recording"]["missing_ticks"] == {}
    )


def test_recorded_bag_is_jazzy_mcap_with_offered_qos(recorded):
    _, bag = recorded
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    topics = {
        t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["topics_with_message_count"]
    }
    # what the publishers offered, as DDS discovery reports it (like rosbag2: reliability and
    # durability; history and depth are not part of discovery)
    offered = {t: m["offered_qos_profiles"] for t, m in topics.items()}
    assert [(p["reliability"], p["durability"]) for p in offered["/joint_states"]] == [
        ("reliable", "volatile")
    ]
    assert [(p["reliability"], p["durability"]) for p in offered["/run_info"]] == [
        ("reliable", "transient_local")
    ]
    assert topics["/joint_states"]["type_description_hash"].startswith("RIHS01_")


def test_recorded_bag_scores_like_the_live_run_and_the_headless_run(recorded):
    record, bag = recorded
    ref = headless_record("ect")["metrics"]
    from_bag = score(bag)
    for key, value in ref.items():
        assert record["metrics"][key] == pytest.approx(value, rel=1e-9), key
        assert from_bag[key] == pytest.approx(value, rel=1e-9), key
    described = info(bag)
    assert described["run_info"]["controller"] == "ect" and described["topics"]["/clock"][
        "rate_hz"
    ] == pytest.approx(1000.0, rel=1e-3)


def test_a_recorded_composed_ctdmf_run_has_every_ticks_command_and_scores_as_headless(tmp_path):
    """--compose: the plant hosts the 1 kHz loop, which publishes /torque_command only while
    someone but the plant listens. The recorder does, from before t = 0 (the plant starts only
    once it has matched every publisher): every tick's command and every Td is in the bag, and
    the bag scores as the headless run."""
    run, _ = run_bringup(
        tmp_path, "--controller", "ctdmf", "--compose", "--record", str(tmp_path / "bag")
    )
    assert run.returncode == 0, run.stderr[-3000:]
    bag = tmp_path / "bag"
    commands = _mcap_stamps(bag, "/torque_command")
    assert (
        set(range(0, 21_600 * 1_000_000, 1_000_000))
        <= commands
        <= set(range(0, 21_601 * 1_000_000, 1_000_000))
    )  # each tick 0 .. 21.599 s (the final state's answer may come as the plant stops)
    assert set(range(0, 21_600 * 1_000_000, 25_000_000)) <= _mcap_stamps(bag, "/torque_demand")
    ref = headless_record("ctdmf")["metrics"]
    from_bag = score(bag)
    for key, value in ref.items():
        assert from_bag[key] == pytest.approx(value, rel=1e-9), key
    described = info(bag)
    assert described["recording"]["lost"] == {} and described["gaps"] == {}


def _publish_burst(env: dict, n: int, skip: tuple = ()) -> subprocess.CompletedProcess:
    """Publish n JointStates and Clocks as fast as rclpy can (far above 1 kHz), with the KEEP_ALL
    history bring-up gives the 1 kHz publishers (bringup.RECORD_HISTORY); the ticks in `skip` are
    not sent (a publisher that lost them)."""
    code = f"""
import time, rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from rrc_ros.messages import joint_state, to_time
rclpy.init()
node = rclpy.create_node("burst")
qos = QoSProfile(history=HistoryPolicy.{RECORD_HISTORY.upper()}, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE)
pc = node.create_publisher(Clock, "/clock", qos)
ps = node.create_publisher(JointState, "/joint_states", qos)
t0 = time.monotonic()
while ((ps.get_subscription_count() < 1 or pc.get_subscription_count() < 1)
       and time.monotonic() - t0 < 20):
    rclpy.spin_once(node, timeout_sec=0.05)
time.sleep(0.5)
skip = set({list(skip)!r})
for k in range({n}):
    if k not in skip:
        pc.publish(Clock(clock=to_time(k * 1e-3)))
        ps.publish(joint_state(k * 1e-3, [0.0] * 7, [0.0] * 7, [0.0] * 7))
    if k % 500 == 499:
        time.sleep(0.25)   # 1 kHz on average, in bursts of 500
ps.wait_for_all_acked(); pc.wait_for_all_acked()
print("published", {n})
"""
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_rrcsim_record_closes_the_bag_on_signal(tmp_path, sig):
    env = ros_env()
    bag = tmp_path / "bag"
    rec = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rrc_bringup.cli",
            "record",
            "--out",
            str(bag),
            "--topics",
            "/clock",
            "/joint_states",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        burst = _publish_burst(env, 3000)
        assert burst.returncode == 0 and "published 3000" in burst.stdout, burst.stderr[-2000:]
        time.sleep(1.0)
        rec.send_signal(sig)
        out, _ = rec.communicate(timeout=30)
    finally:
        if rec.poll() is None:
            rec.kill()
    assert rec.returncode == 0, out
    summary = json.loads(out.split("recorder summary: ", 1)[1].splitlines()[0])
    assert summary["written"] == {"/clock": 3000, "/joint_states": 3000}
    assert _mcap_counts(bag) == {"/clock": 3000, "/joint_states": 3000}
    assert info(bag)["messages"] == 6000


def test_a_bag_cut_short_by_sigkill_is_reported_by_name(tmp_path):
    env = ros_env()
    bag = tmp_path / "bag"
    rec = subprocess.Popen(
        [sys.executable, "-m", "rrc_bringup.cli", "record", "--out", str(bag)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        assert (
            _publish_burst(env, 8000).returncode == 0
        )  # ~2.3 MB: two complete 1 MiB chunks, then the cut
        # kill once the recorder has written its two complete chunks (it may be behind under load)
        deadline = time.monotonic() + 120
        while (
            sum(f.stat().st_size for f in bag.glob("*.mcap")) < 2 * 2**20
            and time.monotonic() < deadline
        ):
            time.sleep(0.1)
        assert sum(f.stat().st_size for f in bag.glob("*.mcap")) >= 2 * 2**20, (
            "hang guard: the recorder wrote no 2 MiB within 120 s"
        )
    finally:
        os.killpg(rec.pid, signal.SIGKILL)
        rec.wait()
    with pytest.raises(BagError, match="cut short"):
        info(bag)
    cli = subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "score", str(bag)],
        env=env,
        capture_output=True,
        text=True,
    )
    assert cli.returncode == 2 and "cut short" in cli.stderr and "Traceback" not in cli.stderr
    # its complete chunks survive: a new bag of them, readable by rosbags and by the mcap reader
    out = recover(bag, tmp_path / "recovered")
    counts = out["messages"]
    assert set(counts) == {"/clock", "/joint_states"} and 4000 <= counts["/joint_states"] < 8000, (
        out
    )
    assert info(tmp_path / "recovered")["messages"] == sum(counts.values())
    stamps = sorted(_mcap_stamps(tmp_path / "recovered", "/joint_states"))
    assert stamps == [
        k * 1_000_000 for k in range(len(stamps))
    ]  # a prefix of what was sent, nothing out of order


def test_lost_messages_are_counted_and_reported_in_the_bag_and_by_rrcsim_info(tmp_path):
    """A publisher that lost 98 ticks (3.402 .. 3.499 s, as issue 10 saw): the recorder cannot
    have them, so it says so, in its summary and log, in the bag's metadata, and `rrcsim info`
    reports the gap from the bag's own stamps and exits 1."""
    env = ros_env()
    bag = tmp_path / "bag"
    rec = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rrc_bringup.cli",
            "record",
            "--out",
            str(bag),
            "--topics",
            "/clock",
            "/joint_states",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        burst = _publish_burst(env, 4000, skip=tuple(range(3402, 3500)))
        assert burst.returncode == 0, burst.stderr[-2000:]
        time.sleep(1.0)
        rec.send_signal(signal.SIGTERM)
        out, _ = rec.communicate(timeout=60)
    finally:
        if rec.poll() is None:
            rec.kill()
    assert rec.returncode == 0, out
    summary = json.loads(out.split("recorder summary: ", 1)[1].splitlines()[0])
    assert summary["written"] == {"/clock": 3902, "/joint_states": 3902}
    assert summary["missing_ticks"] == {"/clock": 98, "/joint_states": 98}
    assert summary["gaps"]["/joint_states"] == [[3.401, 3.5, 98]]
    assert (
        "messages lost: /joint_states misses 98 ticks: 3.401 -> 3.500 s (98); the bag says so"
        in out
    )
    described = info(bag)
    assert described["gaps"] == {
        t: {"missing": 98, "spans_s": [[3.401, 3.5, 98]]} for t in ("/clock", "/joint_states")
    }
    assert described["recording"]["missing_ticks"] == {"/clock": 98, "/joint_states": 98}
    cli = subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "info", str(bag)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert cli.returncode == 1, cli.stdout + cli.stderr
    assert "LOST: /joint_states misses 98 ticks: 3.401 -> 3.500 s (98)" in cli.stdout
    assert "recording incomplete: /clock misses 98 ticks" in cli.stderr


def test_recorder_refuses_unknown_topics_and_an_existing_bag(tmp_path):
    env = ros_env()
    run = lambda *a: subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "record", *a],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )  # noqa: E731
    bad = run("--out", str(tmp_path / "b"), "--topics", "/joint_state")
    assert bad.returncode == 2 and "unknown topic(s) /joint_state" in bad.stderr
    (tmp_path / "exists").mkdir()
    again = run("--out", str(tmp_path / "exists"))
    assert again.returncode == 2 and "exists; a bag is never overwritten" in again.stderr
