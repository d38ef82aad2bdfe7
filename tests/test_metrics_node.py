"""metrics_node never waits for poses that cannot come: the plant's end (its last diagnostic and
/tool_pose count) or the hang guard stops it with an error line naming the first instant
missing. The peer is a plain rclpy client with default QoS, as a user would write it."""

import subprocess
import sys
import time

import yaml

from conftest import rclpy_in_test, ros_env, stop_nodes

RUN_INFO = {"hc_s": 0.025, "segments": {"circle": [10, 20]}, "circle_points": 4, "repetitions": 1}
NEED = 10 + 4  # the instants scored: up to the circle's start, then its points once


def _metrics_with_a_user_peer(params, send):
    """Start metrics_node (-p params), publish with plain rclpy what `send(pub_pose,
    pub_desired, pub_diag)` sends once it listens; its exit code and log (hang guard 60 s)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String

    env = ros_env()
    args = [sys.executable, "-m", "metrics_node.metrics_node", "--ros-args"]
    for p in params:
        args += ["-p", p]
    proc = subprocess.Popen(
        args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    done = rclpy_in_test(env)
    try:
        node = rclpy.create_node("user_peer")
        info = node.create_publisher(
            String,
            "/run_info",
            QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL),
        )
        pubs = [
            node.create_publisher(PoseStamped, "/tool_pose", 10),
            node.create_publisher(PoseStamped, "/desired_pose", 10),
            node.create_publisher(DiagnosticArray, "/diagnostics", 10),
        ]
        # hang guard: the metrics node's four subscriptions, /run_info's too (matched late, the
        # latched description reached it after its short hang guard had fired: seen under load)
        deadline = time.monotonic() + 60
        while (
            any(p.get_subscription_count() < 1 for p in [info, *pubs])
            and time.monotonic() < deadline
        ):
            rclpy.spin_once(node, timeout_sec=0.05)
        assert all(p.get_subscription_count() for p in [info, *pubs]), (
            "metrics_node never subscribed"
        )
        info.publish(String(data=yaml.safe_dump(RUN_INFO)))
        send(*pubs)
        deadline = time.monotonic() + 60  # hang guard: the metrics node's exit
        while proc.poll() is None and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        return proc.poll(), proc.stdout.read() if proc.poll() is not None else ""
    finally:
        done()
        stop_nodes([proc])


def _pose(t_s):
    from geometry_msgs.msg import PoseStamped

    msg = PoseStamped()
    msg.header.frame_id = "base_link"
    ns = int(round(t_s * 1e9))
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    msg.pose.orientation.w = 1.0
    return msg


def test_a_plant_that_ended_early_gets_a_named_refusal_at_once():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    def send(tool, desired, diag):
        for k in range(3):
            desired.publish(_pose(0.025 * k))
            tool.publish(_pose(0.025 * k))
        status = DiagnosticStatus(level=DiagnosticStatus.ERROR, name="arm_sim_node")
        status.message = "t=0.0750 s: joint_2: disabled for the test"
        status.values = [KeyValue(key="sent_tool_pose", value="3")]
        diag.publish(DiagnosticArray(status=[status]))

    # the hang guard is far beyond the test's own: the refusal comes from the plant's end alone
    code, log = _metrics_with_a_user_peer(["hang_guard_s:=600.0"], send)
    assert code == 1, log
    assert (
        "cannot score the run: the plant ended (t=0.0750 s: joint_2: disabled for the test) "
        f"having sent 3 /tool_pose, all of them taken: 3 of {NEED} pose pairs in; the first "
        "missing is t=0.075 s (/desired_pose and /tool_pose)"
    ) in log, log


def test_the_hang_guard_names_what_never_came():
    def send(tool, desired, diag):
        for k in range(2):
            desired.publish(_pose(0.025 * k))
        tool.publish(_pose(0.0))

    # the guard counts from the node's start too: 5 s leave the peer's discovery a margin
    code, log = _metrics_with_a_user_peer(["hang_guard_s:=5.0"], send)
    assert code == 1, log
    assert (
        f"cannot score the run: waited 5 s for a pose (hang guard): 1 of {NEED} pose pairs in; "
        "the first missing is t=0.025 s (/tool_pose)"
    ) in log, log
