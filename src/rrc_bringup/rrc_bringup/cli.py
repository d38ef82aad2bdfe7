"""rrcsim: the project's one command. `rrcsim --help` lists the subcommands."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _plain(obj):
    """numpy scalars and arrays as plain JSON values."""
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"cannot write {type(obj).__name__} as JSON")


def _emit_json(obj, target: str | None) -> None:
    if target is None:
        return
    text = json.dumps(obj, indent=2, default=_plain)
    if target == "-":
        print(text)
    else:
        Path(target).write_text(text + "\n")


def _say(quiet: bool):
    def say(msg: str) -> None:
        if not quiet:
            print(msg, file=sys.stderr, flush=True)
    return say


def cmd_model(args) -> int:
    from .model_facts import facts

    numbers, checks = facts()
    numbers["checks"] = [{"name": c.name, "holds": bool(c.holds), "detail": c.detail} for c in checks]
    quiet_table = args.json == "-"
    if not quiet_table:
        width = max(len(c.name) for c in checks)
        for c in checks:
            print(f"{'holds  ' if c.holds else 'FAILS  '} {c.name:<{width}}  {c.detail}")
        failed = [c for c in checks if not c.holds]
        print(f"\n{len(checks) - len(failed)} of {len(checks)} stated facts hold")
    _emit_json(numbers, args.json)
    if args.check and any(not c.holds for c in checks):
        return 1
    return 0


def cmd_analyze(args) -> int:
    from .analysis import write_analysis

    paths = write_analysis(args.out, progress=_say(False))
    print(f"wrote {len(paths)} files to {args.out} (see {Path(args.out) / 'index.md'})")
    return 0


def cmd_bench(args) -> int:
    from .bench import run_bench

    result = run_bench(args.duration, progress=_say(args.json == "-"))
    if args.json != "-":
        print(f"plant_rtf            {result['plant_rtf']:8.1f} x real time (hold command, torque mode)")
        for k, v in result["closed_loop_rtf"].items():
            fault = result["closed_loop_faults"][k]
            print(f"closed_loop_rtf.{k:<5}{v:8.1f} x real time" + (f"  FAULT: {fault}" if fault else ""))
        print(f"rhs_us               {result['rhs_us']:8.1f} us per continuous right-hand side")
    _emit_json(result, args.json)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rrcsim", description="Emulation of the RRC K-1607 arm and its computed-torque controllers.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("model", help="robot description check values and the thesis's drive/torque-loop facts")
    p.add_argument("--check", action="store_true", help="exit non-zero if any stated fact fails")
    p.add_argument("--json", metavar="FILE|-", help="write the facts as JSON to FILE or stdout")
    p.set_defaults(func=cmd_model)
    p = sub.add_parser("analyze", help="write the Chapter 3 analysis figures (PNG) and index.md")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=cmd_analyze)
    p = sub.add_parser("bench", help="speed: real-time factors and right-hand-side cost")
    p.add_argument("--json", metavar="FILE|-", help="write the figures as JSON to FILE or stdout")
    p.add_argument("--duration", type=float, default=5.0, help="simulated seconds per measurement (default 5)")
    p.set_defaults(func=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError) as exc:  # ParameterError, DesignError, file errors: no traceback for the user
        print(f"rrcsim: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
