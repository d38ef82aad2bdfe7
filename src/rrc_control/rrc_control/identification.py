"""Identification of the real arm's drives from a recorded run (issue 14): per joint the RRC
torque-loop gain factor (Kc actual / the drive file's), the Coulomb and the viscous friction at
the gear output; from the link equation, the payload's mass when the run excites it.

What it reads (`RunSignals`, at the 1 kHz tick): link angle q and rate q' (resolvers,
/joint_states position and velocity), the transducer torque Ts (/joint_states effort) and the
command Tc into the RRC loops, held over each tick (/torque_command: ECT's at 1/hc, CTDMF's
1 kHz loop's every tick). It never reads the case: the drive file gives only what the model
already believes (N, Jm, Kf, Bf, T1, T2, Bl and the nominal Kc the factor is relative to).

The regression (SPEC sections 2-3). The gear angle is not measured; the spring relation (3.9)
Ts = Kf (g - q) + Bf (g' - q') gives it from q and Ts:

    g' = q' + s/(Bf s + Kf) Ts                                                   (3.9)

The motor side (3.3-3.5) with the RRC loop (3.13), Tm = Kc (T1 s + 1)/(T2 s + 1) (Tc - Ts),
multiplied by (T2 s + 1), and friction at the gear output F(g') = Fc tanh(g'/w) + Bv g'
(Bv: all the viscous damping on the gear, N^2 Bm in the drive file's terms):

    (T2 s + 1) [N^2 Jm s g' + Ts]
        = (N Kc) (T1 s + 1)(Tc - Ts) - Bv (T2 s + 1) g' - Fc (T2 s + 1) tanh(g'/w)

is linear in theta = (N Kc, Bv, Fc) for a given smoothing w of the Coulomb step; w itself is
found per joint as the minimum of the residual over w (a 1-D search; the residual has one sharp
minimum, at the plant's own 0.02 rad/s on every joint here, and a w fixed 2x off would bias Kc
by 5-11% and Fc by 19-33%: measured). The intervals are conditional on that w. Every term is
passed through the same low-pass L(s) = lambda^4/(s + lambda)^4 (a state-variable filter: L
times any of the s-polynomials above is proper, so no signal is differentiated numerically;
lambda = 150 rad/s, below the drive and loop modes' 150-450 rad/s which the 1 kHz samples
resolve, above the path's content). Ts and q' are taken as linear between samples (first-order
hold), Tc and the friction term as held over each tick (zero-order hold: the DAC's and the
plant's friction input). Tc is the command as sent, before the 12-bit DAC: its quantum (up to 1
N m at joints 1-2) is noise to the regression, not a bias. Least squares per joint on y = L (T2
s + 1)[N^2 Jm s g' + Ts] against the three filtered regressors; 95% intervals from the
Newey-West (HAC) covariance, because the filtered residuals are correlated over ~1/lambda (a
plain sigma^2 (A'A)^-1 is 5.5-6x narrower: measured).

What is not identifiable, and why (measured on the hardware case's excitation): the drive
file's Jm, Kf, Bf, T1, T2 are taken as known. Jm can be fitted as well (`fit_motor_inertia`;
within +/-0.5-3% at joints 1-6 from 15 s, Kc unchanged, though joint 5's Kc interval widens to
~1.1% in a 10 s run), but not at the tool roll: there Ts carries 4% of the motor side's torque
balance (`ts_share`, rms; 92-95% at joints 1-4, 21-33% at 5-6: the link is 0.0016 kg m^2
against N^2 Jm = 0.042), so the equation is nearly homogeneous in (N Kc, Jm, Bv, Fc) and only
their ratios are identifiable (the fit collapses to all-zero); a Jm 10% off in the drive file
biases Kc there by +9% (joint 5: +6.6%, joints 1-4 < 0.7%). Kf 10% off or T1 5% off bias Kc by
< 0.6% and 1.2%.

What the run must excite, per joint (else `IdentificationError` names joint, parameter and
why): the gear must reverse (Coulomb vs a constant offset) at rates well above w, both signs
for a good share of the run; Tc - Ts must vary independently of g' (N Kc vs Bv: a run at one
speed confounds them); and each interval must be narrow enough (`Thresholds`). Only torque
commands identify Kc: a PD run's Tc is made inside the analog velocity loop and a CTCMF run's
inside the analog model-following filter (neither is on the wire), so they are refused.

The payload (`identify_payload`): the link equation (2.1 with 3.2) M(q) q'' + h(q, q') + Bl q' = Ts
is linear in link 7's ten inertial parameters (Pinocchio's joint-torque regressor); the
difference between Ts and the unloaded model's torque is regressed on link 7's columns, with q''
from the same filtered derivative applied to both sides; the mass is reported only if its
interval is narrow (gravity torques must vary with the wrist's pose).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, signal

from rrc_description.drive_params import DriveSet

__all__ = [
    "RunSignals",
    "JointEstimate",
    "Identification",
    "IdentificationError",
    "Thresholds",
    "identify",
    "identify_payload",
    "FILTER_BANDWIDTH_RAD_S",
    "FRICTION_SMOOTHING_RAD_S",
]

# lambda of L(s): below the drive and loop modes (150-450 rad/s), above the excitation (<= 23
# rad/s).
FILTER_BANDWIDTH_RAD_S = 150.0
FILTER_ORDER = 4
# w of the Coulomb model tanh(g'/w) is estimated per joint (the residual's minimum over this
# range, 1-D search; measured: a w fixed 2x off biases Kc by 5-11% and Coulomb by 19-33%).
SMOOTHING_RANGE_RAD_S = (0.002, 0.2)
# the excitation checks count gear rates beyond 5x max(w, this) as clearly moving
FRICTION_SMOOTHING_RAD_S = 0.02
# The first samples are the filters' start (they start at rest at the first sample's values).
SETTLE_S = 0.1
Z95 = 1.959964


class IdentificationError(ValueError):
    """A run that does not identify what was asked; the message names joint, parameter and why."""


@dataclass(frozen=True)
class Thresholds:
    """When a run excites a parameter enough (else refused): 95% interval half-widths and the
    gear's reversals. Each carries its reason."""

    # 1%: the factor must be known to well under the 3% the issue asks of it.
    kc_rel: float = 0.01
    # 10% of the drive file's nominal Coulomb term (the model's prior scale; 0 friction is fine)
    coulomb_of_nominal: float = 0.10
    # the viscous term is a by-product (its truth is the drive file's): refuse only if unknown
    # to more than its own size
    viscous_of_nominal: float = 1.0
    # reversals of the gear above 5 w (a Coulomb step needs both sides), and the share of the
    # run on each side at more than 5 w
    reversals: int = 4
    side_share: float = 0.1


