"""`rrcsim param` and `rrcsim lifecycle`: the standard introspection of a running graph, as
`ros2 param` and `ros2 lifecycle` do it (no ros2cli on this machine), through every node's
standard services: rcl_interfaces/srv/ListParameters, DescribeParameters, GetParameters and
SetParameters (/<node>/list_parameters ...), and for the lifecycle controllers
lifecycle_msgs/srv/GetState, ChangeState and GetAvailableTransitions (/<node>/get_state ...).

    rrcsim param list [NODE]             names, types, values, descriptions (every node without
    NODE)
    rrcsim param get NODE NAME           one value
    rrcsim param describe NODE NAME      its descriptor: description, range, read-only, constraints
    rrcsim param set NODE NAME VALUE     VALUE as YAML (as ros2 param set); the node's refusal is
    printed, exit 1
    rrcsim lifecycle nodes               the lifecycle nodes of the graph
    rrcsim lifecycle get NODE            its state
    rrcsim lifecycle list NODE           the transitions it offers now
    rrcsim lifecycle set NODE TRANSITION configure, activate, deactivate, cleanup, shutdown

--timeout S (default 10) bounds each wait for a service (a hang guard; discovery on a loaded host
takes seconds). Exit 0 on success, 1 when the node refuses or the service does not answer.
"""

from __future__ import annotations

import argparse
import math
import sys

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python

from rrc_ros.ros_services import RESEND_S, call_resending

from .param_values import param_value

__all__ = ["IntrospectionError", "Introspector", "main"]

TYPE_NAMES = {
    v: k[len("PARAMETER_") :].lower()
    for k, v in vars(ParameterType).items()
    if k.startswith("PARAMETER_")
}


class IntrospectionError(RuntimeError):
    """A node that does not answer, or has no such service or parameter; the message names it."""


def _fqn(name: str) -> str:
    return name if name.startswith("/") else "/" + name


class Introspector:
    """A client node of the standard parameter and lifecycle services of other nodes."""

    def __init__(self, node, timeout_s: float = 10.0):
        self.node, self.timeout_s = node, timeout_s
        self._clients: dict = {}

    def _call(self, target: str, service: str, srv_type, request, idempotent: bool = True):
        """The service's answer; an idempotent request is sent again until answered
        (rrc_ros.ros_services: a lost reply), within timeout_s; change_state is sent once."""
        name = f"{_fqn(target)}/{service}"
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=self.timeout_s):
            raise IntrospectionError(
                f"{target}: no service {name} within {self.timeout_s:g} s (is the node running, "
                f"in this "
                f"ROS_DOMAIN_ID?)"
            )
        answer = call_resending(
            client,
            request,
            lambda future, s: rclpy.spin_until_future_complete(self.node, future, timeout_sec=s),
            self.timeout_s,
            RESEND_S if idempotent else math.inf,
        )
        if answer is None:
            raise IntrospectionError(
                f"{target}: {name} did not answer within {self.timeout_s:g} s"
            )
        return answer

    # parameters (rcl_interfaces)
    def list(self, target: str) -> list[str]:
        return sorted(
            self._call(
                target, "list_parameters", ListParameters, ListParameters.Request()
            ).result.names
        )

    def get(self, target: str, names: list[str]) -> dict:
        values = self._call(
            target, "get_parameters", GetParameters, GetParameters.Request(names=names)
        ).values
        out = {}
        for name, value in zip(names, values):
            if value.type == ParameterType.PARAMETER_NOT_SET:
                raise IntrospectionError(f"{target}: no parameter {name}")
            out[name] = parameter_value_to_python(value)
        return out

    def describe(self, target: str, names: list[str]) -> dict:
        descriptors = self._call(
            target,
            "describe_parameters",
            DescribeParameters,
            DescribeParameters.Request(names=names),
        ).descriptors
        return dict(zip(names, descriptors))

    def set(self, target: str, name: str, value) -> tuple[bool, str]:
        """(successful, reason): the node's own answer."""
        msg = Parameter(name, value=value).to_parameter_msg()
        result = self._call(
            target, "set_parameters", SetParameters, SetParameters.Request(parameters=[msg])
        ).results[0]
        return bool(result.successful), result.reason

    # lifecycle (lifecycle_msgs)
    def state(self, target: str) -> str:
        return self._call(target, "get_state", GetState, GetState.Request()).current_state.label

    def transitions(self, target: str) -> list[str]:
        answer = self._call(
            target,
            "get_available_transitions",
            GetAvailableTransitions,
            GetAvailableTransitions.Request(),
        )
        return [t.transition.label for t in answer.available_transitions]

    def change(self, target: str, transition: str) -> bool:
        """Trigger the transition of that label (configure, activate, ..., shutdown) among those
        the node offers in its present state; False if the node's callback refused it."""
        answer = self._call(
            target,
            "get_available_transitions",
            GetAvailableTransitions,
            GetAvailableTransitions.Request(),
        )
        offered = {t.transition.label: t.transition.id for t in answer.available_transitions}
        if transition not in offered:
            raise IntrospectionError(
                f"{target}: no transition {transition!r} from its state {self.state(target)!r}; "
                f"it offers {', '.join(offered) or 'none'}"
            )
        request = ChangeState.Request(
            transition=Transition(id=offered[transition], label=transition)
        )
        answer = self._call(target, "change_state", ChangeState, request, idempotent=False)
        return bool(answer.success)

    def graph_nodes(self, lifecycle_only: bool = False) -> list[str]:
        """Nodes of the graph (this client excluded); with lifecycle_only, those serving
        get_state."""
        names = sorted(
            ns.rstrip("/") + "/" + n
            for n, ns in self.node.get_node_names_and_namespaces()
            if n != self.node.get_name()
        )
        if not lifecycle_only:
            return names
        services = {
            name
            for name, types in self.node.get_service_names_and_types()
            if "lifecycle_msgs/srv/GetState" in types
        }
        return [n for n in names if f"{n}/get_state" in services]


