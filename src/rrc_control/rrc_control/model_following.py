"""Model-following torque loop designs R Tc = T Td - S Ts (SPEC section 4, Eqs. 3.14-3.24,
3.37-3.44).

The plant is the closed RRC loop B/A of one joint (``drive_tf.rrc_loop``). Both designs solve
A R' + B- S = A0 Am (Eq. 3.23) with ``pole_placement.solve_diophantine``, then R = R' B+,
T = A0 Bm' with Bm = B- Bm'. Polynomials are highest-power first; continuous in s (rad/s),
discrete in z at period h (s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import drive_tf
from .pole_placement import DesignError, polymul, solve_diophantine, trim, tustin_polynomials

__all__ = [
    "ModelFollowingSpec",
    "CTCMF_BASELINE",
    "CTDMF_BASELINE",
    "RSTDesign",
    "continuous_design",
    "zoh_model",
    "discrete_design",
    "robustness_M",
]


@dataclass(frozen=True)
class ModelFollowingSpec:
    """Model wn^2/(s^2 + 2 zeta wn s + wn^2) (wn rad/s), observer (s + a)^2 (a rad/s); h_s = 0 for
    continuous."""

    wn: float
    zeta: float
    a: float
    h_s: float = 0.0

    def validate(self) -> None:
        for name in ("wn", "zeta", "a"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise DesignError(
                    f"model-following {name} must be positive and finite, got {value!r}"
                )
        if self.h_s < 0.0 or not math.isfinite(self.h_s):
            raise DesignError(f"model-following period h_s must be >= 0, got {self.h_s!r}")


CTCMF_BASELINE = ModelFollowingSpec(wn=400.0, zeta=1.0, a=800.0)  # Table 4.1
CTDMF_BASELINE = ModelFollowingSpec(wn=300.0, zeta=1.0, a=600.0, h_s=0.001)  # Table 4.1


@dataclass(frozen=True)
class RSTDesign:
    """R Tc = T Td - S Ts; `plant_num/den` is the B/A the design was made for; `model_num/den` is
    Bm/Am."""

    R: np.ndarray
    S: np.ndarray
    T: np.ndarray
    plant_num: np.ndarray
    plant_den: np.ndarray
    model_num: np.ndarray
    model_den: np.ndarray
    jl: float
    h_s: float  # 0.0: continuous

    def closed_loop(self, plant_num=None, plant_den=None) -> tuple[np.ndarray, np.ndarray]:
        """Ts/Td = B T / (A R + B S) for the design plant, or for another plant B/A (mismatch)."""
        b = self.plant_num if plant_num is None else plant_num
        a = self.plant_den if plant_den is None else plant_den
        return polymul(b, self.T), np.polyadd(polymul(a, self.R), polymul(b, self.S))


def _check_stable(poly: np.ndarray, discrete: bool, what: str) -> None:
    roots = np.roots(trim(poly))
    bad = np.abs(roots) >= 1.0 if discrete else roots.real >= 0.0
    if np.any(bad):
        raise DesignError(f"{what} is unstable: roots {np.round(roots[bad], 4).tolist()}")


def continuous_design(drive, jl: float, spec: ModelFollowingSpec = CTCMF_BASELINE) -> RSTDesign:
    """CTCMF (SPEC section 4): every zero of B cancelled (B+ = B/b3, B- = b3), R' = 1/A4, deg S =
    3, deg T = 2."""
    spec.validate()
    loop = drive_tf.rrc_loop(drive, jl)
    b, a = trim(loop.num), trim(loop.den)
    _check_stable(b, False, f"{drive.name}: RRC loop numerator B (the zeros cancelled by CTCMF)")
    b_lead = b[0]
    b_plus = b / b_lead
    am = np.array([1.0, 2.0 * spec.zeta * spec.wn, spec.wn**2])
    a0 = polymul([1.0, spec.a], [1.0, spec.a])
    r_prime, s = solve_diophantine(a, [b_lead], polymul(a0, am), deg_x=0, deg_y=3)
    t = a0 * (spec.wn**2 / b_lead)  # Bm = B- Bm', Bm = wn^2
    design = RSTDesign(polymul(r_prime, b_plus), s, t, b, a, np.array([spec.wn**2]), am, jl, 0.0)
    _check_stable(design.closed_loop()[1], False, f"{drive.name}: CTCMF closed loop")
    return design


def zoh_model(spec: ModelFollowingSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Bm'(z) times b-, Am(z), A0(z)) of SPEC section 4: ZOH equivalents of wn^2/(s + wn)^2 and (s
    + a)^2."""
    h, wn = spec.h_s, spec.wn
    e = math.exp(-wn * h)
    bm1 = 1.0 - e * (1.0 + wn * h)
    bm0 = e * (e - 1.0 + wn * h)
    am = np.array([1.0, -2.0 * e, e * e])
    ea = math.exp(-spec.a * h)
    a0 = np.array([1.0, -2.0 * ea, ea * ea])
    return 0.5 * np.array([bm1, bm0]), am, a0


