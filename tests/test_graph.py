"""The first slice of the ROS 2 node graph (issue 4): plant, controller and trajectory as
separate processes in lockstep reproduce the headless run exactly; in lockstep a controller that
never comes (startup_timeout_s) or dies (its publisher leaves the graph) disables the arm with a
message naming the command, and a slow one is only waited for (issue 10: no outcome depends on
the host's speed; wall-clock waits are hang guards that name what they waited for)."""

import subprocess
import sys
import time

import numpy as np
import pytest

# noqa: E402  every test its own DDS domain
from conftest import rclpy_in_test, start_node, stop_nodes
from conftest import ros_env as _env
from rrc_description.drive_params import load_drives
from rrc_sim.closed_loop import ArmSetup, simulate
from trajectory_node.iso_path import PathSpec
from trajectory_node.joint_path import plan

pytestmark = pytest.mark.hang_guard(
    300,
    "the node processes of a lockstep or real-time graph run to end (each plant run is bounded by "
    "its own named hang guard)",
)


def _record_run(env, plant_params, others, duration_s):
    """Start `others`, then the plant; record /joint_states positions at the 40 Hz instants."""
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    procs = [start_node(env, *o) for o in others]
    done = rclpy_in_test(env)
    rec = {}
    try:
        node = Node("graph_test_probe")

        def on_state(msg):
            ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            rec.setdefault("all_states", []).append(ns)
            if ns % 25_000_000 == 0:
                rec[ns] = np.array(msg.position)

        def on_desired(msg):
            rec.setdefault("desired", []).append(
                msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            )

        node.create_subscription(
            JointState,
            "/desired_joint_states",
            on_desired,
            QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE),
        )

        from geometry_msgs.msg import PoseStamped

        node.create_subscription(
            JointState,
            "/joint_states",
            on_state,
            QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE),
        )
        # the plant starts only once this probe listens to /tool_pose: discovery is done, nothing
        # is missed
        node.create_subscription(
            PoseStamped,
            "/tool_pose",
            lambda m: None,
            QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE),
        )
        # and once the path's publisher is known to it (a late match would lose the first points)
        deadline = time.monotonic() + 30
        while node.count_publishers("/desired_joint_states") < 1 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        time.sleep(1.0)
        plant = start_node(
            env,
            "arm_sim_node.arm_sim_node",
            f"duration_s:={duration_s}",
            "require_pose_subscriber:=true",
            # a KEEP_ALL history (as when recorded): a probe that falls behind on a loaded host
            # still gets every state (with the default depth of 10 one lost 17% of them)
            "qos_overrides./joint_states.publisher.history:=keep_all",
            *plant_params,
        )
        procs.append(plant)
        deadline = time.monotonic() + 240  # hang guard
        while plant.poll() is None and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.01)
        assert plant.poll() is not None, (
            f"hang guard: the plant did not end its {duration_s} s run within 240 s of wall time"
        )
        # the probe takes what the plant sent before it ended (every state was acknowledged by
        # its reader, not yet handed to this callback): up to the last tick's (hang guard 60 s),
        # when the run completed (a plant that stopped early never sends that tick)
        last_ns, deadline = int(round(duration_s * 1e9)), time.monotonic() + 60
        while (
            plant.returncode == 0
            and last_ns not in rec.get("all_states", ())
            and time.monotonic() < deadline
        ):
            rclpy.spin_once(node, timeout_sec=0.05)
        for _ in range(5):
            rclpy.spin_once(node, timeout_sec=0.02)
        output = plant.stdout.read() if plant.poll() is not None else ""
        return plant.returncode, output, rec
    finally:
        done()
        stop_nodes(procs)


