"""rrcsim's commands on the node graph: `bringup` (the graph, one process per node, run to the
end and scored), `soak` (one long graph run and what must not drift), and, on a running graph,
`swap` (its controller) and `foxglove` (watch it live). Each parser beside its command; PARSERS
names them for cli, SELF_PARSING the one that parses its own options (swap)."""

from __future__ import annotations

from .cli_options import add_case_options, add_self_parsing_command, parse_settings, with_model
from .cli_output import add_json_option, emit_json, say_on_stderr

MODES = ("lockstep", "realtime")


# real time asks SCHED_FIFO by default (issue 10: ECT p99 jitter 23 ms -> 0.13 ms on a loaded
# host); lockstep needs none
DEFAULT_RT_PRIORITY = {"realtime": 50, "lockstep": 0}


def add_bringup_parser(sub) -> None:
    from rrc_control.case import CASES
    from rrc_control.schemes import CONTROLLERS

    p = sub.add_parser(
        "bringup", help="the node graph, one process per node, run to the end and scored"
    )
    p.add_argument(
        "--controller",
        required=True,
        choices=(*CONTROLLERS, "none"),
        help="the built-in controller, or none: the graph waits for one of yours (--interface)",
    )
    p.add_argument(
        "--interface",
        choices=CONTROLLERS,
        help="with --controller none: the scheme whose command your controller sends (its topic, "
        "rate and the plant's analog loops behind it; default pd: /velocity_command at 40 Hz)",
    )
    p.add_argument("--case", default="baseline", choices=CASES)
    p.add_argument("--mode", default="lockstep", choices=MODES)
    p.add_argument("--repetitions", type=int, default=5)
    add_json_option(p)
    p.add_argument(
        "--logs",
        metavar="DIR",
        help="where each node's output goes (default: a temporary directory)",
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        help="ros__parameters YAML (see src/rrc_bringup/config/); its keys win over the case's",
    )
    p.set_defaults(func=cmd_bringup)
    add_case_options(p)
    p.add_argument(
        "--excitation",
        action="store_true",
        help="run the identification path (per-joint multi-sine, trajectory_node.excitation) "
        "instead of the ISO "
        "test; no metrics: record it with --record and read it with `rrcsim identify`",
    )
    p.add_argument(
        "--excitation-duration",
        type=float,
        default=15.0,
        metavar="S",
        help="seconds of multi-sine (default 15)",
    )
    p.add_argument(
        "--excitation-rate-scale",
        type=float,
        default=1.0,
        metavar="X",
        help="peak joint rates x X (default 1)",
    )
    p.add_argument(
        "--record",
        metavar="DIR",
        help="record every topic of the graph into the bag DIR (MCAP, rosbag2 v9)",
    )
    p.add_argument(
        "--foxglove",
        nargs="?",
        type=int,
        const=8765,
        metavar="PORT",
        help="watch it live: a Foxglove WebSocket server on the graph (default port 8765; "
        "Foxglove > Open connection > Foxglove WebSocket ws://127.0.0.1:PORT)",
    )
    p.add_argument(
        "--foxglove-host",
        default="127.0.0.1",
        metavar="ADDR",
        help="the address the Foxglove server listens on (default 127.0.0.1: this machine only)",
    )
    p.add_argument(
        "--standby",
        metavar="C1,C2",
        help="more controllers, configured and inactive, for runtime swaps (e.g. ect,ctdmf)",
    )
    p.add_argument(
        "--swap",
        nargs="+",
        metavar="T:CONTROLLER",
        help="swap the controller at sim time T s (e.g. 7.5:ect 12:pd); implies --standby",
    )
    p.add_argument(
        "--user-controller",
        nargs="+",
        action="extend",
        metavar="NODE:INTERFACE",
        help="your lifecycle node NODE, commanding INTERFACE's command (pd, ect, ctcmf, ctdmf), "
        "as a controller the plant may swap to: --swap T:NODE, rrcsim swap --to NODE, "
        "/controller_manager/switch_controller (start it yourself; docs/interface.md)",
    )
    p.add_argument(
        "--executor",
        default="events",
        choices=("events", "single"),
        help="every node's executor: rclpy's EventsExecutor (default) or the "
        "SingleThreadedExecutor",
    )
    p.add_argument(
        "--spawn",
        default="zygote",
        choices=("zygote", "exec"),
        help="how the node processes start: forked from one process that imported the graph's "
        "modules once (zygote, default: ~1 s of CPU less a node) or each as its own `python -m` "
        "(exec, as ros2 run starts it)",
    )
    p.add_argument(
        "--compose",
        action="store_true",
        help="run the controllers (the motion controllers and CTDMF's 1 kHz loop) in the plant's "
        "process, spun by its executor, as ros2_control's controller manager hosts its "
        "controllers (ROS 2 composition: separate nodes; the loop is called every tick)",
    )
    p.add_argument(
        "--rt-priority",
        type=int,
        default=None,
        metavar="PRIO",
        help="the 1 kHz path's processes ask SCHED_FIFO at PRIO (1-99) and mlockall; a refusal is "
        "reported "
        "in the summary, never fatal (default: 50 in real time, 0 = neither in lockstep; FIFO "
        "preempts "
        "every other process of the host, which keeps 5%% of each core by the kernel's RT "
        "throttling)",
    )


def _started_unix_s() -> float:
    """When this command's process started (s, Unix time): start-up counts its own imports."""
    import psutil

    return psutil.Process().create_time()


