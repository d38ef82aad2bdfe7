"""ISO 9283 path measures of the thesis (SPEC section 7, Eqs. 4.1-4.7).

Inputs are plain arrays in SI (m, rotation matrices); results are in the thesis's units
(mm and 10^-3 rad) under the keys used everywhere: CO_mm, Linf_T_mm, L2_T_mm, Linf_O_mrad,
L2_O_mrad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "KEYS",
    "MetricsError",
    "rotation_angle",
    "quaternion_matrix",
    "orientation_error",
    "PathSamples",
    "cornering_overshoot_mm",
    "circle_metrics",
    "iso_metrics",
    "score_path",
]

KEYS = ("L2_T_mm", "Linf_T_mm", "L2_O_mrad", "Linf_O_mrad", "CO_mm")


class MetricsError(ValueError):
    """Inputs the metrics cannot be computed from; the message says which and why."""


def rotation_angle(r: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation matrices r (..., 3, 3): the angle-axis magnitude.

    atan2(|axis * sin|, cos) from the skew and trace parts is accurate near 0 and near pi,
    where acos((trace - 1)/2) loses half the digits.
    """
    r = np.asarray(r, dtype=float)
    skew = np.stack(
        [r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]],
        axis=-1,
    )
    sin2 = np.linalg.norm(skew, axis=-1)  # 2 sin(angle)
    cos2 = np.trace(r, axis1=-2, axis2=-1) - 1.0  # 2 cos(angle)
    return np.arctan2(sin2, cos2)


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix of a unit quaternion (as geometry_msgs carries orientations)."""
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def orientation_error(r_cmd: np.ndarray, r_act: np.ndarray) -> np.ndarray:
    """alpha_j = angle of R_c,j^T R_j (rad) for stacks of rotation matrices (n, 3, 3)."""
    return rotation_angle(np.einsum("nji,njk->nik", r_cmd, r_act))


@dataclass(frozen=True)
class PathSamples:
    """Commanded and actual tool positions p (n, 3) m and rotations R (n, 3, 3) at the same
    instants."""

    p_cmd: np.ndarray
    p_act: np.ndarray
    r_cmd: np.ndarray
    r_act: np.ndarray

    def check(self) -> None:
        n = len(self.p_cmd)
        for name in ("p_cmd", "p_act"):
            if getattr(self, name).shape != (n, 3):
                raise MetricsError(
                    f"{name} must have shape ({n}, 3), got {getattr(self, name).shape}"
                )
        for name in ("r_cmd", "r_act"):
            if getattr(self, name).shape != (n, 3, 3):
                raise MetricsError(
                    f"{name} must have shape ({n}, 3, 3), got {getattr(self, name).shape}"
                )
        for name in ("p_cmd", "p_act", "r_cmd", "r_act"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise MetricsError(f"{name} holds NaN or Inf")


def cornering_overshoot_mm(corner: PathSamples) -> float:
    """CO = max_i |c_i - x_i| over the samples from the corner on (Eq. 4.1), mm."""
    corner.check()
    if len(corner.p_cmd) == 0:
        raise MetricsError("cornering section is empty")
    return float(np.linalg.norm(corner.p_cmd - corner.p_act, axis=1).max() * 1e3)


def circle_metrics(repetitions: list[PathSamples]) -> dict[str, float]:
    """L_inf(T), L2(T), L_inf(O), L2(O) over n repetitions of the same m commanded points
    (Eqs. 4.2, 4.4-4.7): positions and orientation angles are averaged over repetitions first."""
    if not repetitions:
        raise MetricsError("no circle repetitions to score")
    m = len(repetitions[0].p_cmd)
    if m == 0:
        raise MetricsError("circle repetitions are empty")
    for k, rep in enumerate(repetitions):
        rep.check()
        if len(rep.p_cmd) != m:
            raise MetricsError(
                f"repetition {k + 1} has {len(rep.p_cmd)} points, repetition 1 has {m}"
            )
    c = repetitions[0].p_cmd
    x_bar = np.mean([rep.p_act for rep in repetitions], axis=0)
    dev = np.linalg.norm(c - x_bar, axis=1)
    alpha_bar = np.mean([orientation_error(rep.r_cmd, rep.r_act) for rep in repetitions], axis=0)
    return {
        "L2_T_mm": float(np.sqrt(np.mean(dev**2)) * 1e3),
        "Linf_T_mm": float(dev.max() * 1e3),
        "L2_O_mrad": float(np.sqrt(np.mean(alpha_bar**2)) * 1e3),
        "Linf_O_mrad": float(np.abs(alpha_bar).max() * 1e3),
    }


def iso_metrics(corner: PathSamples, repetitions: list[PathSamples]) -> dict[str, float]:
    """All five measures, keyed as KEYS."""
    out = circle_metrics(repetitions)
    out["CO_mm"] = cornering_overshoot_mm(corner)
    return {k: out[k] for k in KEYS}


def score_path(
    p_cmd: np.ndarray,
    p_act: np.ndarray,
    r_cmd: np.ndarray,
    r_act: np.ndarray,
    segments: dict,
    circle_points: int,
    repetitions: int,
) -> dict[str, float]:
    """The five measures of a whole ISO run sampled at the command instants (index k = t/hc).

    `segments` maps edge1/corner/circle to [start, stop) sample ranges (trajectory_node's
    /run_info); the cornering section runs from the corner point (last sample of edge1) to the
    end of the second edge; the circle is cut into `repetitions` runs of `circle_points`.
    """
    k0, k1 = segments["edge1"][1] - 1, segments["corner"][1]
    c0 = segments["circle"][0]
    need = c0 + circle_points * repetitions
    if len(p_act) < need:
        raise MetricsError(f"run has {len(p_act)} samples, the path needs {need}")
    corner = PathSamples(p_cmd[k0:k1], p_act[k0:k1], r_cmd[k0:k1], r_act[k0:k1])
    reps = [
        PathSamples(
            *(
                a[c0 + i * circle_points : c0 + (i + 1) * circle_points]
                for a in (p_cmd, p_act, r_cmd, r_act)
            )
        )
        for i in range(repetitions)
    ]
    return iso_metrics(corner, reps)
