"""A case is one value (rrc_control.case.Case): it goes to the nodes' ROS parameters and comes
back equal, through rcl's own parsing of the command lines bring-up writes, and every node's
parameter table takes its part."""

from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rrc_control.case import CASES, NODE_FIELDS, Case, case, for_scheme
from rrc_control.schemes import SCHEMES

ALL = [(name, s) for name in CASES for s in SCHEMES]


@pytest.mark.parametrize("name, scheme", ALL)
def test_every_named_case_round_trips_through_its_parameters(name, scheme):
    c = case(name, scheme)
    assert Case.from_parameters(c.to_parameters()) == c
    assert c.name == name and c.scheme == scheme


factors = st.lists(st.floats(0.5, 1.5), min_size=7, max_size=7).map(tuple)
cases = st.builds(
    lambda base, kc, mkc, pay, est, fr, hc, bits: replace(
        case(base, "ect"),
        kc_scale=kc,
        model_kc_scale=mkc,
        payload_scale=pay,
        payload_estimate_scale=est,
        friction_scale=fr,
        hc_s=hc,
        dac_bits=bits,
    ),
    st.sampled_from(list(CASES)),
    factors,
    factors,
    st.floats(0, 2),
    st.floats(0, 2),
    st.floats(0, 3),
    st.sampled_from([0.005, 0.01, 0.025, 0.05]),
    st.integers(0, 16),
)


@settings(max_examples=60, derandomize=True, database=None)
@given(c=cases, scheme=st.sampled_from(list(SCHEMES)))
def test_any_case_a_user_writes_round_trips(c, scheme):
    c = for_scheme(c, scheme)
    assert Case.from_parameters(c.to_parameters()) == c


def test_bad_case_values_are_refused_by_name():
    base = case("baseline", "ect")
    with pytest.raises(ValueError, match="kc_scale must be 7 positive finite factors"):
        replace(base, kc_scale=(1.0,) * 6)
    with pytest.raises(ValueError, match="payload_scale must be a finite number >= 0"):
        replace(base, payload_scale=float("nan"))
    with pytest.raises(ValueError, match="unknown controller 'ectt'"):
        replace(base, scheme="ectt")
    with pytest.raises(ValueError, match="kd must be positive"):
        replace(base, kd=0.0)
    with pytest.raises(ValueError, match="unknown case 'hardwar'"):
        case("hardwar", "ect")


def test_a_thesis_case_under_another_scheme_is_that_schemes_own_case():
    assert for_scheme(case("hardware_payload", "ect"), "ctdmf") == case(
        "hardware_payload", "ctdmf"
    )
    user = replace(case("baseline", "ect"), name="mine", kc_scale=(1.2,) * 7)
    pd = for_scheme(user, "pd")
    assert pd.kc_scale == (1.2,) * 7 and (pd.kp, pd.kd) == (
        SCHEMES["pd"].gains.kp,
        SCHEMES["pd"].gains.kd,
    )


@pytest.mark.parametrize("controller", list(SCHEMES))
def test_bringup_command_lines_parse_back_to_the_case(controller):
    """Each node's `-p` arguments, as bring-up writes them, parsed by rcl (rclpy.init with
    --ros-args), read back to the Case the graph was started for; every value is taken by that
    node's own parameter table (a hardware case with a beam and a mis-estimated one)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    from arm_sim_node.arm_sim_node import PARAMETERS as PLANT
    from ct_controller_node.ct_controller_node import PARAMETERS as CONTROLLER
    from rrc_bringup.bringup import graph_nodes, ros_args
    from rrc_ros.ros_parameters import NodeParameters
    from torque_loop_node.torque_loop_node import PARAMETERS as LOOP
    from trajectory_node.trajectory_node import PARAMETERS as TRAJECTORY

    tables = {
        "arm_sim_node": PLANT,
        "ct_controller_node": CONTROLLER,
        "torque_loop_node": LOOP,
        "trajectory_node": TRAJECTORY,
    }
    for c in (
        case("hardware_payload", controller),
        replace(
            case("payload_under", controller),
            name="mine",
            kc_scale=(0.9,) * 7,
            model_kc_scale=(1.1,) * 7,
            payload_scale=0.5,
        ),
    ):
        nodes, _ = graph_nodes(controller, c, 1, "/tmp/unused.json")
        seen = {}
        for module, params in nodes:
            name = module.split(".")[0]
            if name not in tables:
                continue
            ctx = Context()
            rclpy.init(args=["x", *ros_args(params)], context=ctx, domain_id=0)
            try:
                node = Node(name, context=ctx, start_parameter_services=False)
                values = NodeParameters(
                    node, tables[name]
                ).values  # refuses what the table refuses
                node.destroy_node()
            finally:
                rclpy.try_shutdown(context=ctx)
            seen[name] = {
                k: (tuple(v) if not isinstance(v, (str, bool, int, float)) else v)
                for k, v in values.items()
                if k in NODE_FIELDS[name]
            }
        if not SCHEMES[controller].discrete_loop:
            assert "torque_loop_node" not in seen
        assert Case.from_parameters(seen) == c
