"""A velocity PD controller for rrcsim's plant, written as any ROS 2 user would write one: plain
rclpy and numpy, nothing imported from the project (docs/interface.md is all it relies on).

It answers each control instant's state (/control_joint_states) with a velocity command
w_c = kp (q_d - q) on /velocity_command (the thesis's PD, Eq. 3.1; kp 6 1/s as the built-in
PD), stamped with the state it answers, once the desired angles of that instant are in
(/desired_joint_states, sent one control period ahead). A state the plant re-sends while it
waits gets the same command again.

    python examples/velocity_pd.py [--ros-args -p kp:=6.0]
"""

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState

JOINTS = [f"joint_{i}" for i in range(1, 8)]


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class VelocityPD(Node):
    def __init__(self):
        super().__init__("user_velocity_pd")
        self.kp = self.declare_parameter("kp", 6.0).value
        self.states, self.desired, self.answers = {}, {}, {}
        self.pub = self.create_publisher(JointState, "/velocity_command", 10)  # default QoS
        self.create_subscription(JointState, "/control_joint_states", self.on_state, 10)
        self.create_subscription(JointState, "/desired_joint_states", self.on_desired, 10)

    def on_state(self, msg: JointState) -> None:
        stamp = stamp_ns(msg)
        if stamp in self.answers:  # re-sent while the plant waits: the same answer again
            self.pub.publish(self.answers[stamp])
            return
        self.states[stamp] = msg
        self.answer(stamp)

    def on_desired(self, msg: JointState) -> None:
        self.desired[stamp_ns(msg)] = msg
        self.answer(stamp_ns(msg))

    def answer(self, stamp: int) -> None:
        if stamp not in self.states or stamp not in self.desired:
            return
        state, desired = self.states.pop(stamp), self.desired.pop(stamp)
        q = np.array(state.position)
        q_d = np.array(desired.position)
        cmd = JointState()
        cmd.header.stamp = state.header.stamp
        cmd.name = JOINTS
        cmd.velocity = [float(v) for v in self.kp * (q_d - q)]
        self.pub.publish(cmd)
        self.answers = {stamp: cmd}  # only the last instant is ever re-sent
        for old in [s for s in self.desired if s < stamp]:
            del self.desired[old]


def main() -> None:
    rclpy.init()
    node = VelocityPD()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
