"""Recursive pseudo-inverse-Jacobian inverse kinematics of the 7-DOF arm (SPEC section 7).

Each new Cartesian point is reached from the previous joint solution by Newton steps
  dq = J+ e + (I - J+ J) z,   e = [p_d - p(q); log3(R_d R(q)^T)]  (base-frame twist error),
with the 6x7 frame Jacobian of `tool0` in the base-aligned frame (Pinocchio). The redundancy is
resolved explicitly: z = -k hc (q - q_ref) = -(k hc/2) grad H, H = |q - q_ref|^2, a pull towards a
reference posture (the path's start posture, chosen away from the reference's singularities and
the joint limits), so the elbow and wrist stay where they started instead of drifting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rrc_description import k1607_reference as ref
from rrc_description.robot_model import TOOL_FRAME

__all__ = [
    "POSITION_TOL_M",
    "ORIENTATION_TOL_RAD",
    "REACHED_TOL_M",
    "REACHED_TOL_RAD",
    "PathError",
    "IkSettings",
    "RecursiveIk",
    "singular_margins",
]

POSITION_TOL_M = 1e-10  # Newton stops here
ORIENTATION_TOL_RAD = 1e-10
REACHED_TOL_M = 1e-6  # a point whose residual stays above this is unreachable
REACHED_TOL_RAD = 1e-6


class PathError(ValueError):
    """A path that cannot be run; the message names the point, its time and the joint if any."""


@dataclass(frozen=True)
class IkSettings:
    max_iterations: int = 20
    # rate (1/s) at which the posture error decays in the null space: 2 1/s (0.05 per 40 Hz
    # point) pulls back within ~0.5 s without fighting the task; per point it is rate * period
    nullspace_rate_per_s: float = 2.0
    damping: float = (
        1e-8  # Tikhonov term of the pseudo-inverse (m^2): regularises only near singularities
    )


class RecursiveIk:
    """Stateful solver: `solve(p, R)` starts from the last solution (the recursive scheme)."""

    def __init__(
        self,
        model: pin.Model,
        q_start: np.ndarray,
        q_min: np.ndarray,
        q_max: np.ndarray,
        q_ref: np.ndarray | None = None,
        settings: IkSettings = IkSettings(),
        period_s: float = 0.025,
    ):
        self.model, self.data = model, model.createData()
        self.frame = model.getFrameId(TOOL_FRAME)
        self.q = np.asarray(q_start, dtype=float).copy()
        self.q_min, self.q_max = q_min, q_max
        self.q_ref = self.q.copy() if q_ref is None else np.asarray(q_ref, dtype=float)
        self.range = q_max - q_min
        self.settings = settings
        self.period_s = period_s

    def pose(self, q: np.ndarray) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.frame]

    def error(self, q: np.ndarray, p_d: np.ndarray, r_d: np.ndarray) -> np.ndarray:
        pose = self.pose(q)
        return np.concatenate([p_d - pose.translation, pin.log3(r_d @ pose.rotation.T)])

    def solve(self, p_d: np.ndarray, r_d: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Joint angles (rad) for tool position p_d (m) and rotation r_d; returns (q, |dp| m, |dR|
        rad)."""
        q = self.q.copy()
        s = self.settings
        for it in range(s.max_iterations):
            e = self.error(q, p_d, r_d)
            if (
                np.linalg.norm(e[:3]) < POSITION_TOL_M
                and np.linalg.norm(e[3:]) < ORIENTATION_TOL_RAD
            ):
                break
            jac = pin.computeFrameJacobian(
                self.model, self.data, q, self.frame, pin.LOCAL_WORLD_ALIGNED
            )
            jjt = jac @ jac.T + s.damping * np.eye(6)
            j_pinv = jac.T @ np.linalg.solve(jjt, np.eye(6))
            q = q + j_pinv @ e
            if it == 0:  # the posture pull once per point, in the null space of the task
                q = q + (np.eye(7) - j_pinv @ jac) @ (
                    -s.nullspace_rate_per_s * self.period_s * (q - self.q_ref)
                )
        e = self.error(q, p_d, r_d)
        self.q = q
        return q, float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))


def singular_margins(q: np.ndarray) -> dict[str, float]:
    """Distance (rad) of q from each of the reference's singular regions (negative inside)."""
    return {
        "joint_3": abs(abs(q[2]) - np.pi / 2) - ref.SINGULAR_Q3_MARGIN_RAD,
        "joint_4": abs(q[3]) - ref.SINGULAR_Q4_RAD,
        "joint_6": abs(q[5]) - ref.SINGULAR_Q6_RAD,
    }
