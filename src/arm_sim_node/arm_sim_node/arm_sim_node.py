"""ROS 2 node: the simulated arm with its analog loops (a thin wrapper over ``plant``).

Publishes /clock and /joint_states every tick, /tool_pose at the command period, /diagnostics;
takes /torque_command (effort = Tc or Td) or /velocity_command (velocity = w_c).
Real time (mode realtime): paced by the wall clock, the newest valid command held (ZOH), a
watchdog, and a jitter/latency summary on /diagnostics at the end.
Lockstep (default): at every tick where a command is due (every command_period_s) the plant
waits, at most watchdog_timeout_s, for the command stamped with that tick's measurement, then
steps; between them the DAC holds the last command. The arm's start posture comes from the
latched /run_info (YAML, key q_start).
"""
from __future__ import annotations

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
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from dataclasses import replace

from rrc_description.drive_params import DriveSet, load_drives
from rrc_description.ros_qos import STATE_QOS, CLOCK_QOS, LATCHED_QOS
from rrc_description.ros_main import run_node
from rrc_description.messages import MessageError, joint_state, joint_vector, to_ns, to_time
from rrc_description.payload import load_payload

from .plant import FlexibleArmPlant, PlantConfig

PLANT_MODE = {("torque", "rrc"): "torque", ("torque", "cmf"): "cmf", ("velocity", "rrc"): "velocity"}


