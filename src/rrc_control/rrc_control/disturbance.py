"""One joint under the 1 kHz discrete model-following loop, simulated exactly (Figs. 3.22-3.23,
4.8, 4.17).

The joint (``drive_tf.single_joint_state_space``) is discretised with a zero-order hold at the
loop period: Tc and the step inputs are piecewise constant, so the samples are exact. The
controller R Tc = T Td - S Ts is designed at `design_jl` (gain scheduling: the plant's own Jl).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from . import drive_tf
from .model_following import CTDMF_BASELINE, ModelFollowingSpec, discrete_design

__all__ = ["simulate_discrete_loop", "discrete_disturbance_step"]


def simulate_discrete_loop(
    drive,
    jl: float,
    td: float,
    tdist: float,
    spec: ModelFollowingSpec = CTDMF_BASELINE,
    duration_s: float = 0.2,
    design_jl: float | None = None,
):
    """(t s, Ts N m) for steps of demand `td` and link disturbance `tdist` (N m) at t = 0."""
    design = discrete_design(drive, jl if design_jl is None else design_jl, spec)
    a, b, c = drive_tf.single_joint_state_space(drive, jl)
    h = spec.h_s
    block = np.zeros((7, 7))
    block[:5, :5], block[:5, 5:] = a * h, b * h
    e = expm(block)
    phi, gam = e[:5, :5], e[:5, 5:]
    r, s, t = design.R / design.R[0], design.S / design.R[0], design.T / design.R[0]
    n = int(round(duration_s / h))
    x = np.zeros(5)
    tc_hist, ts_hist, td_hist = np.zeros(4), np.zeros(4), np.zeros(4)
    out = np.empty(n)
    for k in range(n):
        ts = float(c[0] @ x)
        ts_hist = np.roll(ts_hist, 1)
        ts_hist[0] = ts
        td_hist = np.roll(td_hist, 1)
        td_hist[0] = td
        tc_hist = np.roll(tc_hist, 1)
        tc_hist[0] = t @ td_hist - s @ ts_hist - r[1:] @ tc_hist[1:]
        out[k] = ts
        x = phi @ x + gam @ np.array([tc_hist[0], tdist])
    return np.arange(n) * h, out


def discrete_disturbance_step(
    drive, jl: float, spec: ModelFollowingSpec = CTDMF_BASELINE, duration_s: float = 0.2
):
    """(t s, Ts N m) after a unit step of link disturbance torque, Td = 0 (Figs. 4.8, 4.17)."""
    return simulate_discrete_loop(drive, jl, 0.0, 1.0, spec, duration_s)
