"""The plant's schemes as ros2_control's controller manager shows them (issue 21 item 4): the
controllers with their types, rates and interfaces, the hardware's interfaces, and a
SwitchController request (controller_manager_msgs, Jazzy) read into the one scheme swap it asks
for, or refused naming what is wrong. Plain Python (no rclpy): the services that speak it are in
ros_cm_services; the swap itself is the controller manager's (ros_controller_manager), the same
one `rrcsim swap` asks for.

Controllers are the scheme's lifecycle nodes (rrc_control.schemes: `<scheme>_controller`, and
the 1 kHz loop `torque_loop_node` of CTDMF), named as `rrcsim bringup --standby` names them.
Interfaces follow ros2_control's `<joint>/<interface>` naming with its standard interface names
(hardware_interface's position, velocity, effort), which are also the JointState fields they
travel in on the wire:
- a motion controller claims the command interface of its scheme's command (rrc_control.schemes:
  pd: `joint_i/velocity`, w_c into the analog velocity loops; ect and ctcmf: `joint_i/effort`,
  Tc into the RRC torque loops or Td into the model-following loop) and reads
  `joint_i/position` and `joint_i/velocity` (/control_joint_states);
- CTDMF is a chain, as ros2_control would build it: `torque_loop_node` is a chainable controller
  that exports the reference interfaces `joint_i/effort` (Td, /torque_demand) and claims
  `joint_i/effort` of the hardware (Tc), reading `joint_i/position` (M(q)) and `joint_i/effort`
  (Ts); `ctdmf_controller` claims its references, `torque_loop_node/joint_i/effort`.

A switch (`plan_switch`) names controllers to deactivate and to activate; what is active after it
must be exactly one scheme's nodes, other than the active one's: the plant runs one scheme at a
time and always one (its hardware would refuse any other command mode, as ros2_control's
prepare_command_mode_switch does). Strictness as Jazzy's controller manager takes it: STRICT
refuses the whole request at the first name that is unknown, not active (to deactivate) or
already active (to activate); BEST_EFFORT (and 0, unset, whose default is BEST_EFFORT; AUTO and
FORCE_AUTO, which Jazzy does not implement and runs as BEST_EFFORT) drops those names and refuses
only a list none of whose names exists; a request left with nothing to change is answered ok, as
Jazzy does. Refused under either: an empty request, a strictness or timeout out of range, a
controller in both lists (a restart: the plant swaps between schemes), and an outcome that is not
one whole scheme. `timeout` and `activate_asap` are read (a malformed timeout is refused) and
change nothing: the swap happens at the next control instant, whatever the host's speed, and the
answer comes when it is done (lockstep: the plant waits for it, as for `rrcsim swap`).

The user's lifecycle nodes registered with the manager (controller_table: `NODE:INTERFACE`) are
controllers too, each on its own node, named by its node's name: type `user/<interface>`, the
interface's rate, claiming its command interface on the hardware (`joint_i/velocity` or
`joint_i/effort`; on ctdmf's interface, Tc every tick, the loop's role), required state
interfaces all the hardware's (what it reads is its own business). A switch to one is a switch
to a whole controller, like a scheme's.
"""

from __future__ import annotations

from dataclasses import dataclass

from rrc_control.schemes import LIFECYCLE_NODES, SCHEMES
from rrc_description.k1607_reference import JOINT_NAMES

from .controller_table import ControllerTable

__all__ = [
    "BEST_EFFORT",
    "STRICT",
    "AUTO",
    "FORCE_AUTO",
    "NOTHING_TO_SWITCH",
    "ControllerInfo",
    "SwitchRefused",
    "controllers",
    "user_controllers",
    "controller_types",
    "hardware_interfaces",
    "plan_switch",
]

