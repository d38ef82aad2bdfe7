"""rrcsim: the project's one command. `rrcsim --help` lists the subcommands."""

from __future__ import annotations

import argparse
import sys

from . import cli_graph, cli_headless, cli_model
from .cli_output import emit_json

__all__ = ["build_parser", "main"]


def cmd_record(args) -> int:
    from .ros_recorder import main as record_main

    params = [f"out:={args.out}", f"until_done:={str(args.until_done).lower()}"]
    if args.topics:
        params.append(f"topics:=[{','.join(args.topics)}]")
    ros_args = [a for p in params for a in ("-p", p)]
    return record_main(["rrcsim-record", "--ros-args", *ros_args])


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
    cli_graph.add_bringup_parser(sub)
    cli_graph.add_soak_parser(sub)
    cli_graph.add_swap_parser(sub)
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
    cli_graph.add_foxglove_parser(sub)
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
        return cli_graph.run_swap(argv[1:])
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
