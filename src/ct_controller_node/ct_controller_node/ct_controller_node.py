"""ROS 2 lifecycle node: the 1/hc motion controller (PD, CT or ECT), a thin wrapper over
``control_laws``. configure: validate gains, build the model; activate: start answering.

Lockstep: at each control instant t_k (a multiple of hc on the plant's clock) it waits for the
plant's state (/control_joint_states: /joint_states at the control instants only) and the
/desired_joint_states stamped t_k and publishes the command stamped t_k:
the topic of its scheme's record (rrc_control.schemes: /velocity_command for pd, /torque_command
for ect and ctcmf, /torque_demand for ctdmf's 1 kHz loop).
Hand-over (CONVENTIONS.md): configured but inactive, it keeps listening to the desired path
and answers nothing; on its first tick after activation it seeds its backward differences from
the last two desired samples it heard (so q_d' and q_d'' are the path's own from the first
tick, as if it had run all along), or at rest at q_d at the start of a run. The feedback terms
use the measurement of that tick. autostart: true (configure + activate), configure (standby
for a runtime swap) or false.
"""

from __future__ import annotations

import re
import sys
from collections import deque

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.lifecycle import LifecycleNode, State, TransitionCallbackReturn
from sensor_msgs.msg import JointState

from rrc_control.case import model_drives, payload_of
from rrc_control.gains import ControllerGains, GainError
from rrc_control.schemes import LAW_TOPICS, SCHEMES, scheme
from rrc_description.drive_params import load_drives
from rrc_ros.messages import CONTROL_STATES
from rrc_ros.ros_main import run_node, spin
from rrc_ros.ros_parameters import NodeParameters, Param, drive_scale_params, publisher_history
from rrc_ros.ros_qos import COMMAND_QOS, RECORDABLE, STATE_QOS
from rrc_ros.ros_wire import JointStateWire, raw_publish, read_joint_vector, read_joint_vectors

from .control_laws import MotionController

__all__ = ["NS", "PARAMETERS", "CtControllerNode", "autostart", "main"]

NS = 1_000_000_000


def _gains(values: dict) -> ControllerGains:
    return ControllerGains(
        kp=values["kp"],
        kd=values["kd"],
        hc_s=values["hc_s"],
        use_acceleration=values["use_acceleration"],
        use_velocity=values["use_velocity"],
    )


def _gains_check(name: str):
    """The law's own validation (ControllerGains.validate), reported against `name` when its
    message is about it (use_acceleration: the feed-forward rule)."""

    def check(value, values: dict) -> None:
        if values["scheme"] not in SCHEMES:
            return  # refused as scheme (its choices)
        try:
            _gains(values).validate(scheme(values["scheme"]).law)
        except GainError as exc:
            if re.search(rf"\b{name}\b", str(exc)) or (
                name == "use_acceleration" and "q_d'" in str(exc)
            ):
                raise

    return check


# Read at configure, so settable while unconfigured or inactive (and checked then); takes effect
# at the next configure.
PARAMETERS = (
    Param(
        "scheme",
        "ect",
        "control scheme (rrc_control.schemes): pd (Eq. 3.1), ect (Eq. 3.57), ctcmf or ctdmf (Eq. "
        "2.2 "
        "into the analog or the 1 kHz model-following loop)",
        choices=tuple(SCHEMES),
        read_only=False,
    ),
    Param(
        "kp",
        200.0,
        "proportional gain (PD: s^-1; CT, ECT: s^-2)",
        "1/s or 1/s^2",
        low=0.0,
        low_open=True,
        read_only=False,
        check=_gains_check("kp"),
    ),
    Param(
        "kd",
        20.0,
        "derivative gain (CT, ECT; unused by PD)",
        "1/s",
        low=0.0,
        read_only=False,
        check=_gains_check("kd"),
        constraint="> 0 for ct and ect",
    ),
    Param(
        "hc_s",
        0.025,
        "control period 1/hc",
        "s",
        low=0.0,
        low_open=True,
        read_only=False,
        check=_gains_check("hc_s"),
    ),
    Param(
        "use_acceleration",
        True,
        "feed q_d'' forward (Ch. 4.3.4)",
        read_only=False,
        check=_gains_check("use_acceleration"),
        constraint="false when use_velocity is false",
    ),
    Param("use_velocity", True, "feed q_d' forward (Ch. 4.3.4)", read_only=False),
    Param(
        "payload_estimate_scale",
        0.0,
        "the controller's model of the payload: the 12.2 kg beam's mass and inertia x this "
        "(0: none)",
        low=0.0,
        read_only=False,
    ),
    Param(
        "model_kc_scale",
        [1.0] * 7,
        "the controller's model of each torque loop's Kc, x the drive file's",
        low=0.0,
        low_open=True,
        length=7,
        read_only=False,
    ),
    *drive_scale_params(read_only=False),
    Param(
        "model_coulomb_nm",
        [0.0] * 7,
        "the controller's model of each gear output's Coulomb friction (ECT feeds it "
        "forward; 0: none)",
        "N m",
        low=0.0,
        length=7,
        read_only=False,
    ),
    Param(
        "autostart",
        "false",
        "true (configure + activate), configure (standby) or false",
        dynamic_typing=True,
        choices=("true", "false", "configure"),
        deferrable=False,
    ),
    # the law's publisher is made at configure, on its scheme's topic: each such topic's
    # override is declared at start
    *(
        publisher_history(
            topic, f"the {topic} publisher's history, when the scheme publishes there"
        )
        for topic in LAW_TOPICS
    ),
)


