"""The robot state a ROS 2 user's 3D panel needs (issue 13): the URDF with visuals on
/robot_description, the tf tree base_link -> link_1..link_7 -> flange -> tool0 on /tf and
/tf_static from the forward kinematics of /tool_pose, the commanded tool frame, recorded by
default and decoded by the independent mcap_ros2 decoder; the bag names its distribution."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import yaml

from arm_sim_node.robot_state import RobotStateTree, compose, urdf_joints
from rrc_description.robot_model import DESIRED_TOOL_FRAME, build_model, tool_pose
from rrc_description.urdf_builder import URDF_PATH

pytestmark = pytest.mark.hang_guard(600, "a recorded graph run (session fixture `recorded`)")

CHAIN = ["base_link", *(f"link_{i}" for i in range(1, 8)), "flange", "tool0"]
NS = 1_000_000_000


def test_tf_tree_is_the_urdf_chain_and_gives_the_tool_pose(rng):
    tree = RobotStateTree()
    assert [p for p, _ in tree.moving + tree.fixed] == CHAIN[:-1] and [
        c for _, c in tree.moving + tree.fixed
    ] == CHAIN[1:]
    assert [kind for _, kind, _, _ in urdf_joints(URDF_PATH.read_text())] == ["revolute"] * 7 + [
        "fixed"
    ] * 2
    model = build_model()
    data = model.createData()
    for q in rng.uniform(-3.0, 3.0, (20, 7)):
        chain = compose(list(tree.dynamic(q)) + list(tree.static()))
        ref = tool_pose(model, data, q)
        assert np.abs(chain.translation - ref.translation).max() < 1e-12
        assert np.abs(chain.rotation - ref.rotation).max() < 1e-12
        assert np.allclose(np.linalg.norm(tree.dynamic(q)[:, 3:], axis=1), 1.0, atol=1e-15)


def test_the_preallocated_tf_message_is_a_tfmessage(rng):
    """robot_state.TfCdr writes what rosbags' and rclpy's TFMessage read, frames and values."""
    from rclpy.serialization import deserialize_message
    from rosbags.typesys import Stores, get_typestore
    from tf2_msgs.msg import TFMessage

    from arm_sim_node.robot_state import TfCdr

    tree = RobotStateTree()
    cdr = TfCdr(tree.moving + [("base_link", "a_much_longer_frame_name_to_shift_the_alignment")])
    for q in rng.uniform(-3.0, 3.0, (3, 7)):
        rows = np.vstack([tree.dynamic(q), rng.normal(size=7)])
        raw = cdr.write(21, 600_000_000, rows)
        for msg in (
            get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(raw, "tf2_msgs/msg/TFMessage"),
            deserialize_message(raw, TFMessage),
        ):
            got = [
                [
                    t.transform.translation.x,
                    t.transform.translation.y,
                    t.transform.translation.z,
                    t.transform.rotation.x,
                    t.transform.rotation.y,
                    t.transform.rotation.z,
                    t.transform.rotation.w,
                ]
                for t in msg.transforms
            ]
            assert np.array_equal(np.array(got), rows)
            assert [(t.header.frame_id, t.child_frame_id) for t in msg.transforms] == cdr_frames(
                tree
            )
            assert {(t.header.stamp.sec, t.header.stamp.nanosec) for t in msg.transforms} == {
                (21, 600_000_000)
            }


def cdr_frames(tree):
    return tree.moving + [("base_link", "a_much_longer_frame_name_to_shift_the_alignment")]


def test_the_urdf_shows_every_link():
    root = ET.fromstring(URDF_PATH.read_text())
    visuals = {link.get("name"): len(link.findall("visual")) for link in root.iter("link")}
    assert (
        all(visuals[f"link_{i}"] >= 1 for i in range(1, 8))
        and visuals["base_link"] >= 1
        and visuals["flange"] >= 1
    )
    # every visual names a material the URDF defines (RViz and Foxglove colour them)
    defined = {m.get("name") for m in root.findall("material")}
    assert {m.get("name") for v in root.iter("visual") for m in v.findall("material")} <= defined


def test_tf_rate_must_be_whole_ticks():
    from arm_sim_node.plant_parameters import PARAMETERS

    check = next(p for p in PARAMETERS if p.name == "tf_rate_hz").check
    for ok in (0.0, 50.0, 1000.0, 40.0, 1.0):
        check(ok, {"tick_s": 0.001})
    for bad in (30.0, 2000.0, 0.3):
        with pytest.raises(ValueError, match="whole number of plant ticks"):
            check(bad, {"tick_s": 0.001})


def _decoded(bag, topics):
    """{topic: [(log_time ns, message)]} decoded by mcap_ros2 (independent of rosbags and
    rclpy)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = {t: [] for t in topics}
    with open(next(bag.glob("*.mcap")), "rb") as f:
        for _, channel, message, msg in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages(topics=topics):
            out[channel.topic].append((message.log_time, msg))
    return out


def _stamp(header) -> int:
    return header.stamp.sec * NS + header.stamp.nanosec


def _se3(t) -> pin.SE3:
    r, p = t.transform.rotation, t.transform.translation
    return pin.SE3(pin.Quaternion(r.w, r.x, r.y, r.z).matrix(), np.array([p.x, p.y, p.z]))