@dataclass(frozen=True)
class RunSignals:
    """Samples at every tick t_s (s, uniform dt_s): q (n, 7) rad, qd (n, 7) rad/s, ts (n, 7) N m,
    tc (n, 7) N m: the command held over [t_k, t_k + dt)."""

    t_s: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    ts: np.ndarray
    tc: np.ndarray
    source: str = ""

    @property
    def dt_s(self) -> float:
        return float(np.median(np.diff(self.t_s)))

    def __post_init__(self):
        n = len(self.t_s)
        for name in ("q", "qd", "ts", "tc"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (n, 7):
                raise IdentificationError(f"{name} has shape {a.shape}, expected ({n}, 7)")
            if not np.all(np.isfinite(a)):
                raise IdentificationError(f"{name} has non-finite samples")
            object.__setattr__(self, name, a)
        if n < 100:
            raise IdentificationError(f"{n} ticks: too short a run to identify anything")
        steps = np.diff(self.t_s)
        if np.any(np.abs(steps - np.median(steps)) > 1e-6 * np.median(steps) + 1e-9):
            raise IdentificationError(
                "the ticks are not uniform (a gap in /joint_states?): identification needs every "
                "tick"
            )


@dataclass(frozen=True)
class JointEstimate:
    """One joint: the estimates, their 95% intervals, the fit and the excitation measures."""

    kc_scale: float
    kc_scale_ci95: tuple[float, float]
    coulomb_nm: float
    coulomb_nm_ci95: tuple[float, float]
    viscous_nm_s: float
    viscous_nm_s_ci95: tuple[float, float]
    coulomb_smoothing_rad_s: float
    rms_residual_nm: float
    fit_r2: float
    reversals: int
    side_share: tuple[float, float]
    ts_share: float = float(
        "nan"
    )  # rms of L (T2 s+1) Ts over that of y: how much of the motor side Ts carries
    problems: tuple[str, ...] = ()
    motor_inertia_scale: float | None = None  # fit_motor_inertia: Jm / the drive file's
    motor_inertia_scale_ci95: tuple[float, float] | None = None

    def record(self) -> dict:
        return {
            "kc_scale": self.kc_scale,
            "kc_scale_ci95": list(self.kc_scale_ci95),
            "coulomb_nm": self.coulomb_nm,
            "coulomb_nm_ci95": list(self.coulomb_nm_ci95),
            "viscous_nm_s": self.viscous_nm_s,
            "viscous_nm_s_ci95": list(self.viscous_nm_s_ci95),
            "coulomb_smoothing_rad_s": self.coulomb_smoothing_rad_s,
            "rms_residual_nm": self.rms_residual_nm,
            "fit_r2": self.fit_r2,
            "reversals": self.reversals,
            "side_share": list(self.side_share),
        }


@dataclass(frozen=True)
class Identification:
    joints: tuple[JointEstimate, ...]
    payload: dict
    samples: int
    source: str = ""
    residuals: dict = field(
        default_factory=dict, compare=False, repr=False
    )  # joint -> (t, y, fit)

    def record(self) -> dict:
        """{joint_i: {kc_scale, coulomb_nm, viscous_nm_s, ...}, payload, method}: the keys of
        `rrcsim run --json`'s parameters, per joint."""
        out = {f"joint_{j + 1}": e.record() for j, e in enumerate(self.joints)}
        out["payload"] = self.payload
        out["method"] = {
            "source": self.source,
            "samples": self.samples,
            "filter_bandwidth_rad_s": FILTER_BANDWIDTH_RAD_S,
            "smoothing_range_rad_s": list(SMOOTHING_RANGE_RAD_S),
            "regression": "(T2 s+1)[N^2 Jm s g' + Ts] = N Kc (T1 s+1)(Tc-Ts) - Bv (T2 s+1) g' - "
            "Fc (T2 s+1) tanh(g'/w), "
            "g' = q' + s Ts/(Bf s+Kf), all through lambda^4/(s+lambda)^4",
        }
        return out

    @property
    def kc_scale(self) -> tuple[float, ...]:
        return tuple(e.kc_scale for e in self.joints)

    @property
    def coulomb_nm(self) -> tuple[float, ...]:
        return tuple(e.coulomb_nm for e in self.joints)


def _lowpass() -> np.ndarray:
    return (
        np.poly([-FILTER_BANDWIDTH_RAD_S] * FILTER_ORDER) / FILTER_BANDWIDTH_RAD_S**FILTER_ORDER
    )  # 1/L(s)


def _filter(num, den, x: np.ndarray, dt: float, hold: str) -> np.ndarray:
    """num/den (s) applied to samples x (n,) with hold 'foh' (linear between samples) or 'zoh',
    started at rest at x[0] (steady state)."""
    num_d, den_d, zi_unit = _discrete(
        tuple(np.atleast_1d(num).astype(float).tolist()),
        tuple(np.atleast_1d(den).astype(float).tolist()),
        float(dt),
        hold,
    )
    return signal.lfilter(num_d, den_d, x, zi=zi_unit * x[0])[0]


@functools.lru_cache(maxsize=256)
def _discrete(num: tuple, den: tuple, dt: float, hold: str):
    """num/den (s) discretized at dt with `hold`, and the steady-state initial condition of a unit
    input (scipy's, computed once: an identification filters the same few transfer functions
    hundreds of times, the Coulomb regressor once per smoothing tried)."""
    num_d, den_d, _ = signal.cont2discrete((np.array(num), np.array(den)), dt, method=hold)
    num_d = np.ravel(num_d)
    zi_unit = signal.lfilter_zi(num_d, den_d)
    for a in (num_d, den_d, zi_unit):
        a.flags.writeable = False
    return num_d, den_d, zi_unit


def _hac_covariance(a: np.ndarray, r: np.ndarray, lags: int) -> np.ndarray:
    """Newey-West covariance of the least-squares estimate (regressors a (n, p), residuals r)."""
    xtx_inv = np.linalg.inv(a.T @ a)
    u = a * r[:, None]
    s = u.T @ u
    for lag in range(1, lags + 1):
        g = u[lag:].T @ u[:-lag]
        s += (1.0 - lag / (lags + 1)) * (g + g.T)
    return xtx_inv @ s @ xtx_inv


def _regressors(sig: RunSignals, d, j: int):
    """y and the w-independent regressors (N Kc, Bv) of joint j, filtered (module docstring),
    and the function giving the Coulomb regressor for a smoothing w."""
    dt = sig.dt_s
    inv_l = _lowpass()
    n2jm = d.N**2 * d.Jm
    lead2, lead1 = np.array([d.T2, 1.0]), np.array([d.T1, 1.0])
    spring = np.array([d.Bf, d.Kf])
    ts, qd, tc = sig.ts[:, j], sig.qd[:, j], sig.tc[:, j]
    gd = qd + _filter([1.0, 0.0], spring, ts, dt, "foh")  # g' from the spring relation (3.9)
    # y = L (T2 s+1)[N^2 Jm s (q' + s Ts/(Bf s+Kf)) + Ts]
    y = _filter(np.polymul(lead2, [n2jm, 0.0]), inv_l, qd, dt, "foh") + _filter(
        np.polymul(lead2, np.polyadd([n2jm, 0.0, 0.0], spring)),
        np.polymul(inv_l, spring),
        ts,
        dt,
        "foh",
    )
    a_kc = _filter(lead1, inv_l, tc, dt, "zoh") - _filter(lead1, inv_l, ts, dt, "foh")
    a_bv = -(
        _filter(lead2, inv_l, qd, dt, "foh")
        + _filter(np.polymul(lead2, [1.0, 0.0]), np.polymul(inv_l, spring), ts, dt, "foh")
    )
    # L (T2 s+1) s g': the motor-inertia term over N^2 Jm (a regressor when Jm is fitted too)
    a_jm = _filter(np.polymul(lead2, [1.0, 0.0]), inv_l, qd, dt, "foh") + _filter(
        np.polymul(lead2, [1.0, 0.0, 0.0]), np.polymul(inv_l, spring), ts, dt, "foh"
    )
    keep = sig.t_s - sig.t_s[0] >= SETTLE_S

    def coulomb_regressor(w: float) -> np.ndarray:
        return -_filter(lead2, inv_l, np.tanh(gd / w), dt, "zoh")[keep]

    return (
        y[keep],
        np.column_stack([a_kc, a_bv])[keep],
        coulomb_regressor,
        sig.t_s[keep],
        gd,
        n2jm * a_jm[keep],
    )


def _fit_smoothing(y: np.ndarray, a2: np.ndarray, coulomb_regressor) -> tuple[float, np.ndarray]:
    """The friction smoothing w that minimises the residual (a 1-D search on log w over
    SMOOTHING_RANGE_RAD_S: the model is linear in theta for each w) and the regressors at it."""

    def rss(log_w: float) -> float:
        a = np.column_stack([a2, coulomb_regressor(math.exp(log_w))])
        theta, *_ = np.linalg.lstsq(a, y, rcond=None)
        return float(np.sum((y - a @ theta) ** 2))

    grid = np.log(np.geomspace(*SMOOTHING_RANGE_RAD_S, 13))
    k = int(np.argmin([rss(v) for v in grid]))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    best = optimize.minimize_scalar(
        rss, bounds=(lo, hi), method="bounded", options={"xatol": 1e-3}
    ).x
    w = float(math.exp(best))
    return w, np.column_stack([a2, coulomb_regressor(w)])


def identify(
    sig: RunSignals,
    drives: DriveSet,
    thresholds: Thresholds = Thresholds(),
    payload: bool = True,
    fit_motor_inertia: bool = False,
) -> Identification:
    """Per-joint estimates from `sig` (the drive file's `drives` is the model's prior: N, Jm,
    Kf, Bf, T1, T2 known, Kc nominal). fit_motor_inertia: Jm is a fourth unknown (its term
    N^2 Jm s g' moves to the regressors); then only Kc/Jm is identifiable where Ts carries little
    of the motor side's torque (the tool roll: see `ts_share`). Raises IdentificationError naming
    every joint and parameter the run does not excite enough."""
    lags = int(math.ceil(10.0 / (FILTER_BANDWIDTH_RAD_S * sig.dt_s)))  # ~10 filter time constants
    estimates, problems, residuals = [], [], {}
    gd = np.zeros_like(sig.qd)
    for j, d in enumerate(drives.joints):
        name = f"joint_{j + 1}"
        y, a2, coulomb_regressor, t, gd[:, j], a_jm = _regressors(sig, d, j)
        ts_share = (
            float(np.std(y - a_jm) / np.std(y)) if np.std(y) > 0 else 0.0
        )  # L (T2 s+1) Ts in y
        if fit_motor_inertia:
            y, a2 = y - a_jm, np.column_stack([a2, -a_jm])
        w, a = _fit_smoothing(y, a2, coulomb_regressor)
        theta, *_ = np.linalg.lstsq(a, y, rcond=None)
        r = y - a @ theta
        cov = _hac_covariance(a, r, lags)
        half = Z95 * np.sqrt(np.maximum(np.diag(cov), 0.0))
        nkc0 = d.N * d.Kc
        kc, bv, fc = theta[0] / nkc0, theta[1], theta[-1]
        kc_half = half[0] / nkc0
        half = np.array([half[0], half[1], half[-1], half[2] if fit_motor_inertia else np.nan])
        jm = (
            (float(theta[2]), (float(theta[2] - half[3]), float(theta[2] + half[3])))
            if fit_motor_inertia
            else None
        )
        fast = 5 * max(w, FRICTION_SMOOTHING_RAD_S)
        signs = np.sign(gd[np.abs(gd[:, j]) > fast, j])
        reversals = int(np.count_nonzero(np.diff(signs) != 0)) if signs.size else 0
        share = (float(np.mean(gd[:, j] > fast)), float(np.mean(gd[:, j] < -fast)))
        mine = []
        if reversals < thresholds.reversals or min(share) < thresholds.side_share:
            mine.append(
                f"{name}: Coulomb friction not excited: the gear reversed {reversals} times above "
                f"{fast:.3g} rad/s and ran {share[0]:.0%}/{share[1]:.0%} of the run each way "
                f"(needs >= {thresholds.reversals} and >= {thresholds.side_share:.0%})"
            )
        if not kc_half <= thresholds.kc_rel * abs(kc):
            mine.append(
                f"{name}: Kc not excited enough: 95% interval +/-{kc_half:.3g} on the factor "
                f"{kc:.4g} "
                f"(needs <= {thresholds.kc_rel:.0%}; Tc - Ts must vary apart from the gear rate"
                + (
                    f"; with Jm fitted too only Kc/Jm is identifiable when Ts carries little of "
                    f"the motor side's "
                    f"torque: here {ts_share:.1%} of it"
                    if fit_motor_inertia
                    else ""
                )
                + ")"
            )
        if not half[2] <= thresholds.coulomb_of_nominal * max(d.coulomb, 1e-9):
            mine.append(
                f"{name}: Coulomb friction not identified: 95% interval +/-{half[2]:.3g} N m "
                f"(needs <= {thresholds.coulomb_of_nominal:.0%} of the nominal {d.coulomb:g} N m)"
            )
        bv0 = d.N**2 * d.Bm
        if not half[1] <= thresholds.viscous_of_nominal * bv0:
            mine.append(
                f"{name}: viscous friction not identified: 95% interval +/-{half[1]:.3g} N m "
                f"s/rad "
                f"(needs <= {thresholds.viscous_of_nominal:.0%} of the nominal {bv0:.3g})"
            )
        problems += mine
        ss = float(np.sum((y - y.mean()) ** 2))
        estimates.append(
            JointEstimate(
                kc_scale=float(kc),
                kc_scale_ci95=(float(kc - kc_half), float(kc + kc_half)),
                coulomb_nm=float(fc),
                coulomb_nm_ci95=(float(fc - half[2]), float(fc + half[2])),
                viscous_nm_s=float(bv),
                viscous_nm_s_ci95=(float(bv - half[1]), float(bv + half[1])),
                coulomb_smoothing_rad_s=w,
                rms_residual_nm=float(np.sqrt(np.mean(r**2))),
                fit_r2=float(1 - np.sum(r**2) / ss) if ss > 0 else float("nan"),
                reversals=reversals,
                side_share=share,
                ts_share=ts_share,
                problems=tuple(mine),
                motor_inertia_scale=None if jm is None else jm[0],
                motor_inertia_scale_ci95=None if jm is None else jm[1],
            )
        )
        residuals[name] = (t, y, a @ theta)
    if problems:
        raise IdentificationError(
            "the run does not excite what identification needs:\n  " + "\n  ".join(problems)
        )
    pay = (
        identify_payload(sig, drives) if payload else {"identified": False, "reason": "not asked"}
    )
    return Identification(tuple(estimates), pay, len(sig.t_s), sig.source, residuals)


def identify_payload(
    sig: RunSignals, drives: DriveSet, decimate: int = 10, max_rel_ci: float = 0.1
) -> dict:
    """The payload's mass (kg) from the link equation, if the run excites it (see the module
    docstring); {"identified": False, "reason": ...} otherwise."""
    import pinocchio as pin

    from rrc_description.robot_model import build_model

    model = build_model()
    data = model.createData()
    dt = sig.dt_s
    inv_l = _lowpass()
    # the same low-pass on both sides: q'' = s L q', and L on Ts; q, q' through L too (slow)
    qdd = np.column_stack([_filter([1.0, 0.0], inv_l, sig.qd[:, j], dt, "foh") for j in range(7)])
    qd = np.column_stack([_filter([1.0], inv_l, sig.qd[:, j], dt, "foh") for j in range(7)])
    q = np.column_stack([_filter([1.0], inv_l, sig.q[:, j], dt, "foh") for j in range(7)])
    ts = np.column_stack([_filter([1.0], inv_l, sig.ts[:, j], dt, "foh") for j in range(7)])
    bl = drives.vector("Bl")
    keep = np.nonzero(sig.t_s - sig.t_s[0] >= SETTLE_S)[0][::decimate]
    rows, rhs = [], []
    for k in keep:
        tau0 = pin.rnea(model, data, q[k], qd[k], qdd[k]) + bl * qd[k]
        reg = pin.computeJointTorqueRegressor(model, data, q[k], qd[k], qdd[k])
        rows.append(reg[:, -10:])
        rhs.append(ts[k] - tau0)
    a, y = np.vstack(rows), np.concatenate(rhs)
    # mass, first moments (3) and inertia (6) of what is added to link 7
    theta, *_ = np.linalg.lstsq(a, y, rcond=None)
    r = y - a @ theta
    try:
        cov = _hac_covariance(
            a, r, lags=7 * max(1, int(math.ceil(10.0 / (FILTER_BANDWIDTH_RAD_S * dt * decimate))))
        )
    except np.linalg.LinAlgError:
        return {
            "identified": False,
            "reason": "link 7's inertial parameters are not excited (singular regressor)",
        }
    mass, half = float(theta[0]), float(Z95 * math.sqrt(max(cov[0, 0], 0.0)))
    record = {"mass_kg": mass, "mass_kg_ci95": [mass - half, mass + half]}
    if half > max_rel_ci * max(abs(mass), 1.0):
        return dict(
            record,
            identified=False,
            reason=f"payload mass not excited: 95% interval +/-{half:.3g} kg (needs <= "
            f"{max_rel_ci:.0%} of max(mass, 1 kg))",
        )
    return dict(record, identified=True)
