"""What each node of a running graph costs: its process's CPU time (user + system, psutil) and
resident memory, sampled by bring-up while it waits, and read between two wall-clock instants
(the plant's t = 0 and its end), so start-up and teardown are left out.

Resolution: the samples' spacing (bring-up polls every 50 ms) and the kernel's clock tick
(10 ms); over a graph run of a few seconds that is a few per cent of a node's figure.
"""

from __future__ import annotations

import bisect
import time

import psutil

__all__ = ["CpuSamples"]


class CpuSamples:
    """`sample(procs)` records (wall Unix s, CPU s, RSS MB) for each (name, pid); `between(t0, t1)`
    gives each name's CPU seconds from the last sample at or before t0 to the first at or after
    t1 (the nearest there is where none lies beyond)."""

    def __init__(self):
        # name -> (wall Unix s, CPU s, resident memory MB), one entry of each per sample
        self.series: dict[str, tuple[list[float], list[float], list[float]]] = {}

    def sample(self, procs: list[tuple[str, int]]) -> None:
        for name, pid in procs:
            try:
                process = psutil.Process(pid)
                cpu, rss = process.cpu_times(), process.memory_info().rss
            except (psutil.NoSuchProcess, psutil.ZombieProcess, psutil.AccessDenied):
                continue  # it has ended: its last sample stands
            walls, cpus, rsses = self.series.setdefault(name, ([], [], []))
            walls.append(time.time())
            cpus.append(cpu.user + cpu.system)
            rsses.append(rss / 1e6)

    def memory(self, t0: float, t1: float, settle_s: float = 60.0) -> dict[str, dict]:
        """Each name's resident memory (MB) settle_s after t0 (or at t1, if sooner) and at t1,
        and its growth in between (%, of the first): a leak shows as growth once start-up's
        allocations are done."""
        out = {}
        for name, (walls, _, rss) in self.series.items():
            if not walls:
                continue
            # a run shorter than settle_s: its end stands for both
            i1 = min(bisect.bisect_left(walls, t1), len(walls) - 1)
            i0 = min(bisect.bisect_left(walls, min(t0 + settle_s, t1)), i1)
            first, last = rss[i0], rss[i1]
            out[name] = {
                "rss_settled_mb": round(first, 1),
                "rss_end_mb": round(last, 1),
                "rss_max_mb": round(max(rss[i0 : i1 + 1]), 1),
                "growth_pct": round(100.0 * (last - first) / first, 2) if first else None,
            }
        return out

    def between(self, t0: float, t1: float) -> dict[str, float]:
        out = {}
        for name, (walls, cpus, _) in self.series.items():
            if not walls:
                continue
            i0 = max(bisect.bisect_right(walls, t0) - 1, 0)
            i1 = min(bisect.bisect_left(walls, t1), len(walls) - 1)
            out[name] = max(cpus[i1] - cpus[i0], 0.0)
        return out