def _show(value) -> str:
    return (
        repr(value)
        if isinstance(value, str)
        else str(
            list(value) if isinstance(value, (list, tuple)) or hasattr(value, "tolist") else value
        )
    )


def _describe_line(d) -> str:
    parts = [TYPE_NAMES.get(d.type, str(d.type))]
    if d.read_only:
        parts.append("read-only")
    for r in list(d.floating_point_range) + list(d.integer_range):
        parts.append(f"[{r.from_value:g}, {r.to_value:g}]")
    return ", ".join(parts)


def run(args, intro: Introspector) -> int:
    if args.command == "param":
        if args.action == "list":
            for target in [args.node] if args.node else intro.graph_nodes():
                names = intro.list(target)
                values, described = intro.get(target, names), intro.describe(target, names)
                print(f"{_fqn(target)}:")
                for name in names:
                    d = described[name]
                    print(
                        f"  {name} ({_describe_line(d)}) = {_show(values[name])}"
                        + (f"  # {d.description}" if d.description else "")
                    )
            return 0
        if args.name is None:
            raise IntrospectionError(f"rrcsim param {args.action} needs NODE and NAME")
        if args.action == "get":
            print(_show(intro.get(args.node, [args.name])[args.name]))
            return 0
        if args.action == "describe":
            d = intro.describe(args.node, [args.name])[args.name]
            if d.type == ParameterType.PARAMETER_NOT_SET:
                raise IntrospectionError(f"{args.node}: no parameter {args.name}")
            print(
                f"{args.name}: {_describe_line(d)}\n  {d.description}"
                + (f"\n  allowed: {d.additional_constraints}" if d.additional_constraints else "")
            )
            return 0
        if args.value is None:
            raise IntrospectionError("rrcsim param set needs NODE NAME VALUE")
        ok, reason = intro.set(args.node, args.name, param_value(args.value))
        print("set" if ok else f"refused: {reason}")
        return 0 if ok else 1
    # lifecycle
    if args.action == "nodes":
        for name in intro.graph_nodes(lifecycle_only=True):
            print(name)
        return 0
    if args.node is None:
        raise IntrospectionError(f"rrcsim lifecycle {args.action} needs NODE")
    if args.action == "get":
        print(intro.state(args.node))
        return 0
    if args.action == "list":
        for label in intro.transitions(args.node):
            print(label)
        return 0
    if args.transition is None:
        raise IntrospectionError("rrcsim lifecycle set needs NODE TRANSITION")
    ok = intro.change(args.node, args.transition)
    print(f"{args.transition}: {'done' if ok else 'refused'}, now {intro.state(args.node)}")
    return 0 if ok else 1


def build_parser(command: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=f"rrcsim {command}",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__.split("\n\n")[1],
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="longest wait for a service (hang guard), s",
    )
    if command == "param":
        parser.add_argument("action", choices=("list", "get", "describe", "set"))
        parser.add_argument("node", nargs="?")
        parser.add_argument("name", nargs="?")
        parser.add_argument("value", nargs="?")
    else:
        parser.add_argument("action", choices=("nodes", "get", "list", "set"))
        parser.add_argument("node", nargs="?")
        parser.add_argument("transition", nargs="?")
    return parser


def main(command: str, argv=None) -> int:
    args = build_parser(command).parse_args(argv)
    args.command = command
    if command == "param" and args.action != "list" and args.node is None:
        print(f"rrcsim param: error: {args.action} needs NODE", file=sys.stderr)
        return 2
    rclpy.init()
    node = rclpy.create_node(f"rrcsim_{command}_client")
    try:
        return run(args, Introspector(node, args.timeout))
    except IntrospectionError as exc:
        print(f"rrcsim {command}: error: {exc}", file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