@pytest.mark.parametrize("law", ["ect", "pd"])
def test_lockstep_graph_equals_headless_run(law):
    from trajectory_node.trajectory_node import LOOKAHEAD

    duration = 6.0  # the 5 s settle and the first second of the corner section
    env = _env()
    code, output, rec = _record_run(
        env,
        [f"scheme:={law}"],
        [
            (
                "trajectory_node.trajectory_node",
                "repetitions:=1",
                # every desired state reaches a probe that fell behind (depth 10 lost 18 of 241
                # beside another test)
                "qos_overrides./desired_joint_states.publisher.history:=keep_all",
            ),
            (
                "ct_controller_node.ct_controller_node",
                f"scheme:={law}",
                "autostart:=true",
                f"kp:={200.0 if law == 'ect' else 6.0}",
            ),
        ],
        duration,
    )
    assert code == 0, output
    drives = load_drives()
    path = plan(PathSpec(repetitions=1), drives)
    ref = simulate(law, ArmSetup(drives), path.desired, duration)
    pairs = [
        (rec[int(round(t * 1e9))], q)
        for t, q in zip(ref.log["t"], ref.log["q"])
        if int(round(t * 1e9)) in rec
    ]
    assert len(pairs) == len(ref.log["t"]) == round(duration / 0.025)  # every control instant
    # topic rates as specified (sim time): /joint_states every 1 ms tick (all of them: KEEP_ALL),
    # /desired_joint_states every hc, LOOKAHEAD instants past the plant's last (the path goes on)
    states = np.unique(rec["all_states"])
    assert np.array_equal(states, np.arange(round(duration * 1000) + 1) * 1_000_000)
    desired = np.unique(rec["desired"])
    assert np.array_equal(desired, np.arange(round(duration / 0.025) + 1 + LOOKAHEAD) * 25_000_000)
    moved = np.abs(ref.log["q"][-1] - ref.log["q"][0]).max()
    assert moved > 1e-3  # the compared stretch includes motion
    worst = max(np.abs(a - b).max() for a, b in pairs)
    assert worst <= 1e-9 * max(1.0, moved)


def test_lockstep_without_a_controller_never_enables_the_arm():
    """No controller at all: the plant waits startup_timeout_s for a publisher of the command
    topic (a controller may still be loading its model), then says which command never came."""
    env = _env()
    code, output, _ = _record_run(
        env,
        ["startup_timeout_s:=10.0", "watchdog_timeout_s:=0.1"],
        [("trajectory_node.trajectory_node", "repetitions:=1")],
        2.0,
    )
    assert code == 1, output
    assert (
        "t=0.0000 s: all: lockstep: the effort command stamped t=0.000 s will not come: no "
        "controller published "
        "/torque_command within 10 s (startup_timeout_s); arm disabled"
    ) in output, output


def test_a_best_effort_controller_is_named_as_why_no_command_came(tmp_path):
    """A user's controller that publishes /torque_command BEST_EFFORT is in the graph, yet the
    plant's RELIABLE subscription is never matched with it: the plant warns naming the policy
    when it appears, and the fault after startup_timeout_s says it, not only the silence."""
    import textwrap

    script = tmp_path / "best_effort_controller.py"
    script.write_text(
        textwrap.dedent(
            """
            import rclpy
            from rclpy.qos import QoSProfile, ReliabilityPolicy
            from sensor_msgs.msg import JointState

            rclpy.init()
            node = rclpy.create_node("user_best_effort_controller")
            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
            node.create_publisher(JointState, "/torque_command", qos)
            rclpy.spin(node)
            """
        )
    )
    env = _env()
    user = subprocess.Popen([sys.executable, str(script)], env=env)
    try:
        code, output, _ = _record_run(
            env,
            ["startup_timeout_s:=10.0"],
            [("trajectory_node.trajectory_node", "repetitions:=1")],
            2.0,
        )
    finally:
        stop_nodes([user])
    assert code == 1, output
    assert (
        "a publisher on /torque_command offers a QoS incompatible with the plant's "
        "(RELIABILITY): it is not matched"
    ) in output, output
    assert (
        "will not come: no controller published /torque_command within 10 s "
        "(startup_timeout_s); a publisher on /torque_command offered an incompatible QoS "
        "(RELIABILITY), so it was not matched: the plant takes commands RELIABLE, KEEP_LAST, "
        "VOLATILE; arm disabled"
    ) in output, output


def _run_plant_realtime(env, others, params, timeout=120):
    procs = [start_node(env, *o) for o in others]
    try:
        time.sleep(1.5)
        args = [
            sys.executable,
            "-m",
            "arm_sim_node.arm_sim_node",
            "--ros-args",
            "-p",
            "mode:=realtime",
        ]
        for p in params:
            args += ["-p", p]
        plant = subprocess.run(args, env=env, capture_output=True, text=True, timeout=timeout)
        return plant.returncode, plant.stdout + plant.stderr
    finally:
        stop_nodes(procs)


