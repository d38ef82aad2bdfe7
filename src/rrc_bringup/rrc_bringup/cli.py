"""rrcsim: the project's one command. `rrcsim --help` lists the subcommands."""

from __future__ import annotations

import argparse
import sys

from . import cli_headless, cli_model
from .cli_options import add_case_options, parse_settings, with_model
from .cli_output import emit_json, say_on_stderr

__all__ = ["build_parser", "main"]


# real time asks SCHED_FIFO by default (issue 10: ECT p99 jitter 23 ms -> 0.13 ms on a loaded
# host); lockstep needs none
DEFAULT_RT_PRIORITY = {"realtime": 50, "lockstep": 0}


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


def cmd_record(args) -> int:
    from .ros_recorder import main as record_main

    params = [f"out:={args.out}", f"until_done:={str(args.until_done).lower()}"]
    if args.topics:
        params.append(f"topics:=[{','.join(args.topics)}]")
    ros_args = [a for p in params for a in ("-p", p)]
    return record_main(["rrcsim-record", "--ros-args", *ros_args])


def cmd_foxglove(args) -> int:
    from .ros_foxglove import main as foxglove_main

    params = [f"host:={args.host}", f"port:={args.port}"]
    return foxglove_main(
        ["rrcsim-foxglove", "--ros-args", *(a for p in params for a in ("-p", p))]
    )


def cmd_plot(args) -> int:
    from .bag_plots import plot_bag

    for path in plot_bag(args.bag, args.out):
        print(path)
    return 0


def cmd_score(args) -> int:
    from .bag_tools import score, segment_scores, swaps

    metrics = score(args.bag)
    out = dict(metrics)
    if swaps(args.bag):
        out["segments"] = segment_scores(args.bag)
    if args.json != "-":
        for k, v in metrics.items():
            print(f"  {k:<12} {v:10.3f}")
        if "segments" in out:
            print("  per controller segment (RMS and max of the path error):")
            print(
                f"    {'controller':<10} {'from s':>7} {'to s':>7} {'rms T mm':>9} "
                f"{'max T mm':>9} {'rms O mrad':>10} {'max O mrad':>10}"
            )
            for seg in out["segments"]:
                print(
                    f"    {seg['controller']:<10} {seg['from_s']:7.3f} {seg['to_s']:7.3f} "
                    f"{seg['rms_T_mm']:9.3f} {seg['max_T_mm']:9.3f} "
                    f"{seg['rms_O_mrad']:10.3f} {seg['max_O_mrad']:10.3f}"
                )
    emit_json(out, args.json)
    return 0


def cmd_info(args) -> int:
    from .bag_tools import info

    out = info(args.bag)
    print(
        f"{out['path']}: {out['messages']} messages over {out['duration_s']:.2f} s (ROS 2 "
        f"{out['ros_distro'] or 'distribution unnamed'})"
    )
    for topic, t in sorted(out["topics"].items()):
        rate = f"{t['rate_hz']:8.1f} Hz" if t["rate_hz"] else ""
        print(f"  {topic:<24} {t['type']:<36} {t['count']:8d} {rate}")
    if out["run_info"]:
        print(
            "run: "
            + ", ".join(
                f"{k}={out['run_info'][k]}"
                for k in ("controller", "hc_s", "repetitions")
                if k in out["run_info"]
            )
        )
    for sw in out["swaps"]:
        print(f"swap at {sw['t_s']:.3f} s: {sw['from']} -> {sw['to']} {sw['result']}")
    # a recording that lost messages says so, loudly, and exits 1
    lost = []
    for topic, g in sorted(out["gaps"].items()):
        spans = ", ".join(f"{a:.3f} -> {b:.3f} s ({n})" for a, b, n in g["spans_s"][:5])
        lost.append(
            f"{topic} misses {g['missing']} ticks: "
            f"{spans}{' ...' if len(g['spans_s']) > 5 else ''}"
        )
    rec = out["recording"] or {}
    for topic, n in sorted(rec.get("lost", {}).items()):
        lost.append(f"the recorder was told by DDS that {n} messages of {topic} were lost")
    for topic, n in sorted(rec.get("missing_ticks", {}).items()):
        if topic not in out["gaps"]:
            lost.append(f"the recorder saw {n} ticks of {topic} missing")
    for line in lost:
        print(f"LOST: {line}")
        print(f"rrcsim info: recording incomplete: {line}", file=sys.stderr)
    return 1 if lost else 0


