"""ROS 2 node: scores the run live (a thin wrapper over ``iso_metrics.score_path``).

Takes the latched /run_info (segments, circle points, repetitions), /desired_pose and
/tool_pose matched by stamp; when every sample of the path has arrived it publishes the five
measures on /diagnostics (name metrics_node, message "done"), writes them to json_path if set,
and exits 0.

It never waits for poses that cannot come: once the plant's last diagnostic (name arm_sim_node,
with its count of /tool_pose sent) is in and every one of those poses has arrived, a run that
still lacks a pose pair is refused at once (exit 1) naming the first instant missing and why; and
hang_guard_s (wall s without a new pose) bounds every other wait, named the same way.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from rrc_ros.messages import to_ns
from rrc_ros.ros_main import make_executor, run_node
from rrc_ros.ros_parameters import NodeParameters, Param
from rrc_ros.ros_qos import LATCHED_QOS
from rrc_ros.ros_wire import PoseStampedWire

from .iso_metrics import MetricsError, quaternion_matrix, score_path
from .pose_table import PoseTable

__all__ = ["POSE_QOS", "NS", "PARAMETERS", "pose_arrays", "MetricsNode", "main"]

POSE_QOS = QoSProfile(
    depth=1000, reliability=ReliabilityPolicy.RELIABLE
)  # a deep queue: nothing is dropped while scoring
NS = 1_000_000_000


def _writable(value: str, _) -> None:
    if value and not Path(value).parent.is_dir():
        raise ValueError(f"no directory {Path(value).parent} to write {Path(value).name} in")


PARAMETERS = (
    Param(
        "hang_guard_s",
        300.0,
        "longest wait without a new pose before the run is given up (a hang guard, wall time; "
        "the plant's own is 300 s)",
        "s",
        low=0.0,
        low_open=True,
    ),
    Param(
        "json_path",
        "",
        "file the five measures are written to (empty: none)",
        check=_writable,
        constraint="empty or a file in an existing directory",
    ),
)


def pose_arrays(pose7) -> tuple[np.ndarray, np.ndarray]:
    """(position m, rotation matrix) of a pose as its 7 values (x, y, z, qx, qy, qz, qw)."""
    return np.array(pose7[:3]), quaternion_matrix(*pose7[3:])


def read_pose(raw: bytes, wire: PoseStampedWire) -> tuple[int, tuple[float, ...]]:
    """(stamp ns, x, y, z, qx, qy, qz, qw) of a serialized PoseStamped: at the wire's offsets when
    it has the layout our nodes publish, else decoded by rclpy (any publisher's frame_id)."""
    parsed = wire.read(raw)
    if parsed is not None:
        return parsed[0], parsed[1]["pose"]
    msg = deserialize_message(raw, PoseStamped)
    p, o = msg.pose.position, msg.pose.orientation
    return to_ns(msg.header.stamp), (p.x, p.y, p.z, o.x, o.y, o.z, o.w)


class MetricsNode(Node):
    def __init__(self):
        super().__init__("metrics_node")
        v = NodeParameters(self, PARAMETERS)
        self.json_path, self.hang_guard_s = v["json_path"], v["hang_guard_s"]
        self.info = None
        self.tool_poses = 0  # /tool_pose messages taken (the plant counts those it sent alike)
        self.plant_end: tuple[str, int] | None = None  # its last message, /tool_pose sent
        self.failure: str | None = None
        self.last_progress = time.monotonic()
        # stamp ns -> pose (x, y, z m, qx, qy, qz, qw), kept compactly until the run is scored
        self.cmd, self.act = PoseTable(), PoseTable()
        self._pose_wire = PoseStampedWire("base_link")
        self.result: dict | None = None
        self.pairs = 0
        self.pub = self.create_publisher(
            DiagnosticArray,
            "/diagnostics",
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
        )
        self.create_subscription(String, "/run_info", self._on_info, LATCHED_QOS)
        self.create_subscription(
            DiagnosticArray, "/diagnostics", self._on_diagnostics, QoSProfile(depth=100)
        )
        self.create_subscription(
            PoseStamped, "/desired_pose", lambda m: self._on_pose(self.cmd, m), POSE_QOS, raw=True
        )
        self.create_subscription(
            PoseStamped, "/tool_pose", lambda m: self._on_pose(self.act, m), POSE_QOS, raw=True
        )

    def _on_info(self, msg: String) -> None:
        self.info = yaml.safe_load(msg.data)
        self.period_ns = int(round(self.info["hc_s"] * NS))
        for store in (self.cmd, self.act):
            store.set_period(self.period_ns)
        seg = self.info["segments"]
        self.need = seg["circle"][0] + self.info["circle_points"] * self.info["repetitions"]

    def _on_pose(self, store: PoseTable, raw: bytes) -> None:
        try:
            stamp, pose = read_pose(raw, self._pose_wire)
        except Exception as exc:  # rclpy raises its own error types for bytes it cannot decode
            self.get_logger().warning(f"undecodable PoseStamped refused: {exc}")
            return
        new = stamp not in store  # a pose re-sent while the plant waited counts once
        store[stamp] = pose
        self.last_progress = time.monotonic()
        if store is self.act:
            self.tool_poses += 1
        other = self.act if store is self.cmd else self.cmd
        if new and stamp in other:
            self.pairs += 1  # both poses of this instant are in: O(1) per message
        if self.info is not None and self.result is None and self.pairs >= self.need:
            self._maybe_score()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name == "arm_sim_node" and "sent_tool_pose" in values:
                self.plant_end = (status.message, int(values["sent_tool_pose"]))

    def first_missing(self) -> tuple[str, list[str]]:
        """What is missing, in words, and the topics the first instant without its pose pair
        lacks ([] when nothing is)."""
        if self.info is None:
            return "no /run_info yet (the trajectory node's latched path description)", []
        for k in range(self.need):
            s = k * self.period_ns
            lacking = [
                t
                for t, store in (("/desired_pose", self.cmd), ("/tool_pose", self.act))
                if s not in store
            ]
            if lacking:
                return (
                    f"{self.pairs} of {self.need} pose pairs in; the first missing is "
                    f"t={s / NS:.3f} s ({' and '.join(lacking)})"
                ), lacking
        return f"{self.pairs} of {self.need} pose pairs in", []

    def check_waits(self, now: float) -> None:
        """Sets `failure` when the result can no longer come: the plant ended, every /tool_pose
        it sent is in, and an instant still lacks its /tool_pose (a lacking /desired_pose is
        still on its way: the trajectory publishes every instant, and in lockstep the plant
        stepped past it only once it had it); or the hang guard ran out."""
        if self.result is not None or self.failure is not None:
            return
        if self.plant_end is not None and self.tool_poses >= self.plant_end[1]:
            missing, lacking = self.first_missing()
            if "/tool_pose" in lacking:
                message, sent = self.plant_end
                self.failure = (
                    f"the plant ended ({message}) having sent {sent} /tool_pose, all of them "
                    f"taken: {missing}"
                )
        if self.failure is None and now - self.last_progress > self.hang_guard_s:
            self.failure = (
                f"waited {self.hang_guard_s:g} s for a pose (hang guard): "
                f"{self.first_missing()[0]}"
            )
        if self.failure is not None:
            self.get_logger().error(f"cannot score the run: {self.failure}")
            arr = DiagnosticArray()
            arr.status = [
                DiagnosticStatus(
                    level=DiagnosticStatus.ERROR, name="metrics_node", message=self.failure
                )
            ]
            self.pub.publish(arr)

    def _maybe_score(self) -> None:
        stamps = [k * self.period_ns for k in range(self.need)]
        if not all(s in self.cmd and s in self.act for s in stamps):
            return
        cmd = [pose_arrays(self.cmd[s]) for s in stamps]
        act = [pose_arrays(self.act[s]) for s in stamps]
        try:
            self.result = score_path(
                np.array([c[0] for c in cmd]),
                np.array([a[0] for a in act]),
                np.array([c[1] for c in cmd]),
                np.array([a[1] for a in act]),
                self.info["segments"],
                self.info["circle_points"],
                self.info["repetitions"],
            )
        except MetricsError as exc:
            self.get_logger().error(f"cannot score the run: {exc}")
            self.result = {}
            return
        arr = DiagnosticArray()
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name="metrics_node", message="done")
        status.values = [KeyValue(key=k, value=repr(v)) for k, v in self.result.items()]
        arr.status = [status]
        self.pub.publish(arr)
        if self.json_path:
            with open(self.json_path, "w") as f:
                json.dump(self.result, f, indent=2)
        self.get_logger().info(
            "ISO metrics: " + ", ".join(f"{k} {v:.4f}" for k, v in self.result.items())
        )


def _score(node: MetricsNode) -> int:
    executor = make_executor(node.context)
    executor.add_node(node)
    while rclpy.ok() and node.result is None and node.failure is None:
        executor.spin_once(timeout_sec=0.1)
        node.check_waits(time.monotonic())
    return 0 if node.result else 1


def main(argv=None) -> int:
    return run_node(MetricsNode, _score, argv)


if __name__ == "__main__":
    sys.exit(main())
