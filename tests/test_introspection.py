"""Standard introspection on every node (issue 13): parameters listed, described, got and set
through the standard rcl_interfaces services, the controllers' lifecycle through the standard
lifecycle_msgs services, from rclpy (rrc_bringup.ros_introspect, which `rrcsim param` and
`rrcsim lifecycle` wrap, and a raw client of the service), and from the command line."""

import subprocess
import sys

import pytest

from conftest import rclpy_in_test, ros_env, stop_nodes

pytestmark = pytest.mark.hang_guard(
    300, "standalone nodes to serve their parameter and lifecycle services"
)

WAIT_S = 120.0  # hang guard of each service wait (discovery and start-up on a loaded host)


def _tables():
    from arm_sim_node.arm_sim_node import PARAMETERS as plant
    from ct_controller_node.ct_controller_node import PARAMETERS as controller
    from metrics_node.metrics_node import PARAMETERS as metrics
    from rrc_bringup.ros_recorder import PARAMETERS as recorder
    from torque_loop_node.torque_loop_node import PARAMETERS as loop
    from trajectory_node.trajectory_node import PARAMETERS as trajectory

    return {
        "arm_sim_node": plant,
        "ct_controller_node": controller,
        "metrics_node": metrics,
        "recorder": recorder,
        "torque_loop_node": loop,
        "trajectory_node": trajectory,
    }


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    """Every node alone, idle: the plant waits for /run_info (trajectory_node's is remapped away),
    the controller unconfigured (autostart false), the 1 kHz loop configured (standby)."""
    tmp = tmp_path_factory.mktemp("introspect")
    env = ros_env()
    given = {
        "arm_sim_node": {"startup_timeout_s": 600.0, "hang_guard_s": 600.0},
        "torque_loop_node": {"autostart": "configure"},
        "metrics_node": {"json_path": str(tmp / "metrics.json")},
        "recorder": {"out": str(tmp / "bag")},
        "ct_controller_node": {"kp": 150.0},
        "trajectory_node": {},
    }
    modules = {
        "arm_sim_node": "arm_sim_node.arm_sim_node",
        "ct_controller_node": "ct_controller_node.ct_controller_node",
        "metrics_node": "metrics_node.metrics_node",
        "recorder": "rrc_bringup.ros_recorder",
        "torque_loop_node": "torque_loop_node.torque_loop_node",
        "trajectory_node": "trajectory_node.trajectory_node",
    }
    procs = []
    for name, module in modules.items():
        args = [a for k, v in given[name].items() for a in ("-p", f"{k}:={v}")]
        if name == "trajectory_node":
            args += ["-r", "/run_info:=/run_info_held"]
        procs.append(
            subprocess.Popen(
                [sys.executable, "-m", module, "--ros-args", *args],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
            )
        )
    done = rclpy_in_test(env)
    import rclpy

    from rrc_bringup.ros_introspect import Introspector

    node = rclpy.create_node("introspection_test")
    try:
        yield Introspector(node, WAIT_S), given, env
    finally:
        node.destroy_node()
        done()
        stop_nodes(procs)


def test_every_node_lists_describes_and_gets_its_parameters(graph):
    intro, given, _ = graph
    for name, table in _tables().items():
        names = intro.list(name)
        assert {p.name for p in table} <= set(names), name
        assert "use_sim_time" in names, name
        described = intro.describe(name, [p.name for p in table])
        values = intro.get(name, [p.name for p in table])
        for p in table:
            d, want = described[p.name], p.descriptor()
            assert d.description == want.description and d.read_only == want.read_only, (
                name,
                p.name,
            )
            assert d.additional_constraints == want.additional_constraints, (name, p.name)
            expected = given[name].get(p.name, p.default)
            got = values[p.name]
            assert (list(got) if isinstance(expected, list) else got) == expected, (name, p.name)
    assert (
        intro.describe("arm_sim_node", ["tf_rate_hz"])["tf_rate_hz"]
        .floating_point_range[0]
        .from_value
        == 0.0
    )


def test_set_through_the_service_is_checked_by_the_node(graph):
    intro, _, _ = graph
    ok, reason = intro.set("arm_sim_node", "watchdog_timeout_s", 1.0)
    assert not ok and "read-only" in reason, reason  # read once at start
    ok, reason = intro.set("ct_controller_node", "kp", float("inf"))
    assert not ok and reason.startswith(
        "ct_controller_node: parameter kp = inf refused: must be finite"
    ), reason
    assert intro.set("ct_controller_node", "kp", 120.0) == (True, "")
    assert intro.get("ct_controller_node", ["kp"]) == {"kp": 120.0}


def test_lifecycle_of_the_controllers_through_the_standard_services(graph):
    intro, _, _ = graph
    from lifecycle_msgs.srv import GetState

    assert set(intro.graph_nodes(lifecycle_only=True)) == {
        "/ct_controller_node",
        "/torque_loop_node",
    }
    assert intro.state("torque_loop_node") == "inactive"  # autostart configure: a standby
    # a raw client of the standard service, as any ROS 2 tool would call it
    raw = intro._call("ct_controller_node", "get_state", GetState, GetState.Request())
    assert raw.current_state.label == "unconfigured"
    assert "configure" in intro.transitions("ct_controller_node")
    for transition, state in (
        ("configure", "inactive"),
        ("activate", "active"),
        ("deactivate", "inactive"),
    ):
        assert intro.change("ct_controller_node", transition), transition
        assert intro.state("ct_controller_node") == state
    from rrc_bringup.ros_introspect import IntrospectionError

    with pytest.raises(
        IntrospectionError, match="no transition 'configure' from its state 'inactive'"
    ):
        intro.change("ct_controller_node", "configure")


def test_the_command_line_wraps_them(graph):
    _, _, env = graph

    def rrcsim(*args, wait_s=WAIT_S):
        return subprocess.run(
            [sys.executable, "-m", "rrc_bringup.cli", *args, "--timeout", str(wait_s)],
            env=env,
            capture_output=True,
            text=True,
            timeout=wait_s + 60,
        )

    run = rrcsim("param", "get", "arm_sim_node", "tf_rate_hz")
    assert run.returncode == 0 and run.stdout.strip() == "50.0", run.stderr
    run = rrcsim("param", "set", "trajectory_node", "hc_s", "0.01")
    assert (
        run.returncode == 1 and run.stdout.startswith("refused:") and "read-only" in run.stdout
    ), run.stdout + run.stderr
    run = rrcsim("param", "list", "metrics_node")
    assert run.returncode == 0 and "json_path (string, read-only) = " in run.stdout, (
        run.stdout + run.stderr
    )
    run = rrcsim("lifecycle", "get", "torque_loop_node")
    assert run.returncode == 0 and run.stdout.strip() == "inactive", run.stderr
    run = rrcsim(
        "param", "get", "no_such_node", "x", wait_s=2.0
    )  # never comes: any wait ends the same
    assert run.returncode == 1 and "no service /no_such_node/get_parameters" in run.stderr
