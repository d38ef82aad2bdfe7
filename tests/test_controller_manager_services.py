"""ros2_control's controller manager services on the plant (issue 21 item 4): list_controllers,
switch_controller, list_controller_types and list_hardware_interfaces of controller_manager_msgs
(Jazzy), called by a plain rclpy client as a user (or `ros2 control`) calls them, against a
running graph (in real time: see the session fixture); and the translation of a
SwitchController request into one scheme swap (arm_sim_node.controller_view), which refuses by
name whatever it cannot do."""

import json
import re
import subprocess
import sys
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arm_sim_node import controller_view
from arm_sim_node.controller_view import (
    BEST_EFFORT,
    NOTHING_TO_SWITCH,
    STRICT,
    SwitchRefused,
    plan_switch,
)
from conftest import rclpy_in_test, ros_env, stop_bringup
from rrc_control.schemes import LIFECYCLE_NODES, SCHEMES

GRAPH_HANG_GUARD_S = 500
pytestmark = [
    pytest.mark.hang_guard(
        GRAPH_HANG_GUARD_S + 120,
        "an ECT graph with PD, CTCMF and CTDMF standing by, its /controller_manager services' "
        "answers and the end of the run",
    ),
    pytest.mark.realtime,
]

JOINTS = [f"joint_{i}" for i in range(1, 8)]


# ---------------------------------------------------------------- the translation, in-process
@pytest.mark.parametrize(
    "activate,deactivate,strictness,active,expected",
    [
        (["pd_controller"], ["ect_controller"], STRICT, "ect", "pd"),
        (["pd_controller"], ["ect_controller"], 0, "ect", "pd"),  # unset: BEST_EFFORT
        (["ctdmf_controller", "torque_loop_node"], ["ect_controller"], STRICT, "ect", "ctdmf"),
        (["ect_controller"], ["ctdmf_controller", "torque_loop_node"], 4, "ctdmf", "ect"),
        # best effort drops an unknown name, one not active, one already active
        (
            ["lqr", "pd_controller"],
            ["ect_controller", "ctcmf_controller"],
            BEST_EFFORT,
            "ect",
            "pd",
        ),
        (["ect_controller"], [], BEST_EFFORT, "ect", None),  # nothing left: ok, as Jazzy
        (["pd_controller", "pd_controller"], ["ect_controller"], BEST_EFFORT, "ect", "pd"),
    ],
)
def test_a_switch_names_one_scheme(activate, deactivate, strictness, active, expected):
    assert plan_switch(activate, deactivate, strictness, active) == expected


@pytest.mark.parametrize(
    "activate,deactivate,strictness,timeout,words",
    [
        ([], [], STRICT, (0, 0), "empty request"),
        ([], [], BEST_EFFORT, (0, 0), "empty request"),
        (["lqr"], ["ect_controller"], STRICT, (0, 0), "name 'lqr' because no controller"),
        (["lqr"], ["ect_controller"], BEST_EFFORT, (0, 0), "name 'lqr' because no controller"),
        (["pd_controller"], ["pd"], STRICT, (0, 0), "deactivate controller with name 'pd'"),
        (["pd_controller"], [], STRICT, (0, 0), "while ect_controller stays active"),
        (["pd_controller"], [], BEST_EFFORT, (0, 0), "while ect_controller stays active"),
        (
            ["pd_controller", "ctcmf_controller"],
            ["ect_controller"],
            STRICT,
            (0, 0),
            "pd_controller, ctcmf_controller at once",
        ),
        (
            ["pd_controller"],
            ["ctcmf_controller"],
            STRICT,
            (0, 0),
            "'ctcmf_controller' can not be deactivated since it is not active",
        ),
        (["ect_controller"], [], STRICT, (0, 0), "'ect_controller' is already active"),
        (["ect_controller"], ["ect_controller"], BEST_EFFORT, (0, 0), "in both"),
        (["ctdmf_controller"], ["ect_controller"], STRICT, (0, 0), "ctdmf_controller alone"),
        ([], ["ect_controller"], STRICT, (0, 0), "would leave the arm with no controller"),
        (["pd_controller", "pd_controller"], ["ect_controller"], STRICT, (0, 0), "named twice"),
        (["pd_controller"], ["ect_controller"], 7, (0, 0), "strictness 7 is none of"),
        (["pd_controller"], ["ect_controller"], -1, (0, 0), "strictness -1 is none of"),
        (["pd_controller"], ["ect_controller"], STRICT, (-1, 0), "timeout must be"),
        (["pd_controller"], ["ect_controller"], STRICT, (0, 10**9), "timeout must be"),
    ],
)
def test_a_switch_it_cannot_do_is_refused_by_name(
    activate, deactivate, strictness, timeout, words
):
    with pytest.raises(SwitchRefused) as refused:
        plan_switch(activate, deactivate, strictness, "ect", *timeout)
    assert words in str(refused.value), str(refused.value)


