"""The 1 kHz discrete, gain-scheduled model-following torque loop of CTDMF (SPEC section 4).

Block (Drake style): discrete, period h_s (1 ms). State: the last three Td, Ts and Tc of each
joint (N m). Inputs: Td (N m, from computed torque, held between its 40 Hz updates) and the
sampled Ts (N m). Output: Tc (N m) into the RRC loops through DAC + ZOH. The R, S, T
polynomials are recomputed from Jl = M_ii(q) by `schedule` at the computed-torque rate.

Scheduling is vectorised over the seven joints: A(s) and B(s) of the RRC loop are affine in Jl,
so their Tustin images are too, and the Diophantine equation (Eq. 3.23) is solved as a batch of
5x5 Sylvester systems (the batched form of ``pole_placement.sylvester_matrix``). `tests/` checks it
against
``model_following.discrete_design`` joint by joint.
"""

from __future__ import annotations

import numpy as np

from rrc_control import drive_tf
from rrc_control.model_following import CTDMF_BASELINE, ModelFollowingSpec, zoh_model
from rrc_control.pole_placement import DesignError, tustin_polynomials

__all__ = ["NJ", "DiscreteModelFollowingLoop", "schedule_design", "loop_tick"]

NJ = 7


class DiscreteModelFollowingLoop:
    """R(q^-1) Tc[k] = T(q^-1) Td[k] - S(q^-1) Ts[k] per joint, with coefficients scheduled on
    Jl."""

    def __init__(self, drives, spec: ModelFollowingSpec = CTDMF_BASELINE):
        spec.validate()
        if spec.h_s <= 0.0:
            raise DesignError("the discrete model-following loop needs a period h_s > 0")
        self.spec, self.drives = spec, drives
        self.period_s = spec.h_s
        # Tustin images of A and B (degree 4, highest first) as a0 + Jl a1, b0 + Jl b1, taken
        # from Jl = 1 and 2 kg m^2 (at Jl = 0 the degree drops and the (z + 1) powers change).
        images = np.zeros((2, 2, NJ, 5))
        for j, d in enumerate(drives.joints):
            for k, jl in enumerate((1.0, 2.0)):
                loop = drive_tf.rrc_loop(d, jl)
                images[k, :, j] = tustin_polynomials(loop.num, loop.den, spec.h_s)
        (b_at1, a_at1), (b_at2, a_at2) = images
        self._a1, self._b1 = a_at2 - a_at1, b_at2 - b_at1
        self._a0, self._b0 = a_at1 - self._a1, b_at1 - self._b1
        bm_prime, am, a0 = zoh_model(spec)
        self._target = np.polymul(a0, am)  # A0 Am, degree 4
        self._t_unit = np.polymul(a0, bm_prime)  # A0 Bm' before division by b_lead, degree 3
        self.R = np.zeros((NJ, 4))
        self.S = np.zeros((NJ, 4))
        self.T = np.zeros((NJ, 4))
        self.jl = np.full(NJ, np.nan)
        self._hist = np.zeros((NJ, 12))
        self._coef = np.zeros((NJ, 12))
        self._hold_scale = np.array(
            [drive_tf.disturbance_scale(d) for d in drives.joints]
        )  # S of Eq. 3.55

    def schedule(self, jl: np.ndarray) -> None:
        """Recompute R, S, T for link inertias jl (kg m^2, one per joint). Raises DesignError if
        a Sylvester matrix is singular."""
        jl = np.asarray(jl, dtype=float)
        if jl.shape != (NJ,) or not np.all(np.isfinite(jl)) or np.any(jl <= 0.0):
            raise DesignError(f"link inertias must be 7 positive finite values, got {jl!r}")
        r, s, t, coef, cond = schedule_design(
            self._a0, self._a1, self._b0, self._b1, self._target, self._t_unit, jl
        )
        if not np.all(np.isfinite(cond) & (cond < 1e13)):
            j = int(np.argmax(np.where(np.isfinite(cond), cond, np.inf)))
            raise DesignError(
                f"{self.drives[j].name}: Sylvester matrix singular at Jl={jl[j]:g} kg m^2 "
                f"(condition {cond[j]:.3g})"
            )
        self.R, self.S, self.T, self._coef = r, s, t, coef
        self.jl = jl

    @property
    def design_polynomials(self) -> tuple[np.ndarray, ...]:
        """(a0, a1, b0, b1, A0 Am, A0 Bm') of `schedule_design`: what a lane batch stacks."""
        return self._a0, self._a1, self._b0, self._b1, self._target, self._t_unit

    @property
    def coefficients(self) -> np.ndarray:
        """(7, 12): Tc[k] = coefficients @ [Td k..k-3, Ts k..k-3, Tc k..k-3] per joint (the
        Tc[k] column is 0), i.e. R, S, T divided by R's leading coefficient."""
        return self._coef

    def activate(self, tc: np.ndarray, ts: np.ndarray) -> None:
        """Hand-over from the current Tc and Ts (N m): histories at rest, with the Td that keeps
        R Tc = T Td - S Ts in equilibrium, so the first output equals `tc` (no jump)."""
        if np.any(np.isnan(self.jl)):
            raise DesignError("schedule() must run before activate()")
        tc, ts = np.asarray(tc, float), np.asarray(ts, float)
        td = (self.R.sum(axis=1) * tc + self.S.sum(axis=1) * ts) / self.T.sum(axis=1)
        self._hist[:, 0:4] = td[:, None]
        self._hist[:, 4:8] = ts[:, None]
        self._hist[:, 8:12] = tc[:, None]

    def hand_over(self, ts: np.ndarray) -> np.ndarray:
        """Take the drives over from the RRC loops holding a still link: Tc = S Ts (Eq. 3.55, the
        command that holds it), histories at rest (see activate). Returns that Tc (N m)."""
        tc = self._hold_scale * np.asarray(ts, float)
        self.activate(tc, ts)
        return tc

    def update(self, td: np.ndarray, ts: np.ndarray) -> np.ndarray:
        """One 1 kHz tick: new Td and sampled Ts (N m) in, Tc (N m) out."""
        return loop_tick(self._hist, self._coef, td, ts)


