"""Each joint alone, linearised, under each scheme: the sampled closed loop over one control
period, its spectral radius, and the 1 kHz loop's disturbance gain on its design model beside the
exactly sampled plant. What `rrcsim analyze` maps over each joint's Jl range.

The linear part is the plant's own (``arm_sim_node.analog_model.AnalogStack``) with the link
inertia matrix replaced by diag(Jl): seven decoupled joints, each a rigid link of inertia Jl on its
flexible drive and analog loops, advanced by its exact zero-order-hold discretisation at the
plant tick. The motion law is the one of ``ct_controller_node.control_laws`` linearised about rest
(regulation to q_d = 0; feed-forward does not change stability): PD w_c = -kp q; computed torque
Td = Jl^ v + Bl q'; ECT Tc = S (Jl^ v + Bl q') + (N Jm/Kc) v + (N Bm/Kc) q' (Eq. 3.57); v = -kp q
- kd q'. It reads the state at each control instant and its output is held for hc (DAC + ZOH),
with no computation delay, as the headless runner and the lockstep graph do. CTDMF's 1 kHz loop
is the ``DiscreteModelFollowingLoop`` itself, scheduled on Jl^.

Not modelled: Coriolis and gravity (zero at rest for one joint), the other joints' coupling,
friction and quantisation, safety limits. A spectral radius >= 1 means the scheme diverges on
that joint whatever the path; < 1 is necessary, not sufficient, for the arm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.signal import lfilter

from arm_sim_node.analog_model import BIAS_LINK, CMD, AnalogStack
from rrc_control import drive_tf
from rrc_control.disturbance import discrete_loop_system
from rrc_control.gains import ControllerGains
from rrc_control.model_following import continuous_design, discrete_design, zoh_model
from rrc_control.pole_placement import tustin_polynomials
from rrc_control.schemes import SCHEMES
from rrc_description.drive_params import DriveSet
from torque_loop_node.discrete_loop import DiscreteModelFollowingLoop

from .torque_loops import step_responses

__all__ = [
    "NJ",
    "TICK_S",
    "PeriodMap",
    "period_map",
    "DisturbanceGain",
    "discrete_disturbance_gain",
    "StabilityMap",
    "stability_map",
]

NJ = 7
TICK_S = 1e-3  # the plant tick and the 1 kHz loop's period


@dataclass(frozen=True)
class PeriodMap:
    """x[k+1] = P x[k] over one control period, per joint: `radius` (7,) spectral radius of the
    joint's block, `P` the whole (decoupled) map on the state at a control instant."""

    P: np.ndarray
    radius: np.ndarray


def _tick_matrices(
    stack: AnalogStack, jl: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Phi, Gamma_cmd, Gamma_dist) of one plant tick with M = diag(jl): exact ZOH."""
    a, b = stack.matrices(np.diag(1.0 / jl))
    n = a.shape[0]
    block = np.zeros((n + 14, n + 14))
    block[:n, :n] = a * TICK_S
    block[:n, n : n + 7] = b[:, CMD] * TICK_S
    block[:n, n + 7 :] = b[:, BIAS_LINK] * TICK_S
    e = expm(block)
    return e[:n, :n], e[:n, n : n + 7], e[:n, n + 7 :]


def _law_gain(
    scheme_name: str,
    stack: AnalogStack,
    model: DriveSet,
    jl_model: np.ndarray,
    gains: ControllerGains,
) -> np.ndarray:
    """(7, n) map from the state to the command the motion law sends at rest (see module
    docstring)."""
    lay = stack.layout
    n = lay.size
    idx = np.arange(NJ)
    law = SCHEMES[scheme_name].law
    k = np.zeros((NJ, n))
    if law == "pd":
        k[idx, idx + lay.q.start] = -gains.kp
        return k
    v = model.vector
    bl = v("Bl")
    v_q, v_qd = -gains.kp, -gains.kd  # v = v_q q + v_qd q'
    inertia, damping = jl_model, bl
    if law == "ect":
        scale = np.array([drive_tf.disturbance_scale(d) for d in model.joints])
        motor_j, motor_b = v("N") * v("Jm") / v("Kc"), v("N") * v("Bm") / v("Kc")
        inertia, damping = scale * jl_model + motor_j, scale * bl + motor_b
    k[idx, idx + lay.q.start] = inertia * v_q
    k[idx, idx + lay.qd.start] = inertia * v_qd + damping
    return k


def _joint_indices(stack: AnalogStack, j: int, extra: int) -> np.ndarray:
    """Indices of joint j's states in the augmented vector [x; held command; extra per joint]."""
    lay = stack.layout
    base = [
        lay.q.start + j,
        lay.qd.start + j,
        lay.g.start + j,
        lay.gd.start + j,
        lay.lead.start + j,
    ]
    base += [int(lay.extra(k)[j]) for k in range(lay.n_extra)]
    n = lay.size
    base.append(n + j)
    base += [n + NJ + j * extra + k for k in range(extra)]
    return np.array(base)


