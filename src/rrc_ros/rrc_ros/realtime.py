"""Real-time scheduling for the 1 kHz processes, when the host permits (no rclpy here).

RRCSIM_SCHED_FIFO=<priority> (1-99) asks SCHED_FIFO for the process, RRCSIM_MLOCKALL=1 asks
mlockall(MCL_CURRENT | MCL_FUTURE). Both are applied before rclpy.init, so the middleware's
threads (created by init and by the first node) inherit the policy. A refusal (no CAP_SYS_NICE /
RLIMIT_RTPRIO, RLIMIT_MEMLOCK) is reported, never fatal: `status()` says what was granted.
Off by default: on a shared host a SCHED_FIFO process preempts everyone else's work (the kernel's
RT throttling, sched_rt_runtime_us, still leaves others 5% of each core).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

__all__ = ["try_sched_fifo", "try_mlockall", "apply_from_environment", "status"]

SCHED_ENV, MLOCK_ENV = "RRCSIM_SCHED_FIFO", "RRCSIM_MLOCKALL"
MCL_CURRENT, MCL_FUTURE = 1, 2

_status: dict[str, str] = {}


def try_sched_fifo(priority: int) -> str:
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, ValueError) as exc:
        return f"refused ({exc})"
    return f"granted (SCHED_FIFO {priority})"


def try_mlockall() -> str:
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        return f"refused ({os.strerror(ctypes.get_errno())})"
    return "granted"


def apply_from_environment() -> dict[str, str]:
    """Apply what the environment asks for (once per process); returns status()."""
    if _status:
        return status()
    prio = os.environ.get(SCHED_ENV, "")
    if prio not in ("", "0"):
        try:
            _status["sched_fifo"] = try_sched_fifo(int(prio))
        except ValueError:
            _status["sched_fifo"] = f"refused ({SCHED_ENV}={prio!r} is not an integer priority)"
    if os.environ.get(MLOCK_ENV, "") not in ("", "0"):
        _status["mlockall"] = try_mlockall()
    _status.setdefault("sched_fifo", "not asked")
    _status.setdefault("mlockall", "not asked")
    return status()


def status() -> dict[str, str]:
    return dict(_status)
