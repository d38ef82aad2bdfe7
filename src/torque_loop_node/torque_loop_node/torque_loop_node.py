"""ROS 2 node: the 1 kHz discrete model-following torque loop of CTDMF (a thin wrapper over
``discrete_loop``). /torque_demand (Td, 1/hc) and /joint_states (Ts in effort, every tick) in,
/torque_command (Tc) out every tick, stamped with the state it answers (the 1 kHz messages taken
and sent serialized, rrc_ros.ros_wire). R, S, T are rescheduled
from M_ii(q) of the controllers' model whenever a new Td arrives (the computed-torque rate).
Lockstep: at a control instant it waits for the Td of that instant before answering.
A lifecycle node like the motion controllers (CTDMF is the pair): inactive it answers nothing;
on activation it hands over at its first control instant from the measured Ts (Tc = S Ts, the
command that holds the link, with the filter histories at rest). autostart: true, configure or
false.

Hosted (`rrcsim bringup --compose`, a `sink` set before activation): the plant's process holds
the node and calls it every tick, as ros2_control's controller manager calls its controllers
between the hardware's read and write: `take_measured(stamp, (q, Ts))` with the values the
plant's /joint_states carries, and the answer goes to `sink(raw, published, stamp, tc)` (the
plant's command input: the message's bytes and the values in them), and out on /torque_command
whenever anyone but the plant listens there (published: whether it went out).
The node takes no /joint_states subscription then; everything else (parameters, lifecycle,
/torque_demand, what it publishes) is the same.
"""

from __future__ import annotations

import sys

import numpy as np
from rclpy.lifecycle import LifecycleNode, State, TransitionCallbackReturn
from sensor_msgs.msg import JointState

from rrc_control.case import model_drives, payload_of
from rrc_control.schemes import SCHEMES, TORQUE_DEMAND_TOPIC
from rrc_description.drive_params import load_drives
from rrc_description.robot_model import build_model, inertia_matrix
from rrc_ros.messages import MessageError, joint_vector, to_ns
from rrc_ros.ros_main import run_node, spin
from rrc_ros.ros_parameters import NodeParameters, Param, drive_scale_params, publisher_history
from rrc_ros.ros_qos import COMMAND_QOS, RECORDABLE, STATE_QOS
from rrc_ros.ros_wire import (
    JointStateWire,
    raw_publish,
    read_joint_vectors,
    subscription_counter,
)

from .discrete_loop import DiscreteModelFollowingLoop

__all__ = ["NS", "PARAMETERS", "TorqueLoopNode", "autostart", "main"]

NS = 1_000_000_000

PARAMETERS = (  # read once at start
    Param(
        "autostart",
        "true",
        "true (configure + activate), configure (standby) or false",
        dynamic_typing=True,
        choices=("true", "false", "configure"),
    ),
    Param(
        "hc_s",
        0.025,
        "the motion controller's period: Td arrives at its multiples",
        "s",
        low=0.0,
        low_open=True,
    ),
    # its publisher is made at configure: the override is declared at start
    publisher_history("/torque_command", "the 1 kHz command publisher's history"),
    Param(
        "payload_estimate_scale",
        0.0,
        "the controllers' model of the payload (M_ii(q) for R, S, T): the 12.2 kg beam's "
        "mass and inertia x this (0: none)",
        low=0.0,
    ),
    Param(
        "model_kc_scale",
        [1.0] * 7,
        "the controllers' model of each torque loop's Kc, x the drive file's",
        low=0.0,
        low_open=True,
        length=7,
    ),
    *drive_scale_params(),
)


