"""Every node's parameters from one table (CONVENTIONS.md, "Parameters"): each declared with a
ParameterDescriptor (description with unit, FloatingPointRange/IntegerRange, read_only), checked
by one function in an on-set-parameters callback, so `-p` overrides, parameter files and a
`ros2 param set` while running are refused the same way; names a node does not take are refused
too (`refuse_unknown`, called by `ros_main.run_node` once the node is built; the plant calls it
as soon as its table is declared, before it builds anything).

A refusal names the node, the parameter, the value and what is allowed, e.g.
``arm_sim_node: parameter watchdog_timeout_s = -3.0 refused: must be > 0; allowed (0, inf] s``.
The checks beyond type, finiteness, range and choices are the numerics' own validation (a
`check(value, values)` that raises ValueError), never a copy of it.
"""

from __future__ import annotations

import array
import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)

from rrc_description.validation import ParameterError

__all__ = [
    "INT64_MAX",
    "Param",
    "NodeParameters",
    "refuse_unknown",
    "publisher_history",
    "drive_scale_params",
]

INT64_MAX = 2**63 - 1


@dataclass(frozen=True)
class Param:
    """One parameter: name, default (its type is the parameter's), description and unit; an
    inclusive range [low, high] (low_open: low itself refused), choices, a fixed array length,
    read_only (read once at start: refused while running), and `check(value, values)`, the
    numerics' own validation (raises ValueError; `values` holds every parameter of the node)."""

    name: str
    default: object
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple | None = None
    length: int | None = None
    read_only: bool = True
    check: Callable[[object, dict], None] | None = None
    constraint: str = ""  # what `check` demands, in words
    dynamic_typing: bool = False  # e.g. autostart: true/false/configure
    deferrable: bool = (
        True  # with NodeParameters(defer_values=True): False refuses it at start all the same
    )

    @property
    def kind(self) -> type:
        d = self.default
        if isinstance(d, (list, tuple)):
            return list
        return type(d)

    @property
    def element(self) -> type | None:
        return (
            type(self.default[0])
            if isinstance(self.default, (list, tuple)) and self.default
            else None
        )

    def allowed(self) -> str:
        """What the parameter takes, in words (also the descriptor's additional_constraints)."""
        unit = f" {self.unit}" if self.unit else ""
        parts = []
        if self.choices is not None:
            parts.append(
                "one of " + ", ".join(repr(c) if c == "" else str(c) for c in self.choices)
            )
        if self.low is not None or self.high is not None:
            lo = "-inf" if self.low is None else f"{self.low:g}"
            hi = "inf" if self.high is None else f"{self.high:g}"
            what = "each " if self.kind is list else ""
            close = ")" if self.high is None else "]"
            parts.append(f"{what}{'(' if self.low_open else '['}{lo}, {hi}{close}{unit}")
        if self.length is not None:
            parts.append(f"{self.length} values")
        if self.constraint:
            parts.append(self.constraint)
        if not parts:
            parts.append(
                {
                    bool: "true or false",
                    str: "a string",
                    list: "a list",
                    int: "an integer",
                    float: "a number",
                }.get(self.kind, str(self.kind))
                + unit
            )
        return "; ".join(parts)

    def descriptor(self) -> ParameterDescriptor:
        unit = f" ({self.unit})" if self.unit else ""
        d = ParameterDescriptor(
            description=self.description + unit,
            read_only=self.read_only,
            additional_constraints=self.allowed(),
            dynamic_typing=self.dynamic_typing,
        )
        lo = -math.inf if self.low is None else self.low
        hi = math.inf if self.high is None else self.high
        if self.kind is float and (self.low is not None or self.high is not None):
            d.floating_point_range = [
                FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
            ]
        elif self.kind is int and (self.low is not None or self.high is not None):
            d.integer_range = [
                IntegerRange(
                    from_value=int(max(lo, -INT64_MAX)), to_value=int(min(hi, INT64_MAX)), step=1
                )
            ]
        return d

    @staticmethod
    def _scalar_type_refusal(v, kind: type) -> str | None:
        if kind is bool and not isinstance(v, bool):
            return "must be true or false"
        if kind is int and (isinstance(v, bool) or not isinstance(v, int)):
            return "must be an integer"
        if kind is float and (isinstance(v, bool) or not isinstance(v, float)):
            return (
                f"must be a floating-point number (write {v}.0)"
                if isinstance(v, int) and not isinstance(v, bool)
                else "must be a floating-point number"
            )
        if kind is str and not isinstance(v, str):
            return "must be a string"
        return None

    def _scalar_range_refusal(self, v) -> str | None:
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if not math.isfinite(v):
                return "must be finite"
            if self.low is not None and (v < self.low or (self.low_open and v == self.low)):
                return f"must be {'>' if self.low_open else '>='} {self.low:g}"
            if self.high is not None and v > self.high:
                return f"must be <= {self.high:g}"
        return None

    def type_refusal(self, value) -> str | None:
        """Why `value` has the wrong type for this parameter (rclpy could not even declare it)."""
        if self.dynamic_typing:
            return None
        if self.kind is list:
            if not isinstance(value, (list, tuple, array.array)):
                return "must be a list"
            for i, v in enumerate(value):
                why = self._scalar_type_refusal(v, self.element or type(v))
                if why is not None:
                    return f"item {i} ({v!r}) {why}"
            return None
        return self._scalar_type_refusal(value, self.kind)

    def refusal(self, value, values: dict) -> str | None:
        """Why `value` is refused (None: taken): type, then finiteness and range, choices, length,
        then `check`. `values`: every parameter of the node, this one included, for checks that
        involve several (the gains of a law)."""
        why = self.type_refusal(value)
        if why is not None:
            return why
        if self.dynamic_typing:
            if self.choices is not None and str(value).lower() not in self.choices:
                return "not one of the choices"
        elif self.kind is list:
            if self.length is not None and len(value) != self.length:
                return f"must have {self.length} values, got {len(value)}"
            for i, v in enumerate(value):
                why = self._scalar_range_refusal(v)
                if why is not None:
                    return f"item {i} ({v!r}) {why}"
        else:
            why = self._scalar_range_refusal(value)
            if why is not None:
                return why
            if self.choices is not None and value not in self.choices:
                return "not one of the choices"
        if self.check is not None:
            try:
                self.check(value, values)
            except ValueError as exc:
                return str(exc)
        return None


