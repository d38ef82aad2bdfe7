"""Transfer functions of one joint's flexible drive and of the RRC torque loop around it.

Polynomials are numpy coefficient arrays, highest power first, in s (rad/s). Parameters come
from ``rrc_description.drive_params.JointDrive`` (SI: N m, rad, s, kg m^2).
Sources: SPEC section 2 (Eqs. 3.2-3.12) and section 3 (Eqs. 3.13, 3.25); disturbance path
Eq. 3.54; equivalent inertia and damping Eqs. 3.48-3.49.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .pole_placement import polymul

__all__ = [
    "drive_denominator",
    "drive_numerator",
    "drive_pole_limit",
    "TorqueLoopTF",
    "rrc_loop",
    "rrc_disturbance_numerator",
    "equivalent_inertia",
    "equivalent_damping",
    "disturbance_scale",
    "is_hurwitz",
    "frequency_response",
    "bandwidth_rad_s",
    "single_joint_state_space",
]


def _mul(*polys) -> np.ndarray:
    out = np.array([1.0])
    for p in polys:
        out = polymul(out, p)
    return out


def drive_denominator(d, jl: float) -> np.ndarray:
    """D3(s) = N^2 (Jm s + Bm)(Jl s^2 + (Bl + Bf) s + Kf) + (Jl s + Bl)(Bf s + Kf)   (Eq.
    3.10-3.11)."""
    n2 = d.N**2
    return np.polyadd(
        n2 * _mul([d.Jm, d.Bm], [jl, d.Bl + d.Bf, d.Kf]), _mul([jl, d.Bl], [d.Bf, d.Kf])
    )


def drive_numerator(d, jl: float) -> np.ndarray:
    """N (Jl s + Bl)(Bf s + Kf): numerator of G = Ts/Tm after the s = 0 cancellation (Eq. 3.10)."""
    return d.N * _mul([jl, d.Bl], [d.Bf, d.Kf])


def drive_pole_limit(d) -> np.ndarray:
    """Roots of N^2 Jm s^2 + (N^2 Bm + Bf) s + Kf (Eq. 3.12): where two drive poles go as Jl grows,
    rad/s."""
    return np.roots([d.N**2 * d.Jm, d.N**2 * d.Bm + d.Bf, d.Kf])


@dataclass(frozen=True)
class TorqueLoopTF:
    """Closed RRC torque loop Ts/Tc = B(s)/A(s) of one joint at link inertia Jl (Eq. 3.25)."""

    num: np.ndarray  # B(s), degree 3
    den: np.ndarray  # A(s), degree 4
    jl: float


def rrc_loop(d, jl: float) -> TorqueLoopTF:
    """B = N Kc (T1 s + 1)(Jl s + Bl)(Bf s + Kf);  A = (T2 s + 1) D3 + B   (Eq. 3.25 with Gc of Eq.
    3.13)."""
    b = d.Kc * _mul([d.T1, 1.0], drive_numerator(d, jl))
    a = np.polyadd(_mul([d.T2, 1.0], drive_denominator(d, jl)), b)
    return TorqueLoopTF(b, a, jl)


def rrc_disturbance_numerator(d, jl: float) -> np.ndarray:
    """Numerator of Ts/Tdist for the RRC loop with Tc = 0, over the same A(s) (Eq. 3.54).

    -(T2 s + 1) N^2 (Jm s + Bm)(Bf s + Kf): the drive's motor side and lead loaded through the
    spring (B7..B4 of Eq. 3.54 are this product's coefficients). The net link torque
    Tapp = Ts + Tdist then has Tapp/Tdist = (A + that)/A. At DC a held-free link settles where
    Ts = -N^2 Bm Kf / A(0) per unit disturbance. The link inertia enters through A only.
    """
    return -(d.N**2) * _mul([d.T2, 1.0], [d.Jm, d.Bm], [d.Bf, d.Kf])


def equivalent_inertia(d, jl: float) -> float:
    """Jeq = N Jm / Kc + Jl (1 + N Kc)/(N Kc), kg m^2 (Eq. 3.48)."""
    return d.N * d.Jm / d.Kc + jl * (1.0 + d.N * d.Kc) / (d.N * d.Kc)


def equivalent_damping(d) -> float:
    """Beq = N Bm / Kc + Bl (1 + N Kc)/(N Kc), N m s/rad (Eq. 3.49)."""
    return d.N * d.Bm / d.Kc + d.Bl * (1.0 + d.N * d.Kc) / (d.N * d.Kc)


def disturbance_scale(d) -> float:
    """(1 + N Kc)/(N Kc): steady Tc per unit torque to cancel on a held link (Eqs. 3.55-3.56)."""
    return (1.0 + d.N * d.Kc) / (d.N * d.Kc)


def is_hurwitz(poly: np.ndarray) -> bool:
    """True when every root of `poly` has a negative real part."""
    return bool(np.all(np.roots(poly).real < 0.0))


def frequency_response(num: np.ndarray, den: np.ndarray, w_rad_s: np.ndarray) -> np.ndarray:
    """Complex value of num/den at s = j w."""
    s = 1j * np.asarray(w_rad_s, dtype=float)
    return np.polyval(num, s) / np.polyval(den, s)


def bandwidth_rad_s(
    num: np.ndarray, den: np.ndarray, w_ref: float = 10.0, w_max: float = 1e5
) -> float:
    """Torque-loop bandwidth, rad/s: the first frequency above `w_ref` where |num/den (jw)| falls
    3 dB below its passband value |num/den (j w_ref)|.

    The reference is the passband at w_ref = 10 rad/s, not DC: below about Bl/Jl (0.01-5 rad/s
    for our joints) the RRC loop's gain is set by the viscous dampings, not by the loop, and the
    DC-relative -3 dB point would land there. Returns inf when the gain never drops that far
    up to `w_max`.
    """
    w = np.geomspace(w_ref, w_max, 20000)
    mag = np.abs(frequency_response(num, den, w))
    threshold = mag[0] / np.sqrt(2.0)
    below = np.nonzero(mag < threshold)[0]
    if below.size == 0:
        return float("inf")
    k = below[0]
    f = (np.log(threshold) - np.log(mag[k - 1])) / (np.log(mag[k]) - np.log(mag[k - 1]))
    return float(np.exp(np.log(w[k - 1]) + f * (np.log(w[k]) - np.log(w[k - 1]))))


def single_joint_state_space(d, jl: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One joint with its RRC loop and a rigid link of inertia Jl (Eqs. 3.2, 3.5, 3.9, 3.13).

    State [theta_l rad, theta_l' rad/s, theta_g rad, theta_g' rad/s, c lead state N m];
    inputs [Tc, Tdist] (N m; Tdist acts on the link); output Ts (N m). Returns (A, B, C).
    """
    n2jm = d.N**2 * d.Jm
    ratio = d.T1 / d.T2
    c_ts = np.array([-d.Kf, -d.Bf, d.Kf, d.Bf, 0.0])  # Ts = Kf (g - l) + Bf (g' - l')
    a = np.zeros((5, 5))
    b = np.zeros((5, 2))
    a[0, 1] = 1.0
    a[1] = c_ts / jl
    a[1, 1] -= d.Bl / jl
    b[1, 1] = 1.0 / jl
    a[2, 3] = 1.0
    # Tm = Kc (ratio e + (1 - ratio) c), e = Tc - Ts
    a[3] = (-c_ts - d.N * d.Kc * ratio * c_ts) / n2jm
    a[3, 3] -= d.N**2 * d.Bm / n2jm
    a[3, 4] += d.N * d.Kc * (1.0 - ratio) / n2jm
    b[3, 0] = d.N * d.Kc * ratio / n2jm
    a[4] = -c_ts / d.T2
    a[4, 4] -= 1.0 / d.T2
    b[4, 0] = 1.0 / d.T2
    return a, b, c_ts.reshape(1, 5)