def test_recorded_tf_chain_gives_the_tool_pose_of_the_same_instant(recorded):
    _, bag = recorded
    got = _decoded(bag, ["/tf", "/tf_static", "/tool_pose", "/desired_pose", "/robot_description"])
    assert [m.data for _, m in got["/robot_description"]] == [URDF_PATH.read_text()]
    ((static_time, static),) = got["/tf_static"]
    fixed = {t.child_frame_id: t for t in static.transforms}
    assert [(t.header.frame_id, t.child_frame_id) for t in static.transforms] == [
        ("link_7", "flange"),
        ("flange", "tool0"),
    ]
    links, desired = {}, {}
    for log_time, msg in got["/tf"]:
        stamps = {_stamp(t.header) for t in msg.transforms}
        assert stamps == {log_time}  # one instant per message, recorded at its stamp
        children = [t.child_frame_id for t in msg.transforms]
        if children == [DESIRED_TOOL_FRAME]:
            desired[log_time] = msg.transforms[0]
        else:
            assert [(t.header.frame_id, t.child_frame_id) for t in msg.transforms] == list(
                zip(CHAIN[:7], CHAIN[1:8])
            )
            assert log_time not in links  # once per instant, never re-sent
            links[log_time] = {t.child_frame_id: t for t in msg.transforms}
    # the plant's /tf every 20 ms of sim time (tf_rate_hz 50), t = 0 to the end of the 21.6 s run
    assert sorted(links) == [k * 20_000_000 for k in range(1081)]
    poses = {_stamp(m.header): m for _, m in got["/tool_pose"]}
    common = sorted(set(poses) & set(links))
    assert (
        len(common) == 216
    )  # every 100 ms, where the 25 ms poses meet the 20 ms frames (no pose at the end, 21.6 s)
    for ns in common:
        chain = pin.SE3.Identity()
        for child in CHAIN[1:8]:
            chain = chain * _se3(links[ns][child])
        chain = chain * _se3(fixed["flange"]) * _se3(fixed["tool0"])
        p, o = poses[ns].pose.position, poses[ns].pose.orientation
        assert np.abs(chain.translation - [p.x, p.y, p.z]).max() < 1e-9, ns
        assert np.abs(chain.rotation - pin.Quaternion(o.w, o.x, o.y, o.z).matrix()).max() < 1e-9, (
            ns
        )
    # the commanded tool frame is /desired_pose itself, at every control instant
    wanted = {_stamp(m.header): m for _, m in got["/desired_pose"]}
    assert sorted(desired) == sorted(wanted)
    for ns, t in desired.items():
        p = wanted[ns].pose.position
        assert t.header.frame_id == "base_link" and (
            t.transform.translation.x,
            t.transform.translation.y,
            t.transform.translation.z,
        ) == (p.x, p.y, p.z)


def test_recorded_bag_offers_robot_state_qos_and_names_jazzy(recorded):
    record, bag = recorded
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["ros_distro"] == "jazzy"
    topics = {
        t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["topics_with_message_count"]
    }
    for topic, durability in (
        ("/tf", "volatile"),
        ("/tf_static", "transient_local"),
        ("/robot_description", "transient_local"),
    ):
        assert {
            (p["reliability"], p["durability"]) for p in topics[topic]["offered_qos_profiles"]
        } == {("reliable", durability)}, topic
    assert (
        topics["/tf"]["type_description_hash"]
        == "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
    )
    sent, written = record["bag"]["sent"], record["bag"]["written"]
    for topic in ("/robot_description", "/tf_static"):
        assert written[topic] == sent[topic] == 1, topic
    # the plant's frames (each once) and trajectory_node's commanded tool frame (with each
    # /desired_pose)
    plant_frames = [
        m for _, m in _decoded(bag, ["/tf"])["/tf"] if m.transforms[0].child_frame_id == "link_1"
    ]
    assert len(plant_frames) == sent["/tf"] == 1081 and written["/tf"] >= sent["/tf"] + 865
    from mcap.reader import make_reader

    with open(next(bag.glob("*.mcap")), "rb") as f:  # the MCAP file's own copy of the metadata too
        (record_meta,) = [m for m in make_reader(f).iter_metadata() if m.name == "rosbag2"]
    assert yaml.safe_load(record_meta.metadata["serialized_metadata"])["ros_distro"] == "jazzy"


def test_info_lists_the_robot_state_topics(recorded):
    from rrc_bags.bag_tools import info

    out = info(recorded[1])
    assert (
        out["topics"]["/tf"]["type"]
        == out["topics"]["/tf_static"]["type"]
        == "tf2_msgs/msg/TFMessage"
    )
    assert out["topics"]["/robot_description"]["count"] == 1 and out["ros_distro"] == "jazzy"


def test_headless_bag_names_jazzy(tmp_path):
    from rrc_bags.bag_writer import BagWriter, ros_distro

    assert ros_distro() == "jazzy"  # this machine's rclpy is the ros-jazzy wheel
    with BagWriter(tmp_path / "bag", distro="rolling"):
        pass
    assert (
        yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())[
            "rosbag2_bagfile_information"
        ]["ros_distro"]
        == "rolling"
    )
