"""Service calls that outlast a lost reply. With Fast DDS a server that has not yet matched the
client's reply reader drops its reply, although `wait_for_service` returned (ros2/rclpy#1181;
seen here once: a list_parameters of arm_sim_node unanswered for 120 s). A second request is
answered, so an idempotent request is sent again every RESEND_S until answered."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

__all__ = ["RESEND_S", "call_resending"]

# s between sends of an idempotent request: a reply takes ~1 ms here, and a node busy in a
# lockstep tick still answers well within it (its spin runs every tick)
RESEND_S = 2.0


def call_resending(
    client,
    request,
    spin_until: Callable,
    timeout_s: float,
    resend_s: float = RESEND_S,
):
    """`client`'s answer to `request`, or None if none came within timeout_s (a hang guard).
    The request is sent again every resend_s (only for an idempotent request; math.inf: once).
    spin_until(future, seconds) spins the client's node until the future is done or the time is
    up."""
    deadline = time.monotonic() + timeout_s
    while True:
        future = client.call_async(request)
        left = deadline - time.monotonic()
        spin_until(future, max(min(left, resend_s), 0.0))
        if future.done():
            return future.result()
        client.remove_pending_request(future)
        if math.isinf(resend_s) or time.monotonic() >= deadline:
            return None