def publisher_history(topic: str, what: str) -> Param:
    """The QoS override of `topic`'s publisher history (`qos_overrides.<topic>.publisher.history`,
    keep_last or keep_all), declared with the node's other parameters: rclpy declares it only when
    the publisher is made, and a publisher made at configure would make bring-up's keep_all (a
    recorded run) an unknown parameter at start. `what`: its description's words."""
    return Param(
        f"qos_overrides.{topic}.publisher.history",
        "keep_last",
        f"{what} (keep_all when recorded: no sample dropped)",
        choices=("keep_last", "keep_all"),
    )


def _show(value) -> str:
    if isinstance(value, array.array):
        value = list(value)
    return repr(value)


class NodeParameters:
    """Declares `table` on `node` (values from its overrides: -p, --params-file), refusing a bad
    value at start with ParameterError and while running through the on-set callback. Read the
    values as `params["name"]`.

    defer_values (lifecycle controllers, CONVENTIONS: "configured: gains validated"): a value of
    the right type that is refused does not stop the node; it is declared (without its range, or
    rclpy would refuse to declare it) and `refusals()` reports it, so on_configure fails with the
    reason and a standby controller stays up unconfigured (a swap to it is then refused). A wrong
    type or an unknown name is refused at start either way."""

    def __init__(self, node, table: tuple[Param, ...] | list[Param], defer_values: bool = False):
        self.node_name = node.get_name()
        self.table = {p.name: p for p in table}
        overrides = getattr(
            node, "_parameter_overrides", {}
        )  # rclpy: -p and --params-file values for this node
        values = {
            p.name: (overrides[p.name].value if p.name in overrides else p.default) for p in table
        }
        # checked before anything is declared, the given ones first: one line naming the first bad
        # parameter, the one the user set when a value is wrong only together with another
        deferred = set()
        for p in sorted(table, key=lambda p: p.name not in overrides):
            message = self._message(p, values[p.name], values)
            if message is not None:
                if (
                    not (defer_values and p.deferrable)
                    or p.type_refusal(values[p.name]) is not None
                ):
                    raise ParameterError(message)
                deferred.add(p.name)
        for p in table:
            d = p.descriptor()
            if p.name in deferred:
                d.floating_point_range, d.integer_range = [], []
            node.declare_parameter(p.name, p.default, d)
        self.values = {p.name: node.get_parameter(p.name).value for p in table}
        # the same check for every later set (start values were checked above)
        node.add_on_set_parameters_callback(self._on_set)

    def refusals(self) -> list[str]:
        """The refusal of every present value that is refused (only with defer_values)."""
        return [
            m
            for p in self.table.values()
            if (m := self._message(p, self.values[p.name], self.values)) is not None
        ]

    def __getitem__(self, name: str):
        return self.values[name]

    def _message(self, p: Param, value, values: dict) -> str | None:
        why = p.refusal(value, values)
        if why is None:
            return None
        return (
            f"{self.node_name}: parameter {p.name} = {_show(value)} refused: {why}; allowed "
            f"{p.allowed()}"
        )

    def _on_set(self, parameters) -> SetParametersResult:
        mine = [x for x in parameters if x.name in self.table]
        candidate = dict(self.values, **{x.name: x.value for x in mine})
        for x in mine:
            message = self._message(self.table[x.name], x.value, candidate)
            if message is not None:
                return SetParametersResult(successful=False, reason=message)
        changed = {x.name for x in mine}
        for (
            p
        ) in self.table.values():  # a change may make another value wrong (kd = 0 once law is ct)
            if p.name in changed or p.refusal(self.values[p.name], self.values) is not None:
                continue  # (one already refused, deferred to configure, does not block other sets)
            if (why := p.refusal(candidate[p.name], candidate)) is not None:
                names = ", ".join(f"{x.name} = {_show(x.value)}" for x in mine)
                return SetParametersResult(
                    successful=False,
                    reason=f"{self.node_name}: parameter {names} refused: with it, "
                    f"{p.name} = {_show(candidate[p.name])} is refused: {why}",
                )
        self.values = candidate
        return SetParametersResult(successful=True)


