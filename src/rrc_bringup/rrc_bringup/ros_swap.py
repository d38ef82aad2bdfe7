"""`rrcsim swap`: ask the running graph's plant to swap the controller (the service of
arm_sim_node.ros_controller_manager), and wait for the answer.

    rrcsim swap --to ect               at the next control instant
    rrcsim swap --to ect --at 7.5      at the first control instant at or after t = 7.5 s (sim
    time)
    rrcsim swap --plan 7.5:ect 12:pd   several, all sent at once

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
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from rrc_control.schemes import CONTROLLERS

__all__ = ["SERVICE", "parse_plan", "request", "swap", "main"]

SERVICE = "/arm_sim_node/switch_controller"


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


def swap(
    plan: list[tuple[float | None, str]], wait_service_s: float = 30.0, timeout_s: float = 600.0
) -> list[dict]:
    """Send every request at once; return their answers in plan order. Needs rclpy initialised."""
    node = rclpy.create_node("rrcsim_swap")
    try:
        client = node.create_client(SetParameters, SERVICE)
        if not client.wait_for_service(timeout_sec=wait_service_s):
            raise RuntimeError(
                f"no {SERVICE} service after {wait_service_s:g} s: is a graph with standby "
                f"controllers "
                "running (rrcsim bringup --standby ...) in this ROS_DOMAIN_ID?"
            )
        futures = [client.call_async(request(to, at)) for at, to in plan]
        deadline = time.monotonic() + timeout_s
        while not all(f.done() for f in futures):
            if time.monotonic() > deadline:
                raise RuntimeError(f"no answer from {SERVICE} within {timeout_s:g} s")
            rclpy.spin_once(node, timeout_sec=0.1)
        out = []
        for (at, to), f in zip(plan, futures):
            res = f.result().results[0]
            out.append(
                {
                    "controller": to,
                    "at_s": at,
                    "successful": bool(res.successful),
                    "reason": res.reason,
                }
            )
        return out
    finally:
        node.destroy_node()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="rrcsim swap",
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n")[2],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--to", help="the controller to activate: pd, ect, ctcmf, ctdmf")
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
        unknown = [to for _, to in plan if to not in CONTROLLERS]
        if unknown:
            raise ValueError(
                f"unknown controller {unknown[0]!r}; choose one of {', '.join(CONTROLLERS)}"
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