NAMES = [*LIFECYCLE_NODES, "lqr", "", "ECT_controller"]


@settings(max_examples=500)
@given(
    activate=st.lists(st.sampled_from(NAMES), max_size=4),
    deactivate=st.lists(st.sampled_from(NAMES), max_size=4),
    strictness=st.integers(-2, 6),
    active=st.sampled_from(list(SCHEMES)),
    timeout=st.tuples(st.integers(-(2**31), 2**31 - 1), st.integers(0, 2**32 - 1)),
)
def test_any_request_is_one_whole_scheme_swap_or_a_refusal(
    activate, deactivate, strictness, active, timeout
):
    """Whatever a request holds, the answer is a scheme other than the active one whose nodes
    are exactly what is active after it, nothing to do (best effort), or SwitchRefused; under
    STRICT a swap means every name was a valid step."""
    try:
        target = plan_switch(activate, deactivate, strictness, active, *timeout)
    except SwitchRefused as exc:
        assert str(exc)
        return
    assert 0 <= strictness <= 4 and timeout[0] >= 0 and timeout[1] < 10**9
    on_now = set(SCHEMES[active].nodes)
    if target is None:
        assert strictness != STRICT
        return
    assert target != active
    known_on = {n for n in activate if n in LIFECYCLE_NODES and n not in on_now}
    known_off = {n for n in deactivate if n in on_now}
    assert (on_now - known_off) | known_on == set(SCHEMES[target].nodes)
    if strictness == STRICT:
        assert set(activate) == known_on and set(deactivate) == known_off
        assert len(activate) == len(set(activate)) and len(deactivate) == len(set(deactivate))


def test_each_controllers_interfaces_are_its_schemes_command():
    info = controller_view.controllers(0.025, 0.001)
    assert tuple(info) == LIFECYCLE_NODES
    assert info["pd_controller"].command_interfaces == tuple(f"{j}/velocity" for j in JOINTS)
    for name in ("ect_controller", "ctcmf_controller", "torque_loop_node"):
        assert info[name].command_interfaces == tuple(f"{j}/effort" for j in JOINTS), name
    assert info["ctdmf_controller"].command_interfaces == tuple(
        f"torque_loop_node/{j}/effort" for j in JOINTS
    )
    assert info["torque_loop_node"].chainable and info["torque_loop_node"].update_rate_hz == 1000
    assert {c.update_rate_hz for n, c in info.items() if n != "torque_loop_node"} == {40}
    command, state = controller_view.hardware_interfaces()
    assert len(command) == 14 and len(state) == 21
    claimed = {i for c in info.values() for i in c.command_interfaces}
    assert claimed - set(command) == {f"torque_loop_node/{j}/effort" for j in JOINTS}


# ---------------------------------------------------------------- a user's client, over DDS
# (plain rclpy and controller_manager_msgs only, default QoS, as in a user's script)