def period_map(
    scheme_name: str,
    drives: DriveSet,
    jl: np.ndarray,
    jl_model: np.ndarray | None = None,
    gains: ControllerGains | None = None,
    cmf_design_jl: np.ndarray | None = None,
    cmf_designs: list | None = None,
    discrete_loop: DiscreteModelFollowingLoop | None = None,
) -> PeriodMap:
    """The sampled closed loop of every joint alone over one control period hc.

    jl: the arm's link inertias (7,), kg m^2; jl_model: the controller's (default jl);
    cmf_design_jl: where CTCMF's fixed gains were designed (default: jl_model, the caller passes
    each joint's minimum Jl as the plant does). cmf_designs: those designs already made (the
    scheme's ``continuous_design`` per joint at cmf_design_jl), discrete_loop: the scheme's
    ``DiscreteModelFollowingLoop`` (rescheduled here): a caller mapping many jl passes them
    rather than redesigning per call.
    """
    scheme = SCHEMES[scheme_name]
    gains = gains or scheme.gains
    jl = np.asarray(jl, dtype=float)
    jl_model = jl if jl_model is None else np.asarray(jl_model, dtype=float)
    designs = None
    if scheme.plant_loop == "cmf":
        designs = cmf_designs
        if designs is None:
            at = jl_model if cmf_design_jl is None else np.asarray(cmf_design_jl, dtype=float)
            designs = [
                continuous_design(d, float(x), scheme.analog_loop)
                for d, x in zip(drives.joints, at)
            ]
    stack = AnalogStack(drives, scheme.plant_loop, designs)
    phi, gam, _ = _tick_matrices(stack, jl)
    n = stack.layout.size
    law = _law_gain(scheme_name, stack, drives, jl_model, gains)
    ticks = int(round(gains.hc_s / TICK_S))
    if scheme.discrete_loop is None:
        # [x; u held]: u is reset from the state at the control instant, then held `ticks` ticks
        tick = np.block([[phi, gam], [np.zeros((NJ, n)), np.eye(NJ)]])
        reset = np.block([[np.eye(n), np.zeros((n, NJ))], [law, np.zeros((NJ, NJ))]])
        extra = 0
    else:
        loop = discrete_loop or DiscreteModelFollowingLoop(drives, scheme.discrete_loop)
        loop.schedule(jl_model)
        coef = (
            loop.coefficients
        )  # Tc[k] = coef @ [Td k..k-3, Ts k..k-3, Tc k..k-3] (Tc[k] column 0)
        ts_x = stack.ts_x
        # augmented [x; Td held; per joint Td k-1..k-3, Ts k-1..k-3, Tc k-1..k-3]
        extra = 9
        size = n + NJ + NJ * extra
        tc_row = np.zeros((NJ, size))
        for j in range(NJ):
            h = n + NJ + j * extra
            tc_row[j, n + j] += coef[j, 0]  # Td[k] = held demand
            tc_row[j, h : h + 3] += coef[j, 1:4]  # Td[k-1..k-3]
            tc_row[j, :n] += coef[j, 4] * ts_x[j]  # Ts[k] sampled now
            tc_row[j, h + 3 : h + 6] += coef[j, 5:8]  # Ts[k-1..k-3]
            tc_row[j, h + 6 : h + 9] += coef[j, 9:12]  # Tc[k-1..k-3]
        tick = np.zeros((size, size))
        tick[:n] = gam @ tc_row
        tick[:n, :n] += phi
        tick[n : n + NJ, n : n + NJ] = np.eye(NJ)
        for j in range(NJ):
            h = n + NJ + j * extra
            tick[h, n + j] = 1.0  # Td[k] becomes Td[k-1]
            tick[h + 1, h], tick[h + 2, h + 1] = 1.0, 1.0
            tick[h + 3, :n] = ts_x[j]  # Ts[k] becomes Ts[k-1]
            tick[h + 4, h + 3], tick[h + 5, h + 4] = 1.0, 1.0
            tick[h + 6] = tc_row[j]  # Tc[k] becomes Tc[k-1]
            tick[h + 7, h + 6], tick[h + 8, h + 7] = 1.0, 1.0
        reset = np.eye(size)
        reset[n : n + NJ] = 0.0
        reset[n : n + NJ, :n] = law
    p = np.linalg.matrix_power(tick, ticks) @ reset
    radius = np.array(
        [
            max(abs(np.linalg.eigvals(p[np.ix_(ix, ix)])))
            for ix in (_joint_indices(stack, j, extra) for j in range(NJ))
        ]
    )
    return PeriodMap(p, radius)