def discrete_design(drive, jl: float, spec: ModelFollowingSpec = CTDMF_BASELINE) -> RSTDesign:
    """CTDMF (SPEC section 4): Tustin plant, B- = b (z + 1) kept, B+ monic cubic cancelled; deg R =
    S = T = 3."""
    spec.validate()
    if spec.h_s <= 0.0:
        raise DesignError("discrete model-following design needs a period h_s > 0")
    loop = drive_tf.rrc_loop(drive, jl)
    bz, az = tustin_polynomials(loop.num, loop.den, spec.h_s)
    bz = trim(bz)
    # B(z) = b_lead (z + 1) B+(z): divide out the Tustin zero at z = -1 exactly.
    quotient, remainder = np.polydiv(bz, np.array([1.0, 1.0]))
    if abs(remainder[-1]) > 1e-9 * np.abs(bz).max():
        raise DesignError(
            f"{drive.name}: Tustin numerator has no zero at z = -1 (relative degree is not 1)"
        )
    b_lead = quotient[0]
    b_plus = quotient / b_lead
    _check_stable(b_plus, True, f"{drive.name}: cancelled zeros B+ of the discrete RRC loop")
    bm_prime, am, a0 = zoh_model(spec)
    b_minus = b_lead * np.array([1.0, 1.0])
    r_prime, s = solve_diophantine(az, b_minus, polymul(a0, am), deg_x=0, deg_y=3)
    t = polymul(a0, bm_prime / b_lead)
    model_num = polymul([1.0, 1.0], bm_prime)
    design = RSTDesign(polymul(r_prime, b_plus), s, t, bz, az, model_num, am, jl, spec.h_s)
    _check_stable(design.closed_loop()[1], True, f"{drive.name}: CTDMF closed loop")
    return design


def robustness_M(drive, design: RSTDesign, w_rad_s: np.ndarray) -> np.ndarray:
    """M(jw) of the small-gain test (Eqs. 3.31-3.36) for a continuous design at its nominal Jl.

    With L = Jl s^2 + Bl s, the closed loop's characteristic polynomial times s is X + L Y, where
    X = N^2 (T2 s + 1)(Jm s^2 + Bm s)(Bf s + Kf) R (the thesis's NM). An inertia/damping error
    enters as delta = dL/(L + dL), |delta| <= 1 for dJl, dBl >= 0, and M = X/(X + L_nom Y).
    """
    d = drive
    s = 1j * np.asarray(w_rad_s, dtype=float)
    r, sp = np.polyval(design.R, s), np.polyval(design.S, s)
    pm = d.Jm * s**2 + d.Bm * s
    f = d.Bf * s + d.Kf
    lag = d.T2 * s + 1.0
    lead = d.N * d.Kc * (d.T1 * s + 1.0)
    x = d.N**2 * lag * pm * f * r
    y = (lag * (d.N**2 * pm + f) + lead * f) * r + lead * f * sp
    l_nom = design.jl * s**2 + d.Bl * s
    return x / (x + l_nom * y)
