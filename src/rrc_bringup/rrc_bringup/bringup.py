"""`rrcsim bringup`: the node graph as separate processes, one per node (the role of a launch
file), torn down on success, on the failure of any node, and on Ctrl-C or SIGTERM.

Each node is started the way `ros2 run <pkg> <exe>` would start it (same module, same
--ros-args). The run's record has the same shape as `rrcsim run --json`.
"""

from __future__ import annotations

import functools
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rrc_control.case import CASES, Case, for_scheme
from rrc_control.case import case as named_case
from rrc_control.schemes import LAW_TOPICS, SCHEMES
from rrc_description.drive_params import load_drives
from rrc_ros.summary import read_summary
from trajectory_node.excitation import ExcitationSpec, plan_excitation
from trajectory_node.iso_path import PathSpec
from trajectory_node.joint_path import plan

from .node_cpu import CpuSamples
from .node_zygote import ForkedProcess, Zygote

__all__ = [
    "GRAPH_CASES",
    "FOREIGN",
    "FOREIGN_WAIT_S",
    "ros_value",
    "iso_duration_s",
    "graph_nodes",
    "CONFIG_DIR",
    "FROM_COMMAND_LINE",
    "case_parameters",
    "GRAPH_WIDE",
    "write_config",
    "apply_params_file",
    "ros_args",
    "Graph",
    "METRICS_HANG_GUARD_S",
    "RECORD_HISTORY",
    "RECORDER_LAG_S",
    "recording_params",
    "error_lines",
    "run_graph",
]

GRAPH_CASES = tuple(CASES)
# --controller none: the graph without a built-in controller, for one of the user's (started
# beside it, docs/interface.md); the plant waits this long (s, wall) for its first command
FOREIGN = "none"
FOREIGN_WAIT_S = 120.0


