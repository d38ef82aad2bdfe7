"""The poses a metrics node keeps until it scores the run, compactly: what a long run must not
grow by.

A dict of stamp -> 7-tuple costs ~400 bytes a pose (key, tuple, seven float objects): a 10-minute
soak grew the metrics node by 45% (75 -> 109 MB; `rrcsim soak`). Once the path's period is
known (its /run_info), a pose at a multiple of it is one row of a float64 array (56 bytes), grown
by doubling, with a mask of the rows present; any other stamp (before /run_info, or off the
period's grid, as a foreign publisher may send) stays in a dict. Reads give the same 7 floats.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PoseTable"]


class PoseTable:
    """stamp ns -> pose (x, y, z m, qx, qy, qz, qw), the mapping's `in`, `[]`, `[] =` and len."""

    def __init__(self):
        self.period_ns: int | None = None
        self._rows = np.empty((0, 7))
        self._present = np.zeros(0, dtype=bool)
        self._count = 0
        self._other: dict[int, tuple[float, ...]] = {}

    def set_period(self, period_ns: int) -> None:
        """The grid the path's instants lie on; poses kept so far move onto it."""
        if self.period_ns is not None or period_ns <= 0:
            return
        self.period_ns = period_ns
        kept, self._other = self._other, {}
        for stamp, pose in kept.items():
            self[stamp] = pose

    def _row(self, stamp: int) -> int | None:
        if self.period_ns is None or stamp < 0 or stamp % self.period_ns:
            return None
        return stamp // self.period_ns

    def __contains__(self, stamp: int) -> bool:
        k = self._row(stamp)
        if k is None:
            return stamp in self._other
        return k < len(self._present) and bool(self._present[k])

    def __getitem__(self, stamp: int) -> tuple[float, ...]:
        k = self._row(stamp)
        if k is None:
            return self._other[stamp]
        if not (k < len(self._present) and self._present[k]):
            raise KeyError(stamp)
        return tuple(self._rows[k].tolist())

    def __setitem__(self, stamp: int, pose) -> None:
        k = self._row(stamp)
        if k is None:
            self._other[stamp] = tuple(pose)
            return
        if k >= len(self._present):
            size = max(k + 1, 2 * len(self._present), 1024)
            rows, present = np.empty((size, 7)), np.zeros(size, dtype=bool)
            rows[: len(self._rows)] = self._rows
            present[: len(self._present)] = self._present
            self._rows, self._present = rows, present
        self._count += not self._present[k]
        self._rows[k] = pose
        self._present[k] = True

    def __len__(self) -> int:
        return self._count + len(self._other)
