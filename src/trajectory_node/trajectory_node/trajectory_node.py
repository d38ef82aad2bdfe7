"""ROS 2 node: the ISO path (a thin wrapper over ``joint_path``), or with path:=excitation the
identification path of ``excitation`` (a per-joint multi-sine; its /run_info has no ISO segments).
Publishes the latched
/run_info (YAML: q_start, rates, repetitions, segments) once, then at each control instant (the
plant's /control_joint_states, whose stamp alone it reads) /desired_joint_states (position = q_d)
and /desired_pose of the next instant (one control period ahead, so the round trip of an
instant is plant -> controller -> plant alone), stamped with that instant,
and the same pose as frame base_link -> tool0_desired on /tf (with each /desired_pose, a re-sent
one too, so Foxglove and RViz show the commanded tool beside the arm's own frames); "done" on
/diagnostics when the last
repetition is over (q_d is then held at the path's end).
"""

from __future__ import annotations

import sys

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TransformStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from rrc_description.drive_params import load_drives
from rrc_description.robot_model import DESIRED_TOOL_FRAME
from rrc_ros.messages import CONTROL_STATES, header_stamp_ns, to_time
from rrc_ros.ros_main import graph_subscribers, run_node
from rrc_ros.ros_parameters import NodeParameters, Param
from rrc_ros.ros_qos import LATCHED_QOS, RECORDABLE, STATE_QOS, TF_QOS
from rrc_ros.ros_wire import JointStateWire, PoseStampedWire, raw_publish

from .excitation import ExcitationError, ExcitationSpec, plan_excitation
from .iso_path import PathSpec
from .joint_path import plan

__all__ = ["NS", "PARAMETERS", "TrajectoryNode", "main"]

NS = 1_000_000_000
# control instants the desired path goes out ahead of the plant's state (command_gate takes
# desired angles up to one control period ahead)
LOOKAHEAD = 1


def _path_check(value, values: dict) -> None:
    """The path's own validation (PathSpec.validate)."""
    PathSpec(
        hc_s=values["hc_s"], repetitions=values["repetitions"], speed_m_s=values["speed_m_s"]
    ).validate()


PARAMETERS = (  # read once at start
    Param(
        "hc_s", 0.025, "the control period: a path point every hc_s", "s", low=0.0, low_open=True
    ),
    Param("repetitions", 5, "turns of the ISO circle", low=1),
    Param(
        "speed_m_s",
        0.25,
        "tool speed on the circle",
        "m/s",
        low=0.0,
        low_open=True,
        check=_path_check,
    ),
    Param("controller", "", "the controller's name, for /run_info (a label)"),
    Param(
        "require_pose_subscriber",
        False,
        "hold /run_info (which starts the plant) until a metrics node listens",
    ),
    Param(
        "path",
        "iso",
        "which path: the ISO 9283 test or the identification excitation (issue 14)",
        choices=("iso", "excitation"),
    ),
    Param(
        "excitation_duration_s",
        15.0,
        "path excitation: how long the multi-sine runs",
        "s",
        low=0.0,
        low_open=True,
    ),
    Param(
        "excitation_rate_scale",
        1.0,
        "path excitation: peak joint rates x trajectory_node.excitation.PEAK_RATE_RAD_S",
        low=0.0,
        low_open=True,
    ),
)


