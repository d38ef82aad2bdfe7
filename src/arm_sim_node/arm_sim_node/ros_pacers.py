"""The plant node's two pacers: they step the plant through the tick schedule
(rrc_control.schedule, the one the headless runner steps) on the node's narrow surface
(`PlantPort`: publish, wait, spin, stop).

Lockstep: at every tick where a command is due the plant waits for the command stamped with
that tick's measurement (and, at a control instant, for that instant's desired angles, which it
checks), then steps; a slow controller is waited for, a dead one disables the arm. Real time:
paced by the wall clock, the newest valid command held (ZOH), a watchdog, a jitter and latency
summary at the end.
"""

from __future__ import annotations

import json
import time
from array import array
from typing import Protocol

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus

from rrc_ros import realtime
from rrc_ros.messages import sim_ns
from rrc_ros.ros_main import QuietCollector, executor_kind
from rrc_ros.summary import DISABLED, DONE, RUNNING

from .safety import Fault

__all__ = ["run_lockstep", "run_realtime", "OVERRUN_S"]

OVERRUN_S = 0.05  # real time: lateness (s) beyond which the plant re-anchors its wall clock
# Real time: the last SPIN_S (s) before a tick are polled, not slept: a core that went idle
# wakes late. Measured 2026-12-16 (ECT, near idle, SCHED_FIFO): once the 40 Hz nodes no longer
# woke at 1 kHz the cores idled between ticks and the tick jitter's p99 went from 83-136 us to
# 330-413 us sleeping to the tick. Costs at most SPIN_S of CPU a tick.
SPIN_S = 0.0002
OK_EVERY = 16  # lockstep: ticks between two looks at rclpy.ok()


class PlantPort(Protocol):
    """What a pacer uses of the plant node (ArmSimNode)."""

    plant: object  # arm_sim_node.plant.FlexibleArmPlant
    gate: object  # command_gate.CommandGate
    schedule: object  # rrc_control.schedule.TickSchedule (a swap may replace it)
    manager: object  # ros_controller_manager.ControllerManager or None
    duration_s: float
    startup_s: float

    def publish_state(self) -> None: ...
    def publish_pose(self) -> None: ...
    def wait(
        self, predicate, what: str, timeout_s: float | None = None, republish=None, gone=None
    ) -> bool: ...
    def stop(self, fault: Fault, final: bool = True) -> int: ...
    def report(self, level: int, message: str, values: dict | None = None) -> None: ...
    def diagnose(self, level: int, message: str, values: dict | None = None) -> None: ...
    def finish(self, level: int, message: str, values: dict) -> None: ...


def _ticks(node) -> int | None:
    return node.schedule.ticks(node.duration_s) if node.duration_s > 0 else None


def _now_ns(node) -> int:
    return sim_ns(node.plant.t)


def _started(node) -> None:
    """t = 0: the wall clock (Unix s) and the process's CPU (s) when the arm starts; bring-up
    tells the graph's own speed (from t = 0 to the end) from its start-up with them. The active
    scheme's nodes in the graph now are the ones a wait later looks for."""
    node.summary.update(started_unix_s=time.time(), started_cpu_s=time.process_time())
    node.active_nodes_gone()


def _ready(node) -> bool:
    """Wait (startup_timeout_s) for what t = 0 needs (ArmSimNode.ready_to_start); on a timeout
    the arm is not started and the error names what was missing."""
    what = "/run_info with q_start" + (
        " and a /tool_pose subscriber" if node.require_pose_subscriber else ""
    )
    if node.recorder_lag_s > 0:
        what += " and the recorder matched on every publisher of the topics it records"
    if node.wait(node.ready_to_start, what, node.startup_s):
        return True
    lacking = node.recorder_unmatched() if node.recorder_lag_s > 0 else []
    node.report(
        DiagnosticStatus.ERROR,
        node.wait_failure
        + (f" (the recorder lacks {', '.join(lacking)})" if lacking else "")
        + "; arm not started",
    )
    return False


