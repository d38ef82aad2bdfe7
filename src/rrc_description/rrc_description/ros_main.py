"""The one way every node's executable starts and stops (CONVENTIONS.md): rclpy.init, then
try/finally try_shutdown, Ctrl-C and external shutdown taken quietly, bad parameters (a value
refused by the node's table, a name it does not take, a parameter file rcl cannot parse)
reported in one line on stderr (exit 2) instead of a traceback."""
from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import ExternalShutdownException

from .ros_parameters import refuse_unknown


def run_node(make_node: Callable, body: Callable | None = None, argv=None) -> int:
    """Build the node with make_node(); run body(node) -> exit code, or spin until shut down."""
    try:
        rclpy.init(args=argv if argv is not None else sys.argv)
    except RuntimeError as exc:  # rclpy's RCLError: e.g. a --params-file rcl cannot parse
        print(f"error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    try:
        try:
            node = make_node()
            refuse_unknown(node)
        except (ValueError, TypeError, InvalidParameterTypeException) as exc:
            # every refusal names its node (ParameterError: node, parameter, value, allowed)
            print(f"error: {exc}", file=sys.stderr)
            return 2
        if body is not None:
            return body(node)
        rclpy.spin(node)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        rclpy.try_shutdown()


def graph_subscribers(node, topic: str, ignore: tuple[str, ...] = ("recorder",)) -> int:
    """Subscriptions to `topic` from nodes of the graph, not counting a recorder: a node that
    waits for its consumers must not take the recorder for one."""
    return sum(1 for info in node.get_subscriptions_info_by_topic(topic) if info.node_name not in ignore)
