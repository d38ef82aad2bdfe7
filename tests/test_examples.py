"""examples/: controllers written as a user would write them (plain rclpy, nothing imported from
the project) drive the plant through the interface of docs/interface.md alone."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import headless_record, rclpy_in_test, ros_env, start_node, stop_nodes
from rrc_description.drive_params import load_drives
from trajectory_node.iso_path import PathSpec
from trajectory_node.joint_path import plan

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
# examples/gravity_pd.py's lockstep figures, one repetition of the baseline (docs/interface.md;
# lockstep is deterministic: pinned by the lockstep test, the real-time test's reference)
GRAVITY_PD_LOCKSTEP = {"L2_T_mm": 23.9, "L2_O_mrad": 27.1, "CO_mm": 55.3}

pytestmark = pytest.mark.hang_guard(
    300, "a lockstep graph driven by an example controller to end and be scored"
)


def test_a_users_velocity_pd_drives_the_plant_and_scores_as_the_built_in_pd(tmp_path):
    source = (EXAMPLES / "velocity_pd.py").read_text()
    assert "rrc_" not in source and "_node import" not in source  # nothing of the project
    env = ros_env()
    duration = plan(PathSpec(repetitions=1), load_drives()).duration_s
    metrics_json = tmp_path / "metrics.json"
    procs = [
        start_node(
            env,
            "trajectory_node.trajectory_node",
            "repetitions:=1",
            "controller:=user_velocity_pd",
            "require_pose_subscriber:=true",
        ),
        start_node(env, "metrics_node.metrics_node", f"json_path:={metrics_json}"),
        subprocess.Popen(
            [sys.executable, str(EXAMPLES / "velocity_pd.py")],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        ),
    ]
    try:
        plant = start_node(
            env,
            "arm_sim_node.arm_sim_node",
            "scheme:=pd",
            f"duration_s:={duration}",
            "require_pose_subscriber:=true",
        )
        procs.append(plant)
        try:
            plant.wait(timeout=240)  # hang guard: the plant's own run
            procs[1].wait(timeout=60)  # hang guard: the metrics node's result after it
        except subprocess.TimeoutExpired:
            pytest.fail("hang guard: the graph with the example controller did not end")
        log = plant.stdout.read()
    finally:
        stop_nodes(procs)
    assert plant.returncode == 0, log
    assert procs[1].returncode == 0, procs[1].stdout.read()
    got = json.loads(metrics_json.read_text())
    ref = headless_record("pd")["metrics"]
    for key, value in ref.items():  # the same law on the same plant: the built-in PD's numbers
        assert got[key] == pytest.approx(value, rel=1e-9), key


def _bringup_with(example: str, tmp_path, *args, check: bool = True) -> tuple[dict, str]:
    """`rrcsim bringup --controller none ARGS` with examples/EXAMPLE started beside it: (the
    JSON record, bring-up's stderr); check: bring-up must exit 0 (else its exit code is the
    record's "exit_code")."""
    env = ros_env()
    bringup = subprocess.Popen(
        [sys.executable, "-m", "rrc_bringup.cli", "bringup", "--controller", "none", *args]
        + ["--repetitions", "1", "--json", "-", "--logs", str(tmp_path / "logs")],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    user = subprocess.Popen(
        [sys.executable, str(EXAMPLES / example)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        try:
            out, err = bringup.communicate(timeout=240)  # hang guard: the run and its scoring
        except subprocess.TimeoutExpired:
            pytest.fail(f"hang guard: bring-up with {example} did not end in 240 s")
    finally:
        stop_nodes([bringup, user])
    assert bringup.returncode == 0 or not check, err
    assert "Traceback" not in err, err[-3000:]
    nodes = sorted(p.name.split(".")[0] for p in (tmp_path / "logs").glob("*_node*.log"))
    assert not any(n.startswith(("ct_controller", "torque_loop")) for n in nodes), nodes
    return dict(json.loads(out), exit_code=bringup.returncode), err


def test_bringup_with_no_controller_waits_for_the_users_and_scores_it(tmp_path):
    """`rrcsim bringup --controller none`: plant, trajectory and metrics nodes only; the user's
    controller, started beside it, drives the arm, and bring-up scores the run as the built-in
    PD's."""
    record, err = _bringup_with("velocity_pd.py", tmp_path)
    assert record["controller"] == "none" and record["interface"] == "pd", record
    assert "waiting up to 120 s for your controller on /velocity_command" in err, err
    ref = headless_record("pd")["metrics"]
    for key, value in ref.items():
        assert record["metrics"][key] == pytest.approx(value, rel=1e-9), key


def test_a_users_gravity_compensating_pd_drives_the_torque_loops_between_pd_and_ect(tmp_path):
    """examples/gravity_pd.py, its model from /robot_description (Pinocchio), sends Td to the
    analog torque loops (--interface ect). A PD with gravity compensation and the joints'
    inertias, but no model of the coupling or the acceleration: on every ISO measure it tracks
    better than the thesis's velocity PD and worse than computed torque (ECT)."""
    source = (EXAMPLES / "gravity_pd.py").read_text()
    assert "rrc_" not in source and "_node import" not in source  # nothing of the project
    record, err = _bringup_with("gravity_pd.py", tmp_path, "--interface", "ect")
    assert "waiting up to 120 s for your controller on /torque_command" in err, err
    assert record["faults"] == [], record["faults"]
    pd = headless_record("pd")["metrics"]
    ect = headless_record("ect")["metrics"]
    for key, value in record["metrics"].items():
        assert ect[key] < value < pd[key], (key, ect[key], value, pd[key])
    for key, value in GRAVITY_PD_LOCKSTEP.items():  # the figures docs/interface.md gives
        assert record["metrics"][key] == pytest.approx(value, abs=0.05), key


# a user's node that is not a lifecycle node, as a user would write one (plain rclpy)
PLAIN_NODE = """
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

rclpy.init()
node = Node("plain_controller")
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
"""


def test_a_swap_to_a_users_lifecycle_node_and_back_refusing_what_it_cannot_activate(tmp_path):
    """`rrcsim bringup --controller pd --user-controller ... --swap ...`, in lockstep:
    examples/lifecycle_velocity_pd.py (rclpy.lifecycle, the thesis's PD law) takes the arm at
    3 s and gives it back to the built-in PD at 6 s. Between them a swap to a registered node
    that is not in the graph (5 s) and one to a plain rclpy node (4 s, not a lifecycle node) are
    refused by name, and the user's node keeps the arm. The user's node answered exactly the
    instants 3.000 .. 5.975 s, the built-in PD every other, and since the laws are the same the
    run scores as the unswapped PD, headless, to 1e-9: the hand-overs cost nothing. While it
    runs, /controller_manager/list_controllers (a plain rclpy client) lists the user's nodes
    beside the built-in PD: the lifecycle one as type user/pd, the plain one in state unknown."""
    source = (EXAMPLES / "lifecycle_velocity_pd.py").read_text()
    assert "rrc_" not in source and "_node import" not in source  # nothing of the project
    env = ros_env()
    users = [
        subprocess.Popen(
            [sys.executable, *args],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for args in ([str(EXAMPLES / "lifecycle_velocity_pd.py")], ["-c", PLAIN_NODE])
    ]
    bringup = subprocess.Popen(
        [sys.executable, "-m", "rrc_bringup.cli", "bringup", "--controller", "pd"]
        + ["--user-controller", "user_lifecycle_pd:pd", "plain_controller:pd", "absent_pd:pd"]
        + ["--swap", "3:user_lifecycle_pd", "4:plain_controller", "5:absent_pd", "6:pd"]
        + ["--repetitions", "1", "--json", "-", "--logs", str(tmp_path / "logs")],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    done = rclpy_in_test(env)
    try:
        listed = _list_users_while_running(bringup)
        try:
            out, err = bringup.communicate(timeout=240)  # hang guard: the run and its scoring
        except subprocess.TimeoutExpired:
            pytest.fail("hang guard: the swapped graph did not end in 240 s")
    finally:
        done()
        stop_nodes([bringup, *users])
    assert bringup.returncode == 0, err[-3000:]
    assert listed["user_lifecycle_pd"][0] == "user/pd", listed
    assert listed["user_lifecycle_pd"][1] in ("unconfigured", "inactive", "active"), listed
    assert listed["plain_controller"][1] == "unknown" and "pd_controller" in listed, listed
    record = json.loads(out)
    swaps = [(s["t_s"], s["from"], s["to"], s["result"]) for s in record["swaps"]]
    assert swaps == [
        (3.0, "pd", "user_lifecycle_pd", "ok"),
        (4.0, "user_lifecycle_pd", "plain_controller", "refused"),
        (5.0, "user_lifecycle_pd", "absent_pd", "refused"),
        (6.0, "user_lifecycle_pd", "pd", "ok"),
    ], record["swaps"]
    plain, absent = record["swaps"][1]["reason"], record["swaps"][2]["reason"]
    assert (
        "plain_controller is not a lifecycle node: it serves no /plain_controller/get_state "
        "(lifecycle_msgs/srv/GetState)"
        in plain
        and plain.endswith("user_lifecycle_pd stays active")
    ), plain
    assert (
        "no node absent_pd in the graph within 5 s (absent_pd is your controller on pd's "
        "interface" in absent
    ), absent
    said = users[0].stdout.read()
    assert "deactivated: answered 120 states, t=3.000 to 5.975 s" in said, said
    pd_log = (tmp_path / "logs" / "pd_controller.log").read_text()
    assert "inactive after t=2.975 s" in pd_log and "active at t=6.000 s" in pd_log, pd_log
    ref = headless_record("pd")["metrics"]
    for key, value in ref.items():
        assert record["metrics"][key] == pytest.approx(value, rel=1e-9), key


def _list_users_while_running(bringup) -> dict:
    """{name: (type, state)} of /controller_manager/list_controllers, asked (with rclpy's
    defaults) until it lists both user nodes; the plant had to see them by its swap at 3 s, so
    the graph's end before that fails (hang guard: 120 s)."""
    import time

    import rclpy
    from controller_manager_msgs.srv import ListControllers

    node = rclpy.create_node("a_users_listing")
    client = node.create_client(ListControllers, "/controller_manager/list_controllers")
    end = time.monotonic() + 120
    try:
        while time.monotonic() < end and bringup.poll() is None:
            if not client.wait_for_service(timeout_sec=0.5):
                continue
            future = client.call_async(ListControllers.Request())
            while not future.done() and time.monotonic() < end and bringup.poll() is None:
                rclpy.spin_once(node, timeout_sec=0.1)
            if future.done():
                listed = {c.name: (c.type, c.state) for c in future.result().controller}
                if {"user_lifecycle_pd", "plain_controller"} <= set(listed):
                    return listed
        pytest.fail("hang guard: list_controllers never listed both user nodes while running")
    finally:
        node.destroy_node()


@pytest.mark.realtime
@pytest.mark.hang_guard(
    300, "a real-time graph (21.6 s of wall time) driven by an example controller, scored"
)
@pytest.mark.parametrize(
    "example, interface", [("velocity_pd.py", "pd"), ("gravity_pd.py", "ect")]
)
def test_the_examples_in_real_time_complete_near_their_lockstep_figures_or_trip_safely(
    example, interface, tmp_path
):
    """`--mode realtime`: the plant is paced by the wall clock and holds the last command when
    an answer comes late (the example's Python shares 2 cores with the graph). What real time
    promises on any host is asserted: the run completes, scored within 25% of its lockstep
    figures (velocity_pd: the built-in PD's, headless; gravity_pd: GRAVITY_PD_LOCKSTEP), or a
    named safety limit (or the watchdog) ends it with the arm disabled at that tick; every tick,
    held command and miss is counted. Measured here (2 cores, load ~6), both completed: L2(T)
    25.08 mm (lockstep 25.08; 2 commands held), 23.92 mm (lockstep 23.9; 25 held)."""
    record, err = _bringup_with(
        example, tmp_path, "--interface", interface, "--mode", "realtime", check=False
    )
    summary = record["realtime"]
    ticks = summary["ticks"]
    assert 0 <= summary["held_commands"] <= ticks and 0 <= summary["deadline_misses"] <= ticks
    assert summary["jitter_p50_us"] <= summary["jitter_p99_us"] <= summary["jitter_max_us"]
    assert summary["latency_p50_ms"] <= summary["latency_p99_ms"] <= summary["latency_max_ms"]
    if record["faults"]:
        assert record["exit_code"] == 1 and record["metrics"] is None, record
        (fault,) = record["faults"]
        tripped = re.fullmatch(
            r"t=(\d+\.\d+) s: (joint_[1-7]: .+ beyond .+|all: watchdog: no valid command for "
            r"2 s); arm disabled",
            fault["message"],
        )
        assert tripped, fault
        # counted: the ticks before the one that tripped (a limit is seen after the tick's
        # step, the watchdog before it)
        stepped = 0 if "watchdog" in fault["message"] else 1
        assert ticks == round(float(tripped[1]) * 1000) - stepped, (ticks, fault)
        return
    assert record["exit_code"] == 0 and ticks == 21600, record
    if example == "velocity_pd.py":
        ref = headless_record("pd")["metrics"]
    else:
        ref = GRAVITY_PD_LOCKSTEP
    for key in ("L2_T_mm", "L2_O_mrad"):
        assert record["metrics"][key] == pytest.approx(ref[key], rel=0.25), key


@pytest.mark.parametrize(
    "args, says",
    [
        (["--controller", "none", "--standby", "ect"], "no --standby, --swap"),
        (["--controller", "none", "--compose"], "with --controller none there is none to host"),
        (["--controller", "ect", "--interface", "pd"], "--interface goes with --controller none"),
        (
            ["--controller", "none", "--user-controller", "my_pd:pd"],
            "no --standby, --swap or --user-controller",
        ),
        (
            ["--controller", "pd", "--user-controller", "my_pd"],
            "user controller 'my_pd': expected NODE:INTERFACE, e.g. my_pd:pd",
        ),
        (
            ["--controller", "pd", "--user-controller", "my_pd:lqr"],
            "interface 'lqr' is none of pd, ect, ctcmf, ctdmf",
        ),
        (
            ["--controller", "pd", "--user-controller", "my_pd:pd", "--swap", "3:your_pd"],
            "unknown controller 'your_pd'; choose one of pd, ect, ctcmf, ctdmf or a user "
            "controller (my_pd)",
        ),
        (["--controller", "none", "--interface", "xyz"], "invalid choice: 'xyz'"),
    ],
)
def test_bringup_refuses_what_a_graph_without_a_controller_cannot_do(args, says):
    run = subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "bringup", *args],
        env=ros_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode != 0 and says in run.stderr, run.stderr
