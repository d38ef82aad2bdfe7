"""The names every rrcsim process shares about how a run went, and its structured summary.

Each node that ends a run (the plant, the recorder, the metrics node) writes one JSON object to
the file its `summary_path` (`json_path` for metrics_node) names; bring-up and the tests read
those files, never grepped log lines. /diagnostics carries the same words: a plant's last status
is DONE or DISABLED; a swap's is SWAP_DONE or SWAP_REFUSED.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = [
    "DONE",
    "DISABLED",
    "RUNNING",
    "SWAP_DONE",
    "SWAP_REFUSED",
    "LEVEL_NAMES",
    "ERROR_LEVEL",
    "level_int",
    "level_of",
    "finished",
    "write_summary",
    "read_summary",
]

DONE, DISABLED, RUNNING = "done", "disabled", "running"
SWAP_DONE, SWAP_REFUSED = "controller swap", "controller swap refused"
# diagnostic_msgs/DiagnosticStatus levels (OK 0, WARN 1, ERROR 2, STALE 3)
LEVEL_NAMES = {0: "ok", 1: "warn", 2: "error", 3: "stale"}
ERROR_LEVEL = 2


def level_int(level) -> int:
    """A diagnostic level as an int (rclpy gives the byte field, and DiagnosticStatus.OK..., as
    bytes)."""
    return level[0] if isinstance(level, (bytes, bytearray)) else int(level)


def level_of(status) -> int:
    """A DiagnosticStatus's level as an int."""
    return level_int(status.level)


def finished(status) -> bool:
    """True for the status a node sends last (its run is over: done, disabled, or an error)."""
    return status.message in (DONE, DISABLED) or level_of(status) >= ERROR_LEVEL


def write_summary(path: str | os.PathLike, summary: dict) -> None:
    """Write a summary atomically (a reader never sees half of it)."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".part")
    tmp.write_text(json.dumps(summary, indent=1, default=str))
    tmp.replace(path)


def read_summary(path: str | os.PathLike) -> dict | None:
    """A node's summary, or None if it wrote none (it never reached the end of its run)."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError):
        return None
