"""What each node of a running graph costs: its process's CPU time (user + system, psutil),
sampled by bring-up while it waits, and read between two wall-clock instants (the plant's t = 0
and its end), so start-up and teardown are left out.

Resolution: the samples' spacing (bring-up polls every 50 ms) and the kernel's clock tick
(10 ms); over a graph run of a few seconds that is a few per cent of a node's figure.
"""

from __future__ import annotations

import bisect
import time

import psutil

__all__ = ["CpuSamples"]


class CpuSamples:
    """`sample(procs)` records (wall Unix s, CPU s) for each (name, pid); `between(t0, t1)`
    gives each name's CPU seconds from the last sample at or before t0 to the first at or after
    t1 (the nearest there is where none lies beyond)."""

    def __init__(self):
        self.series: dict[str, tuple[list[float], list[float]]] = {}

    def sample(self, procs: list[tuple[str, int]]) -> None:
        for name, pid in procs:
            try:
                cpu = psutil.Process(pid).cpu_times()
            except (psutil.NoSuchProcess, psutil.ZombieProcess, psutil.AccessDenied):
                continue  # it has ended: its last sample stands
            walls, cpus = self.series.setdefault(name, ([], []))
            walls.append(time.time())
            cpus.append(cpu.user + cpu.system)

    def between(self, t0: float, t1: float) -> dict[str, float]:
        out = {}
        for name, (walls, cpus) in self.series.items():
            if not walls:
                continue
            i0 = max(bisect.bisect_right(walls, t0) - 1, 0)
            i1 = min(bisect.bisect_left(walls, t1), len(walls) - 1)
            out[name] = max(cpus[i1] - cpus[i0], 0.0)
        return out
