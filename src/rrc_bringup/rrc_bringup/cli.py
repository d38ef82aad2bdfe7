"""rrcsim: the project's one command. `rrcsim --help` lists the subcommands.

This module only builds the top-level parser from the command groups and dispatches; each
group's module holds its subcommands, each parser beside its command:

    cli_model          model, analyze, identify            the arm's model
    cli_headless       run, demo, reproduce, sweep, bench  headless runs and studies
    cli_graph          bringup, soak, swap, foxglove       the node graph
    cli_bags           record, replay, info, score, plot,  bags
                       recover
    cli_introspection  param, lifecycle                    a running graph's services

A group's PARSERS maps each command's name to the function adding its parser; its SELF_PARSING
maps the commands that parse their own options to their main(argv) (run here before any parser
is built). Building
the parser imports no simulator: a command's heavy imports are inside its function.
"""

from __future__ import annotations

import argparse
import sys

from . import cli_bags, cli_graph, cli_headless, cli_introspection, cli_model

__all__ = ["GROUPS", "HELP_ORDER", "build_parser", "main"]

GROUPS = (cli_model, cli_headless, cli_graph, cli_bags, cli_introspection)

# the order `rrcsim --help` lists the commands in (the order they had before the groups)
HELP_ORDER = (
    "model",
    "analyze",
    "bench",
    "run",
    "sweep",
    "bringup",
    "soak",
    "swap",
    "replay",
    "param",
    "lifecycle",
    "record",
    "foxglove",
    "plot",
    "score",
    "identify",
    "info",
    "recover",
    "demo",
    "reproduce",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rrcsim",
        description="Emulation of the RRC K-1607 arm and its computed-torque controllers.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    adders = {name: add for group in GROUPS for name, add in group.PARSERS.items()}
    for name in HELP_ORDER:
        adders[name](sub)
    return parser


def _self_parsing() -> dict:
    """{command: its main(argv)} of the commands that parse their own options."""
    return {name: run for group in GROUPS for name, run in group.SELF_PARSING.items()}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    own = _self_parsing().get(argv[0]) if argv else None
    if own:  # its own options (argparse cannot hand them through a subparser)
        return own(argv[1:])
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
