"""What each control scheme needs from the hardware side, for a runtime swap (CONVENTIONS.md,
"Controllers and switching"): the analog loop the plant runs, which lifecycle nodes must be
active, and how often a command is due. Node names follow `rrcsim bringup --standby`."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Wiring:
    """plant_mode: the plant's analog loop (velocity, torque, cmf); nodes: the lifecycle nodes
    that must be active; command_every_tick: True with the 1 kHz loop (else a command per hc)."""

    plant_mode: str
    nodes: tuple[str, ...]
    command_every_tick: bool = False


WIRING = {
    "pd": Wiring("velocity", ("pd_controller",)),
    "ect": Wiring("torque", ("ect_controller",)),
    "ctcmf": Wiring("cmf", ("ctcmf_controller",)),
    "ctdmf": Wiring("torque", ("ctdmf_controller", "torque_loop_node"), command_every_tick=True),
}

COMMAND_TOPIC = {"torque": "/torque_command", "torque_demand": "/torque_command", "velocity": "/velocity_command"}
COMMAND_FIELD = {"torque": "effort", "torque_demand": "effort", "velocity": "velocity"}


def wiring(scheme: str) -> Wiring:
    if scheme not in WIRING:
        raise ValueError(f"unknown controller {scheme!r}; choose one of {', '.join(WIRING)}")
    return WIRING[scheme]


def swap_steps(current: str, target: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(nodes to deactivate, nodes to activate) to go from scheme `current` to `target`; a node
    both need (none today) stays active."""
    old, new = wiring(current).nodes, wiring(target).nodes
    return tuple(n for n in old if n not in new), tuple(n for n in new if n not in old)
