"""Bad parameters are refused with their name (issue 10): every node declares its parameters from
one table (descriptor with unit and range), refuses unknown names and bad values at start in one
stderr line naming node and parameter (exit 2), validates `set` while running in its
on-set-parameters callback, and bring-up prints the refusing node's own line."""

import math
import os
import subprocess
import sys

import pytest

from conftest import ros_env

pytestmark = pytest.mark.hang_guard(
    300, "node processes started with bad parameters to refuse them and exit, or a bring-up to end"
)


_ENV: dict = {}


def _start(module, *args, timeout=60):
    """One node alone, refused at start or at configure: these runs share one DDS domain (a
    domain is never reused within a pytest session, conftest.ros_env, and there are 100)."""
    if "env" not in _ENV:
        _ENV["env"] = ros_env()
    env = _ENV["env"]
    return subprocess.run(
        [sys.executable, "-m", module, "--ros-args", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.parametrize(
    "module, args, line",
    [
        (
            "arm_sim_node.arm_sim_node",
            ["-p", "no_such_param:=1.0"],
            r"arm_sim_node: unknown parameter no_such_param; it takes case, dac_bits, ",
        ),
        (
            "arm_sim_node.arm_sim_node",
            ["-p", "watchdog_timeot_s:=1.0"],
            r"unknown parameter watchdog_timeot_s \(did you mean watchdog_timeout_s\?\)",
        ),
        (
            "arm_sim_node.arm_sim_node",
            ["-p", "watchdog_timeout_s:=-3.0"],
            r"arm_sim_node: parameter watchdog_timeout_s = -3\.0 refused: must be > 0; allowed "
            r"\(0, inf\) s",
        ),
        (
            "arm_sim_node.arm_sim_node",
            ["-p", "watchdog_timeout_s:=3"],
            r"watchdog_timeout_s = 3 refused: must be a floating-point number \(write 3\.0\)",
        ),
        (
            "arm_sim_node.arm_sim_node",
            ["-p", "hc_s:=0.0015"],
            r"hc_s = 0\.0015 refused: must be a whole number of plant ticks",
        ),
        (
            "arm_sim_node.arm_sim_node",
            ["-p", "limits_file:=/nonexistent/drives.yaml"],
            r"limits_file = '/nonexistent/drives.yaml' refused: .*cannot read",
        ),
        (
            "ct_controller_node.ct_controller_node",
            ["-p", "kp:=3"],
            r"ct_controller_node: parameter kp = 3 refused: must be a floating-point",
        ),
        (
            "ct_controller_node.ct_controller_node",
            ["-p", "kpp:=1.0"],
            r"ct_controller_node: unknown parameter kpp \(did you mean kp\?\)",
        ),
        (
            "torque_loop_node.torque_loop_node",
            ["-p", "payload_estimate_scale:=-1.0"],
            r"torque_loop_node: parameter payload_estimate_scale = -1\.0 refused: must be >= 0",
        ),
        (
            "trajectory_node.trajectory_node",
            ["-p", "repetitions:=0"],
            r"trajectory_node: parameter repetitions = 0 refused: must be >= 1",
        ),
        (
            "metrics_node.metrics_node",
            ["-p", "json_pth:=x.json"],
            r"metrics_node: unknown parameter json_pth \(did you mean json_path\?\)",
        ),
        (
            "rrc_bringup.ros_recorder",
            ["-p", "out:=/tmp/rrcsim-no-bag", "-p", "quiet_s:=.inf"],
            r"recorder: parameter quiet_s = inf refused: must be finite",
        ),
    ],
)
def test_a_node_refuses_bad_parameters_at_start_in_one_line(module, args, line):
    import re

    run = _start(module, *args)
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and re.search(line, lines[0]), (
        run.stderr
    )


@pytest.mark.parametrize(
    "args, line",
    [
        (["-p", "kp:=.nan"], "configure refused: ect: kp must be positive and finite, got nan"),
        (
            ["-p", "scheme:=ctcmf", "-p", "kd:=0.0"],
            "configure refused: ct: kd must be positive and finite, got 0.0",
        ),
        (
            ["-p", "scheme:=xyz"],
            "configure refused: ct_controller_node: parameter scheme = 'xyz' refused: not one of "
            "the choices",
        ),
    ],
)
def test_a_controller_refuses_bad_gains_at_configure(args, line):
    """A lifecycle controller checks its values when it configures (CONVENTIONS: "configured: gains
    validated"), with the law's own message first: autostart true exits 1 with that line (a
    standby stays up unconfigured and a swap to it is refused with it, tests/test_swap.py)."""
    run = _start("ct_controller_node.ct_controller_node", "-p", "autostart:=true", *args)
    assert run.returncode == 1 and f"[ct_controller_node]: {line}" in run.stderr, run.stderr


def test_a_parameter_file_is_checked_as_the_command_line_is(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("arm_sim_node:\n  ros__parameters:\n    watchdog_timeout_s: -3.0\n")
    run = _start("arm_sim_node.arm_sim_node", "--params-file", str(path))
    assert (
        run.returncode == 2
        and "arm_sim_node: parameter watchdog_timeout_s = -3.0 refused: must be > 0" in run.stderr
    )
    path.write_text("arm_sim_node:\n  ros__parameters:\n    watchdog_timeout_s: [unclosed\n")
    run = _start("arm_sim_node.arm_sim_node", "--params-file", str(path))
    assert (
        run.returncode == 2
        and "Couldn't parse params file" in run.stderr
        and "Traceback" not in run.stderr
    )


HUNG_TEARDOWN = """
import sys, time, rclpy
from rrc_ros import ros_main
ros_main.REFUSED_EXIT_GUARD_S = 0.5
rclpy.try_shutdown = lambda *a, **k: time.sleep(600)  # the middleware's teardown never ends
from arm_sim_node.arm_sim_node import main
sys.exit(main(["arm_sim_node", "--ros-args", "-p", "no_such_param:=1.0"]))
"""


def test_a_refused_node_exits_2_with_its_line_even_if_the_teardown_hangs():
    """Seen twice in the suite: a refused arm_sim_node that never exited (ros_main's hang
    guards); here rclpy's shutdown is made to hang, and the node still exits 2 at once, its line
    first, then the stacks of where it hung."""
    run = subprocess.run(
        [sys.executable, "-c", HUNG_TEARDOWN],
        env=_ENV.setdefault("env", ros_env()),
        capture_output=True,
        text=True,
        timeout=60,
    )
    lines = run.stderr.splitlines()
    assert run.returncode == 2, run.stderr
    assert lines[0].startswith("error: arm_sim_node: unknown parameter no_such_param;")
    assert lines[1].startswith("(hang guard: rclpy shutdown had not ended 0.5 s after the refusal")
    assert "in <lambda>" in run.stderr  # the hung call's stack


def test_the_plant_refuses_an_unknown_name_before_it_builds_anything(monkeypatch):
    """Both refused nodes seen to hang were a plant refusing an unknown name: the only refusal
    made after the node had built its plant, publishers, subscriptions and an EventsExecutor with
    itself added (never spun), by run_node's check. The plant now refuses as soon as its table is
    declared, with the same line, and leaves with nothing but its parameters, as every other
    refused node does (issue 22)."""
    import rclpy
    from rclpy.context import Context

    from arm_sim_node import arm_sim_node as plant_module
    from rrc_description.validation import ParameterError

    def never(what):
        def build(*args, **kwargs):
            raise AssertionError(f"the refused plant built its {what}")

        return build

    monkeypatch.setattr(plant_module, "FlexibleArmPlant", never("plant"))
    monkeypatch.setattr(plant_module, "make_executor", never("executor"))
    ctx = Context()
    rclpy.init(
        args=["x"], context=ctx, domain_id=int(_ENV.setdefault("env", ros_env())["ROS_DOMAIN_ID"])
    )
    try:
        with pytest.raises(ParameterError) as refused:
            plant_module.ArmSimNode(
                context=ctx,
                cli_args=[
                    "--ros-args",
                    "-p",
                    "no_such_param:=1.0",
                    "-p",
                    "qos_overrides./clock.publisher.depth:=5",
                ],
                start_parameter_services=False,
            )
    finally:
        ctx.try_shutdown()
    assert str(refused.value).startswith(
        "arm_sim_node: unknown parameter no_such_param; it takes case, dac_bits, "
    )  # the qos_overrides name is left to the check once the node is built


def _bringup(*args):
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "rrc_bringup.cli",
            "bringup",
            "--controller",
            "ect",
            "--repetitions",
            "1",
            *args,
        ],
        env=ros_env(),
        capture_output=True,
        text=True,
        timeout=180,
    )


@pytest.mark.parametrize(
    "node, params, said",
    [
        (
            "arm_sim_node",
            "no_such_param: 1.0",
            "node arm_sim_node exited (code 2): arm_sim_node: unknown parameter no_such_param;",
        ),
        (
            "arm_sim_node",
            "watchdog_timeout_s: -3.0",
            "node arm_sim_node exited (code 2): arm_sim_node: parameter watchdog_timeout_s = -3.0 "
            "refused",
        ),
        (
            "ct_controller_node",
            "kp: .nan",
            "node ct_controller_node exited (code 1): configure refused: ect: kp must be positive "
            "and finite, got nan",
        ),
        ("arm_sim_nod", "payload_scale: 1.0", "no node arm_sim_nod in the graph"),
    ],
)
def test_bringup_prints_the_refusing_nodes_own_line(tmp_path, node, params, said):
    path = tmp_path / "p.yaml"
    path.write_text(f"{node}:\n  ros__parameters:\n    {params}\n")
    run = _bringup("--params", str(path), "--logs", str(tmp_path / "logs"))
    assert run.returncode == 2 and said in run.stderr and "Traceback" not in run.stderr, run.stderr
    assert "see /tmp" not in run.stderr  # the node's own line, not only where its log is


@pytest.fixture(scope="module")
def ros():
    import rclpy

    env = ros_env()
    old = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    os.environ.update({k: env[k] for k in old})
    rclpy.init(args=["test"])
    yield
    rclpy.try_shutdown()
    for k, v in old.items():
        os.environ.pop(k, None) if v is None else os.environ.__setitem__(k, v)


def test_set_while_running_is_validated_by_the_same_table(ros):
    from rclpy.parameter import Parameter

    from ct_controller_node.ct_controller_node import CtControllerNode
    from metrics_node.metrics_node import MetricsNode

    node = CtControllerNode()
    try:

        def setp(name, value):
            return node.set_parameters([Parameter(name, value=value)])[0]

        for bad in (
            math.nan,
            -5.0,
        ):  # rclpy checks the descriptor's range (from the table) before the callback
            r = setp("kp", bad)
            assert not r.successful and r.reason.startswith(
                "Parameter kp out of range Min: 0.0, Max: inf"
            ), r.reason
        r = setp("kp", math.inf)  # inside rclpy's closed range: the callback refuses it
        assert not r.successful and r.reason.startswith(
            "ct_controller_node: parameter kp = inf refused: must be finite"
        ), r.reason
        assert setp("kp", 150.0).successful and node.get_parameter("kp").value == 150.0
        r = setp("kd", 0.0)
        assert not r.successful and "kd = 0.0 refused: ect: kd must be positive" in r.reason
        assert setp("scheme", "pd").successful and setp("kd", 0.0).successful  # PD has no kd
        r = setp(
            "scheme", "ect"
        )  # a change that makes another value wrong is refused, naming both
        assert not r.successful and r.reason == (
            "ct_controller_node: parameter scheme = 'ect' refused: with it, kd = 0.0 is refused: "
            "ect: kd must be positive and finite, got 0.0"
        )
        assert node.get_parameter("scheme").value == "pd"
        from rclpy.exceptions import ParameterNotDeclaredException

        with pytest.raises(
            ParameterNotDeclaredException
        ):  # (through the service: a failed result)
            setp("no_such_param", 1.0)
        d = node.describe_parameter("kp")
        assert d.floating_point_range[0].from_value == 0.0 and math.isinf(
            d.floating_point_range[0].to_value
        )
        assert "proportional gain" in d.description and "1/s" in d.description and not d.read_only
    finally:
        node.destroy_node()
    metrics = MetricsNode()
    try:
        r = metrics.set_parameters([Parameter("json_path", value="/tmp/x.json")])[0]
        assert not r.successful and "read-only" in r.reason  # read once at start
    finally:
        metrics.destroy_node()


def test_every_node_declares_from_its_table():
    """Every parameter carries a description, and every float one its range, in the descriptor."""
    from arm_sim_node.arm_sim_node import PARAMETERS as plant
    from ct_controller_node.ct_controller_node import PARAMETERS as controller
    from metrics_node.metrics_node import PARAMETERS as metrics
    from rrc_bringup.ros_recorder import PARAMETERS as recorder
    from torque_loop_node.torque_loop_node import PARAMETERS as loop
    from trajectory_node.trajectory_node import PARAMETERS as trajectory

    for table in (plant, controller, metrics, recorder, loop, trajectory):
        for p in table:
            d = p.descriptor()
            assert d.description and d.additional_constraints, p.name
            if isinstance(p.default, float):
                assert d.floating_point_range, p.name
            assert (
                p.refusal(p.default, {q.name: q.default for q in table}) is None or p.name == "out"
            ), p.name
    watchdog = next(p for p in plant if p.name == "watchdog_timeout_s").descriptor()
    assert (
        watchdog.read_only
        and watchdog.floating_point_range[0].from_value == 0.0
        and "(s)" in watchdog.description
    )
