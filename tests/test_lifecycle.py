"""Lifecycle hygiene of the two lifecycle nodes (the motion controller and the 1 kHz loop):
cleanup releases what configure made, so configure -> cleanup -> configure leaves exactly one
publisher, and the 1 kHz state is subscribed only while active."""

import pytest

from conftest import rclpy_in_test, ros_env

pytestmark = pytest.mark.hang_guard(120, "in-process lifecycle transitions of two nodes")


def _count(node, topic: str, kind: str) -> int:
    return sum(1 for e in getattr(node, kind) if e.topic_name == topic)


@pytest.mark.parametrize(
    "module, cls, command, state",
    [
        (
            "ct_controller_node.ct_controller_node",
            "CtControllerNode",
            "/torque_command",
            "/control_joint_states",
        ),
        (
            "torque_loop_node.torque_loop_node",
            "TorqueLoopNode",
            "/torque_command",
            "/joint_states",
        ),
    ],
)
def test_configure_cleanup_configure_makes_one_publisher(module, cls, command, state):
    import importlib

    from rclpy.lifecycle import TransitionCallbackReturn

    done = rclpy_in_test(ros_env())
    try:
        node = getattr(importlib.import_module(module), cls)()
        assert _count(node, command, "publishers") == 0  # unconfigured: nothing on the wire
        ok = TransitionCallbackReturn.SUCCESS
        assert node.trigger_configure() == ok and _count(node, command, "publishers") == 1
        assert node.trigger_cleanup() == ok and _count(node, command, "publishers") == 0
        assert node.trigger_configure() == ok and _count(node, command, "publishers") == 1
        assert _count(node, state, "subscriptions") == 0  # the plant's state only while active
        assert node.trigger_activate() == ok and _count(node, state, "subscriptions") == 1
        assert node.trigger_deactivate() == ok and _count(node, state, "subscriptions") == 0
        assert node.trigger_cleanup() == ok and _count(node, command, "publishers") == 0
        node.destroy_node()
    finally:
        done()