def run_lockstep(node) -> int:
    """Lockstep: every due command waited for; returns the exit code (0: the run completed)."""
    if not _ready(node):
        return 1
    cmd = node.plant.reset(node.q_start)
    _started(node)
    n_ticks, k = _ticks(node), 0
    # the context is asked every OK_EVERY ticks (a shutdown ends the run at most that many ticks
    # later; each wait for a command sees it at once): asked every tick it was 5% of the plant
    while (k % OK_EVERY or rclpy.ok()) and (n_ticks is None or k < n_ticks):
        sched = node.schedule
        if sched.control_instant(k) and node.manager is not None and node.manager.due():
            # may change node.schedule (a command every tick, or every hc)
            node.manager.swap_lockstep()
            sched = node.schedule
        node.publish_state()
        if sched.control_instant(k):
            node.publish_pose()
        if sched.command_due(k):
            due = node.gate.due_ns = _now_ns(node)
            if sched.control_instant(k) and not node.check_target(due):
                return 1
            if not node.wait(
                lambda: due in node.gate.pending,
                f"the {node.command.field} command stamped t={node.plant.t:.3f} s",
                republish=node.publish_state,
                gone=node.controller_gone,
            ):
                return node.stop(node.plant.disable(node.wait_failure))
            cmd = node.gate.take(due)
            if node.recorder_lag_s > 0 and not node.wait_for_recorder(due):
                return 1
        fault = node.plant.step(cmd)
        if fault is not None:
            node.publish_state()
            return node.stop(fault)
        k += 1
        if k % 1000 == 0:  # 1 Hz on the plant's clock
            node.active_nodes_gone()  # the active nodes seen in the graph so far (~0.1 ms)
            node.diagnose(
                DiagnosticStatus.OK,
                RUNNING,
                {"t_s": round(node.plant.t, 3), "rejected": node.gate.rejected},
            )
    node.publish_state()
    node.finish(DiagnosticStatus.OK, DONE, {"ticks": k, "rejected": node.gate.rejected})
    return 0


class _Latency:
    """Real time: when each state went out (wall s) and how long its command took to come."""

    def __init__(self):
        self.sent: dict[int, float] = {}
        self.latency = array("d")  # s; 8 bytes a tick, not a float object's 32 (a long run)
        self.last_command_wall = time.perf_counter()

    def command_taken(self, stamp: int) -> None:
        self.last_command_wall = time.perf_counter()
        sent = self.sent.pop(stamp, None)
        if sent is not None:
            self.latency.append(self.last_command_wall - sent)


