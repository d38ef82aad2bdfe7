"""ROS 2 node: the simulated arm with its analog loops (a thin wrapper over ``plant``).

Publishes /clock and /joint_states every tick, /tool_pose at the command period, /diagnostics;
takes /torque_command (effort = Tc or Td) or /velocity_command (velocity = w_c).
Real time (mode realtime): paced by the wall clock, the newest valid command held (ZOH), a
watchdog, and a jitter/latency summary on /diagnostics at the end.
Lockstep (default): at every tick where a command is due (every command_period_s) the plant
waits for the command stamped with that tick's measurement, then steps; between them the DAC
holds the last command. No outcome depends on wall time: a slow controller is waited for; a dead
one (no live publisher on the command topic: its DDS liveliness lease, ros_qos, ran out or it
unmatched) disables the arm naming the command; none at all within startup_timeout_s neither
enables it. hang_guard_s bounds every lockstep wait (a hang guard, named in the failure). The arm's start posture comes from the
latched /run_info (YAML, key q_start).
"""
from __future__ import annotations

import array
import json
import sys
import time

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos_overriding_options import QoSOverridingOptions

from dataclasses import replace

from rrc_description.drive_params import DriveSet, load_drives
from rrc_description.ros_qos import COMMAND_QOS, PROGRESS_QOS, STATE_QOS, CLOCK_QOS, LATCHED_QOS
from rrc_description import realtime
from rrc_description.ros_main import QuietCollector, executor_kind, graph_subscribers, make_executor, run_node
from rrc_description.ros_parameters import Param, NodeParameters
from rrc_description.k1607_reference import JOINT_NAMES
from rrc_description.messages import MessageError, joint_state, joint_vector, to_ns, to_time
from rrc_description.payload import load_payload

from .controller_wiring import COMMAND_FIELD, COMMAND_TOPIC, WIRING, wiring
from .plant import FlexibleArmPlant, PlantConfig
from .ros_controller_switch import ControllerSwitch, SwapHandling
from .ros_robot_state import RobotStatePublishers, tf_period_check

NS = 1_000_000_000
OVERRUN_S = 0.05  # real time: lateness (s) beyond which the plant re-anchors its wall clock
PLANT_MODE = {("torque", "rrc"): "torque", ("torque", "cmf"): "cmf", ("velocity", "rrc"): "velocity"}


def _multiple_of_tick(value: float, values: dict) -> None:
    ticks = value / values["tick_s"]
    if abs(ticks - round(ticks)) > 1e-9 * max(1.0, ticks):
        raise ValueError(f"must be a whole number of plant ticks (tick_s = {values['tick_s']:g} s)")


def _divides_periods(value: float, values: dict) -> None:
    for name in ("command_period_s", "hc_s"):
        ticks = values[name] / value
        if abs(ticks - round(ticks)) > 1e-9 * max(1.0, ticks) or round(ticks) < 1:
            raise ValueError(f"{name} = {values[name]:g} s must be a whole number of ticks")


def _swap_items(value, values: dict) -> None:
    for item in (x for x in value if x):
        at, sep, to = item.partition(":")
        try:
            if not sep or not (float(at) >= 0 and float(at) < float("inf")):
                raise ValueError("expected T_S:SCHEME with T_S >= 0")
            wiring(to)
        except ValueError as exc:
            raise ValueError(f"item {item!r}: expected T_S:SCHEME ({exc})") from None