class TrajectoryNode(Node):
    def __init__(self):
        super().__init__("trajectory_node")
        v = NodeParameters(self, PARAMETERS)
        hc, reps, speed, controller = v["hc_s"], v["repetitions"], v["speed_m_s"], v["controller"]
        # with a metrics node in the graph: hold /run_info (which starts the plant) until the
        # metrics node listens, so no commanded pose is published into the void
        self.require_pose_subscriber = v["require_pose_subscriber"]
        if v["path"] == "excitation":
            spec = ExcitationSpec(
                hc_s=hc,
                duration_s=v["excitation_duration_s"],
                rate_scale=v["excitation_rate_scale"],
            )
            try:
                self.path = plan_excitation(spec, load_drives())
            except ExcitationError as exc:
                raise ValueError(f"trajectory_node: no excitation path: {exc}") from None
        else:
            try:
                self.path = plan(
                    PathSpec(hc_s=hc, repetitions=reps, speed_m_s=speed), load_drives()
                )
            except ValueError as exc:  # e.g. a speed whose path leaves the joint limits
                raise ValueError(
                    f"trajectory_node: no path for hc_s = {hc!r}, repetitions = {reps!r}, "
                    f"speed_m_s = {speed!r}: {exc}"
                ) from None
        self.period_ns = int(round(hc * NS))
        self.end_ns = int(round(self.path.duration_s * NS))  # the last instant published ahead
        self._desired_wire = JointStateWire(("position",))  # serialized in place, rrc_ros.ros_wire
        # a KEEP_ALL history on request: a recorded run, a listener that may fall more than 10
        # instants behind
        self.pub_q = self.create_publisher(
            JointState, "/desired_joint_states", STATE_QOS, qos_overriding_options=RECORDABLE
        )
        self.pub_tf = self.create_publisher(TFMessage, "/tf", TF_QOS)
        self.pub_p = self.create_publisher(
            PoseStamped, "/desired_pose", STATE_QOS, qos_overriding_options=RECORDABLE
        )
        self._publish_q, self._publish_pose = raw_publish(self.pub_q), raw_publish(self.pub_p)
        self._pose_wire = PoseStampedWire("base_link")  # serialized in place, rrc_ros.ros_wire
        self._pose7 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # position m, quaternion
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", STATE_QOS)
        self.done_sent = False
        self.next_k = 0
        self.last_clock_ns = -1
        self.pub_info = self.create_publisher(String, "/run_info", LATCHED_QOS)
        if v["path"] == "excitation":
            self.info_text = yaml.safe_dump(dict(self.path.run_info(), controller=controller))
        else:
            self.info_text = yaml.safe_dump(
                {
                    "path": "ISO 9283 corner + circle (trajectory_node.iso_path)",
                    "hc_s": hc,
                    "repetitions": reps,
                    "speed_m_s": speed,
                    "controller": controller,
                    "q_start": [float(v) for v in self.path.q[0]],
                    "segments": {k: list(v) for k, v in self.path.segment_ranges.items()},
                    "circle_points": self.path.spec.circle_points,
                    "duration_s": self.path.duration_s,
                }
            )
        # the plant's state at the control instants: only its stamp is read (never decoded)
        self.create_subscription(JointState, CONTROL_STATES, self._on_instant, STATE_QOS, raw=True)
        self.info_sent = False
        self.info_timer = self.create_timer(0.05, self._publish_info_when_ready)

    def _publish_info_when_ready(self) -> None:
        if self.info_sent:
            return
        if self.require_pose_subscriber and (
            graph_subscribers(self, "/desired_pose") < 1
            or graph_subscribers(self, "/desired_joint_states") < 1
        ):
            return
        self.pub_info.publish(String(data=self.info_text))
        self.info_sent = True
        self.info_timer.cancel()

    def _on_instant(self, raw: bytes) -> None:
        """Publish every control instant up to one past the state's stamp (LOOKAHEAD; a state
        dropped in real time must not lose a point of the path): the next instant's angles are
        in at the plant and the controller before the plant reaches it, so the 40 Hz round trip
        is plant -> controller -> plant alone. Past the path's end, only the instants reached."""
        stamp = header_stamp_ns(raw)
        if (
            stamp == self.last_clock_ns
            and self.next_k > 0
            and stamp < self.next_k * self.period_ns
        ):
            # the plant re-sends a control instant's state while it waits (lockstep): a controller
            # matched late may have missed these points, so they go out again (consumers key by
            # stamp)
            for k in range(stamp // self.period_ns, self.next_k):
                self._publish_point(k)
        self.last_clock_ns = stamp
        # every instant reached, and LOOKAHEAD more up to the path's end
        last = max(stamp, min(stamp + LOOKAHEAD * self.period_ns, self.end_ns))
        while self.next_k * self.period_ns <= last:
            self._publish_point(self.next_k)
            self.next_k += 1

    def _publish_point(self, k: int) -> None:
        t_s = k * self.period_ns / NS
        if t_s >= self.path.duration_s - 1e-9 and not self.done_sent:
            arr = DiagnosticArray()
            arr.header.stamp = to_time(t_s)
            arr.status = [
                DiagnosticStatus(
                    level=DiagnosticStatus.OK,
                    name="trajectory_node",
                    message="done",
                    values=[
                        KeyValue(
                            key="repetitions", value=str(getattr(self.path.spec, "repetitions", 0))
                        )
                    ],
                )
            ]
            self.pub_diag.publish(arr)
            self.done_sent = True
        self._publish_q(self._desired_wire.write(k * self.period_ns, self.path.desired(t_s)))
        idx = min(k, len(self.path.p_m) - 1)
        self._pose7[:3] = self.path.p_m[idx]  # orientation: identity (x, y, z, w = 0, 0, 0, 1)
        self._publish_pose(self._pose_wire.write(k * self.period_ns, self._pose7))
        frame = TransformStamped(child_frame_id=DESIRED_TOOL_FRAME)
        frame.header.stamp, frame.header.frame_id = to_time(t_s), "base_link"
        t = frame.transform
        t.translation.x, t.translation.y, t.translation.z = (float(v) for v in self._pose7[:3])
        t.rotation.w = 1.0
        self.pub_tf.publish(TFMessage(transforms=[frame]))


def main(argv=None) -> int:
    return run_node(TrajectoryNode, argv=argv)


if __name__ == "__main__":
    sys.exit(main())
