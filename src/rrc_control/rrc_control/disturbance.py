"""One joint under the 1 kHz discrete model-following loop, simulated exactly (Figs. 3.22-3.23,
4.8, 4.17).

The joint (``drive_tf.single_joint_state_space``) is discretised with a zero-order hold at the
loop period: Tc and the step inputs are piecewise constant, so the samples are exact. The
controller R Tc = T Td - S Ts is designed at `design_jl` (gain scheduling: the plant's own Jl).
The closed loop is one discrete python-control system (`discrete_loop_system`), its step
response computed by scipy.signal.dlsim: the same samples as the per-sample loop this replaced
to rounding (a relative 1e-9 at most after 1 s, where the slow mode near z = 1 amplifies
rounding; both are that far from an extended-precision run).
"""

from __future__ import annotations

import control
import numpy as np
from scipy.linalg import expm

from . import drive_tf
from .model_following import CTDMF_BASELINE, ModelFollowingSpec, RSTDesign, discrete_design

__all__ = ["discrete_loop_system", "simulate_discrete_loop", "discrete_disturbance_step"]


def discrete_loop_system(
    drive,
    jl: float,
    spec: ModelFollowingSpec = CTDMF_BASELINE,
    design_jl: float | None = None,
    design: RSTDesign | None = None,
) -> control.StateSpace:
    """The closed 1 kHz loop of one joint as a discrete python-control system, period spec.h_s:
    inputs [Td, Tdist] (N m), output the sampled Ts (N m).

    Plant: the joint's ZOH sample (x[k+1] = Phi x[k] + Gamma [Tc[k], Tdist[k]], Ts[k] = C x[k]);
    controller R Tc = T Td - S Ts on the samples of step k (Tc[k] uses Ts[k]: no computation
    delay). `design`: the RST design to use (default: ``discrete_design`` at `design_jl`, default
    `jl`)."""
    if design is None:
        design = discrete_design(drive, jl if design_jl is None else design_jl, spec)
    a, b, c = drive_tf.single_joint_state_space(drive, jl)
    h = spec.h_s
    block = np.zeros((7, 7))
    block[:5, :5], block[:5, 5:] = a * h, b * h
    e = expm(block)
    phi, gam = e[:5, :5], e[:5, 5:]
    plant = control.ss(phi, gam, c, np.zeros((1, 2)), h)  # inputs [Tc, Tdist], output Ts
    # R(q^-1) Tc = T(q^-1) Td - S(q^-1) Ts: R, S, T hold the coefficients of z^3 R(z), ... .
    # State-space algebra (feedback, series): control.interconnect linearises numerically.
    fb = control.ss(control.tf(design.S, design.R, h))
    fb_to_tc = control.ss(fb.A, fb.B, np.vstack([fb.C, 0.0 * fb.C]), [[fb.D[0, 0]], [0.0]], h)
    ff = control.ss(control.tf(design.T, design.R, h))
    prefilter = control.append(ff, control.ss([], [], [], [[1.0]], h))  # [Td, Tdist] -> [., Tdist]
    return control.feedback(plant, fb_to_tc) * prefilter


def simulate_discrete_loop(
    drive,
    jl: float,
    td: float,
    tdist: float,
    spec: ModelFollowingSpec = CTDMF_BASELINE,
    duration_s: float = 0.2,
    design_jl: float | None = None,
    design: RSTDesign | None = None,
):
    """(t s, Ts N m) for steps of demand `td` and link disturbance `tdist` (N m) at t = 0: the
    response of `discrete_loop_system` (scipy.signal.dlsim through python-control)."""
    sys = discrete_loop_system(drive, jl, spec, design_jl, design)
    n = int(round(duration_s / spec.h_s))
    t = np.arange(n) * spec.h_s
    u = np.empty((2, n))
    u[0], u[1] = td, tdist
    resp = control.forced_response(sys, t, u)
    return t, np.asarray(resp.outputs, dtype=float).reshape(n)


def discrete_disturbance_step(
    drive, jl: float, spec: ModelFollowingSpec = CTDMF_BASELINE, duration_s: float = 0.2
):
    """(t s, Ts N m) after a unit step of link disturbance torque, Td = 0 (Figs. 4.8, 4.17)."""
    return simulate_discrete_loop(drive, jl, 0.0, 1.0, spec, duration_s)
