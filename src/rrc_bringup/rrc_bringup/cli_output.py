"""What every rrcsim command writes besides its table: the `--json FILE|-` option and its
writer, and progress lines on stderr."""

from __future__ import annotations

import json
import sys
from pathlib import Path


def add_json_option(p, help: str | None = None) -> None:
    """`--json FILE|-`: the command's record as JSON to FILE, or to stdout instead of its table."""
    p.add_argument("--json", metavar="FILE|-", help=help)


def _plain(obj):
    """numpy scalars and arrays as plain JSON values."""
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"cannot write {type(obj).__name__} as JSON")


def emit_json(obj, target: str | None) -> None:
    """`obj` as JSON to the file `target`, to stdout if it is "-", nowhere if it is None."""
    if target is None:
        return
    text = json.dumps(obj, indent=2, default=_plain)
    if target == "-":
        print(text)
    else:
        Path(target).write_text(text + "\n")


def say_on_stderr(quiet: bool):
    """A function printing progress lines to stderr, or nothing if `quiet`."""

    def say(msg: str) -> None:
        if not quiet:
            print(msg, file=sys.stderr, flush=True)

    return say
