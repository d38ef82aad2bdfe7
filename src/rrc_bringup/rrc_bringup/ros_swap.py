"""`rrcsim swap`: ask the running graph's controller manager to swap the controller, and wait
for the answer.

    rrcsim swap --to ect               at the next control instant
    rrcsim swap --to my_pd             to your lifecycle node (bring-up's --user-controller)
    rrcsim swap --to ect --at 7.5      at the first control instant at or after t = 7.5 s (sim
    time)
    rrcsim swap --plan 7.5:ect 12:pd   several, all sent at once

A swap at the next control instant goes through ros2_control's standard service,
/controller_manager/switch_controller (controller_manager_msgs/srv/SwitchController, STRICT):
the controllers active now (/controller_manager/list_controllers) are deactivated, the named
one's activated. A swap at a given instant (--at, --plan) goes to the plant's
/arm_sim_node/switch_controller (rcl_interfaces/srv/SetParameters: controller, at_s), since
SwitchController carries no instant.

A time that has passed: a request whose --at names a control instant the plant has already
passed when the request arrives is refused, and nothing changes (the reason says "that instant
has passed"); it is never moved to a later instant, so a late request cannot make a run's swap
instant depend on the host's speed. Without --at there is nothing to miss.

Prints one JSON line per request (controller, at_s, successful, reason); exit 0 if every swap
was done, 1 if one was refused, 2 if there is no graph to ask.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from controller_manager_msgs.srv import ListControllers, SwitchController
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from arm_sim_node.controller_table import NODE_NAME
from rrc_control.schemes import CONTROLLERS, SCHEMES

__all__ = [
    "SERVICE",
    "SWITCH_SERVICE",
    "LIST_SERVICE",
    "parse_plan",
    "request",
    "switch_request",
    "swap",
    "main",
]

# a swap at a given instant: the plant's own service (SwitchController has no field for one)
SERVICE = "/arm_sim_node/switch_controller"
# a swap at the next control instant: ros2_control's
SWITCH_SERVICE = "/controller_manager/switch_controller"
LIST_SERVICE = "/controller_manager/list_controllers"


def parse_plan(items: list[str]) -> list[tuple[float, str]]:
    """'7.5:ect' -> (7.5, 'ect'); raises ValueError naming a malformed item."""
    plan = []
    for item in items:
        at, sep, to = item.partition(":")
        try:
            plan.append((float(at), to))
        except ValueError:
            raise ValueError(f"swap {item!r}: expected TIME_S:CONTROLLER, e.g. 7.5:ect") from None
        if not sep or not to:
            raise ValueError(f"swap {item!r}: expected TIME_S:CONTROLLER, e.g. 7.5:ect")
    return plan


def request(to: str, at_s: float | None) -> SetParameters.Request:
    req = SetParameters.Request()
    req.parameters = [
        Parameter(
            name="controller",
            value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=to),
        )
    ]
    if at_s is not None:
        req.parameters.append(
            Parameter(
                name="at_s",
                value=ParameterValue(
                    type=ParameterType.PARAMETER_DOUBLE, double_value=float(at_s)
                ),
            )
        )
    return req


def switch_request(to: str, active: list[str]) -> SwitchController.Request:
    """The STRICT SwitchController request that makes `to` (a scheme, or a user's node) the
    active controller, the controllers in `active` (node names) active now: its nodes that are
    not active are activated, the active ones it does not run on deactivated. If `to` is active
    already, its nodes are named to activate, which STRICT refuses as Jazzy does ("... is
    already active")."""
    nodes = SCHEMES[to].nodes if to in SCHEMES else (to,)
    activate = [n for n in nodes if n not in active]
    deactivate = [n for n in active if n not in nodes]
    return SwitchController.Request(
        activate_controllers=activate or list(nodes),
        deactivate_controllers=deactivate,
        strictness=SwitchController.Request.STRICT,
    )


def _client(node, kind, name: str, wait_service_s: float):
    client = node.create_client(kind, name)
    if not client.wait_for_service(timeout_sec=wait_service_s):
        raise RuntimeError(
            f"no {name} service after {wait_service_s:g} s: is a graph with standby "
            "controllers running (rrcsim bringup --standby ... or --user-controller ...) in this "
            "ROS_DOMAIN_ID?"
        )
    return client


def _wait(node, futures, what: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not all(f.done() for f in futures):
        if time.monotonic() > deadline:
            raise RuntimeError(f"no answer from {what} within {timeout_s:g} s")
        rclpy.spin_once(node, timeout_sec=0.1)


def swap(
    plan: list[tuple[float | None, str]], wait_service_s: float = 30.0, timeout_s: float = 600.0
) -> list[dict]:
    """Send every request at once (at the next instant, at None: SwitchController; at a given
    one: the plant's service); return their answers in plan order. Needs rclpy initialised."""
    node = rclpy.create_node("rrcsim_swap")
    try:
        plant = cm = None
        if any(at is not None for at, _ in plan):
            plant = _client(node, SetParameters, SERVICE, wait_service_s)
        if any(at is None for at, _ in plan):
            lister = _client(node, ListControllers, LIST_SERVICE, wait_service_s)
            cm = _client(node, SwitchController, SWITCH_SERVICE, wait_service_s)
            listing = lister.call_async(ListControllers.Request())
            _wait(node, [listing], LIST_SERVICE, timeout_s)
            active = [c.name for c in listing.result().controller if c.state == "active"]
        futures = [
            plant.call_async(request(to, at))
            if at is not None
            else cm.call_async(switch_request(to, active))
            for at, to in plan
        ]
        services = [n for c, n in ((plant, SERVICE), (cm, SWITCH_SERVICE)) if c is not None]
        _wait(node, futures, " and ".join(services), timeout_s)
        out = []
        for (at, to), f in zip(plan, futures):
            answer = f.result()
            if at is None:
                ok, reason = answer.ok, answer.message
            else:
                ok, reason = answer.results[0].successful, answer.results[0].reason
            out.append({"controller": to, "at_s": at, "successful": bool(ok), "reason": reason})
        return out
    finally:
        node.destroy_node()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="rrcsim swap",
        description=__doc__.split("\n\n")[0],
        epilog="\n\n".join(__doc__.split("\n\n")[2:4]),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--to",
        help="the controller to activate: pd, ect, ctcmf, ctdmf, or your lifecycle node's name "
        "(registered with bring-up's --user-controller NODE:INTERFACE)",
    )
    parser.add_argument(
        "--at",
        type=float,
        help="sim time (s) of the swap: the first control instant at or after it; "
        "refused if that instant has passed when the request arrives; default the next control "
        "instant",
    )
    parser.add_argument(
        "--plan", nargs="+", metavar="T:CONTROLLER", help="several swaps, e.g. 7.5:ect 12:pd"
    )
    parser.add_argument(
        "--wait", type=float, default=30.0, help="how long to wait for the graph's service, s"
    )
    args = parser.parse_args(argv)
    try:
        if bool(args.to) == bool(args.plan):
            raise ValueError("give either --to CONTROLLER [--at T] or --plan T:CONTROLLER ...")
        plan = [(args.at, args.to)] if args.to else parse_plan(args.plan)
        unknown = [to for _, to in plan if to not in CONTROLLERS and not NODE_NAME.fullmatch(to)]
        if unknown:
            raise ValueError(
                f"unknown controller {unknown[0]!r}; choose one of {', '.join(CONTROLLERS)} or "
                f"your lifecycle node's name (bring-up's --user-controller NODE:INTERFACE)"
            )
    except ValueError as exc:
        print(f"rrcsim swap: error: {exc}", file=sys.stderr)
        return 2
    rclpy.init()
    try:
        answers = swap(plan, args.wait)
    except RuntimeError as exc:
        print(f"rrcsim swap: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    finally:
        rclpy.try_shutdown()
    for a in answers:
        print(json.dumps(a), flush=True)
    return 0 if all(a["successful"] for a in answers) else 1


if __name__ == "__main__":
    sys.exit(main())