# controller_manager_msgs/srv/SwitchController's strictness constants (tested equal)
BEST_EFFORT, STRICT, AUTO, FORCE_AUTO = 1, 2, 3, 4
STRICTNESS_NAMES = {BEST_EFFORT: "BEST_EFFORT", STRICT: "STRICT", AUTO: "AUTO"}
STRICTNESS_NAMES[FORCE_AUTO] = "FORCE_AUTO"
# Jazzy's answer to a best-effort request with nothing left to change (ok = true)
NOTHING_TO_SWITCH = (
    "After checking the controllers, no controllers need to be activated or deactivated."
)
# ros2_control's base classes (controller_interface), as list_controller_types reports them
CONTROLLER_BASE = "controller_interface::ControllerInterface"
CHAINABLE_BASE = "controller_interface::ChainableControllerInterface"
LOOP_NODE = "torque_loop_node"  # the 1 kHz loop of a scheme with a discrete loop
# what each node reads of the state (the JointState fields it takes): a motion law q and q'
# (/control_joint_states), the 1 kHz loop q (for M(q)) and Ts (/joint_states)
LAW_READS = ("position", "velocity")
LOOP_READS = ("position", "effort")
LOOP_REFERENCE = "effort"  # Td, the loop's input on /torque_demand (JointState effort)
STATE_INTERFACES = ("position", "velocity", "effort")  # what the plant's /joint_states carries
COMMAND_INTERFACES = ("velocity", "effort")  # what the plant takes (w_c; Tc or Td)
DATA_TYPE = "double"


@dataclass(frozen=True)
class ControllerInfo:
    """One controller as ListControllers reports it (its claimed interfaces are its command
    interfaces while it is active); reference_interfaces: those a chainable one exports (names
    without its prefix, as ros2_control lists them); chained_to: the controllers whose
    references it claims."""

    name: str
    type: str
    base_class: str
    update_rate_hz: int
    command_interfaces: tuple[str, ...]
    state_interfaces: tuple[str, ...]
    reference_interfaces: tuple[str, ...] = ()
    chained_to: tuple[str, ...] = ()

    @property
    def chainable(self) -> bool:
        return bool(self.reference_interfaces)


def _joints(interface: str, prefix: str = "") -> tuple[str, ...]:
    return tuple(f"{prefix}{j}/{interface}" for j in JOINT_NAMES)


def _reads(fields) -> tuple[str, ...]:
    return tuple(i for f in fields for i in _joints(f))


def controllers(hc_s: float, tick_s: float) -> dict[str, ControllerInfo]:
    """Every controller some scheme runs, in rrc_control.schemes' order (LIFECYCLE_NODES)."""
    out: dict[str, ControllerInfo] = {}
    for s in SCHEMES.values():
        law_node = s.nodes[0]
        if s.discrete_loop:
            out[law_node] = ControllerInfo(
                law_node,
                f"ct_controller_node/{s.law.upper()}",
                CONTROLLER_BASE,
                round(1.0 / hc_s),
                _joints(LOOP_REFERENCE, f"{LOOP_NODE}/"),
                _reads(LAW_READS),
                chained_to=(LOOP_NODE,),
            )
            out[LOOP_NODE] = ControllerInfo(
                LOOP_NODE,
                "torque_loop_node/DiscreteModelFollowingLoop",
                CHAINABLE_BASE,
                round(1.0 / tick_s),
                _joints(s.command.field),
                _reads(LOOP_READS),
                reference_interfaces=_joints(LOOP_REFERENCE),
            )
        else:
            out[law_node] = ControllerInfo(
                law_node,
                f"ct_controller_node/{s.law.upper()}",
                CONTROLLER_BASE,
                round(1.0 / hc_s),
                _joints(s.command.field),
                _reads(LAW_READS),
            )
    assert tuple(out) == LIFECYCLE_NODES, (tuple(out), LIFECYCLE_NODES)
    return out


USER_TYPE = "user/{interface}"  # a user's controller's type, by its interface


def user_controllers(table: ControllerTable, hc_s: float, tick_s: float) -> dict:
    """{node: ControllerInfo} of the user's controllers in `table`."""
    out = {}
    for c in table.users:
        s = SCHEMES[c.interface]
        out[c.name] = ControllerInfo(
            c.name,
            USER_TYPE.format(interface=c.interface),
            CONTROLLER_BASE,
            round(1.0 / s.command_period_s(hc_s, tick_s)),
            _joints(s.command.field),
            _reads(STATE_INTERFACES),
        )
    return out


def controller_types(hc_s: float = 0.025, tick_s: float = 0.001) -> list[tuple[str, str]]:
    """(type, base class) of every controller type, each once (ListControllerTypes)."""
    return list(dict.fromkeys((c.type, c.base_class) for c in controllers(hc_s, tick_s).values()))


def hardware_interfaces() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(command interfaces, state interfaces) of the plant's hardware, joint by joint."""
    command = tuple(f"{j}/{i}" for j in JOINT_NAMES for i in COMMAND_INTERFACES)
    state = tuple(f"{j}/{i}" for j in JOINT_NAMES for i in STATE_INTERFACES)
    return command, state


class SwitchRefused(ValueError):
    """A switch request refused; the message names what is wrong."""