def _call(node, service_type, name, request, timeout_s=240.0):
    import rclpy

    client = node.create_client(service_type, f"/controller_manager/{name}")
    try:
        assert client.wait_for_service(timeout_sec=timeout_s), f"hang guard: no {name} service"
        future = client.call_async(request)
        end = time.monotonic() + timeout_s  # hang guard: an answer takes milliseconds
        while not future.done() and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        assert future.done(), f"hang guard: {name} gave no answer within {timeout_s:g} s"
        return future.result()
    finally:
        node.destroy_client(client)


def _list(node):
    from controller_manager_msgs.srv import ListControllers

    return _call(node, ListControllers, "list_controllers", ListControllers.Request()).controller


def _switch(node, activate=(), deactivate=(), strictness=2, timeout_s=0, asap=False):
    from builtin_interfaces.msg import Duration
    from controller_manager_msgs.srv import SwitchController

    request = SwitchController.Request(
        activate_controllers=list(activate),
        deactivate_controllers=list(deactivate),
        strictness=strictness,
        activate_asap=asap,
        timeout=Duration(sec=timeout_s),
    )
    answer = _call(node, SwitchController, "switch_controller", request)
    return answer.ok, answer.message


# (request, words its refusal must hold): each is refused before anything is queued
BAD = [
    (dict(), "empty request"),
    (
        dict(
            activate=["pd_controller", "ctdmf_controller", "torque_loop_node"],
            deactivate=["ect_controller"],
        ),
        "at once",
    ),
    (
        dict(activate=["pd_controller"], deactivate=["ctdmf_controller"]),
        "'ctdmf_controller' can not be deactivated since it is not active",
    ),
    (
        dict(activate=["lqr_controller"], deactivate=["ect_controller"]),
        "'lqr_controller' because no controller with this name exists",
    ),
    (dict(activate=["pd_controller"]), "while ect_controller stays active"),
    (dict(activate=["ctdmf_controller"], deactivate=["ect_controller"]), "ctdmf_controller alone"),
    (dict(deactivate=["ect_controller"]), "would leave the arm with no controller"),
    (
        dict(activate=["pd_controller"], deactivate=["ect_controller"], strictness=7),
        "strictness 7",
    ),
    (
        dict(activate=["pd_controller"], deactivate=["ect_controller"], timeout_s=-1),
        "timeout must",
    ),
    (dict(activate=["ect_controller"]), "'ect_controller' is already active"),
    (dict(activate=["ect_controller"], deactivate=["ect_controller"]), "in both"),
]


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """An ECT graph with PD, CTCMF (kp = -5: it stays unconfigured) and CTDMF standing by, in
    real time; through the services: the listing once every node reports its state, the bad
    requests, a swap to CTCMF (refused: its gains), the swap to PD as `ros2 control
    switch_controllers --activate pd_controller --deactivate ect_controller` sends it
    (strictness unset, timeout 5 s), two requests after it, the listing after; then the run's
    JSON record. Real time, one repetition (21.6 s): a SwitchController has no time field, so
    the swap lands at the control instant after the request arrives. In lockstep that instant
    followed the host's speed (6-8 s at ~10x), and a swap ECT -> PD at 7.050 s, just after the
    ISO corner's start (q_d'' 18 rad/s^2 at 7.0 s), trips joint_3's rate limit (reproduced with
    `rrcsim bringup --controller ect --swap 7.05:pd`; the integrator of PD's velocity loop takes
    ECT's Tc of that instant). In real time the requests land in the first seconds, where the
    path settles the arm at rest (0-5 s), and the run cannot end before them."""
    import rclpy
    from controller_manager_msgs.srv import ListControllerTypes, ListHardwareInterfaces

    tmp = tmp_path_factory.mktemp("cm_services")
    bad = tmp / "bad.yaml"
    bad.write_text("ctcmf_controller:\n  ros__parameters:\n    kp: -5.0\n")
    env = ros_env()
    graph = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rrc_bringup.cli",
            "bringup",
            "--repetitions",
            "1",
            "--mode",
            "realtime",
            "--logs",
            str(tmp / "logs"),
            "--json",
            "-",
            "--controller",
            "ect",
            "--standby",
            "pd,ctcmf,ctdmf",
            "--params",
            str(bad),
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    done = rclpy_in_test(env)
    out = {}
    try:
        node = rclpy.create_node("cm_user")
        ready = {
            "ect_controller": "active",
            "pd_controller": "inactive",
            "ctdmf_controller": "inactive",
            "torque_loop_node": "inactive",
        }
        end = time.monotonic() + 240.0  # hang guard: every node up and configured
        while True:
            listed = _list(node)
            states = {c.name: c.state for c in listed}
            if all(states.get(k) == v for k, v in ready.items()) and "ctcmf_controller" in states:
                break
            assert time.monotonic() < end, f"hang guard: the standby nodes' states: {states}"
            rclpy.spin_once(node, timeout_sec=0.2)  # the next poll, not a wait for luck
        out["before"] = listed
        out["types"] = _call(
            node, ListControllerTypes, "list_controller_types", ListControllerTypes.Request()
        )
        out["hardware_before"] = _call(
            node,
            ListHardwareInterfaces,
            "list_hardware_interfaces",
            ListHardwareInterfaces.Request(),
        )
        out["bad"] = [_switch(node, **request) for request, _ in BAD]
        out["alive_after_bad"] = graph.poll() is None
        out["ctcmf"] = _switch(node, ["ctcmf_controller"], ["ect_controller"])
        out["pd"] = _switch(node, ["pd_controller"], ["ect_controller"], strictness=0, timeout_s=5)
        out["again_best_effort"] = _switch(node, ["pd_controller"], ["ect_controller"], 1)
        out["again_strict"] = _switch(node, ["pd_controller"], ["ect_controller"], 2)
        out["after"] = _list(node)
        out["hardware_after"] = _call(
            node,
            ListHardwareInterfaces,
            "list_hardware_interfaces",
            ListHardwareInterfaces.Request(),
        )
        node.destroy_node()
        stdout, stderr = graph.communicate(timeout=GRAPH_HANG_GUARD_S)
    except subprocess.TimeoutExpired:
        pytest.fail(f"hang guard: the graph did not end within {GRAPH_HANG_GUARD_S} s")
    finally:
        done()
        stop_bringup(graph)
    assert graph.returncode == 0, stderr[-3000:]
    out["record"] = json.loads(stdout)
    return out


