"""An identification path: a per-joint multi-sine about the ISO start posture (issue 14).

What identification needs the run to excite (rrc_control.identification): per joint, gear
rates of both signs and several speeds (Coulomb vs viscous friction at the gear output), and a
torque error Tc - Ts that varies independently of the gear rate (the torque-loop gain N Kc);
for the payload, poses whose gravity torque varies. The ISO circle moves some joints little
(the wrist roll hardly reverses), so this path moves every joint on its own:

    q_d,j(t) = q_start,j + w(t) sum_k a_jk sin(2 pi f_jk (t - t_hold) + phi_jk)

three sines per joint at frequencies distinct across joints (no two joints share a frequency,
so their torques are not collinear), amplitudes a_jk = v_j / (3 * 2 pi f_jk) (each sine
contributes a third of the joint's peak rate v_j), phases from a Schroeder-like rule (low crest
factor), and a smooth window w (a cos^2 ramp over ramp_s) after t_hold of rest. Sampled at the
command period hc, like the ISO path; q_d is held at q_start after the end.

Refuses (ExcitationError) a spec whose path would leave the joint limits or come near the
reference's singular regions (the same margins as the ISO path), naming the joint and time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rrc_description.drive_params import DriveSet
from rrc_description.robot_model import build_model, tool_pose

from .inverse_kinematics import singular_margins
from .joint_path import LIMIT_MARGIN_RAD, START_POSTURE

__all__ = [
    "ExcitationSpec",
    "ExcitationPath",
    "ExcitationError",
    "plan_excitation",
    "PEAK_RATE_RAD_S",
]

# Peak joint rate per joint (rad/s): shoulder and elbow slower (their torques reach hundreds of
# N m; 0.35 rad/s keeps ECT's commands < 30% of tau_max), the wrist faster (its drives are
# friction-dominated: rates of several times the 0.02 rad/s friction smoothing most of the time).
PEAK_RATE_RAD_S = (0.35, 0.3, 0.4, 0.3, 0.8, 0.6, 2.0)
# Lowest of the three frequencies per joint (Hz); the other two are x2.7 and x6.1 (non-harmonic).
BASE_FREQUENCY_HZ = (0.31, 0.37, 0.43, 0.29, 0.53, 0.47, 0.59)
FREQUENCY_RATIOS = (1.0, 2.7, 6.1)


class ExcitationError(ValueError):
    """An excitation path that cannot be run; the message names the joint and the time."""


@dataclass(frozen=True)
class ExcitationSpec:
    """hc_s command period (s), duration_s of the sines, hold_s of rest before, ramp_s of the
    window, rate_scale (x PEAK_RATE_RAD_S)."""

    hc_s: float = 0.025
    duration_s: float = 15.0
    hold_s: float = 1.0
    ramp_s: float = 1.0
    rate_scale: float = 1.0

    def validate(self) -> None:
        for name in ("hc_s", "duration_s", "rate_scale"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ExcitationError(f"excitation: {name} must be positive, got {v!r}")
        for name in ("hold_s", "ramp_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ExcitationError(f"excitation: {name} must be >= 0, got {v!r}")
        if 2 * self.ramp_s > self.duration_s:
            raise ExcitationError(
                f"excitation: duration_s ({self.duration_s:g}) must be at least twice ramp_s "
                f"({self.ramp_s:g})"
            )


@dataclass(frozen=True)
class ExcitationPath:
    """t_s (n,), q (n, 7) rad, p_m (n, 3) tool positions (forward kinematics of q_d)."""

    spec: ExcitationSpec
    t_s: np.ndarray
    q: np.ndarray
    p_m: np.ndarray

    def desired(self, t_s: float) -> np.ndarray:
        k = min(int(round(t_s / self.spec.hc_s)), len(self.q) - 1)
        return self.q[k]

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1]) + self.spec.hc_s

    def run_info(self) -> dict:
        """What /run_info says about this path (no ISO segments: `rrcsim score` refuses it)."""
        s = self.spec
        return {
            "path": "excitation: per-joint multi-sine (trajectory_node.excitation)",
            "hc_s": s.hc_s,
            "excitation": {
                "duration_s": s.duration_s,
                "hold_s": s.hold_s,
                "ramp_s": s.ramp_s,
                "rate_scale": s.rate_scale,
            },
            "q_start": [float(v) for v in self.q[0]],
            "duration_s": self.duration_s,
        }


def _window(t: np.ndarray, spec: ExcitationSpec) -> np.ndarray:
    tau = t - spec.hold_s
    w = np.ones_like(t)
    if spec.ramp_s > 0:
        up = np.clip(tau / spec.ramp_s, 0.0, 1.0)
        down = np.clip((spec.duration_s - tau) / spec.ramp_s, 0.0, 1.0)
        w = np.sin(0.5 * np.pi * up) ** 2 * np.sin(0.5 * np.pi * down) ** 2
    return np.where((tau >= 0) & (tau <= spec.duration_s), w, 0.0)


def excitation_angles(
    spec: ExcitationSpec, t: np.ndarray, q_start: np.ndarray = START_POSTURE
) -> np.ndarray:
    """q_d (len(t), 7) rad at times t (s)."""
    w = _window(np.asarray(t, float), spec)
    tau = np.asarray(t, float) - spec.hold_s
    q = np.tile(np.asarray(q_start, float), (len(tau), 1))
    n = len(FREQUENCY_RATIOS)
    for j in range(7):
        v = PEAK_RATE_RAD_S[j] * spec.rate_scale
        for k, ratio in enumerate(FREQUENCY_RATIOS):
            f = BASE_FREQUENCY_HZ[j] * ratio
            phase = math.pi * k * (k + 1) / n + 0.7 * j  # Schroeder phases, shifted per joint
            q[:, j] += w * v / (n * 2 * math.pi * f) * np.sin(2 * math.pi * f * tau + phase)
    return q


def plan_excitation(
    spec: ExcitationSpec, drives: DriveSet, q_start: np.ndarray = START_POSTURE
) -> ExcitationPath:
    """The whole path, checked against the joint limits and singular regions before anything
    moves."""
    spec.validate()
    n = (
        int(round((spec.hold_s + spec.duration_s + 0.5) / spec.hc_s)) + 1
    )  # 0.5 s of rest at the end
    t = np.arange(n) * spec.hc_s
    q = excitation_angles(spec, t, q_start)
    q_min, q_max = drives.vector("q_min"), drives.vector("q_max")
    for j in range(7):
        low, high = q[:, j].min(), q[:, j].max()
        if low < q_min[j] + LIMIT_MARGIN_RAD or high > q_max[j] - LIMIT_MARGIN_RAD:
            k = int(
                np.argmin(q[:, j]) if low < q_min[j] + LIMIT_MARGIN_RAD else np.argmax(q[:, j])
            )
            raise ExcitationError(
                f"excitation: joint_{j + 1} would reach {q[k, j]:.4f} rad at t={t[k]:.3f} s, "
                f"limits [{q_min[j]:g}, {q_max[j]:g}] (lower rate_scale)"
            )
    for k in range(n):
        for joint, margin in singular_margins(q[k]).items():
            if margin < LIMIT_MARGIN_RAD:
                raise ExcitationError(
                    f"excitation: singular configuration at {joint} at t={t[k]:.3f} s (lower "
                    f"rate_scale)"
                )
    model = build_model()
    data = model.createData()
    p = np.array([tool_pose(model, data, qk).translation for qk in q])
    return ExcitationPath(spec, t, q, p)
