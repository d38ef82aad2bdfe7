"""A service request that is lost is sent again (rrc_ros.ros_services, used by `rrcsim
param`/`lifecycle` and the plant's controller manager): Fast DDS drops a reply when the server
has not yet matched the client's reply reader (ros2/rclpy#1181). Here the first request is lost
for certain: it goes out before the server exists."""

import math

import pytest

from conftest import rclpy_in_test, ros_env

pytestmark = pytest.mark.hang_guard(120, "a service on this test's own node to answer")


def _lost_first_request(resend_s, timeout_s):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    done = rclpy_in_test(ros_env())
    try:
        node = rclpy.create_node("caller")
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        client = node.create_client(Trigger, "/probe_trigger")
        sends = []

        def answer(request, response):
            response.success = True
            return response

        def spin_until(future, seconds):
            sends.append(future)
            if len(sends) == 1:  # the first request is already out, to no one: now the server
                server = rclpy.create_node("server")
                server.create_service(Trigger, "/probe_trigger", answer)
                executor.add_node(server)
            executor.spin_until_future_complete(future, timeout_sec=seconds)

        from rrc_ros.ros_services import call_resending

        reply = call_resending(client, Trigger.Request(), spin_until, timeout_s, resend_s)
        return reply, len(sends)
    finally:
        done()


def test_a_lost_request_is_sent_again_until_answered():
    answer, sends = _lost_first_request(0.5, 60.0)
    assert answer is not None and answer.success and sends >= 2


def test_a_request_sent_once_is_not_sent_again():
    answer, sends = _lost_first_request(math.inf, 3.0)  # volatile: the late server never sees it
    assert answer is None and sends == 1
