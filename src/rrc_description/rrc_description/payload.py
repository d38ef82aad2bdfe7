"""The thesis's test payload (SPEC section 8) and its mis-estimated variants.

A hollow steel beam, 1.2 m long, 51 x 76 mm section, 6.5 mm wall, 12.2 kg, with inertia
diag(1.5, 0.12, 1.5) kg m^2 about its CM in the end-effector frame (long axis along y).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .validation import ParameterError, read_yaml_mapping, require_keys, require_positive

__all__ = ["PAYLOAD_PATH", "Payload", "load_payload"]

PAYLOAD_PATH = Path(__file__).parent / "data" / "payload.yaml"


@dataclass(frozen=True)
class Payload:
    """A rigid payload fixed to `tool0`.

    mass_kg: kg; com_m: CM in the tool0 frame, m; inertia_kg_m2: 3x3 inertia about the CM in
    the tool0 frame, kg m^2.
    """

    name: str
    mass_kg: float
    com_m: tuple[float, float, float]
    inertia_kg_m2: tuple[tuple[float, float, float], ...]

    def scaled(self, factor: float) -> "Payload":
        """The same beam with mass and inertia scaled by `factor` (0.75, 1.25: the thesis's
        under- and over-estimated controller models); the CM stays where it is."""
        require_positive(factor, "payload", "scale factor")
        inertia = tuple(tuple(factor * v for v in row) for row in self.inertia_kg_m2)
        return replace(
            self,
            name=f"{self.name} x{factor:g}",
            mass_kg=factor * self.mass_kg,
            inertia_kg_m2=inertia,
        )


def load_payload(path: Path | str = PAYLOAD_PATH) -> Payload:
    """Load and validate a payload YAML file (keys: name, mass_kg, com_m, inertia_diag_kg_m2)."""
    raw = read_yaml_mapping(path, "payload file")
    require_keys(raw, ("name", "mass_kg", "com_m", "inertia_diag_kg_m2"), "payload")
    mass = require_positive(raw["mass_kg"], "payload", "mass_kg")
    com = _vector3(raw["com_m"], "com_m")
    diag = _vector3(raw["inertia_diag_kg_m2"], "inertia_diag_kg_m2")
    for value in diag:
        require_positive(value, "payload", "inertia_diag_kg_m2")
    inertia = tuple(tuple(float(v) for v in row) for row in np.diag(diag))
    return Payload(str(raw["name"]), mass, com, inertia)


def _vector3(value, key: str) -> tuple[float, float, float]:
    try:
        vec = tuple(float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"payload: {key} must be three numbers, got {value!r}") from exc
    if len(vec) != 3 or not all(np.isfinite(vec)):
        raise ParameterError(f"payload: {key} must be three finite numbers, got {value!r}")
    return vec
