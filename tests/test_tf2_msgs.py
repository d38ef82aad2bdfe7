"""tf2_msgs, built by `make setup` with rosidl (interfaces/tf2_msgs), is ROS 2 Jazzy's: the same
type hashes as rosbags' Jazzy typestore, over DDS too, and the same CDR bytes."""

import json
import sys
from pathlib import Path

import pytest

from conftest import rclpy_in_test, ros_env

pytestmark = pytest.mark.hang_guard(
    120, "an rclpy publisher of tf2_msgs/msg/TFMessage to be listed in the graph"
)

# (rosidl type description file under share/tf2_msgs, type name)
TYPES = [
    ("msg/TFMessage.json", "tf2_msgs/msg/TFMessage"),
    ("msg/TF2Error.json", "tf2_msgs/msg/TF2Error"),
]


@pytest.mark.parametrize("json_file,typename", TYPES)
def test_generated_type_hash_is_jazzys(json_file, typename):
    from rosbags.typesys import Stores, get_typestore

    described = json.loads((Path(sys.prefix) / "share" / "tf2_msgs" / json_file).read_text())
    hashes = {h["type_name"]: h["hash_string"] for h in described["type_hashes"]}
    assert hashes[typename] == get_typestore(Stores.ROS2_JAZZY).hash_rihs01(typename)
    assert hashes[typename].startswith("RIHS01_")


def test_tfmessage_over_dds_has_jazzys_hash_and_bytes():
    import rclpy
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import serialize_message
    from rosbags.typesys import Stores, get_typestore
    from tf2_msgs.msg import TFMessage

    store = get_typestore(Stores.ROS2_JAZZY)
    t = TransformStamped()
    t.header.stamp.sec, t.header.stamp.nanosec, t.header.frame_id, t.child_frame_id = (
        3,
        25_000_000,
        "base_link",
        "link_1",
    )
    t.transform.translation.x, t.transform.rotation.z, t.transform.rotation.w = 0.5, 0.6, 0.8
    raw = serialize_message(TFMessage(transforms=[t, t]))
    back = store.deserialize_cdr(raw, "tf2_msgs/msg/TFMessage")
    assert [x.child_frame_id for x in back.transforms] == ["link_1", "link_1"]
    assert (
        back.transforms[1].transform.rotation.z == 0.6
        and back.transforms[0].header.stamp.nanosec == 25_000_000
    )
    # and back through rosbags' serializer to rclpy: the same message (bytes are not compared: the
    # alignment padding rclpy's CDR writer leaves is not zeroed, seen as 0x20 at a string's end)
    from rclpy.serialization import deserialize_message

    again = deserialize_message(
        bytes(store.serialize_cdr(back, "tf2_msgs/msg/TFMessage")), TFMessage
    )
    assert again == TFMessage(transforms=[t, t])
    done = rclpy_in_test(ros_env())
    try:
        node = rclpy.create_node("tf2_msgs_probe")
        node.create_publisher(TFMessage, "/tf", 10)
        infos = node.get_publishers_info_by_topic("/tf")
        assert [str(i.topic_type_hash) for i in infos] == [
            store.hash_rihs01("tf2_msgs/msg/TFMessage")
        ]
        assert infos[0].topic_type == "tf2_msgs/msg/TFMessage"
        node.destroy_node()
    finally:
        done()
