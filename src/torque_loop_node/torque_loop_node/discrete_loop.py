"""The 1 kHz discrete, gain-scheduled model-following torque loop of CTDMF (SPEC section 4).

Block (Drake style): discrete, period h_s (1 ms). State: the last three Td, Ts and Tc of each
joint (N m). Inputs: Td (N m, from computed torque, held between its 40 Hz updates) and the
sampled Ts (N m). Output: Tc (N m) into the RRC loops through DAC + ZOH. The R, S, T
polynomials are recomputed from Jl = M_ii(q) by `schedule` at the computed-torque rate.

Scheduling is vectorised over the seven joints: A(s) and B(s) of the RRC loop are affine in Jl,
so their Tustin images are too, and the Diophantine equation (Eq. 3.23) is solved as a batch of
5x5 Sylvester systems (``pole_placement.sylvester_matrix``). `tests/` checks it against
``model_following.discrete_design`` joint by joint.
"""
from __future__ import annotations

import numpy as np

from . import drive_tf
from .model_following import CTDMF_BASELINE, ModelFollowingSpec, zoh_model
from .pole_placement import DesignError, sylvester_matrix, tustin_polynomials

NJ = 7


class DiscreteModelFollowingLoop:
    """R(q^-1) Tc[k] = T(q^-1) Td[k] - S(q^-1) Ts[k] per joint, with coefficients scheduled on Jl."""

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
        self._target = np.polymul(a0, am)      # A0 Am, degree 4
        self._t_unit = np.polymul(a0, bm_prime)  # A0 Bm' before division by b_lead, degree 3
        self.R = np.zeros((NJ, 4))
        self.S = np.zeros((NJ, 4))
        self.T = np.zeros((NJ, 4))
        self.jl = np.full(NJ, np.nan)
        self._td = np.zeros((NJ, 4))  # [k, k-1, k-2, k-3]
        self._ts = np.zeros((NJ, 4))
        self._tc = np.zeros((NJ, 4))

    def schedule(self, jl: np.ndarray) -> None:
        """Recompute R, S, T for link inertias jl (kg m^2, one per joint). Raises DesignError if
        a Sylvester matrix is singular or a closed loop would be unstable."""
        jl = np.asarray(jl, dtype=float)
        if jl.shape != (NJ,) or not np.all(np.isfinite(jl)) or np.any(jl <= 0.0):
            raise DesignError(f"link inertias must be 7 positive finite values, got {jl!r}")
        az = self._a0 + jl[:, None] * self._a1
        bz = self._b0 + jl[:, None] * self._b1
        syl = np.empty((NJ, 5, 5))
        b_plus = np.empty((NJ, 4))
        b_lead = np.empty(NJ)
        for j in range(NJ):
            quotient, _ = np.polydiv(bz[j], [1.0, 1.0])  # B = b_lead (z + 1) B+
            b_lead[j] = quotient[0]
            b_plus[j] = quotient / quotient[0]
            syl[j] = sylvester_matrix(az[j], b_lead[j] * np.array([1.0, 1.0]), 0, 3)
        scale = np.linalg.norm(syl, axis=1, keepdims=True)
        scaled = syl / scale
        cond = np.linalg.cond(scaled)
        if np.any(~np.isfinite(cond)) or np.any(cond > 1e13):
            j = int(np.argmax(np.where(np.isfinite(cond), cond, np.inf)))
            raise DesignError(f"{self.drives[j].name}: Sylvester matrix singular at Jl={jl[j]:g} kg m^2")
        sol = np.linalg.solve(scaled, np.broadcast_to(self._target, (NJ, 5))[..., None])[..., 0] / scale[:, 0, :]
        r_prime, s = sol[:, 0], sol[:, 1:]
        self.R = r_prime[:, None] * b_plus
        self.S = s
        self.T = self._t_unit[None, :] / b_lead[:, None]
        self.jl = jl

    def activate(self, tc: np.ndarray, ts: np.ndarray) -> None:
        """Hand-over from the current Tc and Ts (N m): histories at rest, with the Td that keeps
        R Tc = T Td - S Ts in equilibrium, so the first output equals `tc` (no jump)."""
        if np.any(np.isnan(self.jl)):
            raise DesignError("schedule() must run before activate()")
        tc, ts = np.asarray(tc, float), np.asarray(ts, float)
        td = (self.R.sum(axis=1) * tc + self.S.sum(axis=1) * ts) / self.T.sum(axis=1)
        self._td[:] = td[:, None]
        self._ts[:] = ts[:, None]
        self._tc[:] = tc[:, None]

    def update(self, td: np.ndarray, ts: np.ndarray) -> np.ndarray:
        """One 1 kHz tick: new Td and sampled Ts (N m) in, Tc (N m) out."""
        self._td[:, 1:] = self._td[:, :-1]
        self._ts[:, 1:] = self._ts[:, :-1]
        self._tc[:, 1:] = self._tc[:, :-1]
        self._td[:, 0] = td
        self._ts[:, 0] = ts
        acc = (self.T * self._td).sum(axis=1) - (self.S * self._ts).sum(axis=1) - (self.R[:, 1:] * self._tc[:, 1:]).sum(axis=1)
        tc = acc / self.R[:, 0]
        self._tc[:, 0] = tc
        return tc
