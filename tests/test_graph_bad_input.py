"""Bad commands on the wire are refused at the plant's boundary, counted on /diagnostics, and
never reach the plant's state (issue 4)."""

import subprocess
import sys
import time

import numpy as np
import pytest

from ct_controller_node.control_laws import MotionController
from rrc_control.gains import CT_BASELINE
from rrc_description.drive_params import load_drives
from rrc_ros.messages import joint_state, joint_vector, to_ns
from rrc_sim.closed_loop import ArmSetup, simulate
from trajectory_node.iso_path import PathSpec
from trajectory_node.joint_path import plan

pytestmark = pytest.mark.hang_guard(
    300,
    "the plant and trajectory processes while the test publishes bad commands, and the plant's "
    "'done'",
)


def test_bad_commands_are_refused_counted_and_harmless():
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from conftest import rclpy_in_test, ros_env, stop_nodes

    env = ros_env()
    duration = 1.0
    args = lambda m, *p: (
        [sys.executable, "-m", m, "--ros-args"] + [x for q in p for x in ("-p", q)]
    )  # noqa: E731
    procs = [subprocess.Popen(args("trajectory_node.trajectory_node", "repetitions:=1"), env=env)]
    done = rclpy_in_test(env)
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    drives = load_drives()
    controller = MotionController("ect", CT_BASELINE, drives)
    seen = {"states": {}, "desired": {}, "done": None, "answered": set(), "q": {}}
    try:
        node = Node("bad_input_tester")
        pub = node.create_publisher(
            JointState,
            "/torque_command",
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
        )

        def answer(stamp):
            if (
                stamp in seen["answered"]
                or stamp not in seen["states"]
                or stamp not in seen["desired"]
            ):
                return
            state, desired = seen["states"][stamp], seen["desired"][stamp]
            q, qd, q_d = (
                joint_vector(state, "position"),
                joint_vector(state, "velocity"),
                joint_vector(desired, "position"),
            )
            if not seen["answered"]:
                controller.activate(q_d)
            good = controller.update(q_d, q, qd)
            t = stamp / 1e9
            bad = [
                joint_state(t, effort=good),
                joint_state(t, effort=good[:6]),
                joint_state(t, effort=np.where(np.arange(7) == 2, np.nan, good)),
                joint_state(t, effort=np.where(np.arange(7) == 5, np.inf, good)),
                joint_state(t + 0.001, effort=good),
            ]
            bad[0].name = [f"j{i}" for i in range(7)]
            if t > 0:
                bad.append(joint_state(t - 0.025, effort=good))
            for msg in bad:
                pub.publish(msg)
            pub.publish(joint_state(t, effort=good))
            seen["answered"].add(stamp)

        def on_state(msg):
            stamp = to_ns(msg.header.stamp)
            if stamp % 25_000_000 == 0:
                seen["states"][stamp] = msg
                seen["q"][stamp] = np.array(msg.position)
                answer(stamp)

        def on_desired(msg):
            stamp = to_ns(msg.header.stamp)
            seen["desired"][stamp] = msg
            answer(stamp)

        def on_diag(msg):
            for st in msg.status:
                if st.name == "arm_sim_node" and st.message == "done":
                    seen["done"] = {kv.key: kv.value for kv in st.values}

        node.create_subscription(JointState, "/joint_states", on_state, qos)
        node.create_subscription(JointState, "/desired_joint_states", on_desired, qos)
        node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, qos)
        time.sleep(1.0)
        plant = subprocess.Popen(
            args("arm_sim_node.arm_sim_node", f"duration_s:={duration}"),
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        procs.append(plant)
        deadline = time.monotonic() + 90
        while plant.poll() is None and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.01)
        for _ in range(50):
            rclpy.spin_once(node, timeout_sec=0.02)
        log = plant.stdout.read()
    finally:
        done()
        stop_nodes(procs)
    assert plant.returncode == 0, log
    n = len(
        [s for s in seen["answered"] if s < duration * 1e9]
    )  # the final state at t = duration is not stepped
    assert n == 40
    assert (
        seen["done"] is not None and int(seen["done"]["rejected"]) == 6 * n - 1
    )  # 5 bad per instant, plus a past one after t = 0
    for reason in (
        "joint names",
        "effort has 6 values",
        "not finite at joint_3",
        "not finite at joint_6",
        "in the future",
        "in the past",
    ):
        assert reason in log, reason
    path = plan(PathSpec(repetitions=1), drives)
    ref = simulate("ect", ArmSetup(drives), path.desired, duration)
    for t, q in zip(ref.log["t"], ref.log["q"]):
        np.testing.assert_array_equal(
            seen["q"][int(round(t * 1e9))], q
        )  # the bad commands never reached the state
