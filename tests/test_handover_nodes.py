"""The 1 kHz loop node's hand-over after a swap, driven through its callbacks (no DDS): inactive
it answers nothing; activated, states from before its first control instant are dropped and it
answers that instant as soon as both its state and its Td are in, then every tick."""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from conftest import rclpy_in_test, ros_env
from rrc_ros.messages import joint_state, to_ns
from trajectory_node.joint_path import START_POSTURE

pytestmark = pytest.mark.hang_guard(
    120, "the torque_loop_node process to answer the states and demands this test sends"
)


def test_torque_loop_answers_its_first_instant_at_once_after_stale_states():
    env = ros_env()
    done = rclpy_in_test(env)
    try:
        from torque_loop_node.torque_loop_node import TorqueLoopNode

        node = TorqueLoopNode()
        node.trigger_configure()
        node.trigger_activate()
        sent = []
        node._publish = sent.append
        q, ts = np.array(START_POSTURE), np.full(7, 5.0)
        node.trigger_deactivate()
        state = lambda t: serialize_message(joint_state(t, q, np.zeros(7), ts))  # noqa: E731
        node.take_state(state(1.975))
        node._on_demand(joint_state(1.975, effort=np.full(7, 5.0)))
        assert sent == []  # inactive: silent
        node.trigger_activate()
        for k in range(
            1775, 2000
        ):  # delivered after activation, from before the swap instant (seen in a swap run)
            node.take_state(state(k * 1e-3))
        assert sent == []
        node.take_state(state(2.0))
        node._on_demand(joint_state(2.0, effort=np.full(7, 5.0)))
        answers = lambda: [deserialize_message(m, JointState) for m in sent]  # noqa: E731
        assert [to_ns(m.header.stamp) for m in answers()] == [2_000_000_000]  # answered at once
        node.take_state(state(2.001))
        assert len(sent) == 2 and np.all(np.isfinite(answers()[-1].effort))  # and every tick after
        node.destroy_node()
    finally:
        done()
