"""rrc_ros.ros_wire: what the wires write is what rclpy reads, what rclpy writes the wires read,
and a message of any other layout is left to rclpy (None), never misread."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
pose7s = st.lists(finite, min_size=7, max_size=7)
stamps = st.integers(0, 2**31 - 1).flatmap(
    lambda sec: st.integers(0, 999_999_999).map(lambda ns: sec * 1_000_000_000 + ns)
)


def _pose_msg(frame_id, stamp_ns, pose7):
    from geometry_msgs.msg import PoseStamped

    msg = PoseStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.header.frame_id = frame_id
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = pose7
    return msg


@settings(max_examples=60, deadline=None)
@given(stamp=stamps, pose7=pose7s)
def test_pose_wire_writes_what_rclpy_reads_and_reads_what_rclpy_writes(stamp, pose7):
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message, serialize_message

    from rrc_ros.ros_wire import PoseStampedWire

    wire = PoseStampedWire("base_link")
    msg = deserialize_message(wire.write(stamp, np.array(pose7)), PoseStamped)
    assert msg == _pose_msg("base_link", stamp, pose7)
    got = wire.read(serialize_message(_pose_msg("base_link", stamp, pose7)))
    assert got is not None and got[0] == stamp
    assert list(got[1]["pose"]) == pose7


@settings(max_examples=30, deadline=None)
@given(frame_id=st.text(max_size=20).filter(lambda f: f != "base_link" and "\0" not in f))
def test_pose_wire_leaves_any_other_frame_to_rclpy(frame_id):
    from rclpy.serialization import serialize_message

    from rrc_ros.ros_wire import PoseStampedWire

    raw = serialize_message(_pose_msg(frame_id, 5, [1.0] * 7))
    assert PoseStampedWire("base_link").read(raw) is None


def test_metrics_read_pose_takes_both_layouts_alike():
    from rclpy.serialization import serialize_message

    from metrics_node.metrics_node import read_pose
    from rrc_ros.ros_wire import PoseStampedWire

    wire = PoseStampedWire("base_link")
    pose7 = [0.5, -0.25, 1.125, 0.0, 0.6, 0.0, 0.8]
    ours = read_pose(wire.write(3_025_000_000, np.array(pose7)), wire)
    theirs = read_pose(serialize_message(_pose_msg("world", 3_025_000_000, pose7)), wire)
    assert ours == theirs == (3_025_000_000, tuple(pose7))


@settings(max_examples=40, deadline=None)
@given(stamp=stamps, values=st.lists(finite, min_size=21, max_size=21))
def test_joint_state_wire_round_trips_through_rclpy(stamp, values):
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    from rrc_ros.ros_wire import JointStateWire

    wire = JointStateWire(("position", "velocity", "effort"))
    arrays = [np.array(values[7 * i : 7 * i + 7]) for i in range(3)]
    msg = deserialize_message(wire.write(stamp, *arrays), JointState)
    assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == stamp
    assert [list(msg.position), list(msg.velocity), list(msg.effort)] == [
        a.tolist() for a in arrays
    ]
    got = wire.read(serialize_message(msg))
    assert got is not None and got[0] == stamp
    assert [list(got[1][f]) for f in wire.fields] == [a.tolist() for a in arrays]


def _joint_state_msg(stamp_ns, frame_id="", names=None, **fields):
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.header.frame_id = frame_id
    msg.name = names if names is not None else [f"joint_{j + 1}" for j in range(7)]
    for f, v in fields.items():
        setattr(msg, f, [float(x) for x in v])
    return msg


@settings(max_examples=30, deadline=None)
@given(
    stamp=stamps,
    values=st.lists(st.floats(width=64), min_size=21, max_size=21),
    frame_id=st.text(max_size=8).filter(lambda f: "\0" not in f),
)
def test_read_many_reads_what_read_reads_and_nothing_else(stamp, values, frame_id):
    """read_many (numpy over a bag's messages) gives read's stamp and values, bit for bit, where
    read reads a message, and marks every other message (another layout, padding read accepts
    or not, a stub) unread."""
    from rclpy.serialization import serialize_message

    from rrc_ros.ros_wire import JointStateWire

    p, v, e = (values[7 * i : 7 * i + 7] for i in range(3))
    raws = [
        serialize_message(_joint_state_msg(stamp, position=p, velocity=v, effort=e)),
        serialize_message(_joint_state_msg(stamp, frame_id=frame_id, position=p, velocity=v)),
        serialize_message(_joint_state_msg(stamp + 1, position=p)),
        serialize_message(_joint_state_msg(stamp, names=["a"] * 7, effort=e)),
        serialize_message(_joint_state_msg(stamp, effort=e[:6])),
        serialize_message(_joint_state_msg(stamp, effort=e)) + b"\0" * 4,
        serialize_message(_joint_state_msg(stamp, effort=e)) + b"\0" * 9,
        b"\0\1\0\0",
        b"",
    ]
    for fields in (("position", "velocity", "effort"), ("position",), ("effort",)):
        wire = JointStateWire(fields)
        raws.append(wire.write(stamp, *(np.array(values[7 * i : 7 * i + 7]) for i in range(3))))
        ok, got_stamps, got = wire.read_many(raws)
        for k, raw in enumerate(raws):
            one = wire.read(raw)
            assert ok[k] == (one is not None), (fields, k)
            if one is not None:
                assert got_stamps[k] == one[0]
                for f in fields:
                    assert got[f][k].tobytes() == np.array(one[1][f]).tobytes()
        assert ok[-1] and ok.sum() >= 1