@dataclass(frozen=True)
class DisturbanceGain:
    """Ts (N m) `horizon_s` after a unit step of link disturbance under the 1 kHz loop, Td = 0, the
    link free (Fig. 4.8): on the Tustin design model and on the exactly (ZOH) sampled plant.

    At DC the two agree (z = 1 is s = 0 for both), so the steady value says nothing; what differs
    is the slow part. The design cancels B+, the -Bl/Jl zero among its roots; on the sampled plant
    the cancellation is inexact (SPEC section 4, pitfall) and a slow mode near -Bl/Jl carries
    the disturbance: Ts stays for seconds. The thesis's figure shows it over about a second."""

    design: np.ndarray
    sampled: np.ndarray
    horizon_s: float


def discrete_disturbance_gain(
    drives: DriveSet, jl: np.ndarray, horizon_s: float = 1.0, scheme_name: str = "ctdmf"
) -> DisturbanceGain:
    """Per joint at link inertias jl (7,), kg m^2; the loop designed at the same jl."""
    spec = SCHEMES[scheme_name].discrete_loop
    jl = np.asarray(jl, dtype=float)
    n = int(round(horizon_s / spec.h_s))
    design = np.empty(NJ)
    loops = []  # each joint's closed loop on its sampled plant, Tdist -> Ts
    for j, d in enumerate(drives.joints):
        rst = discrete_design(d, float(jl[j]), spec)
        rrc = drive_tf.rrc_loop(d, float(jl[j]))
        nz, _ = tustin_polynomials(
            drive_tf.rrc_disturbance_numerator(d, float(jl[j])), rrc.den, spec.h_s
        )
        # Ts/Tdist = R Nd / (A R + B S) with R = R' B+ and A R' + B- S = A0 Am (Eq. 3.23): on the
        # design model B+ cancels, leaving R' Nd / (A0 Am) (R' a constant; B+ holds a root within
        # 1e-4 of z = 1, so the uncancelled form loses every digit to rounding).
        r_prime = rst.R[0]
        _, am, a0 = zoh_model(spec)
        design[j] = lfilter(r_prime * nz, np.polymul(a0, am), np.ones(n + 1))[-1]
        loops.append(discrete_loop_system(d, float(jl[j]), spec, design=rst)[0, 1])
    # Ts at k = n after the step at k = 0: the seven simulated together (step_responses)
    responses = step_responses(loops, np.arange(n + 1) * spec.h_s)
    sampled = np.array([y[-1] for y in responses])
    return DisturbanceGain(design, sampled, horizon_s)


@dataclass(frozen=True)
class StabilityMap:
    """Over each joint's Jl range (`jl`: (n, 7), kg m^2, unloaded minimum to rated-payload maximum,
    log-spaced): `radius[scheme]` (n, 7), the spectral radius per control period (>= 1: diverges);
    `disturbance`: the 1 kHz loop's Fig. 4.8 measure along the same range."""

    jl: np.ndarray
    radius: dict[str, np.ndarray]
    disturbance: DisturbanceGain
    disturbance_jl: np.ndarray

    def worst(self) -> dict[str, list[float]]:
        """Largest spectral radius per scheme and joint over the range."""
        return {s: r.max(axis=0).tolist() for s, r in self.radius.items()}


def stability_map(
    drives: DriveSet,
    jl_min: np.ndarray,
    jl_max: np.ndarray,
    points: int = 15,
    disturbance_points: int = 6,
) -> StabilityMap:
    """Every scheme on every joint along Jl = jl_min .. jl_max (CTCMF designed at jl_min, as the
    plant does), and the 1 kHz loop's disturbance gain on its design model and sampled plant."""

    def grid(n):
        x = np.linspace(0.0, 1.0, n)[:, None]
        return np.exp((1.0 - x) * np.log(jl_min) + x * np.log(jl_max))

    jl = grid(points)
    radius = {}
    for s, scheme in SCHEMES.items():
        # designed once per scheme, not per row: CTCMF's at jl_min, CTDMF's loop rescheduled
        cmf = (
            [
                continuous_design(d, float(x), scheme.analog_loop)
                for d, x in zip(drives.joints, jl_min)
            ]
            if scheme.plant_loop == "cmf"
            else None
        )
        dloop = (
            None
            if scheme.discrete_loop is None
            else DiscreteModelFollowingLoop(drives, scheme.discrete_loop)
        )
        radius[s] = np.array(
            [
                period_map(
                    s, drives, row, cmf_design_jl=jl_min, cmf_designs=cmf, discrete_loop=dloop
                ).radius
                for row in jl
            ]
        )
    djl = grid(disturbance_points)
    gains = [discrete_disturbance_gain(drives, row) for row in djl]
    dist = DisturbanceGain(
        np.array([g.design for g in gains]),
        np.array([g.sampled for g in gains]),
        gains[0].horizon_s,
    )
    return StabilityMap(jl, radius, dist, djl)
