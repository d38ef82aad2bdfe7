"""rrcsim's commands on bags (rosbag2, MCAP): `record` (the running graph's topics into one),
`replay` (publish one again), `info`, `score` and `plot` (read one) and `recover` (a complete
bag from one cut short). Each parser beside its command; PARSERS names them for cli,
SELF_PARSING the one that parses its own options (replay)."""

from __future__ import annotations

import sys

from .cli_options import add_self_parsing_command
from .cli_output import add_json_option, emit_json


def add_record_parser(sub) -> None:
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


def cmd_record(args) -> int:
    from .ros_recorder import main as record_main

    params = [f"out:={args.out}", f"until_done:={str(args.until_done).lower()}"]
    if args.topics:
        params.append(f"topics:=[{','.join(args.topics)}]")
    ros_args = [a for p in params for a in ("-p", p)]
    return record_main(["rrcsim-record", "--ros-args", *ros_args])


def add_replay_parser(sub) -> None:
    add_self_parsing_command(
        sub,
        "replay",
        help="publish a bag again (rrcsim replay BAG [--topics] [--rate X] [--clock] "
        "[--follow-clock]); "
        "see rrcsim replay -h",
    )


def run_replay(argv: list[str]) -> int:
    """`rrcsim replay ...`: ros_replay parses its own options."""
    from .ros_replay import main as replay_main

    return replay_main(argv)


def add_info_parser(sub) -> None:
    p = sub.add_parser(
        "info",
        help="topics, counts, rates, duration and run description of a bag; messages it lost "
        "(exit 1)",
    )
    p.add_argument("bag")
    p.set_defaults(func=cmd_info)


def cmd_info(args) -> int:
    from rrc_bags.bag_tools import info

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


def add_score_parser(sub) -> None:
    p = sub.add_parser("score", help="the five ISO measures from a bag alone")
    p.add_argument("bag")
    add_json_option(p)
    p.set_defaults(func=cmd_score)


def cmd_score(args) -> int:
    from rrc_bags.bag_tools import score, segment_scores, swaps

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


def add_plot_parser(sub) -> None:
    p = sub.add_parser(
        "plot", help="PNG time series of a bag: q against q_d, torques, path errors, swaps marked"
    )
    p.add_argument("bag")
    p.add_argument("--out", required=True, metavar="DIR", help="where the PNG files go")
    p.set_defaults(func=cmd_plot)


def cmd_plot(args) -> int:
    from rrc_bags.bag_plots import plot_bag

    for path in plot_bag(args.bag, args.out):
        print(path)
    return 0


def add_recover_parser(sub) -> None:
    p = sub.add_parser(
        "recover",
        help="a complete bag from one cut short (the recorder killed): its complete chunks",
    )
    p.add_argument("bag")
    p.add_argument("--out", required=True, metavar="DIR", help="the new bag (must not exist)")
    p.set_defaults(func=cmd_recover)


def cmd_recover(args) -> int:
    from rrc_bags.bag_tools import recover

    out = recover(args.bag, args.out)
    print(
        f"recovered {sum(out['messages'].values())} messages into {out['bag']} "
        f"({out['stopped']}): {out['messages']}"
    )
    return 0


PARSERS = {
    "record": add_record_parser,
    "replay": add_replay_parser,
    "info": add_info_parser,
    "score": add_score_parser,
    "plot": add_plot_parser,
    "recover": add_recover_parser,
}
SELF_PARSING = {"replay": run_replay}
