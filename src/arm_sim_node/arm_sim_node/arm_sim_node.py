"""ROS 2 node: the simulated arm with its analog loops (a thin wrapper over ``plant``).

Publishes /clock and /joint_states every tick (serialized in place, rrc_ros.ros_wire), the same
state on /control_joint_states and /tool_pose at every control instant, /diagnostics;
takes the command of its scheme (rrc_control.schemes: /torque_command with effort = Tc or Td, or
/velocity_command with velocity = w_c). What it takes is decided by the command gate
(command_gate), when by the pacers (ros_pacers: lockstep or real time, on the tick schedule of
rrc_control.schedule), swaps by the controller manager beside it (ros_controller_manager).
No lockstep outcome depends on wall time: a slow controller is waited for; a dead one (no
publisher left on the command topic: a killed process's leave the graph when its DDS
participant's lease ends, ros_qos) disables the arm naming the command; none at all within
startup_timeout_s neither enables it, and says so (naming a publisher whose QoS was
incompatible, if one tried).
hang_guard_s bounds every lockstep wait (a hang guard, named in the failure). The arm's start
posture comes from the latched /run_info (YAML, key q_start). At the end the node writes its
summary (rrc_ros.summary) to summary_path, if given.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSCompatibility, qos_check_compatible
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from rrc_control.schedule import TickSchedule
from rrc_control.schemes import COMMANDS, PLANT_COMMAND_TOPICS, plant_command
from rrc_control.schemes import scheme as scheme_record
from rrc_description.drive_params import load_drives
from rrc_description.k1607_reference import JOINT_NAMES
from rrc_ros.messages import (
    CONTROL_STATES,
    RECORDER_MATCHED,
    MessageError,
    joint_vector,
    sim_ns,
    to_ns,
    to_time,
)
from rrc_ros.ros_main import executor_kind, graph_subscribers, make_executor, run_node
from rrc_ros.ros_parameters import NodeParameters, refuse_unknown
from rrc_ros.ros_qos import (
    CLOCK_QOS,
    COMMAND_QOS,
    LATCHED_QOS,
    PROGRESS_QOS,
    RECORDABLE,
    STATE_QOS,
)
from rrc_ros.ros_wire import (
    ClockWire,
    JointStateWire,
    PoseStampedWire,
    all_finite,
    raw_publish,
    read_joint_vector,
    subscription_counter,
)
from rrc_ros.summary import LEVEL_NAMES, level_int, write_summary

from .command_gate import CommandGate
from .controller_table import ControllerTable
from .plant import FlexibleArmPlant, arm_of_case
from .plant_parameters import PARAMETERS
from .ros_controller_manager import ControllerManager
from .ros_pacers import run_lockstep, run_realtime
from .ros_robot_state import RobotStatePublishers
from .safety import Fault

__all__ = ["ArmSimNode", "PARAMETERS", "main"]

NS = 1_000_000_000
# a hosted loop's answers remembered until their copy comes back on the plant's subscription
# (its KEEP_LAST history may drop some: the oldest are forgotten past this many)
ECHOES_KEPT = 256
# a wait for a command longer than this (wall s) also looks for the active nodes in the graph
GRAPH_CHECK_AFTER_S = 1.0
# a wait longer than this (wall s) asks the graph for the command topic's publishers (~10 us a
# call): a wait that ends within a tick, as nearly every one does, asks nothing
PUBLISHERS_CHECK_AFTER_S = 0.05


class ArmSimNode(Node):
    def __init__(
        self, **node_kwargs
    ):  # node_kwargs: e.g. cli_args of a composed process (rrc_bringup.ros_compose)
        super().__init__("arm_sim_node", **node_kwargs)
        v = NodeParameters(self, PARAMETERS)
        # a name it does not take is refused here, not by run_node once it is built: a refused
        # plant leaves with nothing but its parameters, like every other refused node (no plant,
        # publishers, subscriptions or EventsExecutor with itself added, never spun, in the
        # teardown of a participant still in discovery), and ~1 s sooner (issue 22)
        refuse_unknown(self, later=("qos_overrides.",))
        self.mode, self.case = v["mode"], v["case"]
        start_scheme = scheme_record(v["scheme"])
        self.tick_s, self.hc_s = v["tick_s"], v["hc_s"]
        self.hc_ns = int(round(self.hc_s * NS))
        self.schedule = TickSchedule.of(start_scheme, self.hc_s, self.tick_s)
        self.startup_s, self.duration_s = v["startup_timeout_s"], v["duration_s"]
        self.hang_guard_s, self.loop_answer_wait_s = (
            v["hang_guard_s"],
            v["loop_answer_wait_ticks"] * v["tick_s"],
        )
        self.require_pose_subscriber, self.recorder_lag_s = (
            v["require_pose_subscriber"],
            v["recorder_lag_s"],
        )
        self.summary_path, self.tf_rate_hz = v["summary_path"], v["tf_rate_hz"]
        # the arm of the case (rrc_control.case), built as the headless runner builds it
        nominal = load_drives(v["limits_file"] or load_drives.__defaults__[0])
        self.plant = FlexibleArmPlant(
            **arm_of_case(v, nominal, start_scheme.plant_loop, self.tick_s)
        )
        # the compiled kernels load from numba's cache at their first call (~0.35 s): here,
        # while discovery goes on, not at t = 0 (reset again at q_start then; no step is taken)
        self.plant.reset(np.zeros(7))
        self.gate = CommandGate(self.mode, v["watchdog_timeout_s"])
        self.summary: dict = {
            "node": "arm_sim_node",
            "case": self.case,
            "scheme": start_scheme.name,
            "mode": self.mode,
        }
        self.wait_failure = ""  # why the last wait ended without its event
        self.q_start = None
        self.target_fault: Fault | None = None  # real time: a desired angle refused as it arrived
        self.latency = None  # real time: the pacer's latency tracker
        self.recorder_ns = -1
        self.recorder_matched: dict[str, int] | None = None  # the recorder's RECORDER_MATCHED
        self.start_topics = sorted({start_scheme.command.topic, start_scheme.law_topic})
        self.seen_alive: set[str] = set()  # topics that have had a publisher (or a command)
        self.incompatible: dict[str, str] = {}  # topic -> the QoS policy a publisher broke
        self.seen_nodes: set[str] = set()  # the active scheme's nodes seen in the graph
        self.start_scheme = start_scheme.name
        self._make_publishers()
        # 1 kHz loops in this process (host()), and their answers, which come back on the
        # plant's own /torque_command subscription too (bytes -> how many are still to come)
        self.hosted: list = []
        self._echoes: dict[bytes, int] = {}
        self._make_subscriptions()
        swap_plan = [x for x in v["swap_plan"] if x]
        user_controllers = [x for x in v["user_controllers"] if x]
        self.manager = None
        if v["switch_controllers"]:
            # lockstep: the plant waits for the swap, its lifecycle calls are hang-guarded only
            self.manager = ControllerManager(
                self,
                self,
                start_scheme.name,
                self.hc_s,
                self.hang_guard_s if self.mode == "lockstep" else None,
                ControllerTable(user_controllers),
            )
            for item in swap_plan:
                at, _, to = item.partition(":")
                try:
                    self.manager.request(to, float(at))
                except ValueError as exc:
                    raise ValueError(
                        f"arm_sim_node: swap_plan item {item!r}: expected T_S:CONTROLLER ({exc})"
                    ) from None
        elif swap_plan or user_controllers:
            raise ValueError(
                f"arm_sim_node: {'swap_plan' if swap_plan else 'user_controllers'} needs "
                "switch_controllers:=true (swaps between lifecycle controllers)"
            )
        # every spin of the plant goes through its own executor (ros_main.make_executor)
        self.spinner = make_executor(self.context)
        self.spinner.add_node(self)
        # the single-threaded executor's spin_once rebuilds its wait set (slow): it waits for a
        # tick in slices of at most 0.5 ms; the events executor wakes on the event itself
        self.wait_slice_s = 1.0 if executor_kind() == "events" else 0.0005

    def _make_publishers(self) -> None:
        self.pub_clock = self.create_publisher(
            Clock, "/clock", CLOCK_QOS, qos_overriding_options=RECORDABLE
        )
        self.pub_state = self.create_publisher(
            JointState, "/joint_states", STATE_QOS, qos_overriding_options=RECORDABLE
        )
        self.pub_pose = self.create_publisher(
            PoseStamped, "/tool_pose", STATE_QOS, qos_overriding_options=RECORDABLE
        )
        self.pub_diag = self.create_publisher(
            DiagnosticArray, "/diagnostics", STATE_QOS, qos_overriding_options=RECORDABLE
        )
        # a subscriber at 1/hc (a motion controller, the trajectory) takes this one
        self.pub_control = self.create_publisher(JointState, CONTROL_STATES, STATE_QOS)
        self.sent = {
            "/clock": 0,
            "/joint_states": 0,
            CONTROL_STATES: 0,
            "/tool_pose": 0,
            "/diagnostics": 0,
        }
        self.robot_state = RobotStatePublishers(
            self, self.tf_rate_hz, self.sent
        )  # /robot_description, /tf_static, /tf
        # the 1 kHz messages, serialized once: each tick writes its values in place
        self._clock_wire = ClockWire()
        self._state_wire = JointStateWire(("position", "velocity", "effort"))
        self._state_wire.check()
        self._publish_clock, self._publish_state, self._publish_control, self._publish_pose = (
            raw_publish(p)
            for p in (self.pub_clock, self.pub_state, self.pub_control, self.pub_pose)
        )
        self._clock_readers = subscription_counter(self.pub_clock)
        self._state_readers = subscription_counter(self.pub_state)
        self._pose_wire = PoseStampedWire("base_link")  # /tool_pose, every control instant
        self._pose7 = np.zeros(7)  # position (m), orientation x, y, z, w
        # the commands as our controllers send them (any other layout is decoded by rclpy)
        self._command_wires = {
            topic: JointStateWire((field,))
            for topic, field in {c.topic: c.field for c in COMMANDS.values()}.items()
        }

    def _make_subscriptions(self) -> None:
        if self.recorder_lag_s > 0:
            self.create_subscription(
                String,
                RECORDER_MATCHED,
                lambda m: setattr(self, "recorder_matched", json.loads(m.data)),
                LATCHED_QOS,
            )
            self.create_subscription(
                Clock,
                "/recorder/written",
                self._on_recorder,
                PROGRESS_QOS,
            )
        # both command topics: the one the present loop takes is used, the other refused
        for topic in PLANT_COMMAND_TOPICS:
            self.create_subscription(
                JointState,
                topic,
                lambda raw, t=topic: self._on_command_message(raw, t),
                COMMAND_QOS,
                event_callbacks=SubscriptionEventCallbacks(
                    incompatible_qos=lambda i, t=topic: self._on_incompatible(t, i)
                ),
                raw=True,
            )
        self.create_subscription(String, "/run_info", self._on_run_info, LATCHED_QOS)
        # the desired joint angles, checked against the position limits at each control instant
        # before that instant's command is used (plant.check_targets, as in closed_loop.simulate)
        self.create_subscription(JointState, "/desired_joint_states", self._on_desired, STATE_QOS)

    # ------------------------------------------------------------- the manager's hardware
    # interface
    @property
    def t_s(self) -> float:
        return self.plant.t

    def take_scheme(self, target: str) -> np.ndarray:
        """Hand the drives to scheme `target`'s analog loop (between two ticks; a user's
        controller takes its interface's); the new schedule; only the new law's answers from
        now on. Returns the command the DAC holds."""
        new = scheme_record(target)
        held = self.plant.switch_mode(new.plant_loop)
        self.schedule = TickSchedule.of(new, self.hc_s, self.tick_s)
        self.gate.new_law(sim_ns(self.plant.t))
        return held

    def holding_command(self) -> np.ndarray:
        return self.plant.holding_command()

    def spin_once(self, timeout_s: float) -> None:
        self.spinner.spin_once(timeout_sec=timeout_s)

    # ------------------------------------------------------------- inputs
    @property
    def command(self):
        """What the drives take now (rrc_control.schemes.Command: kind, topic, field)."""
        return plant_command(self.plant.mode)

    def _on_incompatible(self, topic: str, info) -> None:
        """A publisher on a command topic that the plant cannot match (rcl's requested
        incompatible QoS event): remembered, so the fault of a command that never came names it."""
        policy = info.last_policy_kind.name.removeprefix("RMW_QOS_POLICY_")
        if topic not in self.incompatible:
            self.get_logger().warning(
                f"a publisher on {topic} offers a QoS incompatible with the plant's ({policy}): "
                f"it is not matched; commands are taken RELIABLE, KEEP_LAST, VOLATILE "
                f"(docs/interface.md)"
            )
        self.incompatible[topic] = policy

    def _on_recorder(self, msg: Clock) -> None:
        self.recorder_ns = max(self.recorder_ns, to_ns(msg.clock))

    def _on_run_info(self, msg: String) -> None:
        info = yaml.safe_load(msg.data) or {}
        if self.q_start is None and "q_start" in info:
            self.q_start = np.array(info["q_start"], dtype=float)

    def host(self, loop) -> None:
        """A 1 kHz loop node in this process (rrc_bringup.ros_compose), called as ros2_control's
        controller manager calls its controllers: every /joint_states's values go to its
        `take_measured(stamp, (q, Ts))`, and each answer it gives (its `sink`: the message's
        bytes and the values in them) is this plant's command input at once, as if it had come
        on the loop's topic (where it also goes when anyone else listens: that copy, back on the
        plant's own subscription, is known and skipped). Taken as values, read from no bytes; a
        non-finite one is refused as the same bytes would be."""
        topic = scheme_record("ctdmf").command.topic

        def sink(raw: bytes, published: bool, stamp: int, tc: np.ndarray) -> None:
            if published:  # its copy will come back on this plant's subscription
                self._echoes[raw] = self._echoes.get(raw, 0) + 1
                while len(self._echoes) > ECHOES_KEPT:  # echoes a full history dropped
                    self._echoes.pop(next(iter(self._echoes)))
            if all_finite(tc.tolist()):
                self._take_command(topic, stamp, tc, None)
            else:
                self._on_command(raw, topic)

        loop.sink = sink
        self.hosted.append(loop)

    def _on_command_message(self, raw: bytes, topic: str) -> None:
        self.seen_alive.add(topic)
        left = self._echoes.get(raw)
        if left:  # a hosted loop's answer, already taken: its copy on the topic is not new
            if left == 1:
                del self._echoes[raw]
            else:
                self._echoes[raw] = left - 1
            return
        self._on_command(raw, topic)

    def _on_command(self, raw: bytes, topic: str) -> None:
        """Validated at the boundary (command_gate): topic of the present loop, names, length,
        finiteness, stamp (the serialized command read by rrc_ros.ros_wire)."""
        stamp, cmd, error = read_joint_vector(raw, self._command_wires[topic], self.command.field)
        self._take_command(topic, stamp, cmd, error)

    def _take_command(
        self, topic: str, stamp: int, cmd: np.ndarray | None, error: str | None
    ) -> None:
        self.gate.closed = (
            "a controller swap is in progress"
            if self.manager is not None and self.manager.in_progress
            else None
        )
        taken, why = self.gate.command(
            topic,
            self.command.topic,
            self.plant.mode,
            stamp,
            sim_ns(self.plant.t),
            cmd,
            error,
        )
        if why is not None:
            self._reject(why)
        elif taken and self.latency is not None:
            self.latency.command_taken(stamp)

    def _on_desired(self, msg: JointState) -> None:
        """Names and count checked here (refused and counted like a bad command); the values,
        NaN/Inf included, go to plant.check_targets: lockstep at the instant they are due,
        real time as they arrive."""
        q_d = np.array(msg.position, dtype=float)
        if list(msg.name) != list(JOINT_NAMES) or q_d.shape != (7,):
            try:
                joint_vector(msg, "position")
            except MessageError as exc:
                self._reject(self.gate.refuse(f"desired joint angles refused: {exc}"))
                return
        stamp = to_ns(msg.header.stamp)
        new, why = self.gate.desired(stamp, sim_ns(self.plant.t), self.hc_ns, q_d)
        if why is not None:
            self._reject(why)
        elif not new:
            return
        elif self.mode == "realtime":
            self.gate.taken_target(stamp, q_d)
            if self.target_fault is None and self.plant.fault is None:
                self.target_fault = self.plant.check_targets(q_d)
        else:
            self.gate.targets[stamp] = q_d

    def _reject(self, why: str) -> None:
        self.get_logger().warning(why)
        self.diagnose(DiagnosticStatus.WARN, why)

    # ------------------------------------------------------------- what the pacers use
    def check_target(self, due: int) -> bool:
        """Lockstep, at a control instant: wait for its desired joint angles and check them
        before the command is taken; False (the run is over) on a fault or a timeout."""
        if self.wait(
            lambda: due in self.gate.targets,
            f"the desired joint angles stamped t={self.plant.t:.3f} s",
            republish=self.publish_state,
        ):
            fault = self.plant.check_targets(self.gate.target_checked(due))
            if fault is None:
                return True
        else:
            fault = self.plant.disable(self.wait_failure)
        self.stop(fault)
        return False

    def stop(self, fault: Fault, final: bool = True) -> int:
        """The arm is disabled (the fault latched): log it, say it on /diagnostics (final: as the
        run's last diagnostic), keep it for the summary. Returns the exit code, 1."""
        self.get_logger().error(fault.message)
        self.summary["fault"] = fault.to_dict()
        if final:
            self.finish(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
        else:
            self.diagnose(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
        return 1

    def report(self, level: int, message: str, values: dict | None = None) -> None:
        """A log line (info, warning or error by level) and a /diagnostics status."""
        text = (values or {}).get("reason", message)
        # one call line per severity: rclpy keys a log call by its line and raises
        # "Logger severity cannot be changed between calls" if one line logs two severities (a
        # refused swap, WARN, then a done one, INFO, ended the plant)
        log, kind = self.get_logger(), level_int(level)
        if kind == 0:
            log.info(text)
        elif kind == 1:
            log.warning(text)
        else:
            log.error(text)
        self.diagnose(level, message, values)

    def diagnose(self, level, message: str, values: dict | None = None) -> None:
        """A /diagnostics status (no log line)."""
        arr = DiagnosticArray()
        arr.header.stamp = to_time(self.plant.t)
        status = DiagnosticStatus(
            level=level, name="arm_sim_node", message=message, hardware_id="rrc_k1607"
        )
        status.values = [KeyValue(key=k, value=str(v)) for k, v in (values or {}).items()]
        arr.status = [status]
        self.pub_diag.publish(arr)
        self.sent["/diagnostics"] += 1

    def finish(self, level, message: str, values: dict) -> None:
        """The last diagnostic, with what was sent on each topic (a recorder's count must
        match)."""
        self.sent["/diagnostics"] += 1  # this message itself
        self.diagnose(
            level,
            message,
            dict(values, **{"sent" + t.replace("/", "_"): n for t, n in self.sent.items()}),
        )
        self.sent["/diagnostics"] -= 1
        self.summary.update(
            status=LEVEL_NAMES[level_int(level)],
            message=message,
            sim_time_s=round(self.plant.t, 6),
        )

    def publish_state(self) -> None:
        """/clock and /joint_states (and at a control instant the same bytes on
        /control_joint_states), serialized in place (the same values and stamps as
        messages.joint_state and to_time would build). The 1 kHz topics go out only while a
        reader is matched (asked of the middleware every tick, ~2 us: what it would deliver to
        nobody is not handed to it, ~6 us a publish; `sent` counts what went out)."""
        q, qd, ts = self.plant.measured_views()
        ns = sim_ns(self.plant.t)
        state = self._state_wire.write(ns, q, qd, ts)
        if self._clock_readers():
            self._publish_clock(self._clock_wire.write(ns))
            self.sent["/clock"] += 1
        if self._state_readers():
            self._publish_state(state)
            self.sent["/joint_states"] += 1
        if ns % self.hc_ns == 0:
            self._publish_control(state)
            self.sent[CONTROL_STATES] += 1
        for loop in self.hosted:  # the values /joint_states carries, as arrays it may keep
            loop.take_measured(ns, (q.copy(), ts.copy()))
        self.robot_state.tick(ns, q)

    def publish_pose(self) -> None:
        """/tool_pose in base_link, serialized in place (the values and stamp a PoseStamped of
        the same pose and to_time would hold)."""
        pose = self.plant.tool_pose()
        self._pose7[:3] = pose.translation
        self._pose7[3:] = _quaternion(pose.rotation)
        self._publish_pose(self._pose_wire.write(sim_ns(self.plant.t), self._pose7))
        self.sent["/tool_pose"] += 1

    def wait(
        self, predicate, what: str, timeout_s: float | None = None, republish=None, gone=None
    ) -> bool:
        """Spin until predicate(), or `gone()` names why it will never hold, or the hang guard
        (timeout_s, default hang_guard_s) ends it (why: self.wait_failure); `republish` re-sends
        the due state every 0.25 s (a late subscriber then still gets it; the controller ignores
        stamps it has answered)."""
        timeout_s = self.hang_guard_s if timeout_s is None else timeout_s
        start = time.monotonic()
        last = start
        while not predicate():
            now = time.monotonic()
            why = gone(now - start) if gone is not None else None
            if why:
                self.wait_failure = f"lockstep: {what} will not come: {why}"
                return False
            if now - start > timeout_s:
                self.wait_failure = f"lockstep: waited {timeout_s:g} s for {what} (hang guard)"
                return False
            if republish is not None and now - last > 0.25:
                republish()
                last = now
            self.spinner.spin_once(timeout_sec=0.01)
        return True

    def controller_gone(self, waited_s: float) -> str | None:
        """Lockstep: why the due command will never come (None: a live controller may still send
        it). A slow controller is no fault; none alive on the command topic is, once one was (or
        none has appeared within startup_timeout_s: a controller still loading its model is
        waited for that long)."""
        why = self._gone(
            self.command.topic,
            waited_s,
            "its controller is gone: it left the graph",
            f"no controller published {self.command.topic} within {self.startup_s:g} s "
            f"(startup_timeout_s)",
        )
        if why is None and waited_s > GRAPH_CHECK_AFTER_S:
            # a live standby on the same topic keeps a publisher on it: the active scheme's
            # own nodes are looked for in the graph (a killed process leaves it when its DDS
            # participant's lease ends)
            left = self.active_nodes_gone()
            if left:
                why = f"{' and '.join(left)} left the graph (its process is gone)"
        return why

    def active_nodes_gone(self) -> list[str]:
        """The active controller's nodes once seen in the graph and no longer in it (names as
        bring-up gives them, or a user controller's own; nodes of other names, run one by one,
        are not looked for)."""
        names = set(self.get_node_names())
        wanted = (
            self.manager.active_nodes
            if self.manager is not None
            else scheme_record(self.start_scheme).nodes
        )
        self.seen_nodes.update(n for n in wanted if n in names)
        return [n for n in wanted if n in self.seen_nodes and n not in names]

    def _matching_publishers(self, topic: str) -> int:
        """Publishers on `topic` in the graph whose QoS this plant's subscription matches (a
        best-effort one is in the graph, yet never delivers)."""
        wanted = PROGRESS_QOS if topic == "/recorder/written" else COMMAND_QOS
        return sum(
            qos_check_compatible(info.qos_profile, wanted)[0] != QoSCompatibility.ERROR
            for info in self.get_publishers_info_by_topic(topic)
        )

    def _gone(self, topic: str, waited_s: float, lost: str, never: str) -> str | None:
        if waited_s < PUBLISHERS_CHECK_AFTER_S:
            return None
        if self._matching_publishers(topic):
            self.seen_alive.add(topic)
            return None
        if topic in self.seen_alive:
            return f"no publisher left on {topic} ({lost})"
        if waited_s <= self.startup_s:
            return None
        if topic in self.incompatible:
            never += (
                f"; a publisher on {topic} offered an incompatible QoS "
                f"({self.incompatible[topic]}), so it was not matched: the plant takes commands "
                f"RELIABLE, KEEP_LAST, VOLATILE"
            )
        return never

    def ready_to_start(self) -> bool:
        """/run_info is in, the metrics node listens (if required), and a recorder (if any) is
        matched on every topic the plant publishes, so not even the first tick goes unrecorded."""
        if self.q_start is None or (
            self.require_pose_subscriber and graph_subscribers(self, "/tool_pose") == 0
        ):
            return False
        if self.recorder_lag_s > 0:
            for pub in (
                self.pub_clock,
                self.pub_state,
                self.pub_pose,
                self.pub_diag,
                *self.robot_state.publishers,
            ):
                infos = self.get_subscriptions_info_by_topic(pub.topic_name)
                if "recorder" not in {
                    i.node_name for i in infos
                } or pub.get_subscription_count() < len(infos):
                    return False
            return not self.recorder_unmatched()
        return True

    def recorder_unmatched(self) -> list[str]:
        """Recording: what the recorder has not matched yet, as this plant sees the graph: the
        recorded topics with a publisher its reader lacks, and the starting scheme's topics with
        no publisher yet (its controllers answer t = 0: their first messages must be recorded)."""
        if self.recorder_matched is None:
            return [f"{RECORDER_MATCHED} (the recorder's report)"]
        absent = [t for t in self.start_topics if not self.count_publishers(t)]
        seen = {t: self.count_publishers(t) for t in self.recorder_matched}
        return [f"{t} (no publisher yet)" for t in absent] + [
            f"{t} ({seen[t]} publishers, {n} matched)"
            for t, n in self.recorder_matched.items()
            if seen[t] > n
        ]

    def wait_for_recorder(self, due_ns: int) -> bool:
        """Lockstep with a recorder: hold until it has written up to recorder_lag_s ago, so the
        publishers' history (deepened by bring-up) can never overflow for it."""
        # at t = 0 the recorder must have the first state itself: it may have been matched late
        need = max(due_ns - int(self.recorder_lag_s * 1e9), 0)

        def gone(waited_s):
            if self._gone("/recorder/written", waited_s, "the recorder", "none") is None:
                return None
            return (
                f"the recorder is gone (no publisher left on /recorder/written; it has written "
                f"up to {self.recorder_ns / 1e9:.3f} s)"
            )

        if self.wait(
            lambda: self.recorder_ns >= need,
            f"the recorder's progress to {need / 1e9:.3f} s",
            republish=self.publish_state if due_ns == 0 else None,
            gone=gone,
        ):
            return True
        self.stop(self.plant.disable(self.wait_failure))
        return False


def _quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    import pinocchio as pin

    q = pin.Quaternion(r)
    return float(q.x), float(q.y), float(q.z), float(q.w)


def simulate(node: ArmSimNode) -> int:
    code = run_lockstep(node) if node.mode == "lockstep" else run_realtime(node)
    if "started_unix_s" in node.summary:
        node.summary.update(ended_unix_s=time.time(), ended_cpu_s=time.process_time())
    if node.manager is not None:
        node.manager.finish_requests()
        node.summary["swaps"] = node.manager.records
        node.manager.destroy()
    # the last ticks must reach every reliable reader (a recorder) before the process goes
    from rclpy.duration import Duration

    # recorded: as long as the recorder needs (a hang guard; it is behind under load); else briefly
    wait_s = node.hang_guard_s if node.recorder_lag_s > 0 else 5.0
    lost = []
    for pub in (
        node.pub_clock,
        node.pub_state,
        node.pub_pose,
        node.pub_diag,
        *node.robot_state.publishers,
    ):
        if not pub.wait_for_all_acked(Duration(seconds=wait_s)) and node.recorder_lag_s > 0:
            lost.append(pub.topic_name)
            node.get_logger().error(
                f"messages lost: {pub.topic_name} not acknowledged by every reader within "
                f"{wait_s:g} s "
                "(hang guard); the recorder may miss the last ticks"
            )
    node.summary.update(
        sent=dict(node.sent), rejected=node.gate.rejected, unacknowledged=lost, exit_code=code
    )
    if node.summary_path:
        write_summary(node.summary_path, node.summary)
    node.destroy_node()
    return code


def main(argv=None) -> int:
    return run_node(ArmSimNode, simulate, argv)


if __name__ == "__main__":
    sys.exit(main())
