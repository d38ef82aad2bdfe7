"""Each joint's torque or velocity loop under each scheme, as the plant and controllers build it:
its DC gain from the command to the output on a free and on a held link, and its step response
(issue 24 item 1; `rrcsim analyze` writes the table and the figures).

The loops (one joint alone, its link a rigid inertia Jl; python-control systems):
- pd: the analog PI velocity loop on the RRC torque loop (``AnalogStack`` mode velocity),
  w_c -> q' (rad/s per rad/s).
- ect: ECT's torque part of Eq. 3.57 into the RRC loop, Tc = S Td (S = (1 + N Kc)/(N Kc),
  Eqs. 3.55-3.56), Td -> Ts; ect+rate adds the law's motor-damping term (N Bm/Kc) q', taken
  continuous (the 40 Hz law samples it; at DC the held sample is the same constant).
- ctcmf: the analog model-following loop R Tc = T Td - S Ts (Eq. 3.24), fixed gains designed at
  each joint's minimum Jl (SPEC 4, as the plant does), Td -> Ts.
- ctdmf: the 1 kHz discrete loop (``DiscreteModelFollowingLoop``, gain-scheduled on the plant's
  own Jl) on the RRC loop sampled with a zero-order hold, Td -> Ts.

A free link is the plant of Eq. 3.25 (the link turns: at DC it runs at a constant rate, the
state's common angle removed by the coordinate g - q); a held link has q = q' = 0 (a posture held
against gravity, a link at a stop: Jl -> infinity). Closed forms (`closed_form`): RRC's free-link
DC B(0)/A(0) = N Kc Bl / A0-part, so ECT's S B(0)/A(0) = Bl (1 + N Kc)/(N^2 Bm + Bl (1 + N Kc))
free and 1 held; with the rate term 1 and 1; PD's PI gives 1 free (q' = w_c), 0 held;
CTCMF 1 free at every Jl (A(0), B(0) cancel in T/R) and 1/(1 - delta) held, delta =
Kf Bm/(T2 Jl_min Jm a^2 wn^2); CTDMF 1 free and 1/(1 - delta_d) held, delta_d =
Kf Bm/(T2 Jl Jm a'^2 wn'^2) at the scheduled Jl with Tustin's warped frequencies
x' = (2/h) tanh(x h/2): the discrete counterpart, from A R' + B- S = A0 Am (Eq. 3.23) at z = -1
(B- = b (z + 1) vanishes there, so R' = A0(-1) Am(-1)/A(-1), A(-1) = 16 A4 (2/h)^4) and at z = 1
(A(1) - B(1) A_held(0)/B_held(0) = 16 N^2 Kf Bm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from arm_sim_node.analog_model import CMD, AnalogStack
from rrc_control import drive_tf
from rrc_control.model_following import CTCMF_BASELINE, CTDMF_BASELINE, continuous_design
from rrc_description.drive_params import DriveSet
from torque_loop_node.discrete_loop import DiscreteModelFollowingLoop

__all__ = [
    "LOOPS",
    "LOOP_TEXT",
    "JL_CASES",
    "LoopDesigns",
    "loop_designs",
    "joint_loop",
    "closed_form",
    "DcGain",
    "dc_gains",
    "model_response",
    "stable",
    "step_responses",
]

LOOPS = ("pd", "ect", "ect+rate", "ctcmf", "ctdmf")
LOOP_TEXT = {
    "pd": "PD: analog PI velocity loop, w_c -> q'",
    "ect": "ECT: Tc = S Td into the RRC loop, Td -> Ts",
    "ect+rate": "ECT with its (N Bm/Kc) q' term, Td -> Ts",
    "ctcmf": "CTCMF: analog model following (designed at min Jl), Td -> Ts",
    "ctdmf": "CTDMF: 1 kHz model following (scheduled on Jl), Td -> Ts",
}
JL_CASES = ("min", "median", "max")
_MODE = {
    "pd": "velocity",
    "ect": "torque",
    "ect+rate": "torque",
    "ctcmf": "cmf",
    "ctdmf": "torque",
}


def _single_joint(stack: AnalogStack, jl: float, j: int, output: str):
    """(A, B, C) of joint j alone at link inertia jl, states [q, q', g, g', lead, extras]."""
    jl_all = np.ones(7)
    jl_all[j] = jl
    a, b = stack.matrices(np.diag(1.0 / jl_all))
    lay = stack.layout
    ix = [lay.q.start + j, lay.qd.start + j, lay.g.start + j, lay.gd.start + j, lay.lead.start + j]
    ix += [int(lay.extra(k)[j]) for k in range(lay.n_extra)]
    ix = np.array(ix)
    big_a = a[np.ix_(ix, ix)]
    big_b = b[ix, CMD.start + j].reshape(-1, 1)
    if output == "qd":
        c = np.zeros((1, len(ix)))
        c[0, 1] = 1.0
    else:
        c = stack.ts_x[j, ix].reshape(1, -1)
    return big_a, big_b, c


def _free(a, b, c):
    """The free link without its common angle: states [q', g - q, g', lead, extras]."""
    t = np.eye(len(a))
    t[2, 0] = -1.0  # g - q
    t_inv = np.linalg.inv(t)
    a2, b2, c2 = t @ a @ t_inv, t @ b, c @ t_inv
    scale = np.abs(a2).max()
    if np.abs(a2[:, 0]).max() > 1e-9 * scale:
        raise RuntimeError("the free link's states depend on its angle: not a single joint")
    return a2[1:, 1:], b2[1:], c2[:, 1:]


def _held(a, b, c):
    """The held link: q = q' = 0, states [g, g', lead, extras]."""
    return a[2:, 2:], b[2:], c[:, 2:]


@dataclass(frozen=True)
class LoopDesigns:
    """What `joint_loop` designs once per drive set: CTCMF's fixed designs (each joint at its
    `jl_min`) and CTDMF's 1 kHz loop (rescheduled per call). `loop_designs` builds it; pass one
    to every `joint_loop` call of a batch rather than redesigning per call."""

    cmf: list | None
    discrete: DiscreteModelFollowingLoop


def loop_designs(drives: DriveSet, jl_min: np.ndarray | None = None) -> LoopDesigns:
    """CTCMF designed at each joint's jl_min (None: no ctcmf loops) and CTDMF's loop."""
    cmf = (
        None
        if jl_min is None
        else [continuous_design(x, float(m)) for x, m in zip(drives.joints, jl_min)]
    )
    return LoopDesigns(cmf, DiscreteModelFollowingLoop(drives))


def joint_loop(
    loop: str,
    drives: DriveSet,
    j: int,
    jl: float,
    link: str,
    jl_min: np.ndarray | None = None,
    designs: LoopDesigns | None = None,
):
    """The python-control system of `loop` (LOOPS) at joint j (0-based), link inertia jl (kg m^2),
    link "free" or "held". jl_min: CTCMF's design inertias (each joint's minimum Jl); designs:
    `loop_designs(drives, jl_min)`, built here when not given."""
    d = drives[j]
    cmf = None
    if loop == "ctcmf":
        cmf = designs.cmf if designs is not None else None
        if cmf is None:
            if jl_min is None:
                raise ValueError("ctcmf needs the design inertias jl_min")
            cmf = [continuous_design(x, float(m)) for x, m in zip(drives.joints, jl_min)]
    stack = AnalogStack(drives, _MODE[loop], cmf)
    a, b, c = _single_joint(stack, jl, j, "qd" if loop == "pd" else "ts")
    if loop.startswith("ect"):
        if loop == "ect+rate":  # Tc += (N Bm/Kc) q'
            a = a + (d.N * d.Bm / d.Kc) * b @ np.eye(1, len(a), 1)
        b = b * drive_tf.disturbance_scale(d)
    a, b, c = (_free if link == "free" else _held)(a, b, c)
    plant = control.ss(a, b, c, np.zeros((1, 1)))
    if loop != "ctdmf":
        return plant
    h = CTDMF_BASELINE.h_s
    dloop = designs.discrete if designs is not None else DiscreteModelFollowingLoop(drives)
    sched = np.ones(7)
    sched[j] = jl
    dloop.schedule(sched)
    r, s, t = dloop.R[j], dloop.S[j], dloop.T[j]  # R(q^-1) ... = z^-3 R(z): same coefficients
    sampled = control.sample_system(plant, h, method="zoh")
    return control.feedback(sampled, control.tf(s, r, h)) * control.tf(t, r, h)


def closed_form(loop: str, d, jl: float, link: str, jl_min: float) -> float:
    """The loop's DC gain from the module docstring's formulas (jl_min: CTCMF's design Jl)."""
    if link == "free":
        if loop == "ect":
            k = 1.0 + d.N * d.Kc
            return d.Bl * k / (d.N**2 * d.Bm + d.Bl * k)
        return 1.0
    if loop == "pd":
        return 0.0
    if loop in ("ect", "ect+rate"):
        return 1.0
    if loop == "ctcmf":
        a, wn = CTCMF_BASELINE.a, CTCMF_BASELINE.wn
        return 1.0 / (1.0 - d.Kf * d.Bm / (d.T2 * jl_min * d.Jm * a**2 * wn**2))
    spec = CTDMF_BASELINE
    h = spec.h_s
    a, wn = ((2.0 / h) * math.tanh(x * h / 2.0) for x in (spec.a, spec.wn))
    return 1.0 / (1.0 - d.Kf * d.Bm / (d.T2 * jl * d.Jm * a**2 * wn**2))


@dataclass(frozen=True)
class DcGain:
    loop: str
    joint: int  # 1..7
    jl_case: str
    jl: float
    free: float
    free_closed_form: float
    held: float
    held_closed_form: float
    free_stable: bool = True
    held_stable: bool = True  # False: the loop diverges there (its DC gain is not reached)


def _dc(sys) -> float:
    return float(np.real(np.squeeze(control.dcgain(sys))))


def stable(sys) -> bool:
    """Every pole inside the unit circle (discrete) or the left half plane (continuous)."""
    poles = np.asarray(sys.poles())
    return bool(np.all(np.abs(poles) < 1.0) if sys.dt else np.all(poles.real < 0.0))


def step_responses(systems: list, t: np.ndarray) -> list[np.ndarray]:
    """The unit-step response of each SISO python-control system (all continuous, or all
    discrete with one dt) on the time grid t (s), as ``control.step_response(sys, t)`` gives it.

    The stable ones are simulated together: one ``control.forced_response`` of their
    block-diagonal union (``control.append``), every input stepped at once. Its simulation is a
    per-sample Python loop, so one loop over the grid for all systems costs about what one did
    for each. The samples agree with one simulation per system to rounding (the union's matrix
    exponential and products round differently). An unstable system runs alone: its growth must
    not reach the others through the shared products."""
    out: list[np.ndarray | None] = [None] * len(systems)
    ok = [k for k, sys in enumerate(systems) if stable(sys)]
    groups = [ok] if ok else []
    groups += [[k] for k in range(len(systems)) if k not in ok]
    for group in groups:
        union = control.append(*(control.ss(systems[k]) for k in group))
        resp = control.forced_response(union, t, np.ones((len(group), len(t))), squeeze=False)
        for row, k in enumerate(group):
            out[k] = resp.outputs[row]
    return out


def dc_gains(drives: DriveSet, env) -> list[DcGain]:
    """Every loop at every joint at its minimum, median and maximum Jl (`env`:
    inertia_envelope()), free and held, and whether the loop is stable there. PD's held value is
    0 by construction (q' held; its integrator winds up, which is not counted as unstable)."""
    out = []
    designs = loop_designs(drives, env.minimum)
    for loop in LOOPS:
        for j in range(7):
            for name, jl in zip(JL_CASES, (env.minimum[j], env.median[j], env.maximum[j])):
                jl = float(jl)
                free_sys = joint_loop(loop, drives, j, jl, "free", env.minimum, designs)
                held_sys = (
                    None
                    if loop == "pd"
                    else joint_loop(loop, drives, j, jl, "held", env.minimum, designs)
                )
                free = _dc(free_sys)
                held = 0.0 if held_sys is None else _dc(held_sys)
                out.append(
                    DcGain(
                        loop,
                        j + 1,
                        name,
                        jl,
                        free,
                        closed_form(loop, drives[j], jl, "free", env.minimum[j]),
                        held,
                        closed_form(loop, drives[j], jl, "held", env.minimum[j]),
                        stable(free_sys),
                        True if held_sys is None else stable(held_sys),
                    )
                )
    return out


def model_response(loop: str):
    """The model Bm/Am the model-following loop follows (Eq. 3.23): continuous for ctcmf, the
    ZOH model for ctdmf."""
    if loop == "ctcmf":
        wn, z = CTCMF_BASELINE.wn, CTCMF_BASELINE.zeta
        return control.tf([wn**2], [1.0, 2 * z * wn, wn**2])
    if loop == "ctdmf":
        from rrc_control.model_following import zoh_model

        bm_prime, am, _ = zoh_model(CTDMF_BASELINE)
        return control.tf(np.polymul([1.0, 1.0], bm_prime), am, CTDMF_BASELINE.h_s)
    raise ValueError(f"{loop} follows no model")
