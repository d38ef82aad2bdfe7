"""The ISO path in joint space: the Cartesian points of ``iso_path`` through ``RecursiveIk``.

`plan()` gives the precomputed table; `StreamingPath` yields one point per call from the same
code (the teleoperation case: the path is not known ahead). Either refuses, before anything
moves, a point that cannot be reached, a joint limit that would be crossed or a singular
configuration, naming the point, its time and the joint.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rrc_description import k1607_reference, robot_model
from rrc_description.drive_params import DriveSet
from rrc_description.robot_model import build_model
from rrc_description.urdf_builder import URDF_PATH

from . import inverse_kinematics, iso_path
from .inverse_kinematics import (
    REACHED_TOL_M,
    REACHED_TOL_RAD,
    PathError,
    RecursiveIk,
    singular_margins,
)
from .iso_path import PathPoint, PathSpec, cartesian_points, segments
from .path_cache import cached_table, module_constants, source_digest

__all__ = [
    "START_POSTURE",
    "TOOL_ROTATION",
    "LIMIT_MARGIN_RAD",
    "JointPath",
    "StreamingPath",
    "plan",
]

# Start posture at S with R = I, found by a seeded search (200 random seeds within the limits,
# keeping the IK solution whose whole path stays farthest from the reference's singular regions
# and the joint limits: 0.19 rad at worst, at joint 4). It is also the null-space reference.
START_POSTURE = np.array([0.3068, -0.6529, 0.8662, 2.0579, 0.4814, -1.5949, -1.0456])
TOOL_ROTATION = np.eye(3)
# Stay this far (rad) inside the safety limits and outside the singular regions.
LIMIT_MARGIN_RAD = 0.02


@dataclass(frozen=True)
class JointPath:
    """t_s (n,), p_m (n, 3) commanded tool positions, q (n, 7) rad, with the segment layout."""

    spec: PathSpec
    t_s: np.ndarray
    p_m: np.ndarray
    q: np.ndarray
    segment_ranges: dict

    def desired(self, t_s: float) -> np.ndarray:
        """q_d at command instant t_s (the held value after the last point)."""
        k = min(int(round(t_s / self.spec.hc_s)), len(self.q) - 1)
        return self.q[k]

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1]) + self.spec.hc_s


class StreamingPath:
    """One IK-solved point per `next()`; raises PathError naming point, time and joint."""

    def __init__(self, spec: PathSpec, drives: DriveSet, q_start: np.ndarray = START_POSTURE):
        self.spec = spec
        self.model = build_model()
        self.q_min, self.q_max = drives.vector("q_min"), drives.vector("q_max")
        self.ik = RecursiveIk(
            self.model, q_start, self.q_min, self.q_max, q_ref=q_start, period_s=spec.hc_s
        )
        self._points = cartesian_points(spec)

    def __iter__(self):
        return self

    def __next__(self) -> tuple[PathPoint, np.ndarray]:
        point = next(self._points)
        q, err_p, err_r = self.ik.solve(point.p, TOOL_ROTATION)
        where = (
            f"path point {point.k} ({point.segment}) at t={point.t_s:.3f} s, "
            f"p={np.round(point.p, 4).tolist()} m"
        )
        if err_p > REACHED_TOL_M or err_r > REACHED_TOL_RAD:
            raise PathError(f"{where}: unreachable, IK residual {err_p:.3g} m / {err_r:.3g} rad")
        for j in range(7):
            if q[j] < self.q_min[j] + LIMIT_MARGIN_RAD or q[j] > self.q_max[j] - LIMIT_MARGIN_RAD:
                raise PathError(
                    f"{where}: joint_{j + 1} would reach {q[j]:.4f} rad, limits "
                    f"[{self.q_min[j]:g}, {self.q_max[j]:g}]"
                )
        for joint, margin in singular_margins(q).items():
            if margin < LIMIT_MARGIN_RAD:
                raise PathError(
                    f"{where}: singular configuration at {joint} (q = {np.round(q, 4).tolist()})"
                )
        return point, q.copy()


def plan(spec: PathSpec, drives: DriveSet, q_start: np.ndarray = START_POSTURE) -> JointPath:
    """The whole path, solved and checked before the arm moves (read back from the path cache
    when these inputs were planned before: path_cache)."""
    q_start = np.asarray(q_start, dtype=float)
    q_min, q_max = drives.vector("q_min"), drives.vector("q_max")
    key = (
        repr(spec).encode(),
        q_start.tobytes(),
        q_min.tobytes(),
        q_max.tobytes(),
        source_digest(
            __file__,
            inverse_kinematics.__file__,
            iso_path.__file__,
            robot_model.__file__,
            k1607_reference.__file__,
            str(URDF_PATH),
        ),
        module_constants(sys.modules[__name__], inverse_kinematics, iso_path, k1607_reference),
        f"numpy {np.__version__} pinocchio {pin.__version__}".encode(),
    )
    table = cached_table("iso_joint_path", key, lambda: _solve(spec, drives, q_start))
    return JointPath(
        spec, table[:, 0].copy(), table[:, 1:4].copy(), table[:, 4:].copy(), segments(spec)
    )


def _solve(spec: PathSpec, drives: DriveSet, q_start: np.ndarray) -> np.ndarray:
    """[t_s, p_m (3), q rad (7)] at each point, through the IK (raises PathError)."""
    rows = [
        np.concatenate(([point.t_s], point.p, q))
        for point, q in StreamingPath(spec, drives, q_start)
    ]
    return np.array(rows)
