"""Parameter values written as text (`-p name:=value`, `rrcsim param set NODE NAME VALUE`), read
the way rcl reads them: YAML, and a number with an exponent but no dot (which YAML 1.1 leaves a
string) as a float. No rclpy."""

from __future__ import annotations

import yaml

__all__ = ["param_value"]


def param_value(text: str):
    value = yaml.safe_load(text) if text.strip() else text
    if isinstance(value, str) and value.strip().lower() not in (
        "nan",
        "inf",
        "-inf",
        "+inf",
        "infinity",
        "-infinity",
    ):
        try:
            return float(value)
        except ValueError:
            return value
    return value
