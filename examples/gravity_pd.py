"""A gravity-compensating joint PD for rrcsim's plant through its torque interface, written as any
ROS 2 user would write one: plain rclpy, numpy and Pinocchio, nothing imported from the project
(docs/interface.md is all it relies on).

The arm's model comes from the URDF the plant publishes on /robot_description (latched). At each
control instant (/control_joint_states) it sends the torque demand

    Td = g(q) + (diag(M(q)) + J_r) (kp (q_d - q) + kd (q_d' - q'))        (N m)

on /torque_command, stamped with the state it answers, once the desired angles of that instant
are in (/desired_joint_states, sent one control period ahead). g(q) is the gravity torque and
M(q) the joint-space inertia of the URDF's rigid-body model. The URDF holds the links only: each
joint's motor, seen through its gear, adds its rotor inertia N^2 Jm, which at the wrist is many
times the link's; J_r (rotor_inertia_kg_m2) is a rough figure of it per joint, as a data sheet
would give. kp (1/s^2) and kd (1/s) are per unit of each joint's inertia, so one pair of gains
suits every joint; q_d' is the backward difference of the desired angles over one control period
(0 at the first instant). Run the plant behind the analog torque loops:
`rrcsim bringup --controller none --interface ect`. A state the plant re-sends while it waits
gets the same command again.

    python examples/gravity_pd.py [--ros-args -p kp:=200.0 -p kd:=20.0]
"""

import numpy as np
import pinocchio as pin
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import String

JOINTS = [f"joint_{i}" for i in range(1, 8)]


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class GravityPD(Node):
    def __init__(self):
        super().__init__("user_gravity_pd")
        self.kp = self.declare_parameter("kp", 200.0).value
        self.kd = self.declare_parameter("kd", 20.0).value
        rotor = [2.0, 2.0, 1.0, 1.0, 0.5, 0.5, 0.05]  # kg m^2: round figures, not measured ones
        self.rotor = np.array(self.declare_parameter("rotor_inertia_kg_m2", rotor).value)
        self.model = self.data = None
        self.last_desired = None  # (stamp ns, q_d rad) of the last instant answered
        self.states, self.desired, self.answers = {}, {}, {}
        self.pub = self.create_publisher(JointState, "/torque_command", 10)  # default QoS
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(String, "/robot_description", self.on_description, latched)
        self.create_subscription(JointState, "/control_joint_states", self.on_state, 10)
        self.create_subscription(JointState, "/desired_joint_states", self.on_desired, 10)

    def on_description(self, msg: String) -> None:
        self.model = pin.buildModelFromXML(msg.data)
        self.data = self.model.createData()
        self.get_logger().info(f"model from /robot_description: {self.model.nq} joints")
        for stamp in sorted(self.states):
            self.answer(stamp)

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
        if self.model is None or stamp not in self.states or stamp not in self.desired:
            return
        state, desired = self.states.pop(stamp), self.desired.pop(stamp)
        q, qd = np.array(state.position), np.array(state.velocity)
        q_d = np.array(desired.position)
        qd_d = np.zeros(7)
        if self.last_desired is not None and self.last_desired[0] < stamp:
            qd_d = (q_d - self.last_desired[1]) / ((stamp - self.last_desired[0]) * 1e-9)
        self.last_desired = (stamp, q_d)
        gravity = pin.computeGeneralizedGravity(self.model, self.data, q)
        inertia = np.diag(pin.crba(self.model, self.data, q)) + self.rotor
        cmd = JointState()
        cmd.header.stamp = state.header.stamp
        cmd.name = JOINTS
        pd = self.kp * (q_d - q) + self.kd * (qd_d - qd)
        cmd.effort = [float(v) for v in gravity + inertia * pd]
        self.pub.publish(cmd)
        self.answers = {stamp: cmd}  # only the last instant is ever re-sent
        for old in [s for s in self.desired if s < stamp]:
            del self.desired[old]


def main() -> None:
    rclpy.init()
    node = GravityPD()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
