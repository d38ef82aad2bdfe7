"""The swap service's requests (issue 22 item 8): any list of parameters, of any names, types and
values, is read or refused by name (arm_sim_node.swap_request), in-process and through the real
service of a running plant, whose swap service keeps answering and whose arm is untouched."""

import math
import threading
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

from arm_sim_node.swap_request import (
    LATEST_AT_S,
    NEXT_INSTANT,
    SwapRequestError,
    read_swap_request,
)
from conftest import rclpy_in_test, ros_env, start_node, stop_nodes
from rrc_control.schemes import SCHEMES

pytestmark = pytest.mark.hang_guard(
    300, "a plant process's swap service to answer every request sent to it"
)

NAMES = ["controller", "at_s", "controler", "at", "", "AT_S"]
numbers = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -1.0, 2.5, 1e9, 1e10, -0.0, 5e-324]
)


@st.composite
def values(draw) -> ParameterValue:
    kind = draw(st.integers(0, 9))
    v = ParameterValue(type=kind)
    v.string_value = draw(st.sampled_from([*SCHEMES, "lqr", "", "ECT", "pd "]))
    v.double_value = draw(numbers)
    v.integer_value = draw(st.integers(-(2**63), 2**63 - 1) | st.integers(-3, 30))
    v.bool_value = draw(st.booleans())
    return v


requests = st.lists(
    st.builds(lambda n, v: Parameter(name=n, value=v), st.sampled_from(NAMES), values()),
    max_size=4,
)


def _expected(params):
    """What the rules of swap_request say of these parameters: None (refused) or the pair."""
    names = [p.name for p in params]
    if set(names) - {"controller", "at_s"} or len(set(names)) < len(names):
        return None
    by = {p.name: p.value for p in params}
    c = by.get("controller")
    if c is None or c.type != ParameterType.PARAMETER_STRING or c.string_value not in SCHEMES:
        return None
    at = by.get("at_s")
    if at is None or at.type == ParameterType.PARAMETER_NOT_SET:
        return c.string_value, NEXT_INSTANT
    if at.type == ParameterType.PARAMETER_DOUBLE:
        t = at.double_value
    elif at.type == ParameterType.PARAMETER_INTEGER:
        t = float(at.integer_value)
    else:
        return None
    return (c.string_value, t) if math.isfinite(t) and 0 <= t <= LATEST_AT_S else None


@settings(max_examples=400)
@given(params=requests)
def test_a_request_is_read_as_its_rules_say_or_refused_naming_what_is_wrong(params):
    expected = _expected(params)
    try:
        got = read_swap_request(params)
    except SwapRequestError as exc:
        assert expected is None, (params, exc)
        reason = str(exc)
        assert any(
            word in reason
            for word in (
                "unknown parameter",
                "given twice",
                "no controller",
                "controller must",
                "unknown controller",
                "at_s must",
            )
        ), reason
        seen, first = set(), None
        for p in params:  # the first parameter misspelt or repeated is the one named
            if p.name not in ("controller", "at_s") or p.name in seen:
                first = p.name
                break
            seen.add(p.name)
        if first is not None:
            assert repr(first) in reason, reason
        return
    assert got == expected, (params, got)


def _call(client, request, timeout_s=30.0):
    import rclpy

    future = client.call_async(request)
    end = time.monotonic() + timeout_s
    while not future.done() and time.monotonic() < end:
        rclpy.spin_once(client.node, timeout_sec=0.05)
    assert future.done(), "hang guard: the swap service gave no answer within 30 s"
    return future.result().results[0]


def test_the_running_plants_service_refuses_bad_requests_by_name_and_keeps_answering():
    """A plant waiting for its graph (its service up): NaN, negative, integer-typed, misspelt,
    duplicated and unknown requests from a plain rclpy client are each refused with the reason
    read_swap_request gives, two clients at once included; the plant is still running after."""
    import rclpy
    from rcl_interfaces.srv import SetParameters

    env = ros_env()
    plant = start_node(
        env, "arm_sim_node.arm_sim_node", "switch_controllers:=true", "startup_timeout_s:=120.0"
    )
    done = rclpy_in_test(env)
    try:
        node = rclpy.create_node("swap_request_prober")
        client = node.create_client(SetParameters, "/arm_sim_node/switch_controller")
        client.node = node
        assert client.wait_for_service(timeout_sec=60.0), "hang guard: no swap service in 60 s"

        def param(name, **v):
            return Parameter(name=name, value=ParameterValue(**v))

        ect = param("controller", type=ParameterType.PARAMETER_STRING, string_value="ect")
        bad = [
            [ect, param("at_s", type=ParameterType.PARAMETER_DOUBLE, double_value=math.nan)],
            [ect, param("at_s", type=ParameterType.PARAMETER_DOUBLE, double_value=-3.0)],
            [ect, param("at_s", type=ParameterType.PARAMETER_BOOL, bool_value=True)],
            [ect, param("at", type=ParameterType.PARAMETER_DOUBLE, double_value=2.0)],
            [ect, ect],
            [param("controller", type=ParameterType.PARAMETER_INTEGER, integer_value=3)],
            [param("controller", type=ParameterType.PARAMETER_STRING, string_value="lqr")],
            [],
        ]
        for params in bad:
            with pytest.raises(SwapRequestError) as refused:
                read_swap_request(params)
            answer = _call(client, SetParameters.Request(parameters=params))
            assert not answer.successful and answer.reason == str(refused.value), answer
        # two clients at once, each its own answer
        other = node.create_client(SetParameters, "/arm_sim_node/switch_controller")
        other.node = node
        answers = {}
        threads = [
            threading.Thread(
                target=lambda c=c, p=p: answers.__setitem__(
                    id(c), c.call(SetParameters.Request(parameters=p), timeout_sec=30.0)
                )
            )
            for c, p in ((client, bad[0]), (other, bad[3]))
        ]
        calling = threading.Event()
        calling.set()

        def spin():
            while calling.is_set():
                rclpy.spin_once(node, timeout_sec=0.05)

        spinner = threading.Thread(target=spin)
        spinner.start()
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=40)  # hang guard: each call's own is 30 s
        calling.clear()
        spinner.join(timeout=10)
        got = sorted(a.results[0].reason for a in answers.values() if a is not None)
        assert len(got) == 2 and "at_s must be" in got[0] and "unknown parameter 'at'" in got[1]
        assert plant.poll() is None, plant.stdout.read()  # the plant lives on
    finally:
        done()
        stop_nodes([plant])