@pytest.mark.realtime
def test_realtime_run_is_paced_by_the_wall_clock_and_reports_jitter():
    import json

    code, log = _run_plant_realtime(
        _env(),
        [
            ("trajectory_node.trajectory_node", "repetitions:=1"),
            ("ct_controller_node.ct_controller_node", "scheme:=pd", "kp:=6.0", "autostart:=true"),
        ],
        # the watchdog is tested elsewhere; here a host stall must not end the run
        ["scheme:=pd", "duration_s:=10.0", "watchdog_timeout_s:=60.0"],
    )
    assert code == 0, log
    summary = json.loads(log.split("realtime summary: ", 1)[1].splitlines()[0])
    assert summary["ticks"] == 10000
    assert summary["wall_s"] >= 9.99  # never faster than the wall clock
    for key in (
        "jitter_p50_us",
        "jitter_p99_us",
        "jitter_max_us",
        "latency_p50_ms",
        "latency_p99_ms",
        "latency_max_ms",
    ):
        assert np.isfinite(summary[key]) and summary[key] >= 0, key
    assert summary["jitter_p50_us"] <= summary["jitter_p99_us"] <= summary["jitter_max_us"]
    assert 0 <= summary["held_commands"] < 400 and summary["deadline_misses"] >= 0


@pytest.mark.realtime
def test_realtime_watchdog_disables_the_arm_without_a_controller():
    t0 = time.monotonic()
    code, log = _run_plant_realtime(
        _env(),
        [("trajectory_node.trajectory_node", "repetitions:=1")],
        ["scheme:=ect", "duration_s:=20.0", "watchdog_timeout_s:=1.0", "startup_timeout_s:=6.0"],
    )
    assert code == 1
    assert (
        "t=0.0000 s: all: no controller answered the first state within 6 s; arm not enabled"
        in log
    )
    assert (
        6.0 <= time.monotonic() - t0
    )  # never enabled before its startup timeout (the run's own hang guard: 120 s)


@pytest.mark.parametrize(
    "mode", ["lockstep", pytest.param("realtime", marks=pytest.mark.realtime)]
)
def test_controller_killed_mid_run_disables_the_arm(mode):
    """SIGKILL the controller once the run is under way: lockstep sees its publisher leave the
    graph (its DDS participant's 3 s lease ends) and names the command it waited for (a slow
    controller is waited for, hang_guard_s); real time trips the watchdog. The plant's log tells
    when the run is under way, not a sleep."""
    env = _env()
    procs = [
        start_node(env, "trajectory_node.trajectory_node", "repetitions:=1"),
        start_node(
            env,
            "ct_controller_node.ct_controller_node",
            "scheme:=pd",
            "kp:=6.0",
            "autostart:=true",
        ),
    ]
    try:
        args = [
            sys.executable,
            "-m",
            "arm_sim_node.arm_sim_node",
            "--ros-args",
            "-p",
            f"mode:={mode}",
            "-p",
            "scheme:=pd",
            "-p",
            "duration_s:=600.0",
            "-p",
            "watchdog_timeout_s:=2.0",
            "-p",
            "hang_guard_s:=120.0",
        ]
        plant = subprocess.Popen(
            args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        procs.append(plant)
        # the plant reports "running" on /diagnostics each simulated second: wait for the first
        # (hang guard 120 s); by then the controller has answered 40 commands
        assert _wait_for_sim_time(env, 1.0, 120.0), (
            "hang guard: the plant's /clock did not reach 1 s within 120 s of wall time"
        )
        assert plant.poll() is None, plant.stdout.read()
        procs[1].kill()  # SIGKILL: no goodbye
        try:
            plant.wait(timeout=120)
        except subprocess.TimeoutExpired:
            pytest.fail(
                "hang guard: the plant did not disable the arm within 120 s of wall time after "
                "its controller was killed"
            )
        log = plant.stdout.read()
    finally:
        stop_nodes(procs)
    assert plant.returncode == 1, log
    if mode == "lockstep":
        assert (
            "lockstep: the velocity command stamped t=" in log
            and " will not come: no publisher left on /velocity_command "
            "(its controller is gone: it left the graph); arm disabled"
            in log
        ), log
    else:
        assert "watchdog: no valid command for 2 s; arm disabled" in log, log


def _wait_for_sim_time(env, t_s: float, hang_guard_s: float) -> bool:
    """Listen to /clock (in this test's domain) until it reaches t_s; False after hang_guard_s of
    wall time."""
    code = f"""
import time, rclpy
from rosgraph_msgs.msg import Clock
from rrc_ros.ros_qos import CLOCK_QOS
rclpy.init()
node = rclpy.create_node("sim_time_probe")
seen = []
node.create_subscription(Clock, "/clock",
                         lambda m: seen.append(m.clock.sec + m.clock.nanosec * 1e-9), CLOCK_QOS)
end = time.monotonic() + {hang_guard_s}
while not (seen and max(seen) >= {t_s}) and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
raise SystemExit(0 if seen and max(seen) >= {t_s} else 1)
"""
    try:
        return (
            subprocess.run(
                [sys.executable, "-c", code], env=env, timeout=hang_guard_s + 30
            ).returncode
            == 0
        )
    except subprocess.TimeoutExpired:
        return False


def test_lockstep_waits_for_a_slow_controller_however_slow():
    """A controller that takes 4 s of wall time for one answer (longer than any watchdog; its
    process busy, not gone: DDS keeps announcing its participant) is waited for: the run
    completes and its states are those of the commands it got (lockstep never decides by wall
    time)."""
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from rrc_ros.messages import joint_state, to_ns
    from rrc_ros.ros_qos import COMMAND_QOS

    env = _env()
    procs = [start_node(env, "trajectory_node.trajectory_node", "repetitions:=1")]
    done = rclpy_in_test(env)
    answered, slow_ns = [], 100_000_000  # the answer to t = 0.1 s comes 4 s late
    try:
        node = Node("slow_controller")
        pub = node.create_publisher(JointState, "/velocity_command", COMMAND_QOS)

        def on_state(msg):
            stamp = to_ns(msg.header.stamp)
            if stamp % 25_000_000 or stamp in answered:
                return
            if stamp == slow_ns:
                time.sleep(4.0)  # busy: no spin, no answer, for longer than any watchdog
            pub.publish(joint_state(stamp / 1e9, velocity=[0.0] * 7))
            answered.append(stamp)

        node.create_subscription(
            JointState,
            "/joint_states",
            on_state,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
        )
        plant = start_node(
            env,
            "arm_sim_node.arm_sim_node",
            "scheme:=pd",
            "duration_s:=0.2",
            "watchdog_timeout_s:=0.5",
        )
        procs.append(plant)
        deadline = time.monotonic() + 120  # hang guard
        while plant.poll() is None and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.01)
        assert plant.poll() is not None, (
            "hang guard: the plant did not end its 0.2 s run within 120 s of wall time"
        )
        log = plant.stdout.read()
    finally:
        done()
        stop_nodes(procs)
    assert plant.returncode == 0, log
    assert slow_ns in answered and set(range(0, 200_000_000, 25_000_000)) <= set(answered), (
        answered
    )  # every instant, the slow one too
    assert "arm disabled" not in log and "refused" not in log, log