class CtControllerNode(LifecycleNode):
    def __init__(self, **node_kwargs):  # node_kwargs: e.g. cli_args of a composed process
        super().__init__("ct_controller_node", **node_kwargs)
        # values checked at configure (a standby with bad gains stays up and refuses to configure);
        # unknown names and wrong types refused at start
        self.params = NodeParameters(self, PARAMETERS, defer_values=True)
        self.controller: MotionController | None = None
        self.active = False
        self.seeded = False
        self.states: dict[int, tuple] = {}  # stamp ns -> (q rad, q' rad/s) of a control instant
        self._state_wire = JointStateWire(("position", "velocity", "effort"))
        self._desired_wire = JointStateWire(("position",))
        self.desired: dict[int, np.ndarray] = {}  # stamp ns -> q_d rad
        self.pub = self.desired_sub = self.state_sub = None
        self.last_answered = (
            -1
        )  # stamp (ns) of the last command sent: a re-sent state is not answered twice
        self.last_msg = None
        # (stamp ns, q_d rad) heard while inactive: the two instants before the hand-over's and its
        # own, which the trajectory publishes one control period ahead
        self.recent_desired: deque = deque(maxlen=3)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", STATE_QOS)

    def _report(self, level, message: str) -> None:
        arr = DiagnosticArray()
        arr.status = [DiagnosticStatus(level=level, name=self.get_name(), message=message)]
        self.pub_diag.publish(arr)

    def on_configure(self, state: State) -> TransitionCallbackReturn:
        g = lambda name: self.get_parameter(name).value  # noqa: E731
        try:
            if g("scheme") not in SCHEMES:  # the table's refusal names it
                raise ValueError(self.params.refusals()[0])
            law = SCHEMES[g("scheme")].law
            gains = ControllerGains(
                kp=float(g("kp")),
                kd=float(g("kd")),
                hc_s=float(g("hc_s")),
                use_acceleration=bool(g("use_acceleration")),
                use_velocity=bool(g("use_velocity")),
            )
            gains.validate(law)  # the law's own checks first, then the rest of the table
            refused = self.params.refusals()
            if refused:
                raise ValueError(refused[0])
            self.controller = MotionController(
                law,
                gains,
                model_drives(
                    load_drives(),
                    g("model_kc_scale"),
                    g("jm_scale"),
                    g("kf_scale"),
                    g("model_jm_scale"),
                ),
                payload_of(float(g("payload_estimate_scale"))),
                g("model_coulomb_nm"),
            )
        except (GainError, ValueError) as exc:
            self.get_logger().error(f"configure refused: {exc}")
            self._report(DiagnosticStatus.ERROR, f"configure refused: {exc}")
            return TransitionCallbackReturn.FAILURE
        topic = scheme(g("scheme")).law_topic
        self.pub = self.create_publisher(
            JointState,
            topic,
            COMMAND_QOS,
            qos_overriding_options=RECORDABLE,
        )
        self.desired_sub = self.create_subscription(
            JointState, "/desired_joint_states", self._on_desired, STATE_QOS, raw=True
        )
        self._publish = raw_publish(self.pub)
        # the command serialized in place (rrc_ros.ros_wire): velocity (pd) or effort
        self._command_wire = JointStateWire(
            ("velocity" if self.controller.output == "velocity" else "effort",)
        )
        self.period_ns = int(round(gains.hc_s * NS))
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        """Back to unconfigured: the law, its publisher and subscription go (a new configure,
        with the parameters as they are then, makes them again: never a second publisher)."""
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _release(self) -> None:
        """What configure and activate made goes (a shutdown may come straight from active:
        the state subscription too, and the node answers nothing more)."""
        self.active = False
        if self.state_sub is not None:
            self.destroy_subscription(self.state_sub)
        if self.pub is not None:
            self.destroy_publisher(self.pub)
            self.destroy_subscription(self.desired_sub)
        self.pub, self.desired_sub, self.controller, self.state_sub = None, None, None, None
        self.last_answered, self.last_msg = -1, None
        self.recent_desired.clear()

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        self.active, self.seeded = True, False
        self.states.clear()
        self.desired = dict(self.recent_desired)  # the next instant's angles may be in already
        # the control instants' state only while active: a standby controller costs nothing
        self.state_sub = self.create_subscription(
            JointState, CONTROL_STATES, self._on_state, STATE_QOS, raw=True
        )
        return super().on_activate(state)

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        self.active = False
        self.destroy_subscription(self.state_sub)
        self.state_sub = None
        self.get_logger().info(f"inactive after t={self.last_answered / NS:.3f} s")
        return super().on_deactivate(state)

    def _on_state(self, raw: bytes) -> None:
        stamp, values, error = read_joint_vectors(raw, self._state_wire, ("position", "velocity"))
        if not self.active or stamp % self.period_ns:
            return
        if error is not None:
            self.get_logger().warning(f"state refused: {error}")
            return
        self.states[stamp] = tuple(values)
        self._try(stamp)

    def _on_desired(self, raw: bytes) -> None:
        stamp, q_d, error = read_joint_vector(raw, self._desired_wire, "position")
        if error is not None:
            self.get_logger().warning(f"message refused: {error}")
            return
        if not self.active:
            self.recent_desired.append((stamp, q_d))
            return
        self.desired[stamp] = q_d
        self._try(stamp)

    def _try(self, stamp: int) -> None:
        if stamp <= self.last_answered:
            # a re-sent state (the plant is still waiting: our command may have been lost before
            # discovery completed): send the same command again, never recompute it
            if stamp == self.last_answered and stamp in self.states and self.last_msg is not None:
                self._publish(self.last_msg)
            self.states.pop(stamp, None)
            self.desired.pop(stamp, None)
            return
        if not self.active or stamp not in self.states or stamp not in self.desired:
            return
        (q, qd), q_d = self.states.pop(stamp), self.desired.pop(stamp)
        if not self.seeded:
            self._seed(stamp, q_d)
        msg = self._command_wire.write(stamp, self.controller.update(q_d, q, qd))
        self._publish(msg)
        self.last_answered, self.last_msg = stamp, msg
        for old in [s for s in self.states if s < stamp]:
            self.states.pop(old)
        for old in [s for s in self.desired if s < stamp]:
            self.desired.pop(old)

    def _seed(self, stamp: int, q_d) -> None:
        how = self.controller.hand_over(stamp, q_d, self.recent_desired)
        self.seeded = True
        self.recent_desired.clear()
        self.get_logger().info(
            f"active at t={stamp / NS:.3f} s, backward differences seeded {how}"
        )


def autostart(node: CtControllerNode) -> int:
    """Configure / activate as the autostart parameter says; 0, 2 for a bad value, 1 when a
    controller that was to be active could not be configured."""
    autostart = str(node.get_parameter("autostart").value).lower()
    if autostart not in ("true", "false", "configure"):
        node.get_logger().error(f"autostart must be true, false or configure, got {autostart!r}")
        return 2
    if autostart != "false":
        if node.trigger_configure() != TransitionCallbackReturn.SUCCESS and autostart == "true":
            # a standby (configure) that failed stays up unconfigured: a swap to it is refused with
            # the reason
            return 1
        if autostart == "true":
            node.trigger_activate()
    return 0


def _serve(node: CtControllerNode) -> int:
    code = autostart(node)
    if code:
        return code
    spin(node)  # ros_main.spin: the process's executor, no automatic gc inside the loop
    return 0


def main(argv=None) -> int:
    return run_node(CtControllerNode, _serve, argv)


if __name__ == "__main__":
    sys.exit(main())
