"""The 40 Hz motion controllers of the Multibus computer: PD (Eq. 3.1), computed torque
(Eq. 2.2) and Equivalent Computed Torque (Eq. 3.57).

Block (Drake style): discrete, period hc_s. State: the backward-difference history.
Input: desired joint angles q_d (rad) and the measurement (q rad, q' rad/s). Output: w_c
(rad/s, PD: into the analog velocity loops), Td (N m, computed torque: into a model-following
torque loop) or Tc (N m, ECT: into the RRC torque loops). M^ and Q^ come from the controller's
own Pinocchio model (link terms and payload estimate only, never motor or transmission inertia);
Q^ = h(q, q') + Bl q' (Coriolis, centrifugal, gravity and the link viscous friction of Eq. 2.1).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rrc_description.drive_params import DriveSet
from rrc_description.payload import Payload
from rrc_description.robot_model import build_model, inertia_matrix

from torque_loop_node.drive_tf import disturbance_scale

from .backward_difference import BackwardDifference

LAWS = ("pd", "ct", "ect")


class GainError(ValueError):
    """Controller gains or settings that cannot be used; the message names the parameter."""


@dataclass(frozen=True)
class ControllerGains:
    """kp (s^-1 for PD, s^-2 for CT/ECT), kd (s^-1), hc_s (s); feed-forward flags of Ch. 4.3.4."""

    kp: float
    kd: float = 0.0
    hc_s: float = 0.025
    use_acceleration: bool = True   # False: drop q_d''
    use_velocity: bool = True       # False: drop q_d' as well (only with use_acceleration False)

    def validate(self, law: str) -> None:
        if law not in LAWS:
            raise GainError(f"unknown control law {law!r}; choose one of {', '.join(LAWS)}")
        for name in ("kp", "hc_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise GainError(f"{law}: {name} must be positive and finite, got {value!r}")
        if law != "pd" and not (np.isfinite(self.kd) and self.kd > 0.0):
            raise GainError(f"{law}: kd must be positive and finite, got {self.kd!r}")
        if self.use_acceleration and not self.use_velocity:
            raise GainError(f"{law}: dropping q_d' while keeping q_d'' is not a thesis case")


PD_BASELINE = ControllerGains(kp=6.0, hc_s=0.025)           # Table 4.1
CT_BASELINE = ControllerGains(kp=200.0, kd=20.0, hc_s=0.025)  # Table 4.1 (ECT, CTCMF, CTDMF)


class MotionController:
    """One of the three laws, with its own model of the arm (payload estimate included)."""

    def __init__(self, law: str, gains: ControllerGains, drives: DriveSet, payload_estimate: Payload | None = None):
        gains.validate(law)
        self.law, self.gains, self.drives = law, gains, drives
        self.model = build_model(payload_estimate)
        self.data = self.model.createData()
        self.diff = BackwardDifference(gains.hc_s)
        v = drives.vector
        self._bl = v("Bl")
        self._scale = np.array([disturbance_scale(d) for d in drives.joints])  # S of Eq. 3.57 (Eqs. 3.55-3.56)
        self._motor_inertia = v("N") * v("Jm") / v("Kc")  # N Jm / Kc of Eq. 3.48
        self._motor_damping = v("N") * v("Bm") / v("Kc")  # N Bm / Kc of Eq. 3.49
        self.last_inertia_diag: np.ndarray | None = None

    @property
    def period_s(self) -> float:
        return self.gains.hc_s

    @property
    def output(self) -> str:
        return {"pd": "velocity", "ct": "torque_demand", "ect": "torque"}[self.law]

    def activate(self, q_d: np.ndarray) -> None:
        """Hand-over: seed the backward differences at q_d (at rest)."""
        self.diff.seed(q_d)

    def update(self, q_d: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """One control tick: command from desired q_d and measured q (rad), q' (rad/s)."""
        g = self.gains
        vel_d, acc_d = self.diff.update(q_d)
        if self.law == "pd":
            return g.kp * (q_d - q)                                            # Eq. 3.1
        if not g.use_acceleration:
            acc_d = np.zeros(7)
        if not g.use_velocity:
            vel_d = np.zeros(7)
        v = servo_acceleration(acc_d, vel_d, q_d, q, qd, g.kp, g.kd)
        m_hat = inertia_matrix(self.model, self.data, q)
        self.last_inertia_diag = np.diag(m_hat).copy()
        q_hat = pin.nonLinearEffects(self.model, self.data, q, qd) + self._bl * qd
        return model_based_command(self.law, m_hat, v, q_hat, self._scale, self._motor_inertia, self._motor_damping, qd)


# The laws' arithmetic, written once for any leading lane axes: MotionController.update calls
# them on (7,) vectors, ct_controller_node.lanes.ControllerLanes on (lanes, 7) arrays.
def servo_acceleration(acc_d, vel_d, q_d, q, qd, kp, kd) -> np.ndarray:
    """v = q_d'' + Kd (q_d' - q') + Kp (q_d - q) (rad/s^2) of Eqs. 2.2 and 3.57."""
    return acc_d + kd * (vel_d - qd) + kp * (q_d - q)


def model_based_command(law: str, m_hat, v, q_hat, scale, motor_inertia, motor_damping, qd) -> np.ndarray:
    """Td = M^ v + Q^ (law ct, Eq. 2.2) or Tc = S (M^ v + Q^) + (N Jm/Kc) v + (N Bm/Kc) q' (law
    ect, Eq. 3.57), N m. M^ v as a stacked product: per lane the same BLAS gemv as M^ @ v."""
    m_v = np.matmul(m_hat, v[..., None])[..., 0]
    if law == "ct":
        return m_v + q_hat                                                     # Eq. 2.2
    return scale * (m_v + q_hat) + motor_inertia * v + motor_damping * qd       # Eq. 3.57