def cmd_bringup(args) -> int:
    from .bringup import run_graph

    swaps = ()
    if args.swap:
        from .ros_swap import parse_plan

        swaps = tuple(parse_plan(args.swap))
    standby = tuple(c for c in (args.standby or "").split(",") if c)
    excitation = None
    if args.excitation:
        from trajectory_node.excitation import ExcitationSpec

        excitation = ExcitationSpec(
            duration_s=args.excitation_duration, rate_scale=args.excitation_rate_scale
        )
    from rrc_control.case import case as named_case
    from rrc_control.case import with_settings

    from .bringup import FOREIGN

    if args.interface and args.controller != FOREIGN:
        raise SystemExit(f"rrcsim bringup: --interface goes with --controller {FOREIGN}")
    interface = args.interface or "pd"
    scheme = interface if args.controller == FOREIGN else args.controller
    settings = parse_settings(args.set or [])
    case = (
        args.case
    )  # a named case goes to the nodes as its parameters; a changed one as its value
    if args.model_from or settings:
        case = with_model(with_settings(named_case(args.case, scheme), settings), args)
    record = run_graph(
        args.controller,
        case,
        args.repetitions,
        args.mode,
        say=say_on_stderr(False),
        log_dir=args.logs,
        params_file=args.params,
        record_dir=args.record,
        standby=standby,
        swaps=swaps,
        executor=args.executor,
        rt_priority=args.rt_priority
        if args.rt_priority is not None
        else DEFAULT_RT_PRIORITY[args.mode],
        compose=args.compose,
        excitation=excitation,
        interface=interface,
        launched_unix_s=_started_unix_s(),
        foxglove=None if args.foxglove is None else (args.foxglove_host, args.foxglove),
        user_controllers=tuple(args.user_controller or ()),
        spawn=args.spawn,
    )
    if args.json != "-":
        if record["metrics"]:
            for k, v in record["metrics"].items():
                print(f"  {k:<12} {v:10.3f}")
            if record["mode"] == "lockstep":
                print(
                    f"  simulated {record['sim_time_s']:.2f} s in {record['wall_time_s']:.1f} s "
                    f"wall (lockstep {record['lockstep_speed']:.2f}x real time; the graph "
                    f"{record['graph_rtf']:.2f}x from t = 0, after {record['startup_s']:.1f} s "
                    f"of start-up)"
                )
            else:
                print(f"  real time: {record['realtime']}")
        elif record["faults"]:
            print(f"  no metrics: {record['faults'][0]['message']}")
        else:
            print(
                f"  excitation run done ({record['sim_time_s']:.2f} s simulated in "
                f"{record['wall_time_s']:.1f} s wall)"
            )
        for sw in record.get("swaps", []):
            print(f"  {sw['reason']}")
        if "bag" in record:
            print(f"  bag {record['bag']['path']}: written {record['bag']['written']}")
    emit_json(record, args.json)
    return 0 if record["metrics"] or (excitation is not None and not record["faults"]) else 1


def add_soak_parser(sub) -> None:
    from rrc_control.case import CASES
    from rrc_control.schemes import CONTROLLERS

    p = sub.add_parser(
        "soak",
        help="one long graph run (the ISO path repeated for --minutes of sim time): memory flat, "
        "misses, a recording complete and scored as headless",
    )
    p.add_argument("--minutes", type=float, default=10.0, help="sim time to run (default 10)")
    p.add_argument("--controller", default="ect", choices=CONTROLLERS)
    p.add_argument("--case", default="baseline", choices=CASES)
    p.add_argument("--mode", default="realtime", choices=MODES)
    p.add_argument("--record", metavar="DIR", help="record the run into the bag DIR and check it")
    p.add_argument("--compose", action="store_true", help="the controllers in the plant's process")
    p.add_argument("--logs", metavar="DIR", help="each node's output (default: a temporary dir)")
    add_json_option(p)
    p.set_defaults(func=cmd_soak)


def cmd_soak(args) -> int:
    from .soak import soak

    record = soak(
        args.minutes,
        args.controller,
        args.case,
        args.mode,
        record_dir=args.record,
        say=say_on_stderr(False),
        log_dir=args.logs,
        compose=args.compose,
        rt_priority=DEFAULT_RT_PRIORITY[args.mode],
    )
    if args.json != "-":
        print(
            f"soak: {args.controller} on {args.case}, {args.mode}, {record['repetitions']} "
            f"repetitions, {record['sim_time_s']:.1f} s simulated in {record['wall_time_s']:.1f} s"
        )
        for c in record["checks"]:
            print(f"  {'PASS' if c['passed'] else 'FAIL'}  {c['check']}: {c['figures']}")
    emit_json(record, args.json)
    return 0 if all(c["passed"] for c in record["checks"]) else 1


def add_swap_parser(sub) -> None:
    add_self_parsing_command(
        sub,
        "swap",
        help="swap the running graph's controller (rrcsim swap --to ect [--at T]); see rrcsim "
        "swap -h",
    )


def run_swap(argv: list[str]) -> int:
    """`rrcsim swap ...`: ros_swap parses its own options."""
    from .ros_swap import main as swap_main

    return swap_main(argv)


def add_foxglove_parser(sub) -> None:
    p = sub.add_parser(
        "foxglove",
        help="a Foxglove WebSocket server on the running graph (read only; Ctrl-C stops it)",
    )
    p.add_argument("--port", type=int, default=8765, help="TCP port (default 8765; 0: any free)")
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on (default 127.0.0.1: this machine)",
    )
    p.set_defaults(func=cmd_foxglove)


def cmd_foxglove(args) -> int:
    from .ros_foxglove import main as foxglove_main

    params = [f"host:={args.host}", f"port:={args.port}"]
    return foxglove_main(
        ["rrcsim-foxglove", "--ros-args", *(a for p in params for a in ("-p", p))]
    )


PARSERS = {
    "bringup": add_bringup_parser,
    "soak": add_soak_parser,
    "swap": add_swap_parser,
    "foxglove": add_foxglove_parser,
}
SELF_PARSING = {"swap": run_swap}