def schedule_design(a0, a1, b0, b1, target, t_unit, jl):
    """R, S, T (..., 7, 4), the loop's coefficients (..., 7, 12) and each Sylvester matrix's
    condition (..., 7) for link inertias jl (..., 7) kg m^2, any leading lane axes (a0..b1
    (..., 7, 5) the Tustin images of A and B as a0 + Jl a1, b0 + Jl b1; target A0 Am, t_unit
    A0 Bm'). `DiscreteModelFollowingLoop.schedule` is the one-lane case and checks cond."""
    az = a0 + jl[..., None] * a1
    bz = b0 + jl[..., None] * b1
    # B = b_lead (z + 1) B+: synthetic division by (z + 1), all joints at once
    quotient = np.empty(bz.shape[:-1] + (4,))
    quotient[..., 0] = bz[..., 0]
    for k in range(1, 4):
        quotient[..., k] = bz[..., k] - quotient[..., k - 1]
    b_lead = quotient[..., 0]
    b_plus = quotient / b_lead[..., None]
    # Sylvester matrices of A R' + b_lead (z + 1) S = A0 Am, deg R' = 0, deg S = 3
    # (the batched form of pole_placement.sylvester_matrix(az, b_lead (z + 1), 0, 3)).
    syl = np.zeros(az.shape[:-1] + (5, 5))
    syl[..., :, 0] = az
    for k in range(4):
        syl[..., k, 1 + k] = b_lead
        syl[..., k + 1, 1 + k] = b_lead
    scale = np.linalg.norm(syl, axis=-2, keepdims=True)
    scaled = syl / scale
    cond = np.linalg.cond(scaled)
    sol = (
        np.linalg.solve(scaled, np.broadcast_to(target, az.shape[:-1] + (5,))[..., None])[..., 0]
        / scale[..., 0, :]
    )
    r_prime, s = sol[..., 0], sol[..., 1:]
    r = r_prime[..., None] * b_plus
    t = t_unit / b_lead[..., None]
    r0 = r[..., :1]
    coef = np.concatenate([t, -s, np.zeros(r.shape[:-1] + (1,)), -r[..., 1:]], axis=-1) / r0
    return r, s, t, coef, cond


def loop_tick(hist: np.ndarray, coef: np.ndarray, td: np.ndarray, ts: np.ndarray) -> np.ndarray:
    """R Tc[k] = T Td[k] - S Ts[k] for one 1 kHz tick, any leading lane axes: `hist` (..., 7, 12)
    (columns Td[k..k-3], Ts[k..k-3], Tc[k..k-3]) is shifted in place, `coef` as
    `DiscreteModelFollowingLoop.coefficients`; Td, Ts (..., 7) N m in, Tc (..., 7) N m out.
    The single loop and the lane batch (rrc_sim.batch_run) both step through here."""
    h = hist
    h[..., 1:4] = h[..., 0:3]
    h[..., 5:8] = h[..., 4:7]
    h[..., 9:12] = h[..., 8:11]
    h[..., 0] = td
    h[..., 4] = ts
    tc = (coef * h).sum(axis=-1)
    h[..., 8] = tc
    return tc
