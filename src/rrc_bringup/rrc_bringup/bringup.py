"""`rrcsim bringup`: the node graph as separate processes, one per node (the role of a launch
file), torn down on success, on the failure of any node, and on Ctrl-C or SIGTERM.

Each node is started the way `ros2 run <pkg> <exe>` would start it (same module, same
--ros-args). The run's record has the same shape as `rrcsim run --json`.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rrc_description.drive_params import load_drives
from trajectory_node.iso_path import PathSpec
from trajectory_node.joint_path import plan

from .cases import build_case
from .schemes import SCHEMES

GRAPH_CASES = ("baseline", "rate100", "payload", "payload_under", "payload_over", "no_acc", "no_acc_vel")


def _estimate_name(payload) -> str:
    if payload is None:
        return "none"
    return "beam" if " x" not in payload.name else "beam_x" + payload.name.split(" x")[-1]


def graph_nodes(controller: str, case: str, repetitions: int, metrics_json: str) -> tuple[list[tuple[str, list[str]]], float]:
    """[(module, ros params)] for every node but the plant, the plant's, and the run's duration (s)."""
    if case not in GRAPH_CASES:
        raise ValueError(f"case {case!r} is not available in the node graph yet (the plant node has no hardware-arm parameters); "
                         f"use one of {', '.join(GRAPH_CASES)} or the headless `rrcsim run`")
    scheme = SCHEMES[controller]
    spec_case = build_case(case, controller, load_drives())
    g = spec_case.gains
    path = plan(PathSpec(hc_s=g.hc_s, repetitions=repetitions), load_drives())
    estimate = _estimate_name(spec_case.setup.payload_estimate)
    law_params = [f"law:={scheme.law}", f"kp:={g.kp}", f"kd:={g.kd}", f"hc_s:={g.hc_s}", "autostart:=true",
                  f"use_acceleration:={str(g.use_acceleration).lower()}", f"use_velocity:={str(g.use_velocity).lower()}",
                  f"payload_estimate:={estimate}", f"torque_loop:={'dmf' if scheme.discrete_loop else 'cmf' if scheme.analog_loop else 'rrc'}"]
    nodes = [("trajectory_node.trajectory_node", [f"hc_s:={g.hc_s}", f"repetitions:={repetitions}", f"controller:={controller}",
                                                   "require_pose_subscriber:=true"]),
             ("metrics_node.metrics_node", [f"json_path:={metrics_json}"]),
             ("ct_controller_node.ct_controller_node", law_params)]
    if scheme.discrete_loop:
        nodes.append(("torque_loop_node.torque_loop_node", [f"hc_s:={g.hc_s}", f"payload_estimate:={estimate}"]))
    command = "velocity" if scheme.plant_mode == "velocity" else "torque"
    plant = [f"command:={command}", f"torque_loop:={'cmf' if scheme.analog_loop else 'rrc'}",
             f"command_period_s:={0.001 if scheme.discrete_loop else g.hc_s}", f"duration_s:={path.duration_s}",
             f"payload:={'beam' if spec_case.setup.payload else 'none'}", "require_pose_subscriber:=true"]
    return nodes + [("arm_sim_node.arm_sim_node", plant)], path.duration_s


class Graph:
    """The running processes; `teardown()` ends them all (SIGTERM, then SIGKILL after a grace)."""

    def __init__(self, env: dict):
        self.env = env
        self.procs: list[tuple[str, subprocess.Popen]] = []

    def start(self, module: str, params: list[str], log_dir: Path) -> subprocess.Popen:
        args = [sys.executable, "-m", module, "--ros-args"]
        for p in params:
            args += ["-p", p]
        log = open(log_dir / f"{module.split('.')[0]}.log", "w")
        proc = subprocess.Popen(args, env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append((module, proc))
        return proc

    def teardown(self, grace_s: float = 5.0) -> None:
        for _, p in self.procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        deadline = time.monotonic() + grace_s
        for _, p in self.procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def run_graph(controller: str, case: str = "baseline", repetitions: int = 5, mode: str = "lockstep",
              say=lambda s: None, log_dir: str | None = None, timeout_s: float = 3600.0) -> dict:
    if mode not in ("lockstep", "realtime"):
        raise ValueError(f"mode must be lockstep or realtime, got {mode!r}")
    logs = Path(log_dir or tempfile.mkdtemp(prefix="rrcsim-graph-"))
    logs.mkdir(parents=True, exist_ok=True)
    metrics_json = logs / "metrics.json"
    nodes, duration = graph_nodes(controller, case, repetitions, str(metrics_json))
    nodes[-1][1].append(f"mode:={mode}")
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    graph = Graph(env)
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def on_signal(signum, frame):
        graph.teardown()
        raise KeyboardInterrupt

    for s in previous:
        signal.signal(s, on_signal)
    wall0 = time.perf_counter()
    try:
        for module, params in nodes[:-1]:
            graph.start(module, params, logs)
            say(f"started {module.split('.')[0]}")
        plant = graph.start(*nodes[-1], logs)
        say("started arm_sim_node: running")
        metrics_proc = next(p for m, p in graph.procs if m.startswith("metrics_node"))
        last_report = time.monotonic()
        while plant.poll() is None:
            dead = [m for m, p in graph.procs if p is not plant and p is not metrics_proc and p.poll() is not None]
            if dead:
                raise RuntimeError(f"node {dead[0].split('.')[0]} exited (code {dict(graph.procs)[dead[0]].returncode}); see {logs}")
            if time.perf_counter() - wall0 > timeout_s:
                raise RuntimeError(f"graph run exceeded {timeout_s:g} s")
            if time.monotonic() - last_report > 5.0:
                say(f"  {time.perf_counter() - wall0:6.1f} s wall")
                last_report = time.monotonic()
            time.sleep(0.05)
        wall = time.perf_counter() - wall0
        fault = None
        if plant.returncode != 0:
            text = (logs / "arm_sim_node.log").read_text()
            errors = [ln for ln in text.splitlines() if "[ERROR]" in ln]
            fault = {"message": errors[-1].split("]: ", 1)[-1] if errors else f"arm_sim_node exited {plant.returncode}"}
        metrics = None
        if fault is None:
            try:
                metrics_proc.wait(timeout=30)
                metrics = json.loads(metrics_json.read_text())
            except (subprocess.TimeoutExpired, OSError, json.JSONDecodeError) as exc:
                fault = {"message": f"metrics_node gave no result: {exc}"}
        record = {"controller": controller, "case": case, "mode": mode, "metrics": metrics, "faults": [fault] if fault else [],
                  "sim_time_s": duration, "wall_time_s": wall, "logs": str(logs)}
        if mode == "lockstep":
            record["lockstep_speed"] = duration / wall if fault is None else None
        else:
            lines = [ln for ln in (logs / "arm_sim_node.log").read_text().splitlines() if "realtime summary: " in ln]
            record["realtime"] = json.loads(lines[-1].split("realtime summary: ", 1)[1]) if lines else None
        return record
    finally:
        graph.teardown()
        for s, h in previous.items():
            signal.signal(s, h)
