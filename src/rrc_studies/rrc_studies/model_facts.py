"""`rrcsim model --check`: the robot description's check values and the thesis's stated facts
about the drives and torque loops, computed from the packaged parameters.

Each fact is a Check(name, holds, detail); `facts()` returns the machine-readable numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rrc_control import drive_tf
from rrc_control.disturbance import discrete_disturbance_step
from rrc_control.model_following import continuous_design, robustness_M
from rrc_description import k1607_reference as ref
from rrc_description.drive_params import DriveSet, load_drives
from rrc_description.inertia_range import inertia_envelope
from rrc_description.payload import load_payload
from rrc_description.robot_model import build_model, holding_torque, inertia_matrix

__all__ = [
    "THESIS_POLE",
    "THESIS_DAMPING_RATIO",
    "BANDWIDTH_RANGE",
    "ROBUSTNESS_W",
    "DISTURBANCE_RATIO",
    "NOMINAL_POSE",
    "Check",
    "facts",
    "min_inverse_M",
    "disturbance_inertias",
]

THESIS_POLE = complex(-12.0, 154.0)  # Eq. 3.12, joint 1
THESIS_DAMPING_RATIO = (0.06, 0.6)  # -Bl/Jl of joint 1, thesis Ch. 3.2
BANDWIDTH_RANGE = (300.0, 500.0)  # rad/s, Figs. 3.15-3.16
ROBUSTNESS_W = np.geomspace(0.1, 1e5, 4000)
DISTURBANCE_RATIO = 10.0  # "many times" joint 1's steady Ts (Fig. 4.8 gives no absolute value)
NOMINAL_POSE = np.array(ref.CHECK_POSE_NOMINAL)  # the payload-robustness pose of Fig. 4.17


@dataclass(frozen=True)
class Check:
    name: str
    holds: bool
    detail: str

    def __post_init__(self):
        object.__setattr__(self, "holds", bool(self.holds))


def _joint_dict(values) -> dict:
    return {name: v for name, v in zip(ref.JOINT_NAMES, values)}


def facts(drives: DriveSet | None = None) -> tuple[dict, list[Check]]:
    """(JSON-ready numbers, list of checks) for the packaged description and drive file."""
    drives = drives or load_drives()
    env = inertia_envelope()
    model = build_model()
    data = model.createData()
    out: dict = {}
    checks: list[Check] = []

    diag = {
        "nominal": np.diag(inertia_matrix(model, data, NOMINAL_POSE)),
        "zero": np.diag(inertia_matrix(model, data, np.zeros(7))),
    }
    out["inertia_diag"] = {k: v.tolist() for k, v in diag.items()}
    worst_m = max(
        np.abs(diag["nominal"] - ref.CHECK_INERTIA_DIAG_NOMINAL).max(),
        np.abs(diag["zero"] - ref.CHECK_INERTIA_DIAG_ZERO).max(),
    )
    wrist = list(ref.CHECK_WRIST_JOINTS)
    worst_rel = max(
        np.abs(
            diag["nominal"][wrist] / np.array(ref.CHECK_INERTIA_DIAG_NOMINAL)[wrist] - 1.0
        ).max(),
        np.abs(diag["zero"][wrist] / np.array(ref.CHECK_INERTIA_DIAG_ZERO)[wrist] - 1.0).max(),
    )
    checks.append(
        Check(
            "inertia diagonals match the reference",
            worst_m <= ref.CHECK_INERTIA_TOL_KG_M2 and worst_rel <= ref.CHECK_WRIST_REL_TOL,
            f"worst |dM_ii| = {worst_m:.4f} kg m^2 (tol {ref.CHECK_INERTIA_TOL_KG_M2}); wrist "
            f"joints 5-7 within "
            f"{100 * worst_rel:.1f}% (tol {100 * ref.CHECK_WRIST_REL_TOL:.0f}%)",
        )
    )
    gravity = {
        k: (-holding_torque(model, data, np.array(q, float)))
        for k, (q, _) in ref.CHECK_GRAVITY.items()
    }
    out["gravity"] = {k: v.tolist() for k, v in gravity.items()}
    worst_g = max(
        np.abs(gravity[k] - np.array(g)).max() for k, (_, g) in ref.CHECK_GRAVITY.items()
    )
    checks.append(
        Check(
            "gravity torques match the reference",
            worst_g <= ref.CHECK_GRAVITY_TOL_NM,
            f"worst |dg| = {worst_g:.2e} N m (tol {ref.CHECK_GRAVITY_TOL_NM})",
        )
    )

    poles = [drive_tf.drive_pole_limit(d) for d in drives.joints]
    upper = [p[np.argmax(p.imag)] for p in poles]
    out["drive_pole_limit"] = _joint_dict([[float(p.real), float(p.imag)] for p in upper])
    err = abs(upper[0] - THESIS_POLE) / abs(THESIS_POLE)
    checks.append(
        Check(
            "joint 1 drive poles tend to -12 +/- j154 rad/s (Eq. 3.12)",
            err <= 0.05,
            f"{upper[0].real:.2f} +/- j{upper[0].imag:.2f} rad/s ({100 * err:.2f}% off)",
        )
    )

    bl = drives[0].Bl
    ratio = [float(-bl / env.unloaded.p05[0]), float(-bl / env.unloaded.p95[0])]
    out["link_damping_ratio_joint_1"] = [min(ratio), max(ratio)]
    out["link_damping_ratio_joint_1_all_poses"] = [
        float(-bl / env.minimum[0]),
        float(-bl / env.unloaded.maximum[0]),
    ]
    lo_ok = THESIS_DAMPING_RATIO[0] / 1.5 <= -max(ratio) <= THESIS_DAMPING_RATIO[0] * 1.5
    hi_ok = THESIS_DAMPING_RATIO[1] / 1.5 <= -min(ratio) <= THESIS_DAMPING_RATIO[1] * 1.5
    checks.append(
        Check(
            "-Bl/Jl of joint 1 spans about -0.06 to -0.6",
            lo_ok and hi_ok,
            f"{min(ratio):.3f} to {max(ratio):.3f} over the central 90% of non-singular poses "
            f"(all poses: "
            f"{out['link_damping_ratio_joint_1_all_poses'][0]:.3f} to "
            f"{out['link_damping_ratio_joint_1_all_poses'][1]:.3f})",
        )
    )

    stable = True
    worst = ""
    for j, d in enumerate(drives.joints):
        for jl in np.geomspace(env.minimum[j], env.maximum[j], 200):
            if not drive_tf.is_hurwitz(drive_tf.rrc_loop(d, jl).den):
                stable, worst = False, f"{d.name} unstable at Jl = {jl:g} kg m^2"
                break
    out["torque_loop_stable_all_inertias"] = stable
    checks.append(
        Check(
            "RRC torque loop stable for every Jl in range (Routh-Hurwitz)",
            stable,
            worst or "all 7 joints, 200 inertias each, unloaded min to rated-payload max",
        )
    )

    bandwidth = []
    for j, d in enumerate(drives.joints):
        loop = drive_tf.rrc_loop(d, env.median[j])
        bandwidth.append(drive_tf.bandwidth_rad_s(loop.num, loop.den))
    out["torque_loop_bandwidth_rad_s"] = _joint_dict(bandwidth)
    for j in (0, 6):
        ok = BANDWIDTH_RANGE[0] <= bandwidth[j] <= BANDWIDTH_RANGE[1]
        checks.append(
            Check(
                f"RRC loop bandwidth 300-500 rad/s at {ref.JOINT_NAMES[j]}",
                ok,
                f"{bandwidth[j]:.0f} rad/s at median Jl = {env.median[j]:.4g} kg m^2",
            )
        )

    inv_m = min_inverse_M(drives)
    out["model_following_min_inv_M"] = _joint_dict(inv_m)
    for j in (0, 6):
        checks.append(
            Check(
                f"CTCMF small-gain test 1/|M| > 1 at {ref.JOINT_NAMES[j]} (Figs. 3.18-3.19)",
                inv_m[j] > 1.0,
                f"min 1/|M| = {inv_m[j]:.4g} (designed at Jl = {env.minimum[j]:.4g} kg m^2, Kf = "
                f"{drives[j].Kf:g} N m/rad)",
            )
        )

    steady = _disturbance_facts(drives, env)
    out["discrete_loop_disturbance_steady_Ts"] = steady
    checks.append(
        Check(
            "CTDMF: unit disturbance, Ts returns to ~0 at joint 1 (Fig. 4.8)",
            abs(steady["unloaded"]["joint_1"]) < 0.05,
            f"Ts = {steady['unloaded']['joint_1']:.4f} N m",
        )
    )
    j1 = abs(steady["unloaded"]["joint_1"])
    ratio = min(abs(steady["unloaded"]["joint_6"]), abs(steady["unloaded"]["joint_7"])) / max(
        j1, 1e-12
    )
    checks.append(
        Check(
            "CTDMF: steady Ts at joints 6 and 7 unloaded many times joint 1's (Fig. 4.8)",
            ratio > DISTURBANCE_RATIO,
            f"Ts = {steady['unloaded']['joint_6']:.3f}, {steady['unloaded']['joint_7']:.3f} N m: "
            f"{ratio:.0f}x joint 1's",
        )
    )
    small = max(abs(steady["payload"]["joint_6"]), abs(steady["payload"]["joint_7"]))
    checks.append(
        Check(
            "CTDMF: joints 6 and 7 robust with the payload (Fig. 4.17)",
            small < 0.05,
            f"Ts = {steady['payload']['joint_6']:.4f}, {steady['payload']['joint_7']:.4f} N m",
        )
    )
    return out, checks


def min_inverse_M(drives: DriveSet | None = None) -> list[float]:
    """Per joint, min over frequency of 1/|M(jw)| for CTCMF's fixed design at the joint's minimum
    Jl (the small-gain test, Eqs. 3.31-3.36); > 1: stable for every larger inertia."""
    drives = drives or load_drives()
    env = inertia_envelope()
    return [
        float(
            (
                1.0 / np.abs(robustness_M(d, continuous_design(d, env.minimum[j]), ROBUSTNESS_W))
            ).min()
        )
        for j, d in enumerate(drives.joints)
    ]


def disturbance_inertias(env) -> dict[str, np.ndarray]:
    """Jl used for Figs. 4.8/4.17: unloaded median (joint 7: its constant unloaded value) and
    with the thesis beam at the nominal pose."""
    unloaded = env.median.copy()
    unloaded[6] = env.minimum[6]
    model = build_model(load_payload())
    loaded = np.diag(inertia_matrix(model, model.createData(), NOMINAL_POSE))
    return {"unloaded": unloaded, "payload": loaded}


def _disturbance_facts(drives: DriveSet, env) -> dict:
    result = {}
    for case, jl in disturbance_inertias(env).items():
        result[case] = {}
        for j in (0, 5, 6):
            _, ts = discrete_disturbance_step(drives[j], float(jl[j]), duration_s=1.0)
            result[case][ref.JOINT_NAMES[j]] = float(ts[-1])
    return result
