"""Bags of runs (issue 5, first part): written as Jazzy does (MCAP, metadata v9), read back by
an independent MCAP reader, scored from the bag alone; bad bags are refused by name."""

import json
import shutil
import subprocess
import sys

import pytest
import yaml

from rrc_bags.bag_tools import BagError, info, score, write_run_bag
from rrc_sim.iso_run import run_iso


@pytest.fixture(scope="module")
def run():
    return run_iso("ect", "baseline", repetitions=1)


@pytest.fixture(scope="module")
def bag(run, tmp_path_factory):
    return write_run_bag(tmp_path_factory.mktemp("bags") / "ect_baseline", run)


def test_bag_is_rosbag2_jazzy_mcap(bag):
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    latched = str(topics["/run_info"]["topic_metadata"]["offered_qos_profiles"]).lower()
    volatile = str(topics["/tool_pose"]["topic_metadata"]["offered_qos_profiles"]).lower()
    assert (
        "durability: 1" in latched or "transient_local" in latched
    )  # each topic's offered QoS is recorded
    assert "durability: 2" in volatile or "volatile" in volatile


def test_an_independent_mcap_reader_reads_it(bag, run):
    from mcap.reader import make_reader

    files = list(bag.glob("*.mcap"))
    assert len(files) == 1
    with open(files[0], "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {c.topic: c for c in summary.channels.values()}
        counts = {
            channels_id: n for channels_id, n in summary.statistics.channel_message_counts.items()
        }
        by_topic = {c.topic: counts[c.id] for c in summary.channels.values()}
        schemas = {s.name for s in summary.schemas.values()}
    assert by_topic["/tool_pose"] == by_topic["/desired_pose"] == len(run.result.log["t"])
    assert channels["/joint_states"].message_encoding == "cdr"
    assert {
        "sensor_msgs/msg/JointState",
        "geometry_msgs/msg/PoseStamped",
        "std_msgs/msg/String",
    } <= schemas


def test_score_from_the_bag_alone_equals_the_run(bag, run):
    from_bag = score(bag)
    for key, value in run.metrics.items():
        assert from_bag[key] == pytest.approx(value, rel=1e-9), key


def test_info_lists_topics_counts_and_the_run(bag):
    out = info(bag)
    assert out["topics"]["/joint_states"]["count"] == out["topics"]["/tool_pose"]["count"] > 800
    assert out["run_info"]["controller"] == "ect" and out["run_info"]["repetitions"] == 1
    assert out["topics"]["/tool_pose"]["rate_hz"] == pytest.approx(40.0, rel=0.01)


def _copy_without(bag, tmp_path, topic):
    """Rewrite the bag without one topic (rosbags reader -> writer)."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer

    from rrc_bags.bag_tools import GRAPH_TOPICS, TYPESTORE

    out = tmp_path / f"without{topic.replace('/', '_')}"
    with (
        AnyReader([bag], default_typestore=TYPESTORE) as reader,
        Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as writer,
    ):
        conns = {}
        for c in reader.connections:
            if c.topic != topic:
                conns[c.id] = writer.add_connection(
                    c.topic,
                    c.msgtype,
                    typestore=TYPESTORE,
                    offered_qos_profiles=[GRAPH_TOPICS[c.topic][1]],
                )
        for c, t, raw in reader.messages():
            if c.id in conns:
                writer.write(conns[c.id], t, raw)
    return out


def test_bad_bags_are_refused_by_name(bag, tmp_path):
    with pytest.raises(BagError, match="no such bag"):
        score(tmp_path / "nothing")
    with pytest.raises(BagError, match="bag has no /run_info"):
        score(_copy_without(bag, tmp_path, "/run_info"))
    with pytest.raises(BagError, match="/tool_pose has 0 of the 864 path samples"):
        score(_copy_without(bag, tmp_path, "/tool_pose"))
    truncated = tmp_path / "truncated"
    shutil.copytree(bag, truncated)
    mcap = next(truncated.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    with pytest.raises(
        BagError,
        match=r"recording was cut short .*without the MCAP end magic.*`rrcsim recover .* --out "
        r"NEW`",
    ):
        score(truncated)
    from rrc_bags.bag_tools import recover

    fixed = recover(
        truncated, tmp_path / "recovered"
    )  # what the message points to runs on it (this bag is one
    assert (
        fixed["stopped"].endswith("at the cut")
        and (tmp_path / "recovered" / "metadata.yaml").exists()
    )  # chunk: none complete)


def test_other_robot_is_refused(run, tmp_path, monkeypatch):
    import rrc_bags.bag_tools as bt

    monkeypatch.setattr(bt, "JOINT_NAMES", tuple(f"j{i}" for i in range(7)))
    other = write_run_bag(tmp_path / "other", run)
    monkeypatch.undo()
    with pytest.raises(BagError, match="a bag of another robot"):
        score(other)


def test_rrcsim_score_and_info_cli(bag, tmp_path):
    ok = subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "score", str(bag), "--json", "-"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert ok.returncode == 0 and set(json.loads(ok.stdout)) == {
        "L2_T_mm",
        "Linf_T_mm",
        "L2_O_mrad",
        "Linf_O_mrad",
        "CO_mm",
    }
    bad = subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "score", str(tmp_path / "none")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 2 and "no such bag" in bad.stderr and "Traceback" not in bad.stderr
    shown = subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "info", str(bag)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (
        shown.returncode == 0 and "/tool_pose" in shown.stdout and "controller=ect" in shown.stdout
    )


def test_joint_states_of_the_graphs_layouts_decode_as_rosbags_does_the_rest_is_left_to_it():
    """bag_tools.joint_state_values (ros_wire's offsets, at once) gives rosbags' stamp and values
    bit for bit for the layouts the graph publishes, and leaves any other JointState (another
    robot's names, a frame_id, 6 values, padding rosbags refuses) to rosbags' deserializer."""
    import numpy as np

    from rrc_bags.bag_tools import TYPESTORE, joint_state_values
    from rrc_ros.ros_wire import JointStateWire

    ts = TYPESTORE
    JointState, Header, Time = (
        ts.types[t]
        for t in (
            "sensor_msgs/msg/JointState",
            "std_msgs/msg/Header",
            "builtin_interfaces/msg/Time",
        )
    )
    rng = np.random.default_rng(5)
    names = [f"joint_{j + 1}" for j in range(7)]

    def ours(fields, ns):
        return JointStateWire(fields).write(ns, *(rng.normal(size=7) for _ in fields))

    def rosbags(ns, frame_id="", name=names, n=7, fields=("position", "velocity", "effort")):
        values = {
            f: rng.normal(size=n) if f in fields else np.zeros(0)
            for f in ("position", "velocity", "effort")
        }
        msg = JointState(
            header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame_id),
            name=name,
            **values,
        )
        return bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/JointState"))

    everything = ("position", "velocity", "effort")
    raws = [
        ours(everything, 1_000_000),
        ours(("effort",), 2_000_000),
        ours(("position",), 3_000_000),
        rosbags(4_000_000),
        rosbags(5_000_000, fields=("effort",)),
        rosbags(6_000_000, frame_id="base_link"),
        rosbags(7_000_000, name=[f"j{i}" for i in range(7)]),
        rosbags(8_000_000, n=6),
        ours(("effort",), 9_000_000) + b"\0" * 8,  # rclpy reads it, rosbags refuses it
    ]
    # the layouts that carry the fields (rosbags serializes the graph's layouts byte for byte)
    expected = {
        everything: [1, 0, 0, 1, 0, 0, 0, 0, 0],
        ("position", "effort"): [1, 0, 0, 1, 0, 0, 0, 0, 0],
        ("effort",): [1, 1, 0, 1, 1, 0, 0, 0, 0],
        ("position",): [1, 0, 1, 1, 0, 0, 0, 0, 0],
    }
    for fields, decoded in expected.items():
        done, stamps, values = joint_state_values(raws, fields)
        assert done.astype(int).tolist() == decoded, fields
        for k in np.flatnonzero(done):
            msg = ts.deserialize_cdr(raws[k], "sensor_msgs/msg/JointState")
            assert list(msg.name) == names and msg.header.frame_id == ""
            assert stamps[k] == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            for f in fields:
                assert values[f][k].tobytes() == np.asarray(getattr(msg, f), float).tobytes()
    with pytest.raises(Exception, match="size mismatch"):
        ts.deserialize_cdr(raws[-1], "sensor_msgs/msg/JointState")