def refuse_unknown(node, later: tuple[str, ...] = ()) -> None:
    """Refuse parameter names given to `node` (-p, --params-file) that it never declared: rclpy
    would ignore them silently. Raises ParameterError naming them and the node.

    later: prefixes of names the node may still declare (``qos_overrides.``: rclpy declares them
    with each publisher), left to the check once it is built; the same line either way."""
    overrides = getattr(node, "_parameter_overrides", {})
    declared = set(node._parameters)
    unknown = sorted(
        name for name in overrides if name not in declared and not name.startswith(later)
    )
    if not unknown:
        return
    takes = sorted(
        n
        for n in declared
        if not n.startswith("qos_overrides.")
        and n not in ("use_sim_time", "start_type_description_service")
    )
    hints = []
    for name in unknown:
        close = difflib.get_close_matches(name, takes, n=1)
        hints.append(f"{name} (did you mean {close[0]}?)" if close else name)
    raise ParameterError(
        f"{node.get_name()}: unknown parameter{'s' if len(unknown) > 1 else ''} "
        f"{', '.join(hints)}; "
        f"it takes {', '.join(takes)}"
    )


def drive_scale_params(read_only: bool = True) -> tuple[Param, ...]:
    """The drive unknowns a case scales (rrc_control.case: jm_scale, kf_scale, model_jm_scale),
    declared alike by every node that builds the drives (the plant, the motion controller, the
    1 kHz loop); read_only False for a node that may take them again at configure."""
    common = dict(low=0.0, low_open=True, length=7, read_only=read_only)
    return (
        Param(
            "jm_scale",
            [1.0] * 7,
            "the arm's motor rotor inertia Jm per joint, x the drive file's (known to the "
            "controllers)",
            **common,
        ),
        Param(
            "kf_scale",
            [1.0] * 7,
            "the arm's drive stiffness Kf (and Bf) per joint, x the drive file's (known to the "
            "controllers)",
            **common,
        ),
        Param(
            "model_jm_scale",
            [1.0] * 7,
            "the controllers' model of each motor's Jm, x the arm's (ECT's N Jm/Kc feed-forward)",
            **common,
        ),
    )
