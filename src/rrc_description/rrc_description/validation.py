"""Shared checks for parameter files: every refusal names the joint (or block) and the key."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path

import yaml

__all__ = [
    "ParameterError",
    "read_yaml_mapping",
    "require_keys",
    "require_number",
    "require_positive",
    "require_non_negative",
]


class ParameterError(ValueError):
    """A parameter file or value that cannot be used; the message names what is wrong."""


def read_yaml_mapping(path: Path | str, what: str, shape: str = "a mapping") -> dict:
    """Parse a YAML file that must hold a mapping; `what` names the file kind in errors."""
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except (
        OSError,
        UnicodeDecodeError,
        yaml.YAMLError,
    ) as exc:  # not UTF-8 text (found by a property test)
        raise ParameterError(f"{path}: cannot read {what}: {exc}") from exc
    if not isinstance(raw, dict):
        raise ParameterError(f"{path}: {what} must be {shape}")
    return raw


def require_keys(raw: Mapping, keys: Iterable[str], where: str) -> None:
    missing = [k for k in keys if k not in raw]
    if missing:
        raise ParameterError(f"{where}: missing key(s) {', '.join(missing)}")


def require_number(value, where: str, key: str) -> float:
    if isinstance(value, bool):
        raise ParameterError(f"{where}: {key} must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{where}: {key} must be a number, got {value!r}") from exc
    if not math.isfinite(number):
        raise ParameterError(f"{where}: {key} must be finite, got {value!r}")
    return number


def require_positive(value, where: str, key: str) -> float:
    number = require_number(value, where, key)
    if number <= 0.0:
        raise ParameterError(f"{where}: {key} must be positive, got {number:g}")
    return number


def require_non_negative(value, where: str, key: str) -> float:
    number = require_number(value, where, key)
    if number < 0.0:
        raise ParameterError(f"{where}: {key} must not be negative, got {number:g}")
    return number
