"""Safety limits (SPEC section 6, thesis Ch. 5.1): checked on commanded and actual values.

A violation latches a Fault that disables the arm; the Fault says which joint, which limit,
what value, against what bound and at what time.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from rrc_control.drive_tf import disturbance_scale
from rrc_description.k1607_reference import JOINT_NAMES

__all__ = ["Fault", "SafetyLimits"]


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
            return (
                f"t={self.time_s:.4f} s: {self.joint}: {self.limit} ({self.value!r}); arm disabled"
            )
        if np.isnan(self.value) and np.isnan(
            self.bound
        ):  # a reason from outside the plant (watchdog)
            return f"t={self.time_s:.4f} s: {self.joint}: {self.limit}; arm disabled"
        return (
            f"t={self.time_s:.4f} s: {self.joint}: {self.limit} {self.value:.6g} beyond "
            f"{self.bound:.6g}; arm disabled"
        )

    def to_dict(self) -> dict:
        out = asdict(self)
        out["value"] = float(self.value) if np.isfinite(self.value) else str(self.value)
        out["message"] = self.message
        return out


class SafetyLimits:
    """Per-joint bounds from the drive set: q_min/q_max (rad), v_max (rad/s), tau_max (N m).

    Command kinds: "velocity" (w_c, against v_max), "torque_demand" (a torque the link should
    receive: Td of a model-following loop or the ideal source's Tc, against tau_max), "torque"
    (Tc into an RRC loop, against tau_max (1 + N Kc)/(N Kc): the Tc that holds tau_max on the
    transducer in steady state, Eq. 3.55; a bound of tau_max would refuse holding torques the
    drive carries).
    """

    def __init__(self, drives):
        self.q_min, self.q_max = drives.vector("q_min"), drives.vector("q_max")
        self.v_max, self.tau_max = drives.vector("v_max"), drives.vector("tau_max")
        self.tc_max = self.tau_max * np.array([disturbance_scale(d) for d in drives.joints])

    def bound(self, kind: str) -> np.ndarray:
        return {"velocity": self.v_max, "torque_demand": self.tau_max, "torque": self.tc_max}[kind]

    @staticmethod
    def _first(values: np.ndarray, over: np.ndarray) -> int | None:
        hits = np.flatnonzero(over)
        return int(hits[0]) if hits.size else None

    def check_command(self, t: float, cmd: np.ndarray, kind: str) -> Fault | None:
        """`kind` as in `bound` (the command's unit: N m or rad/s)."""
        if cmd.shape != (7,):
            return Fault(
                t, "all", f"commanded {kind}: wrong length {cmd.shape}", float("nan"), 7.0
            )
        bad = ~np.isfinite(cmd)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            return Fault(
                t, JOINT_NAMES[j], f"non-finite commanded {kind}", float(cmd[j]), float("nan")
            )
        bound = self.bound(kind)
        j = self._first(cmd, np.abs(cmd) > bound)
        if j is not None:
            return Fault(
                t,
                JOINT_NAMES[j],
                f"commanded {kind}",
                float(cmd[j]),
                float(bound[j] * np.sign(cmd[j])),
            )
        return None

    def check_state(self, t: float, q: np.ndarray, qd: np.ndarray, ts: np.ndarray) -> Fault | None:
        """Actual joint angle, rate and transducer torque."""
        for name, values in (("joint angle", q), ("joint rate", qd), ("transducer torque", ts)):
            bad = ~np.isfinite(values)
            if bad.any():
                j = int(np.flatnonzero(bad)[0])
                return Fault(
                    t, JOINT_NAMES[j], f"non-finite {name}", float(values[j]), float("nan")
                )
        j = self._first(q, q < self.q_min)
        if j is not None:
            return Fault(t, JOINT_NAMES[j], "joint angle", float(q[j]), float(self.q_min[j]))
        j = self._first(q, q > self.q_max)
        if j is not None:
            return Fault(t, JOINT_NAMES[j], "joint angle", float(q[j]), float(self.q_max[j]))
        j = self._first(qd, np.abs(qd) > self.v_max)
        if j is not None:
            return Fault(
                t,
                JOINT_NAMES[j],
                "joint rate",
                float(qd[j]),
                float(self.v_max[j] * np.sign(qd[j])),
            )
        j = self._first(ts, np.abs(ts) > self.tau_max)
        if j is not None:
            return Fault(
                t,
                JOINT_NAMES[j],
                "transducer torque",
                float(ts[j]),
                float(self.tau_max[j] * np.sign(ts[j])),
            )
        return None

    def check_position_targets(self, t: float, q_target: np.ndarray) -> Fault | None:
        """Desired joint angles a controller is about to track (rad)."""
        bad = ~np.isfinite(q_target)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            return Fault(
                t,
                JOINT_NAMES[j],
                "non-finite desired joint angle",
                float(q_target[j]),
                float("nan"),
            )
        for over, bound in (
            (q_target < self.q_min, self.q_min),
            (q_target > self.q_max, self.q_max),
        ):
            j = self._first(q_target, over)
            if j is not None:
                return Fault(
                    t, JOINT_NAMES[j], "desired joint angle", float(q_target[j]), float(bound[j])
                )
        return None
