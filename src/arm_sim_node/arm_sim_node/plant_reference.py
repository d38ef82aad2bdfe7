"""The plant's continuous model without the fast scheme's approximations: M(q), h(q, q') and
the friction are evaluated at every right-hand-side call. Used to validate ``plant.py``
(tests) and for the `rhs_us` benchmark; far too slow for runs.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rrc_description.robot_model import inertia_matrix

from .analog_model import BIAS_GEAR, BIAS_LINK, CMD, N_INPUTS
from .plant import FlexibleArmPlant

__all__ = ["continuous_rhs", "rk4_run"]


def continuous_rhs(plant: FlexibleArmPlant, x: np.ndarray, cmd: np.ndarray) -> np.ndarray:
    """x' (state layout of plant.stack) for command `cmd` held, everything evaluated at x."""
    q, qd = x[:7], x[7:14]
    u = np.zeros(N_INPUTS)
    u[CMD] = cmd
    u[BIAS_LINK] = plant.link_disturbance - pin.nonLinearEffects(plant.model, plant.data, q, qd)
    if plant.config.friction_scale:
        gd = x[plant.layout.gd]
        u[BIAS_GEAR] = (
            -plant.config.friction_scale
            * plant.drives.vector("coulomb")
            * np.tanh(gd / plant.config.coulomb_smoothing_rad_s)
        )
    minv = np.linalg.inv(inertia_matrix(plant.model, plant.data, q))
    a_mat, b_mat = plant.stack.matrices(minv)
    return a_mat @ x + b_mat @ u


def rk4_run(plant: FlexibleArmPlant, cmd_of_t, duration_s: float, h_s: float) -> np.ndarray:
    """Integrate from plant.x with classic RK4 at step h_s; cmd_of_t(t) gives the held command."""
    x = plant.x.copy()
    n = int(round(duration_s / h_s))
    t = plant.t
    for k in range(n):
        cmd = cmd_of_t(t)
        k1 = continuous_rhs(plant, x, cmd)
        k2 = continuous_rhs(plant, x + 0.5 * h_s * k1, cmd)
        k3 = continuous_rhs(plant, x + 0.5 * h_s * k2, cmd)
        k4 = continuous_rhs(plant, x + h_s * k3, cmd)
        x = x + (h_s / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h_s
    return x