class ArmSimNode(Node):
    def __init__(self):
        super().__init__("arm_sim_node")
        def p(name, default, description):
            return self.declare_parameter(name, default, ParameterDescriptor(description=description, read_only=True))

        self.mode = p("mode", "lockstep", "lockstep (wait for every due command) or realtime (wall-clock paced)").value
        self.command_kind = p("command", "torque", "torque: /torque_command into the torque loops; velocity: /velocity_command into the velocity loops").value
        self.torque_loop = p("torque_loop", "rrc", "rrc (the RRC lead loop) or cmf (plus the analog model-following loop)").value
        self.tick_s = p("tick_s", 0.001, "plant tick, s (1 kHz)").value
        self.command_period_s = p("command_period_s", 0.025, "period at which commands are due, s (1/hc, or 0.001 with the 1 kHz loop)").value
        self.watchdog_s = p("watchdog_timeout_s", 2.0, "lockstep: longest wait for a due command; realtime: oldest command kept, s").value
        self.startup_s = p("startup_timeout_s", 30.0, "longest wait for /run_info at start, s").value
        self.duration_s = p("duration_s", 0.0, "simulated time to run, s (0: until stopped)").value
        payload = p("payload", "none", "none or beam (the thesis's 12.2 kg beam at tool0)").value
        self.require_pose_subscriber = p("require_pose_subscriber", False, "start only once /tool_pose has a subscriber (a metrics node)").value
        key = (self.command_kind, self.torque_loop)
        if key not in PLANT_MODE:
            raise ValueError(f"arm_sim_node: unsupported command={self.command_kind} with torque_loop={self.torque_loop}")
        if self.mode not in ("lockstep", "realtime"):
            raise ValueError(f"arm_sim_node: mode must be lockstep or realtime, got {self.mode!r}")
        drives = load_drives(p("limits_file", "", "drive and limit parameter file (default: the packaged drives.yaml)").value or load_drives.__defaults__[0])
        # the Chapter 5 hardware-like arm: the controllers keep the nominal model, the plant differs
        kc_scale = list(p("kc_scale", [1.0] * 7, "per-joint factor on each torque loop's Kc (hardware case)").value)
        friction = p("friction_scale", 0.0, "0: no Coulomb friction (Ch. 4); 1: the drive file's (Ch. 5)").value
        resolver = p("resolver_lsb_rad", 0.0, "resolver quantum, rad (0: ideal)").value
        dac = list(p("dac_lsb", [0.0] * 7, "DAC quantum per joint in the command's unit (0: ideal)").value)
        if len(kc_scale) != 7 or len(dac) != 7 or min(kc_scale) <= 0:
            raise ValueError("arm_sim_node: kc_scale needs 7 positive factors and dac_lsb 7 values")
        drives = DriveSet(tuple(replace(j, Kc=j.Kc * f) for j, f in zip(drives.joints, kc_scale)))
        beam = load_payload() if payload == "beam" else None
        config = PlantConfig(mode=PLANT_MODE[key], dt_s=self.tick_s, friction_scale=friction, resolver_lsb_rad=resolver,
                             dac_lsb=tuple(dac))
        self.plant = FlexibleArmPlant(drives, config, beam)
        self.field = "effort" if self.command_kind == "torque" else "velocity"
        self.pub_clock = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.pub_state = self.create_publisher(JointState, "/joint_states", STATE_QOS)
        self.pub_pose = self.create_publisher(PoseStamped, "/tool_pose", STATE_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", STATE_QOS)
        topic = "/torque_command" if self.command_kind == "torque" else "/velocity_command"
        self.create_subscription(JointState, topic, self._on_command, STATE_QOS)
        self.create_subscription(String, "/run_info", self._on_run_info, LATCHED_QOS)
        self.q_start = None
        self.pending: dict[int, np.ndarray] = {}
        self.due_ns: int | None = None      # stamp of the command the plant is waiting for
        self.last_used_ns = -1
        self.rejected = 0
        self.rejections: list[str] = []

    def _on_run_info(self, msg: String) -> None:
        info = yaml.safe_load(msg.data) or {}
        if self.q_start is None and "q_start" in info:
            self.q_start = np.array(info["q_start"], dtype=float)

    def _on_command(self, msg: JointState) -> None:
        """Validate at the boundary: names, length, finiteness, and the stamp (only the command
        due now is taken; one stamped before it or after the plant's present is refused)."""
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
        if stamp > now:
            self._reject(f"command refused: stamp {stamp / 1e9:.6f} s is in the future (plant at {now / 1e9:.6f} s)")
        elif stamp <= self.last_used_ns:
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
        ready = lambda: self.q_start is not None and (not self.require_pose_subscriber or self.pub_pose.get_subscription_count() > 0)  # noqa: E731
        if not self._wait(ready, "/run_info with q_start", self.startup_s):
            self.get_logger().error(self._fault_message + "; arm not started")
            return 1
        self.rt_command = self.plant.reset(self.q_start)
        self.rt_sent_wall, self.rt_latency = {}, []
        every = int(round(self.command_period_s / self.tick_s))
        n_ticks = int(round(self.duration_s / self.tick_s)) if self.duration_s > 0 else None
        jitter, held, misses = [], 0, 0
        start = time.perf_counter()
        self.rt_last_command_wall = start
        k, code, answered_at = 0, 0, -1
        while rclpy.ok() and (n_ticks is None or k < n_ticks):
            ideal = start + k * self.tick_s
            while True:  # wait for the tick, taking commands meanwhile
                remaining = ideal - time.perf_counter()
                if remaining <= 0:
                    break
                rclpy.spin_once(self, timeout_sec=min(remaining, 0.0005))
            late = time.perf_counter() - ideal
            jitter.append(late)
            misses += late > self.tick_s
            rclpy.spin_once(self, timeout_sec=0.0)
            if k % every == 0:
                if k > 0 and answered_at < self.last_used_ns:
                    answered_at = self.last_used_ns
                elif k > 0:
                    held += 1  # no new command for the last instant: the DAC holds the old one
                self.rt_sent_wall[to_ns(to_time(self.plant.t))] = time.perf_counter()
                self._publish_state()
                self._publish_pose()
            else:
                self._publish_state()
            if time.perf_counter() - self.rt_last_command_wall > self.watchdog_s:
                fault = self.plant.disable(f"watchdog: no valid command for {self.watchdog_s:g} s")
                self.get_logger().error(fault.message)
                self._diagnose(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
                code = 1
                break
            fault = self.plant.step(self.rt_command)
            if fault is not None:
                self.get_logger().error(fault.message)
                self._diagnose(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
                code = 1
                break
            k += 1
            if k % 1000 == 0:  # 1 Hz
                recent = np.array(jitter[-1000:]) * 1e6
                self._diagnose(DiagnosticStatus.OK, "running", {"t_s": round(self.plant.t, 3), "jitter_p99_us": round(float(np.percentile(recent, 99)), 1),
                                                                "deadline_misses": int(misses), "held_commands": held, "rejected": self.rejected})
        us = np.array(jitter) * 1e6
        lat = np.array(self.rt_latency) * 1e3 if self.rt_latency else np.zeros(1)
        summary = {"ticks": k, "wall_s": round(time.perf_counter() - start, 3), "jitter_p50_us": round(float(np.percentile(us, 50)), 1),
                   "jitter_p99_us": round(float(np.percentile(us, 99)), 1), "jitter_max_us": round(float(us.max()), 1),
                   "deadline_misses": int(misses), "held_commands": held, "latency_p50_ms": round(float(np.percentile(lat, 50)), 3),
                   "latency_p99_ms": round(float(np.percentile(lat, 99)), 3), "latency_max_ms": round(float(lat.max()), 3),
                   "rejected": self.rejected}
        self.get_logger().info("realtime summary: " + json.dumps(summary))
        self._diagnose(DiagnosticStatus.OK if code == 0 else DiagnosticStatus.ERROR, "done" if code == 0 else "disabled", summary)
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

    def _publish_state(self) -> None:
        m = self.plant.measurement()
        self.pub_clock.publish(Clock(clock=to_time(m.t_s)))
        self.pub_state.publish(joint_state(m.t_s, m.q, m.qd, m.ts))

    def _publish_pose(self) -> None:
        pose = self.plant.tool_pose()
        msg = PoseStamped()
        msg.header.stamp = to_time(self.plant.t)
        msg.header.frame_id = "base_link"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in pose.translation)
        qx, qy, qz, qw = _quaternion(pose.rotation)
        msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z, msg.pose.orientation.w = qx, qy, qz, qw
        self.pub_pose.publish(msg)

    def _wait(self, predicate, what: str, timeout_s: float | None = None, republish=None) -> bool:
        """Spin until predicate() or timeout; `republish` re-sends the due state every 0.25 s
        (a late subscriber then still gets it; the controller ignores stamps it has answered)."""
        timeout_s = self.watchdog_s if timeout_s is None else timeout_s
        start = time.monotonic()
        last = start
        while not predicate():
            now = time.monotonic()
            if now - start > timeout_s:
                self._fault_message = f"lockstep: waited {timeout_s:g} s for {what}"
                return False
            if republish is not None and now - last > 0.25:
                republish()
                last = now
            rclpy.spin_once(self, timeout_sec=0.01)
        return True

    def run_lockstep(self) -> int:
        ready = lambda: self.q_start is not None and (not self.require_pose_subscriber or self.pub_pose.get_subscription_count() > 0)  # noqa: E731
        if not self._wait(ready, "/run_info with q_start" + (" and a /tool_pose subscriber" if self.require_pose_subscriber else ""), self.startup_s):
            self.get_logger().error(self._fault_message + "; arm not started")
            self._diagnose(DiagnosticStatus.ERROR, self._fault_message + "; arm not started")
            return 1
        cmd = self.plant.reset(self.q_start)
        every = int(round(self.command_period_s / self.tick_s))
        n_ticks = int(round(self.duration_s / self.tick_s)) if self.duration_s > 0 else None
        k = 0
        while rclpy.ok() and (n_ticks is None or k < n_ticks):
            self._publish_state()
            if k % every == 0:
                self._publish_pose()
                due = self.due_ns = to_ns(to_time(self.plant.t))
                if not self._wait(lambda: due in self.pending, f"the {self.field} command stamped t={self.plant.t:.3f} s",
                                  republish=self._publish_state):
                    fault = self.plant.disable(self._fault_message)
                    self.get_logger().error(fault.message)
                    self._diagnose(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
                    return 1
                cmd = self.pending.pop(due)
                self.due_ns, self.last_used_ns = None, due
                self.pending.clear()
            fault = self.plant.step(cmd)
            if fault is not None:
                self.get_logger().error(fault.message)
                self._diagnose(DiagnosticStatus.ERROR, fault.message, fault.to_dict())
                self._publish_state()
                return 1
            k += 1
            if k % 1000 == 0:  # 1 Hz on the plant's clock
                self._diagnose(DiagnosticStatus.OK, "running", {"t_s": round(self.plant.t, 3), "rejected": self.rejected})
        self._publish_state()
        self._diagnose(DiagnosticStatus.OK, "done", {"ticks": k, "rejected": self.rejected})
        return 0


def _quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    import pinocchio as pin

    q = pin.Quaternion(r)
    return float(q.x), float(q.y), float(q.z), float(q.w)


def _simulate(node: ArmSimNode) -> int:
    code = node.run_lockstep() if node.mode == "lockstep" else node.run_realtime()
    node.destroy_node()
    return code


def main(argv=None) -> int:
    return run_node(ArmSimNode, _simulate, argv)

if __name__ == "__main__":
    sys.exit(main())
