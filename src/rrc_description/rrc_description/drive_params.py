"""Drive, loop and limit parameters per joint, loaded and validated from one YAML file.

Symbols as in SPEC sections 2-3 (thesis Eqs. 3.2-3.13), SI units:
N gear ratio (-); Jm motor rotor inertia (kg m^2); Bm motor viscous damping (N m s/rad, motor
side); Kf flexspline + transducer stiffness (N m/rad); Bf its material damping (N m s/rad);
Bl link bearing damping (N m s/rad); Kc RRC compensator gain (motor N m per N m of torque error,
torque constant lumped in); T1 > T2 lead time constants (s); Kv (N m s/rad) and Ki (N m/rad) the
analog PI velocity loop of the PD stack; coulomb: Coulomb friction at the gear output (N m);
q_min < 0 < q_max (rad), v_max (rad/s), tau_max (N m): safety limits.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from .k1607_reference import JOINT_NAMES
from .validation import (
    ParameterError,
    read_yaml_mapping,
    require_keys,
    require_non_negative,
    require_number,
    require_positive,
)

__all__ = ["DRIVES_PATH", "JointDrive", "PARAMETER_KEYS", "DriveSet", "parse_joint", "load_drives"]

DRIVES_PATH = Path(__file__).parent / "data" / "drives.yaml"

_POSITIVE = ("N", "Jm", "Bm", "Kf", "Bf", "Bl", "Kc", "T1", "T2", "Kv", "v_max", "tau_max")
_NON_NEGATIVE = ("Ki", "coulomb")


@dataclass(frozen=True)
class JointDrive:
    """One joint's drive and loop parameters (see the module docstring for symbols and units)."""

    name: str
    N: float
    Jm: float
    Bm: float
    Kf: float
    Bf: float
    Bl: float
    Kc: float
    T1: float
    T2: float
    Kv: float
    Ki: float
    coulomb: float
    q_min: float
    q_max: float
    v_max: float
    tau_max: float


PARAMETER_KEYS = tuple(f.name for f in fields(JointDrive) if f.name != "name")


@dataclass(frozen=True)
class DriveSet:
    """All seven joints' parameters; `vector(key)` gives one parameter as a (7,) array."""

    joints: tuple[JointDrive, ...]

    def vector(self, key: str) -> np.ndarray:
        return np.array([getattr(j, key) for j in self.joints], dtype=float)

    def __getitem__(self, index: int) -> JointDrive:
        return self.joints[index]

    def __len__(self) -> int:
        return len(self.joints)


def parse_joint(name: str, raw) -> JointDrive:
    """Validate one joint's mapping; each refusal names the joint and the key."""
    if not isinstance(raw, dict):
        raise ParameterError(f"{name}: expected a mapping of parameters, got {type(raw).__name__}")
    require_keys(raw, PARAMETER_KEYS, name)
    unknown = sorted(set(raw) - set(PARAMETER_KEYS))
    if unknown:
        raise ParameterError(f"{name}: unknown key(s) {', '.join(unknown)}")
    values = {}
    for key in PARAMETER_KEYS:
        if key in _POSITIVE:
            values[key] = require_positive(raw[key], name, key)
        elif key in _NON_NEGATIVE:
            values[key] = require_non_negative(raw[key], name, key)
        else:
            values[key] = require_number(raw[key], name, key)
    if values["T1"] <= values["T2"]:
        raise ParameterError(
            f"{name}: T1 ({values['T1']:g} s) must exceed T2 ({values['T2']:g} s): the RRC "
            f"compensator is a phase lead"
        )
    if values["q_min"] >= 0.0:
        raise ParameterError(
            f"{name}: q_min must be negative (limits straddle the zero pose), got "
            f"{values['q_min']:g}"
        )
    if values["q_max"] <= 0.0:
        raise ParameterError(
            f"{name}: q_max must be positive (limits straddle the zero pose), got "
            f"{values['q_max']:g}"
        )
    return JointDrive(name=name, **values)


def load_drives(path: Path | str = DRIVES_PATH) -> DriveSet:
    """Load `path` (default: the packaged drives.yaml): a mapping joint_1..joint_7 ->
    parameters."""
    raw = read_yaml_mapping(path, "drive parameter file", "a mapping of joint_1..joint_7")
    require_keys(raw, JOINT_NAMES, str(path))
    extra = sorted(set(raw) - set(JOINT_NAMES))
    if extra:
        raise ParameterError(f"{path}: unknown joint(s) {', '.join(map(str, extra))}")
    return DriveSet(tuple(parse_joint(name, raw[name]) for name in JOINT_NAMES))