def ros_value(value) -> str:
    """A parameter value as `-p name:=value` takes it (YAML: true/false, lists, quoted strings)."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(ros_value(v) for v in value) + "]"
    if isinstance(value, str):
        return "''" if value == "" else value
    return repr(float(value)) if isinstance(value, float) else str(value)


def _params(values: dict) -> list[str]:
    return [f"{k}:={ros_value(v)}" for k, v in values.items()]


def _as_case(case: Case | str, controller: str) -> Case:
    if isinstance(case, Case):
        return case if case.scheme == controller else for_scheme(case, controller)
    if case not in GRAPH_CASES:
        raise ValueError(f"unknown case {case!r}; choose one of {', '.join(GRAPH_CASES)}")
    return named_case(case, controller)


@functools.lru_cache(maxsize=None)
def iso_duration_s(hc_s: float, repetitions: int, speed_m_s: float = 0.25) -> float:
    """The ISO path's duration (s) at this rate and speed: planned through the IK (which also
    refuses an unreachable path before any node starts) once per rate, repetitions and speed, not
    once per graph (the launch files' 36 graphs planned it 36 times: 86 s of a suite run)."""
    return plan(
        PathSpec(hc_s=hc_s, repetitions=repetitions, speed_m_s=speed_m_s), load_drives()
    ).duration_s


def graph_nodes(
    controller: str,
    case: Case | str,
    repetitions: int,
    metrics_json: str,
    standby: tuple[str, ...] = (),
    swaps: tuple[tuple[float, str], ...] = (),
    excitation: ExcitationSpec | None = None,
    interface: str = "pd",
    user_controllers: tuple[str, ...] = (),
) -> tuple[list[tuple[str, list[str]]], float]:
    """[(module, ros params)] for every node but the plant, the plant's, and the run's duration
    (s).
    `case`: a named case or any Case value; each node gets its part of it (Case.to_parameters).
    With standby controllers (runtime swaps), every controller is named <scheme>_controller
    (rrc_control.schemes), the standby ones configured but inactive, each with its own gains.
    excitation: the identification path instead of the ISO test (issue 14): no metrics node
    (nothing to score), the plant and the path start without waiting for one.
    controller FOREIGN ("none"): no controller node at all; the plant takes the command of the
    scheme `interface` (its topic, rate and analog loops) from a controller of the user's.
    user_controllers: the user's lifecycle nodes the plant's manager may swap to, each
    'NODE:INTERFACE' (arm_sim_node.controller_table; started by the user, not here); a swap names
    one by its node's name."""
    from arm_sim_node.controller_table import ControllerTable

    foreign = controller == FOREIGN
    table = ControllerTable(user_controllers)
    for _, to in swaps:
        table.get(to)  # a scheme or a registered user controller, else refused naming both
    if foreign:
        if interface not in SCHEMES:
            raise ValueError(
                f"unknown interface {interface!r}; choose the scheme whose command your "
                f"controller sends: {', '.join(SCHEMES)}"
            )
        if standby or swaps or user_controllers:
            raise ValueError(
                "--controller none has no built-in controller to swap: no --standby, --swap or "
                "--user-controller"
            )
        controller = interface
    unknown = [c for c in standby if c not in SCHEMES]
    if unknown:
        raise ValueError(
            f"unknown standby controller(s) {', '.join(unknown)}; choose from {', '.join(SCHEMES)}"
        )
    standby = tuple(c for c in dict.fromkeys(standby) if c != controller)
    c = _as_case(case, controller)
    parts = c.to_parameters()
    if excitation is not None:
        # the trajectory node is given duration and rate scale (hold and ramp: ExcitationSpec's
        # defaults)
        duration_s = plan_excitation(
            ExcitationSpec(
                hc_s=c.hc_s, duration_s=excitation.duration_s, rate_scale=excitation.rate_scale
            ),
            load_drives(),
        ).duration_s
        nodes = [
            (
                "trajectory_node.trajectory_node",
                _params(parts["trajectory_node"])
                + [
                    f"controller:={controller}",
                    "path:=excitation",
                    f"excitation_duration_s:={float(excitation.duration_s)!r}",
                    f"excitation_rate_scale:={float(excitation.rate_scale)!r}",
                ],
            )
        ]
    else:
        duration_s = iso_duration_s(c.hc_s, repetitions, c.speed_m_s)
        nodes = [
            (
                "trajectory_node.trajectory_node",
                _params(parts["trajectory_node"])
                + [
                    f"repetitions:={repetitions}",
                    f"controller:={FOREIGN if foreign else controller}",
                    "require_pose_subscriber:=true",
                ],
            ),
            ("metrics_node.metrics_node", [f"json_path:={metrics_json}"]),
        ]
    managed = bool(standby or user_controllers)  # the manager swaps: nodes by scheme names
    builtin = [] if foreign else [(controller, "true")]
    for name, autostart in builtin + [(s, "configure") for s in standby]:
        rename = [f"__node:={name}_controller"] if managed else []
        own = _as_case(c, name).to_parameters()["ct_controller_node"]
        nodes.append(
            (
                "ct_controller_node.ct_controller_node",
                _params(own) + [f"autostart:={autostart}"] + rename,
            )
        )
    scheme = SCHEMES[controller]
    if not foreign and any(SCHEMES[s].discrete_loop for s in (controller, *standby)):
        nodes.append(
            (
                "torque_loop_node.torque_loop_node",
                _params(parts["torque_loop_node"])
                + [f"autostart:={'true' if scheme.discrete_loop else 'configure'}"],
            )
        )
    plant = _params(parts["arm_sim_node"]) + [f"duration_s:={duration_s}"]
    if excitation is None:
        plant.append("require_pose_subscriber:=true")
    if foreign:
        plant.append(f"startup_timeout_s:={FOREIGN_WAIT_S!r}")
    if managed:
        plant.append("switch_controllers:=true")
    if user_controllers:
        plant.append("user_controllers:=[" + ",".join(f"'{u}'" for u in user_controllers) + "]")
    if swaps:  # queued in the plant at start: in lockstep each happens exactly at its instant
        plant.append("swap_plan:=[" + ",".join(f"'{float(t)}:{s}'" for t, s in swaps) + "]")
    return nodes + [("arm_sim_node.arm_sim_node", plant)], duration_s


CONFIG_DIR = Path(__file__).resolve().parents[1] / "config"
# set by --controller (scheme, gains) and by --case (hc_s, the name): not in the per-case files
FROM_COMMAND_LINE = ("case", "scheme", "kp", "kd", "hc_s")


def case_parameters(case: str) -> dict:
    """The case-specific settings of every node as a standard ros__parameters mapping (the
    controller's scheme and gains come from --controller)."""
    parts = named_case(case, "ect").to_parameters()
    plant = {k: v for k, v in parts["arm_sim_node"].items() if k not in FROM_COMMAND_LINE}
    return {
        "arm_sim_node": {
            "ros__parameters": dict(plant, watchdog_timeout_s=2.0, startup_timeout_s=30.0)
        },
        "ct_controller_node": {
            "ros__parameters": {
                k: v for k, v in parts["ct_controller_node"].items() if k not in FROM_COMMAND_LINE
            }
        },
        "torque_loop_node": {
            "ros__parameters": {
                k: v for k, v in parts["torque_loop_node"].items() if k not in FROM_COMMAND_LINE
            }
        },
    }


# The graph's timing must agree across nodes: it comes from --case and --repetitions only.
GRAPH_WIDE = ("hc_s", "repetitions", "duration_s", "tick_s", "mode", "scheme")


def write_config(directory: Path = CONFIG_DIR) -> list[Path]:
    """Regenerate src/rrc_bringup/config/<case>.yaml (a test checks the committed files are
    current)."""
    import yaml

    directory.mkdir(parents=True, exist_ok=True)
    out = []
    for case in GRAPH_CASES:
        path = directory / f"{case}.yaml"
        path.write_text(
            f"# rrcsim node parameters for the {case} case (generated by "
            f"rrc_bringup.bringup.write_config)\n"
            + yaml.safe_dump(case_parameters(case), sort_keys=False)
        )
        out.append(path)
    return out


def apply_params_file(
    nodes: list[tuple[str, list[str]]], params_file: str
) -> list[tuple[str, list[str]]]:
    """Let a ros__parameters file win: drop the computed -p of every key it sets for that node,
    and pass the file to the node with --params-file."""
    import yaml

    try:
        raw = yaml.safe_load(Path(params_file).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"{params_file}: cannot read parameter file: {exc}") from exc
    if not isinstance(raw, dict):
        raise ValueError(f"{params_file}: a parameter file maps node names to ros__parameters")
    known = {
        "/**",
        "recorder",
        *(m.split(".")[0] for m, _ in nodes),
        *(f"{c}_controller" for c in SCHEMES),
        "ct_controller_node",
        "torque_loop_node",
    }
    strangers = sorted(str(k) for k in raw if k not in known)
    if strangers:  # every node would ignore them
        raise ValueError(
            f"{params_file}: no node {', '.join(strangers)} in the graph; its nodes are "
            f"{', '.join(sorted(known - {'/**'}))}"
        )
    out = []
    for module, params in nodes:
        renamed = [p.split(":=", 1)[1] for p in params if p.startswith("__node:=")]
        name = renamed[0] if renamed else module.split(".")[0]
        keys = set((raw.get(name) or {}).get("ros__parameters", {})) | set(
            (raw.get("/**") or {}).get("ros__parameters", {})
        )
        clash = sorted(keys & set(GRAPH_WIDE))
        if clash:
            raise ValueError(
                f"{params_file}: {name} sets {', '.join(clash)}: the graph's timing comes from "
                f"--case and --repetitions"
            )
        kept = [p for p in params if p.split(":=")[0] not in keys]
        out.append((module, kept + [f"__params_file:={params_file}"]))
    return out


def ros_args(params: list[str]) -> list[str]:
    """A node's command line after its executable: --ros-args -p/-r/--params-file."""
    args = ["--ros-args"]
    for p in params:
        if p.startswith("__params_file:="):
            args += ["--params-file", p.split(":=", 1)[1]]
        elif p.startswith("__node:="):
            args += ["-r", p]
        else:
            args += ["-p", p]
    return args


SPAWNS = ("zygote", "exec")  # how bring-up starts its node processes (run_graph's spawn)
PLANT_MODULE = "arm_sim_node."  # the one process that imports its own (numba, scipy) itself


class Graph:
    """The running processes; `teardown()` ends them all (SIGTERM, then SIGKILL after a grace).
    preload: the node modules the graph will start; given, its nodes are forked from one process
    that imported them once (node_zygote), else each is its own `python -m` from scratch."""

    def __init__(self, env: dict, preload: tuple[str, ...] = (), log_dir: Path | None = None):
        self.env = env
        self.procs: list[tuple[str, subprocess.Popen | ForkedProcess]] = []
        self.zygote = (
            Zygote(
                sorted(set(preload)),
                env,
                Path(log_dir or tempfile.gettempdir()) / "node_zygote.log",
            )
            if preload
            else None
        )

    def start(
        self,
        module: str,
        params: list[str],
        log_dir: Path,
        env: dict | None = None,
        composed: list[tuple[str, list[str]]] = (),
    ) -> subprocess.Popen | ForkedProcess:
        """One node's process, or (composed: the nodes joining it) one rrc_bringup.ros_compose
        process holding them and this one, logged under this node's name."""
        renamed = [p.split(":=", 1)[1] for p in params if p.startswith("__node:=")]
        path = log_dir / f"{renamed[0] if renamed else module.split('.')[-1]}.log"
        run, argv = module, ros_args(params)
        if composed:
            run, argv = (
                "rrc_bringup.ros_compose",
                [json.dumps([[m, ros_args(p)] for m, p in [*composed, (module, params)]])],
            )
        node_env = dict(self.env, **(env or {}))
        if self.zygote is not None:
            proc = self.zygote.start(run, argv, node_env, path)
        else:
            with open(path, "w") as log:
                proc = subprocess.Popen(
                    [sys.executable, "-m", run, *argv],
                    env=node_env,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                )
        proc.log_path, proc.node_name = path, renamed[0] if renamed else module.split(".")[0]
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
        if self.zygote is not None:
            self.zygote.close()


METRICS_HANG_GUARD_S = (
    120.0  # longest wait for the metrics node's result after the plant's end (a hang guard)
)

# Recording: the 1 kHz publishers keep every sample until the recorder has acknowledged it
# (KEEP_ALL; a full history makes publish wait, it never drops one) and, in lockstep, the plant
# never runs more than RECORDER_LAG_S ahead of what the recorder has written (see ros_recorder).
# Issue 10: with a KEEP_LAST history of 1000 a recorder that fell behind under load lost runs of
# ~100-250 consecutive samples (DDS reported them lost: the writer had dropped them
# unacknowledged). The 40 Hz topics too: with depth 10, two recorded graphs beside a busy core
# lost 138 of 864 /desired_pose (the bag could not be scored).
RECORD_HISTORY = "keep_all"
RECORDER_LAG_S = 0.1
# the recorded topics each node publishes with a shallow history (latched and /tf ones aside)
RECORDED_PUBLISHERS = {
    "arm_sim_node": ("/clock", "/joint_states", "/diagnostics", "/tool_pose"),
    "torque_loop_node": ("/torque_command",),
    "trajectory_node": ("/desired_joint_states", "/desired_pose"),
    "ct_controller_node": LAW_TOPICS,
}


def recording_params(module: str) -> list[str]:
    """What a node needs when the graph is recorded: a KEEP_ALL history on each publisher of a
    recorded topic (`RECORDED_PUBLISHERS`)."""
    extra = [
        f"qos_overrides.{t}.publisher.history:={RECORD_HISTORY}"
        for t in RECORDED_PUBLISHERS.get(module.split(".")[0], ())
    ]
    if module.startswith("arm_sim_node"):
        extra.append(f"recorder_lag_s:={RECORDER_LAG_S}")
    return extra


def error_lines(log: Path) -> list[str]:
    """A node's own error lines from its log: its [ERROR] log messages and the one-line start-up
    refusals of ros_main.run_node ("error: ..."); a traceback's last line if that is all there is.
    """
    text = log.read_text(errors="replace").splitlines() if log.exists() else []
    out = [ln.split("]: ", 1)[-1] for ln in text if "[ERROR]" in ln] + [
        ln[len("error: ") :] for ln in text if ln.startswith("error: ")
    ]
    if not out and any(ln.startswith("Traceback") for ln in text):
        out = [text[-1]]
    return out


# A metrics node that cannot score because the plant ended (a fault) exits as the plant does;
# the wall time (s) bring-up gives the plant to end before it calls the metrics node dead (a
# hang guard: the plant ends within milliseconds of the end it reported)
PLANT_END_GRACE_S = 10.0


def _ends_within(proc: subprocess.Popen, seconds: float) -> bool:
    try:
        proc.wait(timeout=seconds)
        return True
    except subprocess.TimeoutExpired:
        return False


def _died(proc: subprocess.Popen) -> str:
    """What bring-up says when a node exits: its own error lines, then where its log is."""
    errors = error_lines(proc.log_path)
    said = ": " + " | ".join(errors[-3:]) if errors else ""
    return f"node {proc.node_name} exited (code {proc.returncode}){said} (log: {proc.log_path})"


def _graph_speed(plant: dict, launched_unix_s: float, cpu: CpuSamples) -> dict:
    """The graph's own speed, its start-up apart: startup_s (launch to the plant's t = 0, wall),
    graph_rtf (simulated s per wall s from t = 0 to the plant's end), each node's CPU per
    simulated ms (us; the plant's from its own clock, the others' sampled: node_cpu) and its
    resident memory (node_cpu.CpuSamples.memory)."""
    t0, t1, sim_s = plant.get("started_unix_s"), plant.get("ended_unix_s"), plant.get("sim_time_s")
    if t0 is None or t1 is None or not sim_s:
        return {"startup_s": None if t0 is None else t0 - launched_unix_s, "graph_rtf": None}
    cpu_s = dict(cpu.between(t0, t1), arm_sim_node=plant["ended_cpu_s"] - plant["started_cpu_s"])
    per_sim_ms = {n: 1e3 * c / sim_s for n, c in cpu_s.items()}  # CPU s per sim s x 1e3: us/ms
    return {
        "startup_s": t0 - launched_unix_s,
        "graph_rtf": sim_s / (t1 - t0),
        "cpu_us_per_sim_ms": per_sim_ms,
        "memory": cpu.memory(t0, t1),  # each node's RSS a minute after t = 0 and at the end
    }


def run_graph(
    controller: str,
    case: Case | str = "baseline",
    repetitions: int = 5,
    mode: str = "lockstep",
    say=lambda s: None,
    log_dir: str | None = None,
    timeout_s: float = 3600.0,
    params_file: str | None = None,
    record_dir: str | None = None,
    standby: tuple[str, ...] = (),
    swaps: tuple[tuple[float, str], ...] = (),
    executor: str = "events",
    rt_priority: int = 0,
    compose: bool = False,
    excitation: ExcitationSpec | None = None,
    interface: str = "pd",
    launched_unix_s: float | None = None,
    foxglove: tuple[str, int] | None = None,
    user_controllers: tuple[str, ...] = (),
    spawn: str = "zygote",
) -> dict:
    """launched_unix_s: when the command that runs the graph started (s, Unix time; default:
    this call), the start of startup_s; executor: every node's (ros_main.EXECUTORS);
    rt_priority > 0: the nodes on the 1 kHz path
    (plant, controllers, 1 kHz loop, trajectory) ask SCHED_FIFO at that priority and mlockall
    (rrc_ros.realtime; a refusal is reported in the summary, never fatal); compose: the
    controllers (motion controllers, and the 1 kHz loop if the graph has one) run in the plant's
    process (rrc_bringup.ros_compose);
    excitation: run the identification path (no metrics; record it with record_dir);
    controller "none" (FOREIGN): no built-in controller, the plant takes the command of the
    scheme `interface` from one of the user's, waited for FOREIGN_WAIT_S;
    foxglove (host, port): a Foxglove WebSocket server on the graph (rrc_bringup.ros_foxglove, a
    process of its own, started first; the address refused before any node starts);
    user_controllers: the user's lifecycle nodes ('NODE:INTERFACE') swaps may name (graph_nodes);
    spawn: "zygote" forks every node from one process that imported the graph's modules once
    (node_zygote), "exec" starts each as its own `python -m` (SPAWNS).
    """
    from rrc_ros.realtime import MLOCK_ENV, SCHED_ENV
    from rrc_ros.ros_main import EXECUTOR_ENV, EXECUTORS

    from .ros_compose import COMPOSABLE

    if spawn not in SPAWNS:
        raise ValueError(f"spawn must be one of {', '.join(SPAWNS)}, got {spawn!r}")
    if mode not in ("lockstep", "realtime"):
        raise ValueError(f"mode must be lockstep or realtime, got {mode!r}")
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if not 0 <= rt_priority <= 99:
        raise ValueError(
            f"rt_priority must be 0 (none) or a SCHED_FIFO priority 1-99, got {rt_priority}"
        )
    if controller == FOREIGN and compose:
        raise ValueError(
            "--compose hosts the built-in controllers in the plant's process; with --controller "
            "none there is none to host"
        )
    if foxglove is not None:
        from .foxglove_live import check_listen, free_port

        check_listen(*foxglove)
        if foxglove[1] == 0:  # any free port: chosen here, so that bring-up can say which
            foxglove = (foxglove[0], free_port(foxglove[0]))
    logs = Path(log_dir or tempfile.mkdtemp(prefix="rrcsim-graph-"))
    logs.mkdir(parents=True, exist_ok=True)
    metrics_json = logs / "metrics.json"
    if swaps and not standby:  # the built-in ones a swap names (a user's node is the user's)
        standby = tuple(dict.fromkeys(to for _, to in swaps if to in SCHEMES))
    nodes, duration = graph_nodes(
        controller,
        case,
        repetitions,
        str(metrics_json),
        standby,
        swaps,
        excitation,
        interface,
        user_controllers,
    )
    nodes[-1][1].extend([f"mode:={mode}", f"summary_path:={logs / 'arm_sim_node.json'}"])
    if params_file:
        nodes = apply_params_file(nodes, params_file)
    if record_dir:
        if Path(record_dir).exists():
            raise ValueError(f"{record_dir} exists; a bag is never overwritten")
        nodes = [(m, p + recording_params(m)) for m, p in nodes]
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env[EXECUTOR_ENV] = executor
    rt_env = {SCHED_ENV: str(rt_priority), MLOCK_ENV: "1"} if rt_priority else {}
    on_path = ("arm_sim_node", "ct_controller_node", "torque_loop_node", "trajectory_node")
    preload = ()
    if spawn == "zygote":
        # what the graph's processes share (rclpy, numpy, Pinocchio, messages) is imported once;
        # the plant's own (numba, scipy, its kernels: ~1 s) it imports itself, beside the others
        preload = tuple(
            m
            for m in (
                *(m for m, _ in nodes),
                *(("rrc_bringup.ros_recorder",) if record_dir else ()),
                *(("rrc_bringup.ros_foxglove",) if foxglove is not None else ()),
            )
            if not m.startswith(PLANT_MODULE)
        )
    graph = Graph(env, preload, logs)
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def on_signal(signum, frame):
        graph.teardown()
        raise KeyboardInterrupt

    for s in previous:
        signal.signal(s, on_signal)
    wall0 = time.perf_counter()
    launched_unix_s = time.time() if launched_unix_s is None else launched_unix_s
    cpu = CpuSamples()
    try:
        if foxglove is not None:
            host, port = foxglove
            # named: its log and its CPU figure are foxglove_server's
            params = [f"host:={host}", f"port:={port}", "__node:=foxglove_server"]
            graph.start("rrc_bringup.ros_foxglove", params, logs)
            url = f"ws://{f'[{host}]' if ':' in host else host}:{port}"
            say(f"Foxglove: Open connection > Foxglove WebSocket {url}")
        recorder = None
        if record_dir:
            recorder = graph.start(
                "rrc_bringup.ros_recorder",
                [
                    f"out:={Path(record_dir).resolve()}",
                    "until_done:=true",
                    f"summary_path:={logs / 'recorder.json'}",
                ],
                logs,
            )
            say(f"recording to {record_dir}")
        joined = [(m, p) for m, p in nodes[:-1] if compose and m in COMPOSABLE]
        for module, params in nodes[:-1]:
            if (module, params) in joined:
                continue
            graph.start(module, params, logs, rt_env if module.startswith(on_path) else None)
            say(f"started {module.split('.')[0]}")
        plant = graph.start(*nodes[-1], logs, rt_env, composed=joined)
        if joined:
            names = ", ".join(sorted({m.split(".")[0] for m, _ in joined}))
            say(f"{names} composed into the plant's process")
        say("started arm_sim_node: running")
        if controller == FOREIGN:
            say(
                f"waiting up to {FOREIGN_WAIT_S:g} s for your controller on "
                f"{SCHEMES[interface].command.topic} ({interface}'s interface, docs/interface.md)"
            )

        metrics_proc = next((p for m, p in graph.procs if m.startswith("metrics_node")), None)
        last_report = time.monotonic()
        while plant.poll() is None:
            dead = [
                p
                for m, p in graph.procs
                if p not in (plant, metrics_proc, recorder) and p.poll() is not None
            ]
            if recorder is not None and recorder.poll() not in (
                None,
                0,
            ):  # 0: it closed its bag after the plant's end
                dead = [recorder]
            if (
                metrics_proc is not None
                and metrics_proc.poll() not in (None, 0)
                and not _ends_within(plant, PLANT_END_GRACE_S)
            ):  # refused at start (0: it scored; beside a plant that ends, the plant's fault)
                dead = [metrics_proc]
            if dead:
                raise RuntimeError(_died(dead[0]))
            if time.perf_counter() - wall0 > timeout_s:
                raise RuntimeError(f"graph run exceeded {timeout_s:g} s")
            if time.monotonic() - last_report > 5.0:
                say(f"  {time.perf_counter() - wall0:6.1f} s wall")
                last_report = time.monotonic()
            cpu.sample([(p.node_name, p.pid) for _, p in graph.procs])
            time.sleep(0.05)
        wall = time.perf_counter() - wall0
        fault = None
        if plant.returncode != 0:
            errors = error_lines(logs / "arm_sim_node.log")
            if (
                plant.returncode == 2 and errors
            ):  # refused at start (its parameters): not a fault of a run
                raise RuntimeError(_died(plant))
            said = (read_summary(logs / "arm_sim_node.json") or {}).get("fault")
            fault = {
                "message": said["message"]
                if said
                else errors[-1]
                if errors
                else f"arm_sim_node exited {plant.returncode}"
            }
        metrics = None
        if fault is None and metrics_proc is not None:
            try:
                metrics_proc.wait(timeout=METRICS_HANG_GUARD_S)
                metrics = json.loads(metrics_json.read_text())
            except subprocess.TimeoutExpired:
                fault = {
                    "message": f"hang guard: metrics_node wrote no result within "
                    f"{METRICS_HANG_GUARD_S:g} s of wall time after the plant's end"
                }
            except (OSError, json.JSONDecodeError) as exc:
                fault = {"message": f"metrics_node gave no result: {exc}"}
        record = {
            "controller": controller,
            **({"interface": interface} if controller == FOREIGN else {}),
            "case": case.name if isinstance(case, Case) else case,
            "mode": mode,
            "metrics": metrics,
            "faults": [fault] if fault else [],
            "sim_time_s": duration,
            "wall_time_s": wall,
            "logs": str(logs),
        }
        plant_summary = read_summary(logs / "arm_sim_node.json") or {}
        if (
            standby or swaps or user_controllers
        ):  # planned or asked live with `rrcsim swap`: every swap the plant did or refused
            record["swaps"] = plant_summary.get("swaps", [])
        if recorder is not None:
            try:
                recorder.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(recorder.pid, signal.SIGTERM)
                recorder.wait(timeout=30)
            record["bag"] = {
                "path": str(record_dir),
                "sent": plant_summary.get("sent"),
                "written": (read_summary(logs / "recorder.json") or {}).get("written"),
            }
        record.update(_graph_speed(plant_summary, launched_unix_s, cpu))
        if mode == "lockstep":
            record["lockstep_speed"] = duration / wall if fault is None else None
        else:
            record["realtime"] = plant_summary.get("realtime")
        return record
    finally:
        graph.teardown()
        for s, h in previous.items():
            signal.signal(s, h)


if __name__ == "__main__":
    for written in write_config():
        print(f"wrote {written}")
