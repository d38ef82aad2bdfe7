"""Lifecycle hygiene of the two lifecycle nodes (the motion controller and the 1 kHz loop):
cleanup releases what configure made, so configure -> cleanup -> configure leaves exactly one
publisher, and the 1 kHz state is subscribed only while active."""

import pytest

from conftest import rclpy_in_test, ros_env

pytestmark = pytest.mark.hang_guard(120, "in-process lifecycle transitions of two nodes")


# (module, class, the topic it commands on, the plant's state it takes while active)
LIFECYCLE_NODES = [
    (
        "ct_controller_node.ct_controller_node",
        "CtControllerNode",
        "/torque_command",
        "/control_joint_states",
    ),
    ("torque_loop_node.torque_loop_node", "TorqueLoopNode", "/torque_command", "/joint_states"),
]


def _count(node, topic: str, kind: str) -> int:
    return sum(1 for e in getattr(node, kind) if e.topic_name == topic)


@pytest.mark.parametrize("module, cls, command, state", LIFECYCLE_NODES)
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


# the standard lifecycle's primary states and transitions (lifecycle_msgs), what a node must
# follow whatever order its transitions are asked in
UNCONFIGURED, INACTIVE, ACTIVE, FINALIZED = 1, 2, 3, 4
NEXT = {
    "configure": {UNCONFIGURED: INACTIVE},
    "cleanup": {INACTIVE: UNCONFIGURED},
    "activate": {INACTIVE: ACTIVE},
    "deactivate": {ACTIVE: INACTIVE},
    "shutdown": {UNCONFIGURED: FINALIZED, INACTIVE: FINALIZED, ACTIVE: FINALIZED},
}


@pytest.mark.parametrize("module, cls, command, state", LIFECYCLE_NODES)
def test_transitions_in_any_order_follow_the_lifecycle_and_hold_what_the_state_needs(
    module, cls, command, state
):
    """Any sequence of transitions (issue 22 item 8): each one the standard lifecycle allows
    succeeds, any other is refused by rcl with the state untouched, and after
    every step the node holds exactly what its state needs: the command publisher while
    configured, the plant's state subscription only while active, nothing once finalized."""
    import importlib

    from hypothesis import given, settings
    from hypothesis import strategies as st
    from rclpy.lifecycle import TransitionCallbackReturn

    done = rclpy_in_test(ros_env())
    try:
        make = getattr(importlib.import_module(module), cls)

        @settings(max_examples=25)
        @given(steps=st.lists(st.sampled_from(sorted(NEXT)), max_size=8))
        def check(steps):
            node = make()
            try:
                now = UNCONFIGURED
                for step in steps:
                    allowed = NEXT[step].get(now)
                    if allowed is None:
                        # rcl's refusal (rclpy's, for a shutdown from finalized)
                        refused = "Transition is not registered|transtion not possible"
                        with pytest.raises(Exception, match=refused):
                            getattr(node, f"trigger_{step}")()
                    else:
                        answer = getattr(node, f"trigger_{step}")()
                        assert answer == TransitionCallbackReturn.SUCCESS, (steps, step)
                        now = allowed
                    assert node._state_machine.current_state[0] == now, (steps, step)
                    configured = now in (INACTIVE, ACTIVE)
                    held = (
                        _count(node, command, "publishers"),
                        _count(node, state, "subscriptions"),
                    )
                    assert held == (int(configured), int(now == ACTIVE)), (steps, step, held)
            finally:
                node.destroy_node()

        check()
    finally:
        done()
