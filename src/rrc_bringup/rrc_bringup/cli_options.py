"""Parser pieces more than one rrcsim command uses: the case options of `rrcsim run` and
`rrcsim bringup` (--model-from, --set) and what they mean, and the entry of a command that parses
its own options (swap, replay, param, lifecycle)."""

from __future__ import annotations

import argparse


def add_case_options(p) -> None:
    """--model-from and --set: the controllers' model from an identification, and any change of
    the case's fields (`rrcsim run` and `rrcsim bringup` take both: any case runs in the graph as
    headless)."""
    p.add_argument(
        "--model-from",
        metavar="IDENT.json",
        help="the controllers' model of Kc and friction from `rrcsim identify --json`",
    )
    p.add_argument(
        "--set",
        nargs="+",
        action="extend",
        metavar="KEY=VALUE",
        help="change fields of the case (e.g. friction_scale=0.5 kc_scale=1.1,0.9,1,1,1,1,1); "
        "a sweep's row gives the exact command in its `command` column",
    )


def parse_settings(items: list[str]) -> dict[str, str]:
    """`--set KEY=VALUE ...` as {key: text}; a key given twice is an error."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--set {item!r}: expected KEY=VALUE")
        if key in out:
            raise ValueError(f"--set {key}: given twice")
        out[key] = value
    return out


def with_model(c, args):
    """Case `c` with the controllers' model from --model-from, if given."""
    if getattr(args, "model_from", None):
        from rrc_studies.identify import load_identification, model_from

        c = model_from(c, load_identification(args.model_from))
    return c


def add_self_parsing_command(sub, name: str, help: str) -> None:
    """A subcommand that parses its own options (argparse cannot hand them through a
    subparser): listed in `rrcsim --help`, its arguments handed over whole; `rrcsim NAME -h` is
    its own help. cli.main runs it from its group's SELF_PARSING before this parser is built."""
    p = sub.add_parser(name, help=help, add_help=False)
    p.add_argument("args", nargs=argparse.REMAINDER)
