"""What a `/arm_sim_node/switch_controller` request asks (rcl_interfaces/srv/SetParameters), read
from its parameters or refused naming what is wrong: the service's one gate (issue 22 item 8).

A request takes `controller` (string: one of the schemes, or a user controller registered with
the manager, controller_table) and, optionally, `at_s` (double, or an
integer, of seconds of sim time, >= 0: the swap happens at the first control instant at or after
it; absent or unset: the next one). Anything else (a misspelt name, a name given twice, another
type, a NaN or negative time) is refused with a reason that names it, and nothing is queued.
"""

from __future__ import annotations

import math

from rcl_interfaces.msg import ParameterType

from rrc_control.schemes import SCHEMES

__all__ = ["NEXT_INSTANT", "SwapRequestError", "read_swap_request"]

NEXT_INSTANT = -1.0  # at_s of a request that names none: the next control instant
# the latest at_s taken (s of sim time, ~32 years): its stamp in ns stays an exact int64
LATEST_AT_S = 1e9
_TYPE_NAMES = {
    getattr(ParameterType, n): n.removeprefix("PARAMETER_").lower()
    for n in dir(ParameterType)
    if n.startswith("PARAMETER_")
}
_TAKES = "a swap request takes controller (string) and at_s (double, s of sim time)"


class SwapRequestError(ValueError):
    """A request refused: the message names the parameter and what is wrong with it."""


def read_swap_request(parameters, controllers=tuple(SCHEMES)) -> tuple[str, float]:
    """(controller, at_s) of a request's parameters (rcl_interfaces/msg/Parameter), at_s
    NEXT_INSTANT when it names none; raises SwapRequestError otherwise. controllers: the names
    a swap may give (the manager's table)."""
    values = {}
    for p in parameters:
        if p.name not in ("controller", "at_s"):
            raise SwapRequestError(f"unknown parameter {p.name!r}; {_TAKES}")
        if p.name in values:
            raise SwapRequestError(f"parameter {p.name!r} given twice; {_TAKES}")
        values[p.name] = p.value
    if "controller" not in values:
        raise SwapRequestError(f"no controller named; {_TAKES}")
    controller = values["controller"]
    if controller.type != ParameterType.PARAMETER_STRING:
        raise SwapRequestError(
            f"controller must be a string (one of {', '.join(controllers)}), got a "
            f"{_type_name(controller.type)}"
        )
    target = controller.string_value
    if target not in controllers:
        raise SwapRequestError(
            f"unknown controller {target!r}; choose one of {', '.join(controllers)}"
        )
    at = values.get("at_s")
    if at is None or at.type == ParameterType.PARAMETER_NOT_SET:
        return target, NEXT_INSTANT
    if at.type == ParameterType.PARAMETER_DOUBLE:
        at_s = at.double_value
    elif at.type == ParameterType.PARAMETER_INTEGER:
        at_s = float(at.integer_value)
    else:
        raise SwapRequestError(f"at_s must be a number of seconds, got a {_type_name(at.type)}")
    if not (math.isfinite(at_s) and 0.0 <= at_s <= LATEST_AT_S):
        raise SwapRequestError(
            f"at_s must be a sim time of 0 to {LATEST_AT_S:g} s (or absent: the next control "
            f"instant), got {at_s!r}"
        )
    return target, at_s


def _type_name(kind: int) -> str:
    return _TYPE_NAMES.get(kind, f"parameter of type {kind}")