class TorqueLoopNode(LifecycleNode):
    def __init__(
        self, **node_kwargs
    ):  # node_kwargs: e.g. cli_args of a composed process (rrc_bringup.ros_compose)
        super().__init__("torque_loop_node", **node_kwargs)
        self.sink = None  # hosted (ArmSimNode.host): where each answer goes besides the topic
        self.params = NodeParameters(self, PARAMETERS)
        self.active = False
        self.hc_ns = int(round(self.params["hc_s"] * NS))
        self.loop = self.pub = self.demand_sub = self.state_sub = None
        self.demands: dict[int, np.ndarray] = {}
        self.states: dict[int, tuple] = {}  # stamp ns -> (q rad, Ts N m)
        self._state_wire = JointStateWire(("position", "velocity", "effort"))
        self._command_wire = JointStateWire(("effort",))
        self.td = None
        self.started = False
        self.last_answered = -1
        self.last_msg = self.last_tc = None

    def on_configure(self, state: State) -> TransitionCallbackReturn:
        """The controllers' model (payload estimate, Kc) and the loop's design; the publisher."""
        beam = payload_of(self.params["payload_estimate_scale"])
        p = self.params
        drives = model_drives(
            load_drives(), p["model_kc_scale"], p["jm_scale"], p["kf_scale"], p["model_jm_scale"]
        )
        self.model = build_model(beam)
        self.data = self.model.createData()
        self.loop = DiscreteModelFollowingLoop(drives)
        # 1 kHz: a KEEP_ALL history when recorded (qos_overrides./torque_command.publisher.history)
        self.pub = self.create_publisher(
            JointState,
            SCHEMES["ctdmf"].command.topic,
            COMMAND_QOS,
            qos_overriding_options=RECORDABLE,
        )
        self.demand_sub = self.create_subscription(
            JointState, TORQUE_DEMAND_TOPIC, self._on_demand, STATE_QOS
        )
        self._publish = raw_publish(self.pub)  # Tc serialized in place, every tick
        self._readers = subscription_counter(self.pub)
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        self.active, self.started, self.td = True, False, None
        self.states.clear()
        self.demands.clear()
        # the 1 kHz state only while active: a standby loop costs the host nothing (hosted: the
        # plant hands it over, take_measured)
        if self.sink is None:
            self.state_sub = self.create_subscription(
                JointState, "/joint_states", self.take_state, STATE_QOS, raw=True
            )
        self.get_logger().info("active: hands over at its next control instant")
        return super().on_activate(state)

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        self.active = False
        if self.state_sub is not None:
            self.destroy_subscription(self.state_sub)
        self.state_sub = None
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        """Back to unconfigured: the loop, its publisher and subscription go (a new configure makes
        them again)."""
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _release(self) -> None:
        self.active = False  # a shutdown may come straight from active: it answers nothing more
        for sub in (self.state_sub, self.demand_sub):
            if sub is not None:
                self.destroy_subscription(sub)
        if self.pub is not None:
            self.destroy_publisher(self.pub)
        self.loop = self.pub = self.demand_sub = self.state_sub = None
        self.last_answered, self.last_msg, self.last_tc = -1, None, None

    def _on_demand(self, msg: JointState) -> None:
        if not self.active:
            return
        if not self.started and not self.demands:
            self.get_logger().info(
                f"first Td after activation: t={to_ns(msg.header.stamp) / NS:.3f} s, "
                f"states waiting: {sorted(self.states)[:3]}"
            )
        try:
            self.demands[to_ns(msg.header.stamp)] = joint_vector(msg, "effort")
        except MessageError as exc:
            self.get_logger().warning(f"torque demand refused: {exc}")
            return
        self._drain()

    def take_state(self, raw: bytes) -> None:
        """A serialized /joint_states (from the subscription)."""
        if not self.active:
            return
        stamp, values, error = read_joint_vectors(raw, self._state_wire, ("position", "effort"))
        self.take_measured(stamp, values, error)

    def take_measured(self, stamp: int, values, error: str | None = None) -> None:
        """The state stamped `stamp` (ns): values (q rad, Ts N m), arrays this node may keep, or
        None with `error` saying what was wrong with the message (hosted: the plant's own)."""
        if not self.active:
            return
        if stamp <= self.last_answered:
            if stamp == self.last_answered and self.last_msg is not None:
                # a re-sent state: the same answer again
                self._answer(self.last_msg, stamp, self.last_tc)
            return
        if error is not None:
            self.get_logger().warning(f"state refused: {error}")
            return
        self.states[stamp] = tuple(values)
        self._drain()

    def _drain(self) -> None:
        if not self.started:
            # Activated by a swap, the node may still be handed states that were queued before
            # (seen: 1.775-2.0 s for a swap at 2.0 s); its first instant is its first Td's, and
            # every state before that is dropped, so none can block it waiting for a Td that never
            # comes.
            if not self.demands:
                return
            first = min(self.demands)
            for stale in [t for t in self.states if t < first]:
                self.states.pop(stale)
        for stamp in sorted(self.states):
            is_control = stamp % self.hc_ns == 0
            if (
                is_control
                and stamp not in self.demands
                and not (self.started and max(self.states) > stamp)
            ):
                # wait for this instant's Td. Lockstep always waits here (the plant sends no later
                # state before this one is answered); in real time, once a later state is in, the
                # Td is late: the loop keeps the last one and takes the late Td when it comes
                return
            q, ts = self.states.pop(stamp)
            newest = (
                max((t for t in self.demands if t <= stamp), default=None)
                if self.demands  # between control instants there is none (24 ticks in 25)
                else None
            )
            if newest is not None:
                self.td = self.demands.pop(newest)
                for old in [t for t in self.demands if t < newest]:
                    self.demands.pop(old)
                self.loop.schedule(np.diag(inertia_matrix(self.model, self.data, q)))
                if not self.started:
                    self.loop.hand_over(ts)
                    self.started = True
                    self.get_logger().info(
                        f"handed over at t={stamp / NS:.3f} s (Tc = S Ts, histories at rest)"
                    )
            tc = self.loop.update(self.td, ts)
            out = self._command_wire.write(stamp, tc)
            self._answer(out, stamp, tc)
            self.last_answered, self.last_msg, self.last_tc = stamp, out, tc

    def _answer(self, out: bytes, stamp: int, tc: np.ndarray) -> None:
        if self.sink is None:
            self._publish(out)
            return
        # hosted: the plant takes the answer directly; it goes on the wire when anyone else
        # listens too (a recorder, a viewer), checked every tick (~0.5 us)
        published = self._readers() > 1
        if published:
            self._publish(out)
        self.sink(out, published, stamp, tc)


def autostart(node: TorqueLoopNode) -> int:
    """Configure / activate as the autostart parameter says; 0, or 2 for a bad value."""
    autostart = str(node.get_parameter("autostart").value).lower()
    if autostart not in ("true", "false", "configure"):
        node.get_logger().error(f"autostart must be true, false or configure, got {autostart!r}")
        return 2
    if autostart != "false":
        node.trigger_configure()
        if autostart == "true":
            node.trigger_activate()
    return 0


def _serve(node: TorqueLoopNode) -> int:
    code = autostart(node)
    if code:
        return code
    spin(node)  # ros_main.spin: the process's executor, no automatic gc inside the loop
    return 0


def main(argv=None) -> int:
    return run_node(TorqueLoopNode, _serve, argv)


if __name__ == "__main__":
    sys.exit(main())