# Every parameter of the plant (rrc_description.ros_parameters), read once at start (read-only);
# no upper bounds but the plant's own: none of these has a physical maximum.
PARAMETERS = (
    Param("mode", "lockstep", "lockstep (wait for every due command) or realtime (wall-clock paced)", choices=("lockstep", "realtime")),
    Param("command", "torque", "torque: /torque_command into the torque loops; velocity: /velocity_command into the velocity loops",
          choices=("torque", "velocity")),
    Param("torque_loop", "rrc", "rrc (the RRC lead loop) or cmf (plus the analog model-following loop)", choices=("rrc", "cmf")),
    Param("tick_s", 0.001, "plant tick (1 kHz)", "s", low=0.0, low_open=True, check=_divides_periods,
          constraint="divides command_period_s and hc_s"),
    Param("command_period_s", 0.025, "period at which commands are due (1/hc, or 0.001 with the 1 kHz loop)", "s",
          low=0.0, low_open=True, check=_multiple_of_tick, constraint="a multiple of tick_s"),
    Param("watchdog_timeout_s", 2.0, "realtime: oldest command kept (lockstep waits for a live controller)", "s",
          low=0.0, low_open=True),
    Param("startup_timeout_s", 30.0, "longest wait for /run_info at start and for a first publisher of the command topic "
          "(a controller still loading)", "s", low=0.0, low_open=True),
    Param("hang_guard_s", 300.0, "lockstep: longest wall-time wait for a command of a live controller, the recorder or a "
          "swap: a hang guard, never a deadline (a slow host is waited for)", "s", low=0.0, low_open=True),
    # A fraction of the tick, not seconds: it must stay below the tick whatever tick_s is (a
    # property test found a tick_s of 0.5 ms refused for the default wait of 0.6 ms).
    Param("loop_answer_wait_ticks", 0.6, "realtime, a command due every tick (the 1 kHz loop): after each state goes out, the "
          "longest wall-time wait for its answer before the tick is stepped, in ticks (the loop computes within the tick, "
          "as the real one did; a late answer: the last command is held and counted)", "ticks", low=0.0, high=0.95),
    Param("duration_s", 0.0, "simulated time to run (0: until stopped)", "s", low=0.0),
    Param("hc_s", 0.025, "the motion controllers' period: poses are published and swaps happen at its multiples", "s",
          low=0.0, low_open=True, check=_multiple_of_tick, constraint="a multiple of tick_s"),
    Param("controller", "", "the scheme active at start, for runtime swaps (empty: no swaps)", choices=("", *WIRING)),
    Param("swap_plan", [""], "swaps queued at start, each 'T_S:SCHEME' (deterministic in lockstep; the service takes more while running)",
          check=_swap_items, constraint="items T_S:SCHEME, T_S >= 0 s, SCHEME one of " + ", ".join(WIRING)),
    Param("payload", "none", "none or beam (the thesis's 12.2 kg beam at tool0)", choices=("none", "beam")),
    Param("require_pose_subscriber", False, "start only once /tool_pose has a subscriber (a metrics node)"),
    Param("recorder_lag_s", 0.0, "lockstep with a recorder: at each command instant wait until the recorder has written "
          "/joint_states up to this long ago (0: no recorder)", "s", low=0.0),
    Param("limits_file", "", "drive and limit parameter file (empty: the packaged drives.yaml)",
          check=lambda value, _: load_drives(value) if value else None, constraint="a drive file load_drives accepts"),
    Param("kc_scale", [1.0] * 7, "per-joint factor on each torque loop's Kc (hardware case)", low=0.0, low_open=True, length=7),
    Param("friction_scale", 0.0, "0: no Coulomb friction (Ch. 4); 1: the drive file's (Ch. 5)", low=0.0),
    Param("resolver_lsb_rad", 0.0, "resolver quantum (0: ideal)", "rad", low=0.0),
    Param("dac_lsb", [0.0] * 7, "DAC quantum per joint in the command's unit, N m or rad/s (0: ideal)", low=0.0, length=7),
    Param("tf_rate_hz", 50.0, "rate of /tf (the link frames from the resolver angles) in sim time, as robot_state_publisher's "
          "publish_frequency (0: no /tf)", "Hz", low=0.0, check=tf_period_check(0.001), constraint="0 or 1/tf_rate_hz a multiple of tick_s"),
)



