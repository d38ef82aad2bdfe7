"""The range of each joint's effective link inertia Jl = M_ii(q) over the arm's configurations.

"Configuration range" here means: joint angles within the safety limits of the drive file and
outside the reference's singular regions (| |q3| - pi/2 | < 0.12, |q4| < 0.6, |q6| < 0.02 rad),
which the inverse kinematics never enters. A seeded uniform sample of that set gives the
statistics; the minimum and maximum are then polished by a bounded local search from the best
samples. Units: kg m^2.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from . import k1607_reference as ref
from .drive_params import DriveSet, load_drives
from .payload import Payload, load_payload
from .robot_model import build_model, inertia_matrix

__all__ = [
    "RATED_PAYLOAD_FACTOR",
    "InertiaRange",
    "non_singular",
    "sample_configurations",
    "compute_inertia_range",
    "JointInertiaEnvelope",
    "inertia_envelope",
]

RATED_PAYLOAD_FACTOR = 2.0  # thesis: the 12.2 kg beam is "about half the rated payload"


@dataclass(frozen=True)
class InertiaRange:
    """Per joint (7,) arrays, kg m^2: min and max over the configuration range, and percentiles."""

    minimum: np.ndarray
    median: np.ndarray
    maximum: np.ndarray
    p05: np.ndarray
    p95: np.ndarray


def non_singular(q: np.ndarray) -> np.ndarray:
    """Mask of configurations (rows of q, rad) outside the reference's singular regions."""
    q = np.atleast_2d(q)
    return (
        (np.abs(np.abs(q[:, 2]) - np.pi / 2) >= ref.SINGULAR_Q3_MARGIN_RAD)
        & (np.abs(q[:, 3]) >= ref.SINGULAR_Q4_RAD)
        & (np.abs(q[:, 5]) >= ref.SINGULAR_Q6_RAD)
    )


def sample_configurations(drives: DriveSet, n: int, seed: int = 0) -> np.ndarray:
    """`n` non-singular configurations drawn uniformly within the joint limits (rad)."""
    rng = np.random.default_rng(seed)
    lo, hi = drives.vector("q_min"), drives.vector("q_max")
    out = np.empty((0, ref.N_JOINTS))
    while len(out) < n:
        q = rng.uniform(lo, hi, size=(2 * n, ref.N_JOINTS))
        out = np.vstack([out, q[non_singular(q)]])
    return out[:n]


def _cell_bounds(q0: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> list[tuple[float, float]]:
    """The box around q0 inside the joint limits that no singular region cuts (a non-singular
    cell)."""
    bounds = list(zip(lo, hi))
    half_pi, m3 = np.pi / 2, ref.SINGULAR_Q3_MARGIN_RAD
    edges3 = [lo[2], -half_pi - m3, -half_pi + m3, half_pi - m3, half_pi + m3, hi[2]]
    cells3 = [(edges3[0], edges3[1]), (edges3[2], edges3[3]), (edges3[4], edges3[5])]
    bounds[2] = next(c for c in cells3 if c[0] <= q0[2] <= c[1])
    bounds[3] = (ref.SINGULAR_Q4_RAD, hi[3]) if q0[3] > 0 else (lo[3], -ref.SINGULAR_Q4_RAD)
    bounds[5] = (ref.SINGULAR_Q6_RAD, hi[5]) if q0[5] > 0 else (lo[5], -ref.SINGULAR_Q6_RAD)
    return bounds


def _polish(
    model: pin.Model, joint: int, starts: np.ndarray, lo: np.ndarray, hi: np.ndarray, sign: float
) -> float:
    """Best of sign * M_jj over bounded local searches from `starts`, each kept in its non-singular
    cell."""
    data = model.createData()

    def f(q):
        return sign * inertia_matrix(model, data, q)[joint, joint]

    best = min(f(q) for q in starts)
    for q0 in starts:
        res = minimize(
            f, q0, method="L-BFGS-B", bounds=_cell_bounds(q0, lo, hi), options={"maxiter": 80}
        )
        best = min(best, float(res.fun))
    return sign * best


def compute_inertia_range(
    payload: Payload | None = None,
    drives: DriveSet | None = None,
    n: int = 3000,
    seed: int = 0,
    polish: tuple[str, ...] = ("min", "max"),
) -> InertiaRange:
    """Statistics of M_ii(q) over `n` sampled non-singular configurations; the extremes named
    in `polish` are refined by local search (the others are the sample extremes)."""
    drives = drives or load_drives()
    model = build_model(payload)
    data = model.createData()
    qs = sample_configurations(drives, n, seed)
    diag = np.array([np.diag(inertia_matrix(model, data, q)) for q in qs])
    lo, hi = drives.vector("q_min"), drives.vector("q_max")
    minimum, maximum = diag.min(axis=0), diag.max(axis=0)
    for j in range(ref.N_JOINTS):
        order = np.argsort(diag[:, j])
        if "min" in polish:
            minimum[j] = _polish(model, j, qs[order[:4]], lo, hi, +1.0)
        if "max" in polish:
            maximum[j] = _polish(model, j, qs[order[-4:]], lo, hi, -1.0)
    return InertiaRange(
        minimum,
        np.median(diag, axis=0),
        maximum,
        np.percentile(diag, 5, axis=0),
        np.percentile(diag, 95, axis=0),
    )


@dataclass(frozen=True)
class JointInertiaEnvelope:
    """What the loop designs and checks use, kg m^2 per joint: `minimum` (unloaded, the CTCMF
    design point), `median` (unloaded; for joint 7 the thesis beam, its "median payload"),
    `maximum` (with the rated payload, twice the beam)."""

    minimum: np.ndarray
    median: np.ndarray
    maximum: np.ndarray
    unloaded: InertiaRange
    rated: InertiaRange


@lru_cache(maxsize=4)
def inertia_envelope(n: int = 3000, seed: int = 0) -> JointInertiaEnvelope:
    """Cached envelope for the packaged drive file and payload (about 1 s to compute)."""
    beam = load_payload()
    unloaded = compute_inertia_range(None, n=n, seed=seed, polish=("min",))
    rated = compute_inertia_range(
        beam.scaled(RATED_PAYLOAD_FACTOR), n=n, seed=seed, polish=("max",)
    )
    median = unloaded.median.copy()
    # joint 7's Jl does not vary with pose (its axis carries only the tool roll and the beam);
    # Fig. 3.11 varies the payload instead: its median case is the thesis beam.
    loaded = build_model(beam)
    median[6] = inertia_matrix(loaded, loaded.createData(), np.zeros(ref.N_JOINTS))[6, 6]
    return JointInertiaEnvelope(unloaded.minimum, median, rated.maximum, unloaded, rated)