def run_realtime(node) -> int:
    """Paced by the wall clock at 1/tick_s; a missing command is held (ZOH) and counted; no
    command for watchdog_timeout_s disables the arm. Reports jitter, misses and latency."""
    if not _ready(node):
        return 1
    gate, tick_s = node.gate, node.schedule.tick_s
    gate.held = node.plant.reset(node.q_start)
    _started(node)
    lat = node.latency = _Latency()
    n_ticks = _ticks(node)
    # lateness of each tick (s), 8 bytes each: a 10-minute soak's list of floats grew the plant
    # by 24 MB
    jitter, held, misses, overruns = array("d"), 0, 0, 0
    # the arm is enabled once a controller answers its first state (as the real one was):
    # t = 0 goes out, again every 0.25 s, until a command for it arrives (a controller may
    # still be loading its model) or startup_timeout_s ends it
    lat.sent[0] = time.perf_counter()
    node.publish_state()
    node.publish_pose()
    if not node.wait(
        lambda: gate.last_used_ns >= 0,
        "the first command",
        node.startup_s,
        republish=node.publish_state,
    ):
        return node.stop(
            node.plant.disable(
                f"no controller answered the first state within {node.startup_s:g} s; arm not "
                f"enabled"
            )
        )
    collector = QuietCollector()  # start-up is over: no automatic collection inside the loop
    start = time.perf_counter()
    lat.last_command_wall = start
    k, code, answered_at = 0, 0, 0
    manager = node.manager
    while rclpy.ok() and (n_ticks is None or k < n_ticks):
        sched = node.schedule
        ideal = start + k * tick_s
        while True:  # wait for the tick, taking commands meanwhile
            remaining = ideal - time.perf_counter()
            if remaining <= 0:
                break
            sleep_s = min(remaining - SPIN_S, node.wait_slice_s)
            node.spinner.spin_once(timeout_sec=sleep_s if sleep_s > 0 else 0.0)
        late = time.perf_counter() - ideal
        jitter.append(late)
        misses += late > tick_s
        if late > OVERRUN_S:
            # more than 50 ms behind (a stall of the host): re-anchor the clock instead of
            # running late for the rest of the run; counted, like a real-time factor dip
            start += late
            overruns += 1
        node.spinner.spin_once(timeout_sec=0.0)
        if manager is not None and manager.in_progress:
            # swap in progress (real time keeps going): the DAC holds the last command for
            # one period, then the command that holds the arm where it is
            if (
                sched.command_due(k)
                and node.plant.t - manager.started_t_s >= sched.command_period_s - 1e-9
            ):
                gate.held = node.plant.holding_command()
            if sched.control_instant(k):
                new_cmd = manager.try_finish()
                if new_cmd is not None:
                    gate.held = new_cmd
                    sched = node.schedule
        if (
            sched.control_instant(k)
            and manager is not None
            and not manager.in_progress
            and manager.due()
        ):
            manager.start_due()
        if sched.command_due(k):
            if k > 0 and answered_at < gate.last_used_ns:
                answered_at = gate.last_used_ns
            elif k > 0:
                held += 1  # no new command for the last instant: the DAC holds the old one
            lat.sent[_now_ns(node)] = time.perf_counter()
        if k > 0:  # t = 0 is out already
            node.publish_state()
            if sched.control_instant(k):
                node.publish_pose()
        if (
            sched.command_ticks == 1
            and node.loop_answer_wait_s > 0
            and not (manager is not None and manager.in_progress)
        ):
            # the 1 kHz loop answers this state within the tick (a sampled loop whose compute
            # time is under its period), else the DAC holds its last command
            due, until = _now_ns(node), ideal + node.loop_answer_wait_s
            while gate.last_used_ns < due:
                remaining = until - time.perf_counter()
                if remaining <= 0:
                    break
                node.spinner.spin_once(timeout_sec=min(remaining, node.wait_slice_s))
        if time.perf_counter() - lat.last_command_wall > gate.watchdog_s:
            code = node.stop(
                node.plant.disable(f"watchdog: no valid command for {gate.watchdog_s:g} s"),
                final=False,
            )
            break
        fault = node.target_fault or node.plant.step(gate.held)
        if fault is not None:
            code = node.stop(fault, final=False)
            break
        k += 1
        if k % 1000 == 500:  # at most once per second, just after a step: the young generation
            collector.maybe_collect()
        if k % 1000 == 0:  # 1 Hz
            recent = np.array(jitter[-1000:]) * 1e6
            node.diagnose(
                DiagnosticStatus.OK,
                RUNNING,
                {
                    "t_s": round(node.plant.t, 3),
                    "jitter_p99_us": round(float(np.percentile(recent, 99)), 1),
                    "deadline_misses": int(misses),
                    "held_commands": held,
                    "rejected": gate.rejected,
                },
            )
    collector.restore()
    us = np.array(jitter) * 1e6 if jitter else np.zeros(1)
    ms = np.array(lat.latency) * 1e3 if lat.latency else np.zeros(1)
    summary = {
        "ticks": k,
        "wall_s": round(time.perf_counter() - start, 3),
        "jitter_p50_us": round(float(np.percentile(us, 50)), 1),
        "jitter_p99_us": round(float(np.percentile(us, 99)), 1),
        "jitter_max_us": round(float(us.max()), 1),
        "deadline_misses": int(misses),
        "overruns": overruns,
        "held_commands": held,
        "latency_p50_ms": round(float(np.percentile(ms, 50)), 3),
        "latency_p99_ms": round(float(np.percentile(ms, 99)), 3),
        "latency_max_ms": round(float(ms.max()), 3),
        "rejected": gate.rejected,
        "executor": executor_kind(),
        "gc": "quiet" if collector.enabled else "auto",
        **realtime.status(),
    }
    node.summary["realtime"] = summary
    node.get_logger().info(
        "realtime summary: " + json.dumps(summary)
    )  # for a person reading the log
    node.finish(
        DiagnosticStatus.OK if code == 0 else DiagnosticStatus.ERROR,
        DONE if code == 0 else DISABLED,
        summary,
    )
    return code
