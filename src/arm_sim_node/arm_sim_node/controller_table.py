"""The controllers the plant's controller manager swaps between, by the names a swap gives them
(issue 21): the built-in schemes (rrc_control.schemes: `pd`, `ect`, `ctcmf`, `ctdmf`, each on
its lifecycle nodes) and the user's own lifecycle nodes, each registered as `NODE:INTERFACE`
(the plant's parameter `user_controllers`, bring-up's `--user-controller`): the node's name,
which a swap then names, and the scheme whose command it sends (its topic, field, rate and the
analog loop behind it, as `rrcsim bringup --controller none --interface` takes them). A user's
controller runs on one node, its own; the manager configures, activates and deactivates it
through its standard lifecycle services, as it does the built-in ones. Plain Python (no rclpy).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from rrc_control.schemes import LIFECYCLE_NODES, SCHEMES

__all__ = [
    "NODE_NAME",
    "Controller",
    "ControllerTable",
    "UserControllerError",
    "parse_user_controller",
]

# a ROS node name without namespace (rcl's rules): letters, digits, underscores, no digit first
NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_FORM = "NODE:INTERFACE, e.g. my_pd:pd"


class UserControllerError(ValueError):
    """A user controller's registration refused: the message names the item and what is wrong."""


@dataclass(frozen=True)
class Controller:
    """name: what a swap names; interface: the scheme whose command it sends; nodes: the
    lifecycle nodes it runs on (a user's: its own node); user: registered by the user."""

    name: str
    interface: str
    nodes: tuple[str, ...]
    user: bool = False


def parse_user_controller(item: str) -> Controller:
    """'my_pd:pd' -> the user controller on node my_pd sending pd's command; raises
    UserControllerError naming what is wrong."""
    node, sep, interface = item.partition(":")
    if not sep:
        raise UserControllerError(f"user controller {item!r}: expected {_FORM}")
    if not NODE_NAME.fullmatch(node):
        raise UserControllerError(
            f"user controller {item!r}: {node!r} is not a ROS node name (letters, digits and "
            f"underscores, not starting with a digit; no namespace)"
        )
    if interface not in SCHEMES:
        raise UserControllerError(
            f"user controller {item!r}: interface {interface!r} is none of "
            f"{', '.join(SCHEMES)} (the scheme whose command the node sends, "
            f"docs/interface.md)"
        )
    if node in SCHEMES or node in LIFECYCLE_NODES:
        raise UserControllerError(
            f"user controller {item!r}: {node!r} is a built-in controller's name; give your node "
            f"another"
        )
    return Controller(node, interface, (node,), user=True)


class ControllerTable:
    """The built-in schemes and the user's controllers (items 'NODE:INTERFACE'; empty items are
    skipped, as a ROS string array's default [''] holds one)."""

    def __init__(self, user_items=()):
        self.controllers: dict[str, Controller] = {
            s.name: Controller(s.name, s.name, s.nodes) for s in SCHEMES.values()
        }
        for item in (x for x in user_items if x):
            c = parse_user_controller(item)
            if c.name in self.controllers:
                raise UserControllerError(f"user controller {c.name!r} is registered twice")
            self.controllers[c.name] = c

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.controllers)

    @property
    def users(self) -> tuple[Controller, ...]:
        return tuple(c for c in self.controllers.values() if c.user)

    @property
    def nodes(self) -> tuple[str, ...]:
        """Every lifecycle node some controller runs on: the built-in ones, then the user's."""
        return tuple(dict.fromkeys(n for c in self.controllers.values() for n in c.nodes))

    def get(self, name: str) -> Controller:
        """The controller a swap calls `name`; a ValueError naming the choices otherwise."""
        if name not in self.controllers:
            users = [c.name for c in self.users]
            raise ValueError(
                f"unknown controller {name!r}; choose one of {', '.join(SCHEMES)}"
                + (
                    f" or a user controller ({', '.join(users)})"
                    if users
                    else " (or register your lifecycle node as NODE:INTERFACE: bring-up's "
                    "--user-controller, the plant's user_controllers)"
                )
            )
        return self.controllers[name]

    def of_node(self, node: str) -> str:
        """The controller that runs on `node` (one of `nodes`)."""
        return next(c.name for c in self.controllers.values() if node in c.nodes)

    def steps(self, current: str, target: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(nodes to deactivate, nodes to activate) to go from `current` to `target`; a node
        both run on (none today) stays active."""
        old, new = self.get(current).nodes, self.get(target).nodes
        return tuple(n for n in old if n not in new), tuple(n for n in new if n not in old)
