"""The plant's robot state publishers, as robot_state_publisher offers them, so RViz and
Foxglove show the arm (CONVENTIONS.md): /robot_description (std_msgs/String, the URDF, latched),
/tf_static (the fixed joints, latched, once) and /tf (the moving joints from the resolver angles
every 1/tf_rate_hz of sim time). The transforms are robot_state.RobotStateTree's (the forward
kinematics of /tool_pose). The commanded tool frame (base_link -> tool0_desired) goes on /tf
from trajectory_node, with each /desired_pose.

QoS as tf2_ros and robot_state_publisher: /tf RELIABLE, VOLATILE, depth 100; /tf_static and
/robot_description RELIABLE, TRANSIENT_LOCAL, depth 1. Stamps: sim time, /tf_static at 0.
Cost in the 1 kHz loop: one integer test per tick; at a /tf instant, the seven joint transforms
(numpy) written into a serialized message allocated once (robot_state.TfCdr), published raw (no
Python message is built or converted; its layout is checked against rclpy's at start).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import TransformStamped
from rclpy.serialization import deserialize_message
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from rrc_ros.ros_qos import LATCHED_QOS, TF_QOS, TF_STATIC_QOS

from .robot_state import RobotStateTree, TfCdr

__all__ = ["NS", "TOPICS", "RobotStatePublishers"]

NS = 1_000_000_000
TOPICS = ("/robot_description", "/tf_static", "/tf")


def _transform(parent: str, child: str) -> TransformStamped:
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = parent, child
    return t


def _fill(t: TransformStamped, row) -> None:
    tr, rot = t.transform.translation, t.transform.rotation
    tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w = (float(v) for v in row)


class RobotStatePublishers:
    """Created by the plant node; `tick(ns, q)` from its state publisher every tick."""

    def __init__(self, node, tf_rate_hz: float, sent: dict):
        self.tree = RobotStateTree()
        self.sent = sent
        for topic in TOPICS:
            sent.setdefault(topic, 0)
        self.period_ns = int(round(NS / tf_rate_hz)) if tf_rate_hz > 0 else 0
        self.last_ns = -1
        self.pub_description = node.create_publisher(String, "/robot_description", LATCHED_QOS)
        self.pub_static = node.create_publisher(TFMessage, "/tf_static", TF_STATIC_QOS)
        self.pub_tf = node.create_publisher(TFMessage, "/tf", TF_QOS)
        self.pub_description.publish(String(data=self.tree.urdf))
        static = TFMessage(transforms=[_transform(p, c) for p, c in self.tree.fixed])
        for t, row in zip(static.transforms, self.tree.static()):
            _fill(t, row)
        self.pub_static.publish(static)
        sent["/robot_description"] += 1
        sent["/tf_static"] += 1
        self._cdr = TfCdr(self.tree.moving)
        _check_layout(self._cdr, self.tree)

    @property
    def publishers(self) -> tuple:
        return (self.pub_description, self.pub_static, self.pub_tf)

    def tick(self, ns: int, q) -> None:
        """At every multiple of the /tf period (sim time ns), once: the moving joints at the
        measured angles q (rad)."""
        if not self.period_ns or ns % self.period_ns or ns <= self.last_ns:
            return
        self.last_ns = ns
        self.pub_tf.publish(self._cdr.write(ns // NS, ns % NS, self.tree.dynamic(q)))
        self.sent["/tf"] += 1


def _check_layout(cdr: TfCdr, tree: RobotStateTree) -> None:
    """The serialized message TfCdr writes is the one rclpy reads (frames, stamps, values)."""
    rows = np.arange(7.0 * len(tree.moving)).reshape(-1, 7) + 0.5
    msg = deserialize_message(cdr.write(7, 123, rows), TFMessage)
    got = [
        (
            t.header.stamp.sec,
            t.header.stamp.nanosec,
            t.header.frame_id,
            t.child_frame_id,
            t.transform.translation.x,
            t.transform.translation.y,
            t.transform.translation.z,
            t.transform.rotation.x,
            t.transform.rotation.y,
            t.transform.rotation.z,
            t.transform.rotation.w,
        )
        for t in msg.transforms
    ]
    want = [(7, 123, p, c, *row) for (p, c), row in zip(tree.moving, rows.tolist())]
    if got != want:
        raise RuntimeError(
            f"robot_state.TfCdr's TFMessage layout is not rclpy's: {got[:1]} != {want[:1]}"
        )
