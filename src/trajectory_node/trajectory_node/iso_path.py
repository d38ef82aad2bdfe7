"""The ISO 9283 test path of the thesis (SPEC section 7, Ch. 4.2) in the reference's base frame.

In the cube's diagonal plane spanned by u = (1, 0, 0) and v = (0, 1, 1)/sqrt(2) through the
circle centre C = (0, -0.2, 1.2) m, with in-plane coordinates p = C + a u + b v:
- the ISO square has side 2r = 1.0 m, centred at C, so the circle of radius r = 0.5 m touches
  each edge at its middle: the path is continuous in position and, run counter-clockwise, in
  direction where the corner section joins the circle;
- we use the square's lower corner K = (r, -r) = (0.5, -0.554, 0.846) m: its upper corners lie
  beyond the arm's reach with the tool held upright (the circle's top is already at 1.55 m);
- start S = (0, -r): the middle of the bottom edge (the circle's lowest point); settle 5 s;
- cornering section: along the bottom edge to K, turn 90 deg, up the right edge to P0 = (r, 0)
  (0.25 m/s); CO is measured from K on (over the second edge);
- the circle: counter-clockwise from P0, n repetitions. Its speed is 0.25 m/s rounded so that one
  revolution is a whole number m of command periods (m = 503 at 40 Hz: 0.2498 m/s), so every
  repetition has the same m commanded points.
Tool orientation R = I throughout (tool z up, "parallel to the base frame").
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

__all__ = [
    "CENTRE_M",
    "RADIUS_M",
    "U",
    "V",
    "SPEED_M_S",
    "SETTLE_S",
    "PathSpec",
    "PathPoint",
    "in_plane",
    "segments",
    "cartesian_points",
]

CENTRE_M = np.array([0.0, -0.2, 1.2])
RADIUS_M = 0.5
U = np.array([1.0, 0.0, 0.0])
V = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
SPEED_M_S = 0.25
SETTLE_S = 5.0


@dataclass(frozen=True)
class PathSpec:
    """hc_s command period (s), repetitions of the circle, nominal speed (m/s), settle time (s)."""

    hc_s: float = 0.025
    repetitions: int = 5
    speed_m_s: float = SPEED_M_S
    settle_s: float = SETTLE_S

    def validate(self) -> None:
        if not (self.hc_s > 0 and math.isfinite(self.hc_s)):
            raise ValueError(f"path: hc_s must be positive, got {self.hc_s!r}")
        if not (isinstance(self.repetitions, int) and self.repetitions >= 1):
            raise ValueError(
                f"path: repetitions must be an integer >= 1, got {self.repetitions!r}"
            )
        if not (self.speed_m_s > 0 and math.isfinite(self.speed_m_s)):
            raise ValueError(f"path: speed must be positive, got {self.speed_m_s!r}")
        if not (self.settle_s >= 0):
            raise ValueError(f"path: settle time must be >= 0, got {self.settle_s!r}")

    @property
    def circle_points(self) -> int:
        """m: command periods per revolution."""
        return max(8, round(2 * math.pi * RADIUS_M / (self.speed_m_s * self.hc_s)))

    @property
    def edge_points(self) -> int:
        return max(1, round(2 * RADIUS_M / 2 / (self.speed_m_s * self.hc_s)))


@dataclass(frozen=True)
class PathPoint:
    """Sample k at t_s (s): tool position p (m), rotation R, and its segment."""

    k: int
    t_s: float
    p: np.ndarray
    segment: str  # settle | edge1 | corner | circle
    repetition: int  # 1..n on the circle, 0 elsewhere
    index_in_rep: int  # 0..m-1 on the circle


def in_plane(a: float, b: float) -> np.ndarray:
    return CENTRE_M + a * U + b * V


def segments(spec: PathSpec) -> dict:
    """Sample index ranges [start, stop) of each segment (for /run_info and the metrics)."""
    n_settle = round(spec.settle_s / spec.hc_s)
    n_edge = spec.edge_points
    m = spec.circle_points
    out = {"settle": (0, n_settle + 1), "edge1": (n_settle + 1, n_settle + 1 + n_edge)}
    out["corner"] = (out["edge1"][1], out["edge1"][1] + n_edge)
    c0 = out["corner"][1]
    out["circle"] = (c0, c0 + m * spec.repetitions)
    return out


def cartesian_points(spec: PathSpec) -> Iterator[PathPoint]:
    """The commanded tool positions, one per command period, in order."""
    spec.validate()
    seg = segments(spec)
    n_edge, m = spec.edge_points, spec.circle_points
    r = RADIUS_M
    k = 0
    for _ in range(*seg["settle"]):
        yield PathPoint(k, k * spec.hc_s, in_plane(0.0, -r), "settle", 0, 0)
        k += 1
    for i in range(1, n_edge + 1):  # S -> K along +u, K reached at the last sample
        yield PathPoint(k, k * spec.hc_s, in_plane(r * i / n_edge, -r), "edge1", 0, 0)
        k += 1
    for i in range(1, n_edge + 1):  # K -> P0 along +v
        yield PathPoint(k, k * spec.hc_s, in_plane(r, -r + r * i / n_edge), "corner", 0, 0)
        k += 1
    for rep in range(1, spec.repetitions + 1):
        for i in range(1, m + 1):  # counter-clockwise from P0: (r cos th, r sin th)
            th = 2 * math.pi * i / m
            yield PathPoint(
                k,
                k * spec.hc_s,
                in_plane(r * math.cos(th), r * math.sin(th)),
                "circle",
                rep,
                i - 1,
            )
            k += 1