def test_list_controllers_shows_the_active_and_standby_controllers(session):
    listed = {c.name: c for c in session["before"]}
    assert {n: c.state for n, c in listed.items()} == {
        "pd_controller": "inactive",
        "ect_controller": "active",
        "ctcmf_controller": "unconfigured",  # kp = -5: its configure was refused
        "ctdmf_controller": "inactive",
        "torque_loop_node": "inactive",
    }
    assert list(listed) == list(LIFECYCLE_NODES)  # the schemes' order
    ect, pd = listed["ect_controller"], listed["pd_controller"]
    effort = [f"{j}/effort" for j in JOINTS]
    assert ect.claimed_interfaces == effort and ect.required_command_interfaces == effort
    assert ect.type == "ct_controller_node/ECT" and ect.update_rate == 40 and ect.is_async
    assert pd.claimed_interfaces == [] and pd.required_command_interfaces == [
        f"{j}/velocity" for j in JOINTS
    ]
    assert set(pd.required_state_interfaces) == {
        f"{j}/{i}" for j in JOINTS for i in ("position", "velocity")
    }
    ctcmf = listed["ctcmf_controller"]  # unconfigured: no interfaces reported, as ros2_control
    assert ctcmf.required_command_interfaces == [] and ctcmf.claimed_interfaces == []
    loop, ctdmf = listed["torque_loop_node"], listed["ctdmf_controller"]
    assert loop.is_chainable and not loop.is_chained and loop.update_rate == 1000
    assert loop.reference_interfaces == effort
    assert [(c.name, c.reference_interfaces) for c in ctdmf.chain_connections] == [
        ("torque_loop_node", effort)
    ]


