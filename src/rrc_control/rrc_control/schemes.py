"""The four control schemes of the thesis (Table 4.1), each one record that every other place
reads: the motion law at 1/hc, the plant's analog loop, the command the plant takes (kind, topic,
message field), the topic the law publishes on, the lifecycle nodes that run it, the period at
which a command is due. Adding a scheme means adding one record here (CONVENTIONS.md,
"Controllers and switching"; node names follow `rrcsim bringup --standby`)."""

from __future__ import annotations

from dataclasses import dataclass

from .gains import CT_BASELINE, LAW_OUTPUT, PD_BASELINE, ControllerGains
from .model_following import CTCMF_BASELINE, CTDMF_BASELINE, ModelFollowingSpec

__all__ = [
    "LAW_TOPICS",
    "Command",
    "COMMANDS",
    "PLANT_LOOPS",
    "Scheme",
    "SCHEMES",
    "CONTROLLERS",
    "scheme",
    "plant_command",
    "LIFECYCLE_NODES",
    "TORQUE_DEMAND_TOPIC",
    "PLANT_COMMAND_TOPICS",
    "COMMAND_TOPICS",
]


@dataclass(frozen=True)
class Command:
    """A command vector on the wire: kind (torque: Tc N m into the RRC loops; torque_demand: Td N m
    a link should see; velocity: w_c rad/s into the velocity loops), topic and JointState field."""

    kind: str
    topic: str
    field: str


COMMANDS = {
    "torque": Command("torque", "/torque_command", "effort"),
    "torque_demand": Command("torque_demand", "/torque_command", "effort"),
    "velocity": Command("velocity", "/velocity_command", "velocity"),
}
# The 1 kHz loop takes Td on a topic of its own and hands Tc to the plant on /torque_command.
TORQUE_DEMAND_TOPIC = "/torque_demand"
PLANT_COMMAND_TOPICS = tuple(
    dict.fromkeys(c.topic for c in COMMANDS.values())
)  # what the plant listens to
COMMAND_TOPICS = PLANT_COMMAND_TOPICS + (TORQUE_DEMAND_TOPIC,)  # every command on the wire

# The plant's analog loops and the command kind each takes (rigid: no drives, Td straight to the
# links).
PLANT_LOOPS = {
    "torque": "torque",
    "velocity": "velocity",
    "cmf": "torque_demand",
    "rigid": "torque_demand",
}


def plant_command(plant_loop: str) -> Command:
    """What the plant's `plant_loop` takes on the wire."""
    if plant_loop not in PLANT_LOOPS:
        raise ValueError(
            f"unknown plant loop {plant_loop!r}; choose one of {', '.join(PLANT_LOOPS)}"
        )
    return COMMANDS[PLANT_LOOPS[plant_loop]]


@dataclass(frozen=True)
class Scheme:
    """name; law (pd, ct, ect); plant_loop (the plant's analog loop: velocity, torque, cmf); the
    baseline gains; the model-following spec of the 1 kHz loop or of the analog loop, if any."""

    name: str
    law: str
    plant_loop: str
    gains: ControllerGains
    discrete_loop: ModelFollowingSpec | None = None
    analog_loop: ModelFollowingSpec | None = None

    @property
    def command(self) -> Command:
        """What the plant takes while this scheme runs."""
        return plant_command(self.plant_loop)

    @property
    def law_topic(self) -> str:
        """Where the motion law publishes: the plant's command topic, or the 1 kHz loop's input."""
        return TORQUE_DEMAND_TOPIC if self.discrete_loop else self.command.topic

    @property
    def law_output(self) -> str:
        return LAW_OUTPUT[self.law]

    @property
    def command_every_tick(self) -> bool:
        """True with the 1 kHz loop (a command each plant tick), else one per control period hc."""
        return self.discrete_loop is not None

    def command_period_s(self, hc_s: float, tick_s: float) -> float:
        """Period (s) at which the plant waits for a command."""
        return tick_s if self.command_every_tick else hc_s

    @property
    def nodes(self) -> tuple[str, ...]:
        """The lifecycle nodes that must be active (names of `rrcsim bringup --standby`)."""
        return (f"{self.name}_controller",) + (("torque_loop_node",) if self.discrete_loop else ())


SCHEMES = {
    "pd": Scheme("pd", "pd", "velocity", PD_BASELINE),
    "ect": Scheme("ect", "ect", "torque", CT_BASELINE),
    "ctcmf": Scheme("ctcmf", "ct", "cmf", CT_BASELINE, analog_loop=CTCMF_BASELINE),
    "ctdmf": Scheme("ctdmf", "ct", "torque", CT_BASELINE, discrete_loop=CTDMF_BASELINE),
}
CONTROLLERS = tuple(SCHEMES)
# Every topic some motion law publishes on (ct_controller_node's publisher, made at configure).
LAW_TOPICS = tuple(sorted({s.law_topic for s in SCHEMES.values()}))


def scheme(name: str) -> Scheme:
    """The scheme called `name`; a clear error naming the choices otherwise."""
    if name not in SCHEMES:
        raise ValueError(f"unknown controller {name!r}; choose one of {', '.join(SCHEMES)}")
    return SCHEMES[name]


# Every lifecycle node some scheme runs (the controller manager talks to these).
LIFECYCLE_NODES = tuple(dict.fromkeys(n for s in SCHEMES.values() for n in s.nodes))