class ArmSimNode(SwapHandling, Node):
    def __init__(self, **node_kwargs):  # node_kwargs: e.g. cli_args of a composed process (rrc_bringup.ros_compose)
        super().__init__("arm_sim_node", **node_kwargs)
        v = NodeParameters(self, PARAMETERS)
        self.mode, self.command_kind, self.torque_loop = v["mode"], v["command"], v["torque_loop"]
        self.tick_s, self.command_period_s, self.hc_s = v["tick_s"], v["command_period_s"], v["hc_s"]
        self.watchdog_s, self.startup_s, self.duration_s = v["watchdog_timeout_s"], v["startup_timeout_s"], v["duration_s"]
        self.hang_guard_s, self.loop_answer_wait_s = v["hang_guard_s"], v["loop_answer_wait_ticks"] * v["tick_s"]
        controller, swap_plan, payload = v["controller"], [x for x in v["swap_plan"] if x], v["payload"]
        self.require_pose_subscriber, self.recorder_lag_s = v["require_pose_subscriber"], v["recorder_lag_s"]
        key = (self.command_kind, self.torque_loop)
        if key not in PLANT_MODE:
            raise ValueError(f"arm_sim_node: unsupported command={self.command_kind} with torque_loop={self.torque_loop}")
        drives = load_drives(v["limits_file"] or load_drives.__defaults__[0])
        # the Chapter 5 hardware-like arm: the controllers keep the nominal model, the plant differs
        kc_scale, friction, resolver, dac = list(v["kc_scale"]), v["friction_scale"], v["resolver_lsb_rad"], list(v["dac_lsb"])
        drives = DriveSet(tuple(replace(j, Kc=j.Kc * f) for j, f in zip(drives.joints, kc_scale)))
        beam = load_payload() if payload == "beam" else None
        config = PlantConfig(mode=PLANT_MODE[key], dt_s=self.tick_s, friction_scale=friction, resolver_lsb_rad=resolver,
                             dac_lsb=tuple(dac))
        self.plant = FlexibleArmPlant(drives, config, beam)
        # the 1 kHz topics keep every sample when recorded (qos_overrides.<topic>.publisher.history: keep_all)
        deep = QoSOverridingOptions.with_default_policies()
        self.pub_clock = self.create_publisher(Clock, "/clock", CLOCK_QOS, qos_overriding_options=deep)
        self.pub_state = self.create_publisher(JointState, "/joint_states", STATE_QOS, qos_overriding_options=deep)
        self.pub_pose = self.create_publisher(PoseStamped, "/tool_pose", STATE_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", STATE_QOS, qos_overriding_options=deep)
        self.sent = {"/clock": 0, "/joint_states": 0, "/tool_pose": 0, "/diagnostics": 0}
        self.robot_state = RobotStatePublishers(self, v["tf_rate_hz"], self.sent)  # /robot_description, /tf_static, /tf
        self.recorder_ns = -1
        if self.recorder_lag_s > 0:
            self.create_subscription(Clock, "/recorder/written", self._on_recorder, PROGRESS_QOS,
                                     event_callbacks=SubscriptionEventCallbacks(liveliness=lambda i: self._on_liveliness("/recorder/written", i)))
        # both command topics: the one the present loop takes is used, the other refused
        # alive: publishers of each topic whose liveliness lease holds (ros_qos.COMMAND_QOS)
        self.alive = {"/torque_command": 0, "/velocity_command": 0, "/recorder/written": 0}
        for topic in ("/torque_command", "/velocity_command"):
            self.create_subscription(JointState, topic, lambda m, t=topic: self._on_command(m, t), COMMAND_QOS,
                                     event_callbacks=SubscriptionEventCallbacks(liveliness=lambda i, t=topic: self._on_liveliness(t, i)))
        self.switch = None
        if controller:
            if wiring(controller).plant_mode != PLANT_MODE[key]:
                raise ValueError(f"arm_sim_node: controller={controller} needs the {wiring(controller).plant_mode} loop, "
                                 f"not command={self.command_kind} with torque_loop={self.torque_loop}")
            self.switch = ControllerSwitch(self, controller)
            if self.mode == "lockstep":  # the plant waits for the swap: its lifecycle calls are hang-guarded only
                self.switch.call_timeout_s = self.hang_guard_s
            for item in swap_plan:
                at, _, to = item.partition(":")
                try:
                    self.switch.request(to, float(at))
                except ValueError as exc:
                    raise ValueError(f"arm_sim_node: swap_plan item {item!r}: expected T_S:SCHEME ({exc})") from None
        elif swap_plan:
            raise ValueError("arm_sim_node: swap_plan needs the parameter controller (the scheme active at start)")
        self.swaps: list[dict] = []
        self.swap_req = None  # the request whose lifecycle calls are running
        self.create_subscription(String, "/run_info", self._on_run_info, LATCHED_QOS)
        # the desired joint angles, checked against the position limits at each control instant
        # before that instant's command is used (plant.check_targets, as in closed_loop.simulate)
        self.create_subscription(JointState, "/desired_joint_states", self._on_desired, STATE_QOS)
        self.targets: dict[int, np.ndarray] = {}
        self.last_target_ns = -1  # stamp (ns) of the last desired joint angles checked
        self.target_fault = None
        self.q_start = None
        self.pending: dict[int, np.ndarray] = {}
        self.due_ns: int | None = None      # stamp of the command the plant is waiting for
        self.last_used_ns = -1
        self.rejected = 0
        self.rejections: list[str] = []
        self.seen_alive: set[str] = set()
        # every spin of the plant goes through its own executor (ros_main.make_executor)
        self.spinner = make_executor(self.context)
        self.spinner.add_node(self)
        # the single-threaded executor's spin_once rebuilds its wait set (slow): it waits for a
        # tick in slices of at most 0.5 ms; the events executor wakes on the event itself
        self.wait_slice_s = 1.0 if executor_kind() == "events" else 0.0005
        # the 1 kHz messages, allocated once: each tick writes its values into them in place
        self._clock_msg = Clock()
        self._state_msg = joint_state(0.0, np.zeros(7), np.zeros(7), np.zeros(7))
        for name in ("position", "velocity", "effort"):
            setattr(self._state_msg, name, array.array("d", bytes(8 * 7)))
        self._state_views = tuple(np.frombuffer(getattr(self._state_msg, f), dtype=np.float64)
                                  for f in ("position", "velocity", "effort"))

    def _on_liveliness(self, topic: str, info) -> None:
        self.alive[topic] = int(info.alive_count)

    def _on_recorder(self, msg: Clock) -> None:
        self.recorder_ns = max(self.recorder_ns, to_ns(msg.clock))

    def _on_run_info(self, msg: String) -> None:
        info = yaml.safe_load(msg.data) or {}
        if self.q_start is None and "q_start" in info:
            self.q_start = np.array(info["q_start"], dtype=float)

    def _on_desired(self, msg: JointState) -> None:
        """Names and count checked here (refused and counted like a bad command); the values,
        NaN/Inf included, go to plant.check_targets: lockstep at the instant they are due,
        real time as they arrive."""
        q_d = np.array(msg.position, dtype=float)
        if list(msg.name) != list(JOINT_NAMES) or q_d.shape != (7,):
            try:
                joint_vector(msg, "position")
            except MessageError as exc:
                self._reject(f"desired joint angles refused: {exc}")
                return
        stamp, now = to_ns(msg.header.stamp), to_ns(to_time(self.plant.t))
        if stamp > now:
            self._reject(f"desired joint angles refused: stamp {stamp / 1e9:.6f} s is in the future (plant at {now / 1e9:.6f} s)")
        elif stamp < self.last_target_ns:
            self._reject(f"desired joint angles refused: stamp {stamp / 1e9:.6f} s is in the past (checked up to {self.last_target_ns / 1e9:.6f} s)")
        elif stamp == self.last_target_ns:
            return  # the point of the instant just checked, re-sent while the plant waited
        elif self.mode == "realtime":
            self.last_target_ns = stamp
            if self.target_fault is None and self.plant.fault is None:
                self.target_fault = self.plant.check_targets(q_d)
        else:
            self.targets[stamp] = q_d

    def _check_target(self, due: int) -> bool:
        """Lockstep, at a control instant: wait for its desired joint angles and check them
        before the command is taken; False (the run is over) on a fault or a timeout."""
        if self._wait(lambda: due in self.targets, f"the desired joint angles stamped t={self.plant.t:.3f} s",
                      republish=self._publish_state):
            fault = self.plant.check_targets(self.targets[due])
            self.last_target_ns = due
            self.targets = {s: q for s, q in self.targets.items() if s > due}
            if fault is None:
                return True
        else:
            fault = self.plant.disable(self._fault_message)
        self.get_logger().error(fault.message)
        self._finish(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
        return False

    @property
    def field(self) -> str:
        return COMMAND_FIELD[self.plant.command_kind]

    def _on_command(self, msg: JointState, topic: str) -> None:
        """Validate at the boundary: the topic of the present loop, names, length, finiteness,
        and the stamp (only the command due now is taken; one stamped before it or after the
        plant's present is refused)."""
        if self.swap_req is not None:
            self._reject(f"command refused: a controller swap is in progress (stamp {to_ns(msg.header.stamp) / 1e9:.6f} s)")
            return
        if topic != COMMAND_TOPIC[self.plant.command_kind]:
            self._reject(f"command refused: {topic} while the drives take {COMMAND_TOPIC[self.plant.command_kind]} ({self.plant.mode} loop)")
            return
        try:
            cmd = joint_vector(msg, self.field)
        except MessageError as exc:
            self._reject(f"command refused: {exc}")
            return
        stamp = to_ns(msg.header.stamp)
        now = to_ns(to_time(self.plant.t))
        if self.mode == "realtime":
            self._accept_realtime(stamp, now, cmd)
            return
        if stamp > now:
            self._reject(f"command refused: stamp {stamp / 1e9:.6f} s is in the future (plant at {now / 1e9:.6f} s)")
        elif self.due_ns is not None and stamp < self.due_ns or stamp <= self.last_used_ns:
            self._reject(f"command refused: stamp {stamp / 1e9:.6f} s is in the past (due {now / 1e9:.6f} s)")
        else:
            self.pending[stamp] = cmd

    def _accept_realtime(self, stamp: int, now: int, cmd: np.ndarray) -> None:
        """Real time: the newest command wins; a stamp ahead of the plant, older than the one held,
        or older than the watchdog is refused."""
        if stamp == self.last_used_ns:
            return  # the held command re-sent (its state was): nothing new
        if stamp > now:
            self._reject(f"command refused: stamp {stamp / 1e9:.6f} s is in the future (plant at {now / 1e9:.6f} s)")
        elif stamp < self.last_used_ns:
            self._reject(f"command refused: stamp {stamp / 1e9:.6f} s is older than the command held")
        elif now - stamp > self.watchdog_s * 1e9:
            self._reject(f"command refused: stamp {stamp / 1e9:.6f} s is older than the watchdog ({self.watchdog_s:g} s)")
        else:
            self.rt_command, self.last_used_ns = cmd, stamp
            self.rt_last_command_wall = time.perf_counter()
            sent = self.rt_sent_wall.pop(stamp, None)
            if sent is not None:
                self.rt_latency.append(self.rt_last_command_wall - sent)

    def run_realtime(self) -> int:
        """Paced by the wall clock at 1/tick_s; a missing command is held (ZOH) and counted; no
        command for watchdog_timeout_s disables the arm. Reports jitter, misses and latency."""
        ready = self._ready_to_start
        if not self._wait(ready, "/run_info with q_start", self.startup_s):
            self.get_logger().error(self._fault_message + "; arm not started")
            return 1
        self.rt_command = self.plant.reset(self.q_start)
        self.rt_sent_wall, self.rt_latency = {}, []
        every = int(round(self.command_period_s / self.tick_s))
        hc_every = int(round(self.hc_s / self.tick_s))
        n_ticks = int(round(self.duration_s / self.tick_s)) if self.duration_s > 0 else None
        jitter, held, misses, overruns = [], 0, 0, 0
        # the arm is enabled once a controller answers its first state (as the real one was):
        # t = 0 goes out, again every 0.25 s, until a command for it arrives (a controller may
        # still be loading its model) or startup_timeout_s ends it
        self.rt_sent_wall[0] = time.perf_counter()
        self._publish_state()
        self._publish_pose()
        if not self._wait(lambda: self.last_used_ns >= 0, "the first command", self.startup_s, republish=self._publish_state):
            fault = self.plant.disable(f"no controller answered the first state within {self.startup_s:g} s; arm not enabled")
            self.get_logger().error(fault.message)
            self._finish(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
            return 1
        collector = QuietCollector()  # start-up is over: no automatic collection inside the loop
        start = time.perf_counter()
        self.rt_last_command_wall = start
        k, code, answered_at = 0, 0, 0
        while rclpy.ok() and (n_ticks is None or k < n_ticks):
            ideal = start + k * self.tick_s
            while True:  # wait for the tick, taking commands meanwhile
                remaining = ideal - time.perf_counter()
                if remaining <= 0:
                    break
                self.spinner.spin_once(timeout_sec=min(remaining, self.wait_slice_s))
            late = time.perf_counter() - ideal
            jitter.append(late)
            misses += late > self.tick_s
            if late > OVERRUN_S:
                # more than 50 ms behind (a stall of the host): re-anchor the clock instead of
                # running late for the rest of the run; counted, like a real-time factor dip
                start += late
                overruns += 1
            self.spinner.spin_once(timeout_sec=0.0)
            if self.swap_req is not None:
                # swap in progress (real time keeps going): the DAC holds the last command for
                # one period, then the command that holds the arm where it is
                if k % every == 0 and self.plant.t - self.swap_t0 >= self.command_period_s - 1e-9:
                    self.rt_command = self.plant.holding_command()
                if k % hc_every == 0 and not self.switch.running:
                    held_cmd = self._swap_finish()
                    if held_cmd is not None:
                        self.rt_command = held_cmd
                        every = int(round(self.command_period_s / self.tick_s))
            if k % hc_every == 0 and self.swap_req is None and self._swap_due():
                self._swap_start()
            if k % every == 0:
                if k > 0 and answered_at < self.last_used_ns:
                    answered_at = self.last_used_ns
                elif k > 0:
                    held += 1  # no new command for the last instant: the DAC holds the old one
                self.rt_sent_wall[to_ns(to_time(self.plant.t))] = time.perf_counter()
            if k > 0:  # t = 0 is out already
                self._publish_state()
                if k % hc_every == 0:
                    self._publish_pose()
            if every == 1 and self.loop_answer_wait_s > 0 and self.swap_req is None:
                # the 1 kHz loop answers this state within the tick (a sampled loop whose compute
                # time is under its period), else the DAC holds its last command
                due, until = to_ns(to_time(self.plant.t)), ideal + self.loop_answer_wait_s
                while self.last_used_ns < due:
                    remaining = until - time.perf_counter()
                    if remaining <= 0:
                        break
                    self.spinner.spin_once(timeout_sec=min(remaining, self.wait_slice_s))
            if time.perf_counter() - self.rt_last_command_wall > self.watchdog_s:
                fault = self.plant.disable(f"watchdog: no valid command for {self.watchdog_s:g} s")
                self.get_logger().error(fault.message)
                self._diagnose(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
                code = 1
                break
            fault = self.target_fault or self.plant.step(self.rt_command)
            if fault is not None:
                self.get_logger().error(fault.message)
                self._diagnose(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
                code = 1
                break
            k += 1
            if k % 1000 == 500:  # at most once per second, just after a step: the young generation
                collector.maybe_collect()
            if k % 1000 == 0:  # 1 Hz
                recent = np.array(jitter[-1000:]) * 1e6
                self._diagnose(DiagnosticStatus.OK, "running", {"t_s": round(self.plant.t, 3), "jitter_p99_us": round(float(np.percentile(recent, 99)), 1),
                                                                "deadline_misses": int(misses), "held_commands": held, "rejected": self.rejected})
        collector.restore()
        us = np.array(jitter) * 1e6
        lat = np.array(self.rt_latency) * 1e3 if self.rt_latency else np.zeros(1)
        summary = {"ticks": k, "wall_s": round(time.perf_counter() - start, 3), "jitter_p50_us": round(float(np.percentile(us, 50)), 1),
                   "jitter_p99_us": round(float(np.percentile(us, 99)), 1), "jitter_max_us": round(float(us.max()), 1),
                   "deadline_misses": int(misses), "overruns": overruns, "held_commands": held, "latency_p50_ms": round(float(np.percentile(lat, 50)), 3),
                   "latency_p99_ms": round(float(np.percentile(lat, 99)), 3), "latency_max_ms": round(float(lat.max()), 3),
                   "rejected": self.rejected, "executor": executor_kind(), "gc": "quiet" if collector.enabled else "auto",
                   **realtime.status()}
        self.get_logger().info("realtime summary: " + json.dumps(summary))
        self._finish(DiagnosticStatus.OK if code == 0 else DiagnosticStatus.ERROR, "done" if code == 0 else "disabled", summary)
        return code

    def _reject(self, why: str) -> None:
        self.rejected += 1
        self.rejections.append(why)
        self.get_logger().warning(why)
        self._diagnose(DiagnosticStatus.WARN, why)

    def _diagnose(self, level, message: str, values: dict | None = None) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = to_time(self.plant.t)
        status = DiagnosticStatus(level=level, name="arm_sim_node", message=message, hardware_id="rrc_k1607")
        status.values = [KeyValue(key=k, value=str(v)) for k, v in (values or {}).items()]
        arr.status = [status]
        self.pub_diag.publish(arr)
        self.sent["/diagnostics"] += 1

    def _publish_state(self) -> None:
        """/clock and /joint_states, written into the preallocated messages (the same values and
        stamps as messages.joint_state and to_time would build)."""
        m = self.plant.measurement()
        ns = int(round(m.t_s * NS))
        sec, nanosec = ns // NS, ns % NS
        clock, state = self._clock_msg.clock, self._state_msg.header.stamp
        clock.sec, clock.nanosec, state.sec, state.nanosec = sec, nanosec, sec, nanosec
        q, qd, ts = self._state_views
        q[:], qd[:], ts[:] = m.q, m.qd, m.ts
        self.pub_clock.publish(self._clock_msg)
        self.pub_state.publish(self._state_msg)
        self.sent["/clock"] += 1
        self.sent["/joint_states"] += 1
        self.robot_state.tick(ns, m.q)

    def _publish_pose(self) -> None:
        pose = self.plant.tool_pose()
        msg = PoseStamped()
        msg.header.stamp = to_time(self.plant.t)
        msg.header.frame_id = "base_link"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in pose.translation)
        qx, qy, qz, qw = _quaternion(pose.rotation)
        msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z, msg.pose.orientation.w = qx, qy, qz, qw
        self.pub_pose.publish(msg)
        self.sent["/tool_pose"] += 1

    def _wait(self, predicate, what: str, timeout_s: float | None = None, republish=None, gone=None) -> bool:
        """Spin until predicate(), or `gone()` names why it will never hold, or the hang guard
        (timeout_s, default hang_guard_s) ends it; `republish` re-sends the due state every 0.25 s
        (a late subscriber then still gets it; the controller ignores stamps it has answered)."""
        timeout_s = self.hang_guard_s if timeout_s is None else timeout_s
        start = time.monotonic()
        last = start
        while not predicate():
            now = time.monotonic()
            why = gone(now - start) if gone is not None else None
            if why:
                self._fault_message = f"lockstep: {what} will not come: {why}"
                return False
            if now - start > timeout_s:
                self._fault_message = f"lockstep: waited {timeout_s:g} s for {what} (hang guard)"
                return False
            if republish is not None and now - last > 0.25:
                republish()
                last = now
            self.spinner.spin_once(timeout_sec=0.01)
        return True

    def run_lockstep(self) -> int:
        ready = self._ready_to_start
        if not self._wait(ready, "/run_info with q_start" + (" and a /tool_pose subscriber" if self.require_pose_subscriber else ""), self.startup_s):
            self.get_logger().error(self._fault_message + "; arm not started")
            self._diagnose(DiagnosticStatus.ERROR, self._fault_message + "; arm not started")
            return 1
        cmd = self.plant.reset(self.q_start)
        every = int(round(self.command_period_s / self.tick_s))
        hc_every = int(round(self.hc_s / self.tick_s))
        n_ticks = int(round(self.duration_s / self.tick_s)) if self.duration_s > 0 else None
        k = 0
        while rclpy.ok() and (n_ticks is None or k < n_ticks):
            if k % hc_every == 0 and self._swap_due():
                if self._swap_lockstep() is not None:
                    every = int(round(self.command_period_s / self.tick_s))
            self._publish_state()
            if k % hc_every == 0:
                self._publish_pose()
            if k % every == 0:
                due = self.due_ns = to_ns(to_time(self.plant.t))
                if k % hc_every == 0 and not self._check_target(due):
                    return 1
                if not self._wait(lambda: due in self.pending, f"the {self.field} command stamped t={self.plant.t:.3f} s",
                                  republish=self._publish_state, gone=self._controller_gone):
                    fault = self.plant.disable(self._fault_message)
                    self.get_logger().error(fault.message)
                    self._finish(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
                    return 1
                cmd = self.pending.pop(due)
                self.due_ns, self.last_used_ns = None, due
                self.pending.clear()
                if self.recorder_lag_s > 0 and not self._wait_for_recorder(due):
                    return 1
            fault = self.plant.step(cmd)
            if fault is not None:
                self.get_logger().error(fault.message)
                self._publish_state()
                self._finish(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
                return 1
            k += 1
            if k % 1000 == 0:  # 1 Hz on the plant's clock
                self._diagnose(DiagnosticStatus.OK, "running", {"t_s": round(self.plant.t, 3), "rejected": self.rejected})
        self._publish_state()
        self._finish(DiagnosticStatus.OK, "done", {"ticks": k, "rejected": self.rejected})
        return 0

    def _controller_gone(self, waited_s: float) -> str | None:
        """Lockstep: why the due command will never come (None: a live controller may still send
        it). A slow controller is no fault; none alive on the command topic is, once one was (or
        none has appeared within startup_timeout_s: a controller still loading its model is
        waited for that long)."""
        topic = COMMAND_TOPIC[self.plant.command_kind]
        if self.alive[topic] > 0:
            self.seen_alive.add(topic)
            return None
        if topic in self.seen_alive:
            return f"no live publisher on {topic} (its controller is gone: liveliness lost)"
        if waited_s > self.startup_s:
            return f"no controller published {topic} within {self.startup_s:g} s (startup_timeout_s)"
        return None

    def _ready_to_start(self) -> bool:
        """/run_info is in, the metrics node listens (if required), and a recorder (if any) is
        matched on every topic the plant publishes, so not even the first tick goes unrecorded."""
        if self.q_start is None or (self.require_pose_subscriber and graph_subscribers(self, "/tool_pose") == 0):
            return False
        if self.recorder_lag_s > 0:
            for pub in (self.pub_clock, self.pub_state, self.pub_pose, self.pub_diag, *self.robot_state.publishers):
                infos = self.get_subscriptions_info_by_topic(pub.topic_name)
                if "recorder" not in {i.node_name for i in infos} or pub.get_subscription_count() < len(infos):
                    return False
        return True

    def _wait_for_recorder(self, due_ns: int) -> bool:
        """Lockstep with a recorder: hold until it has written up to recorder_lag_s ago, so the
        publishers' history (deepened by bring-up) can never overflow for it."""
        # at t = 0 the recorder must have the first state itself: it may have been matched late
        need = max(due_ns - int(self.recorder_lag_s * 1e9), 0)
        def gone(waited_s):
            if self.alive["/recorder/written"] > 0:
                self.seen_alive.add("/recorder/written")
            elif "/recorder/written" in self.seen_alive or waited_s > self.startup_s:
                return f"the recorder is gone (no live publisher on /recorder/written; it has written up to {self.recorder_ns / 1e9:.3f} s)"
            return None

        if self._wait(lambda: self.recorder_ns >= need, f"the recorder's progress to {need / 1e9:.3f} s",
                      republish=self._publish_state if due_ns == 0 else None, gone=gone):
            return True
        fault = self.plant.disable(self._fault_message)
        self.get_logger().error(fault.message)
        self._finish(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
        return False

    def _finish(self, level, message: str, values: dict) -> None:
        """The last diagnostic, with what was sent on each topic (a recorder's count must match)."""
        self.sent["/diagnostics"] += 1  # this message itself
        self._diagnose(level, message, dict(values, **{"sent" + t.replace("/", "_"): n for t, n in self.sent.items()}))
        self.sent["/diagnostics"] -= 1
        self.get_logger().info("sent: " + json.dumps(self.sent))


def _quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    import pinocchio as pin

    q = pin.Quaternion(r)
    return float(q.x), float(q.y), float(q.z), float(q.w)


def _simulate(node: ArmSimNode) -> int:
    code = node.run_lockstep() if node.mode == "lockstep" else node.run_realtime()
    node.finish_requests()
    if node.switch is not None:
        node.switch.destroy()
    # the last ticks must reach every reliable reader (a recorder) before the process goes
    from rclpy.duration import Duration

    # recorded: as long as the recorder needs (a hang guard; it is behind under load); else briefly
    wait_s = node.hang_guard_s if node.recorder_lag_s > 0 else 5.0
    for pub in (node.pub_clock, node.pub_state, node.pub_pose, node.pub_diag, *node.robot_state.publishers):
        if not pub.wait_for_all_acked(Duration(seconds=wait_s)) and node.recorder_lag_s > 0:
            node.get_logger().error(f"messages lost: {pub.topic_name} not acknowledged by every reader within {wait_s:g} s "
                                    "(hang guard); the recorder may miss the last ticks")
    node.destroy_node()
    return code


def main(argv=None) -> int:
    return run_node(ArmSimNode, _simulate, argv)

if __name__ == "__main__":
    sys.exit(main())
