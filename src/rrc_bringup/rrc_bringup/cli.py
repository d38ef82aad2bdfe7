"""rrcsim: the project's one command. `rrcsim --help` lists the subcommands."""

from __future__ import annotations

import argparse
import sys

from . import cli_bags, cli_graph, cli_headless, cli_model

__all__ = ["build_parser", "main"]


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
    cli_bags.add_replay_parser(sub)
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
    cli_bags.add_record_parser(sub)
    cli_graph.add_foxglove_parser(sub)
    cli_bags.add_plot_parser(sub)
    cli_bags.add_score_parser(sub)
    cli_model.add_identify_parser(sub)
    cli_bags.add_info_parser(sub)
    cli_bags.add_recover_parser(sub)
    cli_headless.add_demo_parser(sub)
    cli_headless.add_reproduce_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["swap"]:  # its own options (argparse cannot hand them through a subparser)
        return cli_graph.run_swap(argv[1:])
    if argv[:1] == ["replay"]:
        return cli_bags.run_replay(argv[1:])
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