def _names(names) -> str:
    return ", ".join(names)


def _choices(active: str, table: ControllerTable) -> str:
    return "; ".join(
        f"{c.name}: {' + '.join(c.nodes)}" for c in table.controllers.values() if c.name != active
    )


def plan_switch(
    activate,
    deactivate,
    strictness: int,
    active: str,
    timeout_sec: int = 0,
    timeout_nanosec: int = 0,
    table: ControllerTable | None = None,
) -> str | None:
    """The controller (a scheme, or a user's of `table`) a SwitchController request swaps to
    (from `active`), None if a best-effort request is left with nothing to change (answered
    ok, NOTHING_TO_SWITCH); raises SwitchRefused naming what is wrong (module docstring)."""
    table = table or ControllerTable()
    known = table.nodes
    activate, deactivate = list(activate), list(deactivate)
    if strictness not in (0, *STRICTNESS_NAMES):
        raise SwitchRefused(
            f"strictness {strictness} is none of BEST_EFFORT (1), STRICT (2), AUTO (3), "
            f"FORCE_AUTO (4), or 0 (unset: BEST_EFFORT)"
        )
    strict = strictness == STRICT
    if timeout_sec < 0 or not 0 <= timeout_nanosec < 1_000_000_000:
        raise SwitchRefused(
            f"timeout must be a Duration of 0 s or more (sec >= 0, 0 <= nanosec < 1e9), got "
            f"sec={timeout_sec} nanosec={timeout_nanosec}"
        )
    on_now = table.get(active).nodes
    if not activate and not deactivate:
        raise SwitchRefused(
            "empty request: activate_controllers and deactivate_controllers are both empty; "
            f"name the controllers to activate ({_choices(active, table)}) and the active ones to "
            f"deactivate ({_names(on_now)})"
        )
    lists = {"deactivate": deactivate, "activate": activate}
    for action, names in lists.items():
        seen = set()
        for n in names:
            if n in seen and strict:
                raise SwitchRefused(
                    f"controller '{n}' is named twice in {action}_controllers ('STRICT' switch)"
                )
            seen.add(n)
        names[:] = list(dict.fromkeys(names))
    for action, names in lists.items():
        unknown = [n for n in names if n not in known]
        if unknown and (strict or len(unknown) == len(names)):
            raise SwitchRefused(
                f"Could not {action} controller with name '{unknown[0]}' because no controller "
                f"with this name exists (this plant's controllers: {_names(known)})"
            )
        names[:] = [n for n in names if n in known]
    both = [n for n in activate if n in deactivate]
    if both:
        raise SwitchRefused(
            f"controller '{both[0]}' is in both activate_controllers and deactivate_controllers: "
            "restarting a controller is not supported (the plant swaps between schemes)"
        )
    for n in list(deactivate):
        if n not in on_now:
            if strict:
                raise SwitchRefused(
                    f"Controller with name '{n}' can not be deactivated since it is not active "
                    f"(active: {_names(on_now)}; 'STRICT' switch)"
                )
            deactivate.remove(n)
    for n in list(activate):
        if n in on_now:
            if strict:
                raise SwitchRefused(f"Controller with name '{n}' is already active.")
            activate.remove(n)
    if not activate and not deactivate:
        return None
    kept = [n for n in on_now if n not in deactivate]
    after = kept + activate
    for c in table.controllers.values():
        if sorted(c.nodes) == sorted(after):
            return c.name
    if not after:
        raise SwitchRefused(
            f"deactivating {_names(deactivate)} would leave the arm with no controller: the "
            f"plant always runs one scheme; name the one to take over in activate_controllers "
            f"({_choices(active, table)})"
        )
    if kept and activate:  # schemes share no node: those activated are another scheme's
        raise SwitchRefused(
            f"activating {_names(activate)} while {_names(kept)} stays active: the plant runs "
            f"one scheme at a time; deactivate {_names(kept)} in the same request"
        )
    wanted = dict.fromkeys(table.of_node(n) for n in after)
    if len(wanted) > 1:
        raise SwitchRefused(
            f"activating {_names(activate)} at once: the plant runs one scheme at a time; "
            f"activate one ({_choices(active, table)})"
        )
    whole = table.get(next(iter(wanted))).nodes
    raise SwitchRefused(
        f"{_names(after)} alone is not a scheme the plant runs: {next(iter(wanted))} runs on "
        f"{' + '.join(whole)}; switch them together"
    )
