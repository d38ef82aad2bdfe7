"""The graph checks the desired joint angles as the headless runner does (issue 10): a path point
beyond a joint's position limit (or not finite), sent through the graph to a real controller and
plant in lockstep, disables the arm with exactly the fault `closed_loop.simulate` gives."""

import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from rrc_description.drive_params import load_drives
from rrc_ros.messages import joint_state, to_ns
from rrc_sim.closed_loop import ArmSetup, simulate
from trajectory_node.iso_path import PathSpec
from trajectory_node.joint_path import plan

pytestmark = pytest.mark.hang_guard(
    300, "a lockstep plant and controller fed a bad path point by this test, and the plant's fault"
)

BAD_T = 0.1  # s: the 5th control instant
DURATION = 0.4


def _bad_path(kind: str):
    drives = load_drives()
    path = plan(PathSpec(repetitions=1), drives)
    q_max = drives.vector("q_max")

    def desired(t):
        q = np.array(path.desired(t), dtype=float)
        if t >= BAD_T - 1e-9:
            q[1] = q_max[1] + 0.05 if kind == "limit" else float("nan")
        return q

    return path, desired


@pytest.mark.parametrize("kind", ["limit", "nan"])
def test_out_of_limit_target_through_the_graph_gives_the_headless_fault(kind):
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from conftest import rclpy_in_test, ros_env, stop_nodes

    path, desired = _bad_path(kind)
    ref = simulate("ect", ArmSetup(load_drives()), desired, DURATION)
    assert ref.fault is not None and ref.fault.time_s == pytest.approx(BAD_T)
    env = ros_env()
    args = lambda m, *p: (
        [sys.executable, "-m", m, "--ros-args"] + [x for q in p for x in ("-p", q)]
    )  # noqa: E731
    procs = [
        subprocess.Popen(
            args("ct_controller_node.ct_controller_node", "autostart:=true"),
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    done = rclpy_in_test(env)
    states = {}
    try:
        node = Node("bad_path_tester")  # plays trajectory_node with a path that leaves the limits
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        pub_q = node.create_publisher(JointState, "/desired_joint_states", qos)
        pub_info = node.create_publisher(String, "/run_info", latched)
        period = 25_000_000
        sent = {"next": 0}

        def on_clock(msg):
            stamp = to_ns(msg.clock)
            if sent["next"] > 0 and stamp == (sent["next"] - 1) * period:
                pub_q.publish(
                    joint_state(stamp / 1e9, position=desired(stamp / 1e9))
                )  # re-sent while the plant waits
            while sent["next"] * period <= stamp:
                t = sent["next"] * period / 1e9
                pub_q.publish(joint_state(t, position=desired(t)))
                sent["next"] += 1

        def on_state(msg):
            stamp = to_ns(msg.header.stamp)
            if stamp % period == 0:
                states[stamp] = np.array(msg.position)

        node.create_subscription(
            Clock, "/clock", on_clock, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        )
        node.create_subscription(JointState, "/joint_states", on_state, qos)
        pub_info.publish(
            String(data=yaml.safe_dump({"q_start": [float(v) for v in path.q[0]], "hc_s": 0.025}))
        )
        plant = subprocess.Popen(
            args("arm_sim_node.arm_sim_node", f"duration_s:={DURATION}"),
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        procs.append(plant)
        deadline = time.monotonic() + 120
        while plant.poll() is None and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.01)
        log = plant.stdout.read()
    finally:
        done()
        stop_nodes(procs)
    assert plant.returncode == 1, log
    errors = [ln.split("]: ", 1)[-1] for ln in log.splitlines() if "[ERROR]" in ln]
    assert errors and errors[-1] == ref.fault.message, (
        log
    )  # the same text: joint, limit, value, bound, time
    assert (
        "desired joint angle" if kind == "limit" else "non-finite desired joint angle"
    ) in errors[-1]
    # the same arm up to the fault: the graph's states at the control instants equal the headless
    # run's
    for t, q in zip(ref.log["t"], ref.log["q"]):
        np.testing.assert_array_equal(states[int(round(t * 1e9))], q)