def test_list_controller_types_and_hardware_interfaces(session):
    types = session["types"]
    assert dict(zip(types.types, types.base_classes)) == {
        "ct_controller_node/PD": "controller_interface::ControllerInterface",
        "ct_controller_node/ECT": "controller_interface::ControllerInterface",
        "ct_controller_node/CT": "controller_interface::ControllerInterface",
        "torque_loop_node/DiscreteModelFollowingLoop": (
            "controller_interface::ChainableControllerInterface"
        ),
    }
    for key, claimed in (("hardware_before", "effort"), ("hardware_after", "velocity")):
        hw = session[key]
        command = {i.name: (i.is_available, i.is_claimed) for i in hw.command_interfaces}
        for j in JOINTS:
            assert command[f"{j}/{claimed}"] == (True, True), key
            assert command[f"{j}/{'velocity' if claimed == 'effort' else 'effort'}"] == (
                True,
                False,
            ), key
            # the inactive loop's references: listed, not available, not claimed
            assert command[f"torque_loop_node/{j}/effort"] == (False, False), key
        assert len(command) == 21 and all(i.data_type == "double" for i in hw.command_interfaces)
        assert sorted(i.name for i in hw.state_interfaces) == sorted(
            f"{j}/{i}" for j in JOINTS for i in ("position", "velocity", "effort")
        )
        assert not any(i.is_claimed for i in hw.state_interfaces)


def test_bad_requests_are_refused_by_name_and_change_nothing(session):
    for (request, words), (ok, message) in zip(BAD, session["bad"]):
        assert not ok and words in message, (request, message)
    assert session["alive_after_bad"]
    ok, message = session["ctcmf"]  # the swap machinery's own refusal, through this service
    assert not ok and re.fullmatch(
        r"swap ect -> ctcmf at t=\d+\.\d{3} s refused: ctcmf_controller refused to configure: "
        r".*kp must be positive.*; ect stays active",
        message,
    ), message
    # nothing of the bad requests reached the plant: its swaps are the two asked after them
    assert [(s["from"], s["to"], s["result"]) for s in session["record"]["swaps"]] == [
        ("ect", "ctcmf", "refused"),
        ("ect", "pd", "ok"),
    ]


def test_switch_controller_swaps_at_a_control_instant_and_the_run_completes(session):
    ok, message = session["pd"]
    at = re.fullmatch(r"swap ect -> pd at t=(\d+\.\d{3}) s done", message)
    assert ok and at, message
    record = session["record"]
    assert record["faults"] == [] and record["metrics"] is not None
    swap = record["swaps"][-1]
    assert swap["result"] == "ok" and swap["reason"] == message
    assert swap["t_s"] == pytest.approx(float(at.group(1)))
    assert abs(swap["t_s"] / 0.025 - round(swap["t_s"] / 0.025)) < 1e-6  # a control instant
    assert swap["t_s"] > record["swaps"][0]["t_s"]  # after the refused one, in order
    assert session["again_best_effort"] == (True, NOTHING_TO_SWITCH)
    ok, message = session["again_strict"]  # the deactivations are checked first, as Jazzy's
    assert not ok and "'ect_controller' can not be deactivated since it is not active" in message
    listed = {c.name: (c.state, c.claimed_interfaces) for c in session["after"]}
    assert listed["pd_controller"] == ("active", [f"{j}/velocity" for j in JOINTS])
    assert listed["ect_controller"] == ("inactive", [])
