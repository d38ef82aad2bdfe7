"""Desired velocity and acceleration from desired positions by backward differences (Eqs.
3.58-3.59).

The path is not known ahead (the thesis's teleoperation case), so at each control tick n:
q_d'[n] = (q_d[n] - q_d[n-1]) / hc  and  q_d''[n] = (q_d'[n] - q_d'[n-1]) / hc.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BackwardDifference"]


class BackwardDifference:
    """State: the previous q_d (rad) and q_d' (rad/s). Sampled at period hc_s (s)."""

    def __init__(self, hc_s: float):
        if not hc_s > 0.0:
            raise ValueError(f"hc must be positive, got {hc_s!r} s")
        self.hc_s = hc_s
        self._q_prev: np.ndarray | None = None
        self._v_prev: np.ndarray | None = None

    def seed(self, q_d: np.ndarray, qd_d: np.ndarray | None = None) -> None:
        """Hand-over: start the history at q_d (rad) moving at qd_d (rad/s, default at rest),
        so the first update yields no spurious velocity or acceleration spike."""
        self._q_prev = np.array(q_d, dtype=float)
        self._v_prev = np.zeros_like(self._q_prev) if qd_d is None else np.array(qd_d, dtype=float)

    def update(self, q_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return (q_d' rad/s, q_d'' rad/s^2) for the new sample q_d (rad)."""
        q_d = np.asarray(q_d, dtype=float)
        if self._q_prev is None:
            self.seed(q_d)
        v = (q_d - self._q_prev) / self.hc_s
        a = (v - self._v_prev) / self.hc_s
        self._q_prev, self._v_prev = q_d.copy(), v
        return v, a
