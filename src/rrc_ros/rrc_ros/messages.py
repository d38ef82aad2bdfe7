"""JointState conventions of CONVENTIONS.md: names joint_1..joint_7, SI units, the stamp of the
measurement a command answers. Conversion and validation, shared by every node.

Imports ROS message types only (no rclpy): plain data in, plain data out.
"""

from __future__ import annotations

import math
import struct

import numpy as np
from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

from rrc_description.k1607_reference import JOINT_NAMES

__all__ = [
    "NS",
    "CONTROL_STATES",
    "sim_ns",
    "to_time",
    "to_ns",
    "joint_state",
    "MessageError",
    "joint_vector",
    "RECORDER_MATCHED",
    "header_stamp_ns",
    "message_type",
]

NS = 1_000_000_000
# The plant's /joint_states of the control instants only (every hc, byte for byte the same
# messages): what a consumer at 1/hc takes, so that it does not wake at every 1 kHz tick.
CONTROL_STATES = "/control_joint_states"
# What a recorder's readers have matched (std_msgs/String, latched: JSON {topic: publishers}): a
# recorded plant starts only once every publisher of every recorded topic is matched.
RECORDER_MATCHED = "/recorder/matched"


def sim_ns(t_s: float) -> int:
    """Sim time in s -> the integer ns every stamp of it carries (to_time's, exactly)."""
    return int(round(t_s * NS))


def to_time(t_s: float) -> Time:
    """Sim time in s -> builtin_interfaces/Time, rounded to the nanosecond (stamps must match
    exactly)."""
    ns = sim_ns(t_s)
    return Time(sec=ns // NS, nanosec=ns % NS)


def to_ns(stamp: Time) -> int:
    return stamp.sec * NS + stamp.nanosec


def joint_state(t_s: float, position=None, velocity=None, effort=None) -> JointState:
    msg = JointState()
    msg.header.stamp = to_time(t_s)
    msg.name = list(JOINT_NAMES)
    msg.position = [] if position is None else [float(v) for v in position]
    msg.velocity = [] if velocity is None else [float(v) for v in velocity]
    msg.effort = [] if effort is None else [float(v) for v in effort]
    return msg


class MessageError(ValueError):
    """A message refused at the boundary; the text says what is wrong with it."""


def joint_vector(msg: JointState, field: str) -> np.ndarray:
    """The `field` (position|velocity|effort) of a JointState as a (7,) array, validated."""
    names = list(msg.name)
    if names != list(JOINT_NAMES):
        raise MessageError(f"joint names {names} are not {list(JOINT_NAMES)}")
    values = list(getattr(msg, field))
    if len(values) != len(JOINT_NAMES):
        raise MessageError(f"{field} has {len(values)} values, expected 7")
    bad = [JOINT_NAMES[i] for i, v in enumerate(values) if not math.isfinite(v)]
    if bad:
        raise MessageError(f"{field} is not finite at {', '.join(bad)}")
    return np.array(values, dtype=float)


_STAMP = {True: struct.Struct("<iI"), False: struct.Struct(">iI")}  # by CDR little-endianness


def header_stamp_ns(raw: bytes) -> int:
    """Sim-time stamp (ns) of a serialized message that starts with a builtin_interfaces/Time:
    every std_msgs/Header (JointState, PoseStamped, DiagnosticArray) and rosgraph_msgs/Clock.
    CDR: a 4-byte encapsulation header (its second byte's low bit: little-endian), then int32
    sec and uint32 nanosec."""
    if len(raw) < 12:
        raise MessageError(f"message of {len(raw)} bytes is too short to carry a stamp")
    sec, nanosec = _STAMP[bool(raw[1] & 1)].unpack_from(raw, 4)
    return sec * NS + nanosec


def message_type(msgtype: str):
    """The rosidl Python class of a type name as bags spell it ("sensor_msgs/msg/JointState")."""
    pkg, _, name = msgtype.split("/")
    module = __import__(f"{pkg}.msg", fromlist=[name])
    return getattr(module, name)
