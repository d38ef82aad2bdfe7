"""The linear part of the plant: seven flexible drives, their RRC torque loops and the optional
analog velocity or model-following loops, as one state-space system x' = A x + B u.

With the link inertia M(q) frozen (its inverse `minv` given), everything the thesis models is
linear in the state (SPEC sections 2-4); the rigid-body nonlinearity enters only through the
bias input (Coriolis, centrifugal, gravity: -h(q, q')) and the gear-side friction input.

State (per joint, 7 each): q link angle (rad), qd link rate (rad/s), g gear angle (rad),
gd gear rate (rad/s), c RRC lead-compensator state (N m), then per mode: velocity: z, the
PI integrator of w_c - qd (rad); cmf: three states of the analog model-following filter (N m).
Input u = [cmd (7), bias_link (7) N m, bias_gear (7) N m]; cmd is Tc (N m, mode torque or
rigid), w_c (rad/s, mode velocity) or Td (N m, mode cmf).
The analog velocity loop of the PD stack (its law is not given in the thesis; ours): a PI on
the joint rate the resolver gives, Tc = Kv (w_c - qd) + Ki z, z' = w_c - qd, per joint, into
the RRC torque loop. The integral removes the gravity droop a P loop would leave at kp = 6.
The analog model-following loop (mode cmf) is R Tc = T Td - S Ts (Eq. 3.24) realised in
observable canonical form, fixed gains designed at each joint's minimum Jl.
Mode rigid replaces each drive by an ideal torque source (Ts = Tc, drive states unused): the
stiff-drive plant on which standard computed torque must give Eq. 2.3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "MODES",
    "EXTRA_STATES",
    "NJ",
    "StateLayout",
    "N_INPUTS",
    "miso_realisation",
    "AnalogStack",
    "frozen_matrices",
]

MODES = ("torque", "velocity", "cmf", "rigid")
EXTRA_STATES = {"torque": 0, "velocity": 1, "cmf": 3, "rigid": 0}
NJ = 7


@dataclass(frozen=True)
class StateLayout:
    """Index slices of the state vector for one mode."""

    mode: str

    @property
    def n_extra(self) -> int:
        return EXTRA_STATES[self.mode]

    @property
    def size(self) -> int:
        return NJ * (5 + self.n_extra)

    q = slice(0, NJ)
    qd = slice(NJ, 2 * NJ)
    g = slice(2 * NJ, 3 * NJ)
    gd = slice(3 * NJ, 4 * NJ)
    lead = slice(4 * NJ, 5 * NJ)

    def extra(self, k: int) -> np.ndarray:
        """Indices of extra state k (0-based) of each joint."""
        return 5 * NJ + np.arange(NJ) * self.n_extra + k


N_INPUTS = 3 * NJ
CMD, BIAS_LINK, BIAS_GEAR = slice(0, NJ), slice(NJ, 2 * NJ), slice(2 * NJ, 3 * NJ)


def miso_realisation(r, s, t):
    """Observable canonical form of Tc = (T/R) Td - (S/R) Ts, deg S = deg R = 3, deg T <= 3.

    Returns (A 3x3, B 3x2 for [Td, Ts], C 1x3, D 1x2)."""
    r = np.asarray(r, float)
    lead = r[0]
    r_m = r / lead
    t_m = np.concatenate([np.zeros(4 - len(t)), np.asarray(t, float)]) / lead
    s_m = np.concatenate([np.zeros(4 - len(s)), -np.asarray(s, float)]) / lead
    d = np.array([t_m[0], s_m[0]])
    rem_t = t_m[1:] - t_m[0] * r_m[1:]
    rem_s = s_m[1:] - s_m[0] * r_m[1:]
    a = np.array([[-r_m[1], 1.0, 0.0], [-r_m[2], 0.0, 1.0], [-r_m[3], 0.0, 0.0]])
    b = np.column_stack([rem_t, rem_s])
    c = np.array([1.0, 0.0, 0.0])
    return a, b, c, d


class AnalogStack:
    """Assembles A(minv) and B(minv) for one drive set and mode; the constant parts are built
    once."""

    def __init__(self, drives, mode: str, cmf_designs=None):
        if mode not in MODES:
            raise ValueError(f"unknown plant mode {mode!r}; choose one of {', '.join(MODES)}")
        if mode == "cmf" and (cmf_designs is None or len(cmf_designs) != NJ):
            raise ValueError("mode cmf needs one continuous model-following design per joint")
        self.mode = mode
        self.layout = lay = StateLayout(mode)
        n, m = lay.size, N_INPUTS
        v = drives.vector
        N, Jm, Bm, Kf, Bf, Bl = v("N"), v("Jm"), v("Bm"), v("Kf"), v("Bf"), v("Bl")
        Kc, T1, T2, Kv, Ki = v("Kc"), v("T1"), v("T2"), v("Kv"), v("Ki")
        idx = np.arange(NJ)
        q_i, qd_i, g_i, gd_i, c_i = (idx + k * NJ for k in range(5))

        # Row maps (7 x n state, 7 x m input) of the transducer torque Ts and the torque command
        # Tc.
        ts_x, ts_u = np.zeros((NJ, n)), np.zeros((NJ, m))
        tc_x, tc_u = np.zeros((NJ, n)), np.zeros((NJ, m))
        if mode == "rigid":
            ts_u[idx, idx] = 1.0
        else:
            ts_x[idx, g_i], ts_x[idx, q_i] = Kf, -Kf
            ts_x[idx, gd_i], ts_x[idx, qd_i] = Bf, -Bf
        a_mat, b_mat = np.zeros((n, n)), np.zeros((n, m))
        if mode in ("torque", "rigid"):
            tc_u[idx, idx] = 1.0
        elif mode == "velocity":
            z_i = lay.extra(0)
            tc_x[idx, qd_i], tc_x[idx, z_i], tc_u[idx, idx] = -Kv, Ki, Kv
            a_mat[z_i, qd_i] = -1.0
            b_mat[z_i, idx] = 1.0
        else:  # cmf
            for j, design in enumerate(cmf_designs):
                ar, br, cr, dr = miso_realisation(design.R, design.S, design.T)
                xr = lay.extra(0)[j] + np.arange(3)
                a_mat[np.ix_(xr, xr)] = ar
                b_mat[xr, j] += br[:, 0]  # Td
                a_mat[xr, :] += np.outer(br[:, 1], ts_x[j])  # -S/R acting on Ts
                tc_x[j, xr] = cr
                tc_u[j, j] += dr[0]
                tc_x[j] += dr[1] * ts_x[j]
        self.ts_x, self.ts_u, self.tc_x, self.tc_u = ts_x, ts_u, tc_x, tc_u

        a_mat[q_i, qd_i] = 1.0
        if mode != "rigid":
            a_mat[g_i, gd_i] = 1.0
            e_x, e_u = tc_x - ts_x, tc_u - ts_u
            ratio = T1 / T2
            tm_x = Kc[:, None] * (ratio[:, None] * e_x)
            tm_x[idx, c_i] += Kc * (1.0 - ratio)
            tm_u = Kc[:, None] * (ratio[:, None] * e_u)
            n2jm = N**2 * Jm
            a_mat[gd_i] = (-ts_x + N[:, None] * tm_x) / n2jm[:, None]
            a_mat[gd_i, gd_i] -= N**2 * Bm / n2jm
            b_mat[gd_i] = (-ts_u + N[:, None] * tm_u) / n2jm[:, None]
            b_mat[gd_i, 2 * NJ + idx] += 1.0 / n2jm
            a_mat[c_i] = e_x / T2[:, None]
            a_mat[c_i, c_i] -= 1.0 / T2
            b_mat[c_i] = e_u / T2[:, None]
        self.a_const, self.b_const = a_mat, b_mat
        # Net link torque Ts - Bl qd + bias_link, multiplied by minv in the qd rows.
        self.link_x = ts_x.copy()
        self.link_x[idx, qd_i] -= Bl
        self.link_u = ts_u.copy()
        self.link_u[idx, NJ + idx] += 1.0
        self._qd_rows = qd_i

    def matrices(self, minv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A and B with the link inertia frozen at M^-1 = minv (7x7, 1/(kg m^2))."""
        return frozen_matrices(
            self.a_const, self.b_const, self.link_x, self.link_u, self._qd_rows, minv
        )

    def transducer_torque(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Ts (N m) of state x under input u (u matters only in mode rigid, where Ts = Tc)."""
        return self.ts_x @ x + self.ts_u @ u

    def torque_command(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Tc (N m) entering the RRC loops: the command itself, or what the analog loop makes of
        it."""
        return self.tc_x @ x + self.tc_u @ u


def frozen_matrices(
    a_const, b_const, link_x, link_u, qd_rows, minv
) -> tuple[np.ndarray, np.ndarray]:
    """A and B of `AnalogStack` with M^-1 = minv frozen, for any leading lane axes (the lanes'
    stacked constants and minv (..., 7, 7)); `AnalogStack.matrices` is the one-lane case."""
    lead = np.shape(minv)[:-2]
    a_mat = np.broadcast_to(a_const, lead + a_const.shape[-2:]).copy()
    b_mat = np.broadcast_to(b_const, lead + b_const.shape[-2:]).copy()
    a_mat[..., qd_rows, :] += minv @ link_x
    b_mat[..., qd_rows, :] += minv @ link_u
    return a_mat, b_mat
