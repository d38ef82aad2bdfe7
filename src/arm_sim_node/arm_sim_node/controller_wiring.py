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


# A swap asked for a sim time that has already passed (the request arrived after the control
# instant it names had been stepped): refused, never moved to a later instant. A late request
# then changes nothing, whatever the host's speed made "late"; moving it would make the run's
# swap instant, and so its numbers, depend on when a message happened to arrive.
PAST_SWAP_RULE = ("a request whose at_s names a control instant the plant has already passed is refused "
                  "(nothing changes; the answer says so); it is never moved to a later instant")


def swap_instant(at_ns: int, hc_ns: int) -> int:
    """The control instant (ns) a swap asked for at_ns happens at: the first multiple of hc at or after it."""
    return -(-at_ns // hc_ns) * hc_ns


def swap_has_passed(at_ns: int, checked_ns: int, hc_ns: int) -> bool:
    """True if the instant of a swap asked for at_ns is at or before checked_ns, the last control
    instant at which the plant looked for due swaps (-1 before the run): PAST_SWAP_RULE refuses it."""
    return swap_instant(at_ns, hc_ns) <= checked_ns
