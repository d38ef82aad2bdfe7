"""The 40 Hz motion laws of many lanes at one control instant (issue 12): `MotionController.update`
lane-vectorised.

What it is: lanes, each a `MotionController` built and activated as a single run's (any law,
gains, payload estimate, drive model), updated together: the backward differences (Eqs.
3.58-3.59) and the laws' arithmetic (control_laws.py's `servo_acceleration` and
`model_based_command`) on (lanes, 7) arrays; the link model M^(q) (CRBA) and h^(q, q') (RNEA)
stay one Pinocchio call per lane on that lane's own model. Every lane's command equals its
controller's `update` bit for bit (tests/test_lanes.py, through the closed loop). What it is not:
a new law. `write_back(row)` leaves a lane's controller as its own update would have.
Rows are the active lanes; `drop` removes rows as lanes leave.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from rrc_description.robot_model import symmetric_from_upper

from .control_laws import (
    MotionController,
    friction_feed_forward,
    model_based_command,
    servo_acceleration,
)

__all__ = ["ControllerLanes"]


class ControllerLanes:
    """State per row: q_d[n-1] (rad) and q_d'[n-1] (rad/s) of each lane's backward difference.
    Input per instant: q_d, q (rad) and q' (rad/s), one row per lane. Output: each lane's command
    in its law's unit (w_c rad/s, Td or Tc N m); `last_inertia_diag` (kg m^2) as the controllers'.
    """

    def __init__(self, controllers: Sequence[MotionController]):
        self.controllers = list(controllers)
        for c in self.controllers:
            if c.diff._q_prev is None:
                raise ValueError("activate every controller before it joins the lanes")
        col = lambda values: np.array(values, dtype=float)[:, None]  # noqa: E731
        g = [c.gains for c in self.controllers]
        self._rows = {
            "q_prev": np.array([c.diff._q_prev for c in self.controllers]),
            "v_prev": np.array([c.diff._v_prev for c in self.controllers]),
            "hc": col([c.diff.hc_s for c in self.controllers]),
            "kp": col([x.kp for x in g]),
            "kd": col([x.kd for x in g]),
            "use_acc": np.array([x.use_acceleration for x in g]),
            "use_vel": np.array([x.use_velocity for x in g]),
            "bl": np.array([c._bl for c in self.controllers]),
            "scale": np.array([c._scale for c in self.controllers]),
            "motor_inertia": np.array([c._motor_inertia for c in self.controllers]),
            "motor_damping": np.array([c._motor_damping for c in self.controllers]),
            "friction_ff": np.array(
                [
                    np.zeros(7) if c._friction_ff is None else c._friction_ff
                    for c in self.controllers
                ]
            ),
            "has_ff": np.array([c._friction_ff is not None for c in self.controllers]),
            "inertia_diag": np.full((len(self.controllers), 7), np.nan),
        }
        self._lanes = np.arange(len(self.controllers))

    def update(self, q_d: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """One control instant of every active lane (rows as in `drop`)."""
        rows = self._rows
        vel_d = (q_d - rows["q_prev"]) / rows["hc"]  # BackwardDifference.update
        acc_d = (vel_d - rows["v_prev"]) / rows["hc"]
        rows["q_prev"], rows["v_prev"] = q_d.copy(), vel_d
        out = np.empty_like(q_d)
        laws = [self.controllers[lane].law for lane in self._lanes]
        for law in set(laws):
            r = np.array([i for i, x in enumerate(laws) if x == law])
            if law == "pd":
                out[r] = rows["kp"][r] * (q_d[r] - q[r])  # Eq. 3.1
                continue
            acc = np.where(rows["use_acc"][r, None], acc_d[r], 0.0)
            vel = np.where(rows["use_vel"][r, None], vel_d[r], 0.0)
            v = servo_acceleration(acc, vel, q_d[r], q[r], qd[r], rows["kp"][r], rows["kd"][r])
            models = [self.controllers[self._lanes[i]] for i in r]
            m_hat = symmetric_from_upper(
                np.array([pin.crba(c.model, c.data, qi) for c, qi in zip(models, q[r])])
            )
            rows["inertia_diag"][r] = np.diagonal(m_hat, axis1=-2, axis2=-1)
            nle = np.array(
                [
                    pin.nonLinearEffects(c.model, c.data, qi, vi)
                    for c, qi, vi in zip(models, q[r], qd[r])
                ]
            )
            q_hat = nle + rows["bl"][r] * qd[r]
            out[r] = model_based_command(
                law,
                m_hat,
                v,
                q_hat,
                rows["scale"][r],
                rows["motor_inertia"][r],
                rows["motor_damping"][r],
                qd[r],
            )
            ff = r[rows["has_ff"][r]] if law == "ect" else r[:0]
            if ff.size:  # as MotionController.update: only lanes whose model carries friction
                out[ff] = out[ff] + friction_feed_forward(rows["friction_ff"][ff], vel_d[ff])
        return out

    @property
    def inertia_diag(self) -> np.ndarray:
        """diag M^(q) (kg m^2) of every row's last update, as
        MotionController.last_inertia_diag."""
        return self._rows["inertia_diag"].copy()

    def write_back(self, row: int) -> MotionController:
        """The row's controller with the lanes' state (its differences, last inertia diagonal)."""
        c = self.controllers[self._lanes[row]]
        c.diff._q_prev, c.diff._v_prev = (
            self._rows["q_prev"][row].copy(),
            self._rows["v_prev"][row].copy(),
        )
        if not np.isnan(self._rows["inertia_diag"][row]).any():
            c.last_inertia_diag = self._rows["inertia_diag"][row].copy()
        return c

    def drop(self, keep: np.ndarray) -> None:
        """Keep only the rows where `keep` is True (lanes that left are written back first)."""
        for row in np.flatnonzero(~keep):
            self.write_back(int(row))
        self._lanes = self._lanes[keep]
        self._rows = {k: v[keep] for k, v in self._rows.items()}
