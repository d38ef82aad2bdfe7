"""Safety limits (SPEC section 6, thesis Ch. 5.1): checked on commanded and actual values.

A violation latches a Fault that disables the arm; the Fault says which joint, which limit,
what value, against what bound and at what time.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from rrc_description.k1607_reference import JOINT_NAMES


@dataclass(frozen=True)
class Fault:
    """A latched safety fault. `joint` is a joint name or "all"; value and bound in SI units."""

    time_s: float
    joint: str
    limit: str
    value: float
    bound: float

    @property
    def message(self) -> str:
        if self.limit.startswith("non-finite"):
            return f"t={self.time_s:.4f} s: {self.joint}: {self.limit} ({self.value!r}); arm disabled"
        return f"t={self.time_s:.4f} s: {self.joint}: {self.limit} {self.value:.6g} beyond {self.bound:.6g}; arm disabled"

    def to_dict(self) -> dict:
        out = asdict(self)
        out["value"] = float(self.value) if np.isfinite(self.value) else str(self.value)
        out["message"] = self.message
        return out


class SafetyLimits:
    """Per-joint bounds from the drive set: q_min/q_max (rad), v_max (rad/s), tau_max (N m)."""

    def __init__(self, drives):
        self.q_min, self.q_max = drives.vector("q_min"), drives.vector("q_max")
        self.v_max, self.tau_max = drives.vector("v_max"), drives.vector("tau_max")
        # Fast path: one comparison of [q, qd, Ts] against centred half-widths (NaN fails <=).
        self._mid = np.concatenate([(self.q_min + self.q_max) / 2, np.zeros(14)])
        self._half = np.concatenate([(self.q_max - self.q_min) / 2, self.v_max, self.tau_max])

    def state_ok(self, q: np.ndarray, qd: np.ndarray, ts: np.ndarray) -> bool:
        """True when every actual value is finite and within its limit (cheap; call check_state if not)."""
        return bool(np.all(np.abs(np.concatenate((q, qd, ts)) - self._mid) <= self._half))

    def command_ok(self, cmd: np.ndarray, kind: str) -> bool:
        """True when `cmd` is a finite 7-vector within its limit (cheap; call check_command if not)."""
        bound = self.tau_max if kind == "torque" else self.v_max
        return cmd.shape == (7,) and bool(np.all(np.abs(cmd) <= bound))

    @staticmethod
    def _first(values: np.ndarray, over: np.ndarray) -> int | None:
        hits = np.flatnonzero(over)
        return int(hits[0]) if hits.size else None

    def check_command(self, t: float, cmd: np.ndarray, kind: str) -> Fault | None:
        """`kind` 'torque' (N m against tau_max) or 'velocity' (rad/s against v_max)."""
        if cmd.shape != (7,):
            return Fault(t, "all", f"commanded {kind}: wrong length {cmd.shape}", float("nan"), 7.0)
        bad = ~np.isfinite(cmd)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            return Fault(t, JOINT_NAMES[j], f"non-finite commanded {kind}", float(cmd[j]), float("nan"))
        bound = self.tau_max if kind == "torque" else self.v_max
        j = self._first(cmd, np.abs(cmd) > bound)
        if j is not None:
            return Fault(t, JOINT_NAMES[j], f"commanded {kind}", float(cmd[j]), float(bound[j] * np.sign(cmd[j])))
        return None

    def check_state(self, t: float, q: np.ndarray, qd: np.ndarray, ts: np.ndarray) -> Fault | None:
        """Actual joint angle, rate and transducer torque."""
        for name, values in (("joint angle", q), ("joint rate", qd), ("transducer torque", ts)):
            bad = ~np.isfinite(values)
            if bad.any():
                j = int(np.flatnonzero(bad)[0])
                return Fault(t, JOINT_NAMES[j], f"non-finite {name}", float(values[j]), float("nan"))
        j = self._first(q, q < self.q_min)
        if j is not None:
            return Fault(t, JOINT_NAMES[j], "joint angle", float(q[j]), float(self.q_min[j]))
        j = self._first(q, q > self.q_max)
        if j is not None:
            return Fault(t, JOINT_NAMES[j], "joint angle", float(q[j]), float(self.q_max[j]))
        j = self._first(qd, np.abs(qd) > self.v_max)
        if j is not None:
            return Fault(t, JOINT_NAMES[j], "joint rate", float(qd[j]), float(self.v_max[j] * np.sign(qd[j])))
        j = self._first(ts, np.abs(ts) > self.tau_max)
        if j is not None:
            return Fault(t, JOINT_NAMES[j], "transducer torque", float(ts[j]), float(self.tau_max[j] * np.sign(ts[j])))
        return None

    def check_position_targets(self, t: float, q_target: np.ndarray) -> Fault | None:
        """Desired joint angles a controller is about to track (rad)."""
        bad = ~np.isfinite(q_target)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            return Fault(t, JOINT_NAMES[j], "non-finite desired joint angle", float(q_target[j]), float("nan"))
        for over, bound in ((q_target < self.q_min, self.q_min), (q_target > self.q_max, self.q_max)):
            j = self._first(q_target, over)
            if j is not None:
                return Fault(t, JOINT_NAMES[j], "desired joint angle", float(q_target[j]), float(bound[j]))
        return None
