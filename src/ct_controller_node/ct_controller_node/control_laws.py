"""The 40 Hz motion controllers of the Multibus computer: PD (Eq. 3.1), computed torque
(Eq. 2.2) and Equivalent Computed Torque (Eq. 3.57).

Block (Drake style): discrete, period hc_s. State: the backward-difference history.
Input: desired joint angles q_d (rad) and the measurement (q rad, q' rad/s). Output: w_c
(rad/s, PD: into the analog velocity loops), Td (N m, computed torque: into a model-following
torque loop) or Tc (N m, ECT: into the RRC torque loops). M^ and Q^ come from the controller's
own Pinocchio model (link terms and payload estimate only, never motor or transmission inertia);
Q^ = h(q, q') + Bl q' (Coriolis, centrifugal, gravity and the link viscous friction of Eq. 2.1).
With a model of the gear-output Coulomb friction Fc (identified, issue 14), ECT adds the steady
Tc that overcomes it through the RRC loop: from the motor side (3.3-3.5) at rest with (3.13),
N Kc (Tc - Ts) = Ts + Fc sign(g'), the term Fc/(N Kc) sign, taken at the desired rate (the
backward difference of q_d, smoothed over FRICTION_FF_RAD_S) so that it does not chatter.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rrc_control.drive_tf import disturbance_scale
from rrc_control.gains import LAW_OUTPUT, ControllerGains
from rrc_description.drive_params import DriveSet
from rrc_description.payload import Payload
from rrc_description.robot_model import build_model, inertia_matrix

from .backward_difference import BackwardDifference

__all__ = [
    "FRICTION_FF_RAD_S",
    "MotionController",
    "servo_acceleration",
    "model_based_command",
    "friction_feed_forward",
]

# tanh(q_d'/w) for the friction feed-forward: 0.02 rad/s, the plant's own smoothing of sign(g').
FRICTION_FF_RAD_S = 0.02


class MotionController:
    """One of the three laws, with its own model of the arm (payload estimate included)."""

    def __init__(
        self,
        law: str,
        gains: ControllerGains,
        drives: DriveSet,
        payload_estimate: Payload | None = None,
        coulomb_nm=None,
    ):
        gains.validate(law)
        self.law, self.gains, self.drives = law, gains, drives
        self.model = build_model(payload_estimate)
        self.data = self.model.createData()
        self.diff = BackwardDifference(gains.hc_s)
        v = drives.vector
        self._bl = v("Bl")
        self._scale = np.array(
            [disturbance_scale(d) for d in drives.joints]
        )  # S of Eq. 3.57 (Eqs. 3.55-3.56)
        self._motor_inertia = v("N") * v("Jm") / v("Kc")  # N Jm / Kc of Eq. 3.48
        self._motor_damping = v("N") * v("Bm") / v("Kc")  # N Bm / Kc of Eq. 3.49
        fc = np.zeros(7) if coulomb_nm is None else np.asarray(coulomb_nm, dtype=float)
        self._friction_ff = (
            fc / (v("N") * v("Kc")) if np.any(fc > 0) else None
        )  # Fc/(N Kc), see the module docstring
        self.last_inertia_diag: np.ndarray | None = None

    @property
    def period_s(self) -> float:
        return self.gains.hc_s

    @property
    def output(self) -> str:
        return LAW_OUTPUT[self.law]

    def activate(self, q_d: np.ndarray) -> None:
        """Hand-over at rest: seed the backward differences at q_d (rad)."""
        self.diff.seed(q_d)

    def hand_over(self, stamp_ns: int, q_d: np.ndarray, heard=()) -> str:
        """Hand-over at the control instant stamp_ns (CONVENTIONS.md, "Controllers and switching"):
        seed the backward differences from the two desired samples heard just before it, when
        they are the path's last two instants (q_d' and q_d'' are then the path's own from the
        first tick, as if the law had run all along), else at rest at q_d. heard: (stamp ns,
        q_d rad) pairs. Returns how it was seeded ("from the desired path" or "at rest")."""
        period_ns = int(round(self.period_s * 1e9))
        hist = [(t, q) for t, q in heard if t < stamp_ns][-2:]
        if (
            len(hist) == 2
            and hist[1][0] == stamp_ns - period_ns
            and hist[0][0] == stamp_ns - 2 * period_ns
        ):
            (_, q2), (_, q1) = hist
            self.diff.seed(q1, (q1 - q2) / self.period_s)
            return "from the desired path"
        self.activate(q_d)
        return "at rest"

    def update(self, q_d: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """One control tick: command from desired q_d and measured q (rad), q' (rad/s)."""
        g = self.gains
        vel_d, acc_d = self.diff.update(q_d)
        rate_d = (
            vel_d  # the friction feed-forward keeps it when q_d' is not fed forward (no_acc_vel)
        )
        if self.law == "pd":
            return g.kp * (q_d - q)  # Eq. 3.1
        if not g.use_acceleration:
            acc_d = np.zeros(7)
        if not g.use_velocity:
            vel_d = np.zeros(7)
        v = servo_acceleration(acc_d, vel_d, q_d, q, qd, g.kp, g.kd)
        m_hat = inertia_matrix(self.model, self.data, q)
        self.last_inertia_diag = np.diag(m_hat).copy()
        q_hat = pin.nonLinearEffects(self.model, self.data, q, qd) + self._bl * qd
        out = model_based_command(
            self.law, m_hat, v, q_hat, self._scale, self._motor_inertia, self._motor_damping, qd
        )
        if self.law == "ect" and self._friction_ff is not None:
            out = out + friction_feed_forward(self._friction_ff, rate_d)
        return out


# The laws' arithmetic, written once for any leading lane axes: MotionController.update calls
# them on (7,) vectors, ct_controller_node.lanes.ControllerLanes on (lanes, 7) arrays.
def servo_acceleration(acc_d, vel_d, q_d, q, qd, kp, kd) -> np.ndarray:
    """v = q_d'' + Kd (q_d' - q') + Kp (q_d - q) (rad/s^2) of Eqs. 2.2 and 3.57."""
    return acc_d + kd * (vel_d - qd) + kp * (q_d - q)


def model_based_command(
    law: str, m_hat, v, q_hat, scale, motor_inertia, motor_damping, qd
) -> np.ndarray:
    """Td = M^ v + Q^ (law ct, Eq. 2.2) or Tc = S (M^ v + Q^) + (N Jm/Kc) v + (N Bm/Kc) q' (law
    ect, Eq. 3.57), N m. M^ v as a stacked product: per lane the same BLAS gemv as M^ @ v."""
    m_v = np.matmul(m_hat, v[..., None])[..., 0]
    if law == "ct":
        return m_v + q_hat  # Eq. 2.2
    return scale * (m_v + q_hat) + motor_inertia * v + motor_damping * qd  # Eq. 3.57


def friction_feed_forward(friction_ff, rate_d) -> np.ndarray:
    """ECT's Coulomb feed-forward (N m of Tc): Fc/(N Kc) tanh(q_d'/w), from the identified Fc
    (rrc_control.case model_coulomb_nm; q_d' kept even when it is not fed forward)."""
    return friction_ff * np.tanh(rate_d / FRICTION_FF_RAD_S)
