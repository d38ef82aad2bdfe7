"""The user's lifecycle nodes as controllers of the plant's manager (issue 21): registered as
NODE:INTERFACE (arm_sim_node.controller_table), named in a swap by their node's name, listed and
switched by ros2_control's services as the built-in ones (controller_view), refused by name
when the registration is wrong. In-process, no graph (the swaps themselves run in
tests/test_examples.py)."""

import pytest

from arm_sim_node import controller_view
from arm_sim_node.controller_table import ControllerTable, UserControllerError
from arm_sim_node.controller_view import BEST_EFFORT, STRICT, SwitchRefused, plan_switch
from arm_sim_node.plant_parameters import PARAMETERS

JOINTS = [f"joint_{i}" for i in range(1, 8)]
TABLE = ControllerTable(["my_pd:pd", "my_ct:ctdmf", ""])  # '' : a ROS string array's default


@pytest.mark.parametrize(
    "items, says",
    [
        (["my_pd"], "user controller 'my_pd': expected NODE:INTERFACE, e.g. my_pd:pd"),
        (["9pd:pd"], "'9pd' is not a ROS node name"),
        (["ns/my_pd:pd"], "'ns/my_pd' is not a ROS node name"),
        (["my_pd:lqr"], "interface 'lqr' is none of pd, ect, ctcmf, ctdmf"),
        (["my_pd:"], "interface '' is none of"),
        (["ect:pd"], "'ect' is a built-in controller's name"),
        (["torque_loop_node:ctdmf"], "'torque_loop_node' is a built-in controller's name"),
        (["a:pd", "a:ect"], "user controller 'a' is registered twice"),
    ],
)
def test_a_wrong_registration_is_refused_by_name(items, says):
    with pytest.raises(UserControllerError) as refused:
        ControllerTable(items)
    assert says in str(refused.value), str(refused.value)


def test_a_user_controller_is_its_own_node_on_its_interface():
    c = TABLE.get("my_pd")
    assert (c.interface, c.nodes, c.user) == ("pd", ("my_pd",), True)
    assert TABLE.names == ("pd", "ect", "ctcmf", "ctdmf", "my_pd", "my_ct")
    assert TABLE.steps("ctdmf", "my_ct") == (("ctdmf_controller", "torque_loop_node"), ("my_ct",))
    assert TABLE.steps("my_pd", "ect") == (("my_pd",), ("ect_controller",))
    with pytest.raises(ValueError, match=r"unknown controller 'lqr'; choose one of pd, ect, "):
        TABLE.get("lqr")
    assert "(my_pd, my_ct)" in str(pytest.raises(ValueError, TABLE.get, "lqr").value)
    # with none registered, the refusal says how to register one
    assert "--user-controller" in str(pytest.raises(ValueError, ControllerTable().get, "x").value)


def test_a_user_controller_claims_its_interfaces_command_at_its_rate():
    info = controller_view.user_controllers(TABLE, 0.025, 0.001)
    assert list(info) == ["my_pd", "my_ct"]
    assert info["my_pd"].type == "user/pd" and info["my_pd"].update_rate_hz == 40
    assert info["my_pd"].command_interfaces == tuple(f"{j}/velocity" for j in JOINTS)
    # on ctdmf's interface it is the loop's role: Tc on the hardware every tick
    assert info["my_ct"].update_rate_hz == 1000 and not info["my_ct"].chainable
    assert info["my_ct"].command_interfaces == tuple(f"{j}/effort" for j in JOINTS)
    assert len(info["my_ct"].state_interfaces) == 21


@pytest.mark.parametrize(
    "activate, deactivate, strictness, active, expected",
    [
        (["my_pd"], ["pd_controller"], STRICT, "pd", "my_pd"),
        (["ect_controller"], ["my_pd"], STRICT, "my_pd", "ect"),
        (["my_ct"], ["ctdmf_controller", "torque_loop_node"], STRICT, "ctdmf", "my_ct"),
        (["my_pd"], ["my_ct", "pd_controller"], BEST_EFFORT, "pd", "my_pd"),
        (["my_pd"], [], BEST_EFFORT, "my_pd", None),
    ],
)
def test_a_switch_names_a_user_controller_by_its_node(
    activate, deactivate, strictness, active, expected
):
    assert plan_switch(activate, deactivate, strictness, active, table=TABLE) == expected


@pytest.mark.parametrize(
    "activate, deactivate, active, says",
    [
        (["my_pd", "ect_controller"], ["pd_controller"], "pd", "my_pd, ect_controller at once"),
        (["my_pd"], [], "pd", "while pd_controller stays active"),
        (["your_pd"], ["pd_controller"], "pd", "name 'your_pd' because no controller"),
        (["ect_controller"], ["my_pd"], "pd", "'my_pd' can not be deactivated since it is not"),
    ],
)
def test_a_switch_with_user_controllers_it_cannot_do_is_refused_by_name(
    activate, deactivate, active, says
):
    with pytest.raises(SwitchRefused) as refused:
        plan_switch(activate, deactivate, STRICT, active, table=TABLE)
    assert says in str(refused.value), str(refused.value)


def test_the_plants_swap_plan_takes_a_registered_user_controller_only():
    param = {p.name: p for p in PARAMETERS}
    values = {"user_controllers": ["my_pd:pd"]}
    assert param["swap_plan"].refusal(["3.0:my_pd", "6.0:pd"], values) is None
    why = param["swap_plan"].refusal(["3.0:your_pd"], values)
    assert "item '3.0:your_pd': expected T_S:CONTROLLER (unknown controller 'your_pd'" in why
    assert "(my_pd)" in why, why
    assert "expected NODE:INTERFACE" in param["user_controllers"].refusal(["my_pd"], {})


@pytest.mark.parametrize(
    "to, active, activate, deactivate",
    [
        ("pd", ["ect_controller"], ["pd_controller"], ["ect_controller"]),
        ("ctdmf", ["pd_controller"], ["ctdmf_controller", "torque_loop_node"], ["pd_controller"]),
        ("ect", ["ctdmf_controller", "torque_loop_node"], ["ect_controller"], None),
        ("my_pd", ["ect_controller"], ["my_pd"], ["ect_controller"]),
        ("pd", ["my_pd"], ["pd_controller"], ["my_pd"]),
        ("pd", ["pd_controller"], ["pd_controller"], []),  # STRICT: "... is already active"
    ],
)
def test_rrcsim_swap_asks_switch_controller_for_the_whole_controller(
    to, active, activate, deactivate
):
    """`rrcsim swap --to C`: the STRICT SwitchController request from the controllers listed
    active (a user's node is its own controller), which plan_switch reads back as C."""
    from rrc_bringup.ros_swap import switch_request

    req = switch_request(to, active)
    assert req.activate_controllers == activate and req.strictness == STRICT
    assert req.deactivate_controllers == (active if deactivate is None else deactivate)
    now = TABLE.of_node(active[0])
    if now != to:
        assert (
            plan_switch(
                req.activate_controllers, req.deactivate_controllers, STRICT, now, table=TABLE
            )
            == to
        )
    else:
        with pytest.raises(SwitchRefused, match="is already active"):
            plan_switch(
                req.activate_controllers, req.deactivate_controllers, STRICT, now, table=TABLE
            )