def cmd_recover(args) -> int:
    from .bag_tools import recover

    out = recover(args.bag, args.out)
    print(
        f"recovered {sum(out['messages'].values())} messages into {out['bag']} "
        f"({out['stopped']}): {out['messages']}"
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rrcsim",
        description="Emulation of the RRC K-1607 arm and its computed-torque controllers.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    cli_model.add_model_parser(sub)
    cli_model.add_analyze_parser(sub)
    cli_headless.add_bench_parser(sub)
    cli_headless.add_run_parser(sub)
    cli_headless.add_sweep_parser(sub)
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
    p.add_argument("--mode", default="lockstep", choices=("lockstep", "realtime"))
    p.add_argument("--repetitions", type=int, default=5)
    p.add_argument("--json", metavar="FILE|-")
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
    p = sub.add_parser(
        "soak",
        help="one long graph run (the ISO path repeated for --minutes of sim time): memory flat, "
        "misses, a recording complete and scored as headless",
    )
    p.add_argument("--minutes", type=float, default=10.0, help="sim time to run (default 10)")
    p.add_argument("--controller", default="ect", choices=CONTROLLERS)
    p.add_argument("--case", default="baseline", choices=CASES)
    p.add_argument("--mode", default="realtime", choices=("lockstep", "realtime"))
    p.add_argument("--record", metavar="DIR", help="record the run into the bag DIR and check it")
    p.add_argument("--compose", action="store_true", help="the controllers in the plant's process")
    p.add_argument("--logs", metavar="DIR", help="each node's output (default: a temporary dir)")
    p.add_argument("--json", metavar="FILE|-")
    p.set_defaults(func=cmd_soak)
    p = sub.add_parser(
        "swap",
        help="swap the running graph's controller (rrcsim swap --to ect [--at T]); see rrcsim "
        "swap -h",
        add_help=False,
    )
    p.add_argument("args", nargs=argparse.REMAINDER)
    p = sub.add_parser(
        "replay",
        help="publish a bag again (rrcsim replay BAG [--topics] [--rate X] [--clock] "
        "[--follow-clock]); "
        "see rrcsim replay -h",
        add_help=False,
    )
    p.add_argument("args", nargs=argparse.REMAINDER)
    for name, what in (
        (
            "param",
            "list, get, describe or set a running node's parameters (standard parameter "
            "services); "
            "see rrcsim param -h",
        ),
        (
            "lifecycle",
            "a controller's lifecycle state and transitions (standard lifecycle services); "
            "see rrcsim lifecycle -h",
        ),
    ):
        p = sub.add_parser(name, help=what, add_help=False)
        p.add_argument("args", nargs=argparse.REMAINDER)
    p = sub.add_parser(
        "record", help="record the running graph's topics into a bag (Ctrl-C or SIGTERM closes it)"
    )
    p.add_argument(
        "--out", required=True, metavar="DIR", help="the bag directory (must not exist)"
    )
    p.add_argument(
        "--topics",
        nargs="+",
        metavar="TOPIC",
        help="only these topics (default: every topic of the graph)",
    )
    p.add_argument(
        "--until-done",
        action="store_true",
        help="stop by itself once the plant reports done or a fault",
    )
    p.set_defaults(func=cmd_record)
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
    p = sub.add_parser(
        "plot", help="PNG time series of a bag: q against q_d, torques, path errors, swaps marked"
    )
    p.add_argument("bag")
    p.add_argument("--out", required=True, metavar="DIR", help="where the PNG files go")
    p.set_defaults(func=cmd_plot)
    p = sub.add_parser("score", help="the five ISO measures from a bag alone")
    p.add_argument("bag")
    p.add_argument("--json", metavar="FILE|-")
    p.set_defaults(func=cmd_score)
    cli_model.add_identify_parser(sub)
    p = sub.add_parser(
        "info",
        help="topics, counts, rates, duration and run description of a bag; messages it lost "
        "(exit 1)",
    )
    p.add_argument("bag")
    p.set_defaults(func=cmd_info)
    p = sub.add_parser(
        "recover",
        help="a complete bag from one cut short (the recorder killed): its complete chunks",
    )
    p.add_argument("bag")
    p.add_argument("--out", required=True, metavar="DIR", help="the new bag (must not exist)")
    p.set_defaults(func=cmd_recover)
    cli_headless.add_demo_parser(sub)
    cli_headless.add_reproduce_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["swap"]:  # its own options (argparse cannot hand them through a subparser)
        from .ros_swap import main as swap_main

        return swap_main(argv[1:])
    if argv[:1] == ["replay"]:
        from .ros_replay import main as replay_main

        return replay_main(argv[1:])
    if argv[:1] in (["param"], ["lifecycle"]):  # the standard parameter and lifecycle services
        from .ros_introspect import main as introspect_main

        return introspect_main(argv[0], argv[1:])
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (
        ValueError,
        OSError,
        RuntimeError,
    ) as exc:  # BagError too  # ParameterError, DesignError, file errors, a failed graph
        print(f"rrcsim: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