def test_a_killed_active_controller_is_named_though_a_standby_keeps_its_topic_alive():
    """ECT active and CTCMF on standby both publish /torque_command, so the topic keeps a
    publisher when the active one is SIGKILLed: the plant finds the active scheme's
    node gone from the graph and disables the arm naming it, long before its 300 s hang guard."""
    import signal

    env = _env()
    procs = [
        start_node(env, "trajectory_node.trajectory_node", "repetitions:=1"),
        start_node(
            env,
            "ct_controller_node.ct_controller_node",
            "scheme:=ect",
            "autostart:=true",  # active (autostart's default, false, left the run at t = 0)
            name="ect_controller",
        ),
        start_node(
            env,
            "ct_controller_node.ct_controller_node",
            "scheme:=ctcmf",
            "autostart:=configure",
            name="ctcmf_controller",
        ),
    ]
    try:
        time.sleep(2.0)
        plant = start_node(env, "arm_sim_node.arm_sim_node", "switch_controllers:=true")
        procs.append(plant)
        # the run is under way: the plant has looked for the active nodes at its 1 Hz of sim
        # time twice (t = 1 and 2 s), so it has seen the controller in the graph (a kill before
        # that, by a wall-clock pause on a loaded host, left a node it never saw: a hang)
        assert _wait_for_sim_time(env, 2.5, 120.0), (
            "hang guard: the plant's /clock did not reach 2.5 s within 120 s of wall time"
        )
        assert plant.poll() is None, plant.stdout.read()
        procs[1].send_signal(signal.SIGKILL)
        try:
            plant.wait(timeout=120)  # hang guard: the plant's own is 300 s
        except subprocess.TimeoutExpired:
            pytest.fail("hang guard: the plant did not notice the killed controller in 120 s")
        log = plant.stdout.read()
    finally:
        stop_nodes(procs)
    assert plant.returncode == 1, log
    assert "will not come: ect_controller left the graph (its process is gone)" in log, log
