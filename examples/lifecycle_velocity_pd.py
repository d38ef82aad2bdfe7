"""examples/velocity_pd.py as a lifecycle node, so that rrcsim's controller manager can swap the
arm to it and back while the arm runs, as it swaps its own controllers: plain rclpy
(rclpy.lifecycle) and numpy, nothing imported from the project (docs/interface.md, "Swapping to
your own controller").

The manager configures it (if it is not yet), activates it at the swap's control instant and
deactivates it at the next swap. Only while active does it answer each control instant's state
(/control_joint_states) with w_c = kp (q_d - q) on /velocity_command (kp 6 1/s, the built-in
PD's), stamped with the state it answers. It listens to the desired angles from its start:
they come one control period ahead, so the angles of the instant it is activated at came while
it was inactive. Its lifecycle publisher sends nothing while it is inactive.

    python examples/lifecycle_velocity_pd.py [--ros-args -p kp:=6.0]
    rrcsim bringup --controller pd --user-controller user_lifecycle_pd:pd \\
        --swap 3:user_lifecycle_pd 6:pd
"""

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.lifecycle import LifecycleNode, State, TransitionCallbackReturn
from sensor_msgs.msg import JointState

JOINTS = [f"joint_{i}" for i in range(1, 8)]
DESIRED_KEPT = 4  # desired angles kept while inactive (the newest; one is what activation needs)


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class LifecycleVelocityPD(LifecycleNode):
    def __init__(self):
        super().__init__("user_lifecycle_pd")
        self.declare_parameter("kp", 6.0)
        self.kp = None
        self.pub = None
        self.active = False
        self.states, self.desired, self.answers = {}, {}, {}
        self.answered: list[int] = []  # the stamps answered in the present activation
        self.create_subscription(JointState, "/control_joint_states", self.on_state, 10)
        self.create_subscription(JointState, "/desired_joint_states", self.on_desired, 10)

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state: State) -> TransitionCallbackReturn:
        kp = self.get_parameter("kp").value
        if not (isinstance(kp, float) and kp > 0):
            self.get_logger().error(f"kp must be a positive number (1/s), got {kp!r}")
            return TransitionCallbackReturn.FAILURE
        self.kp = kp
        self.pub = self.create_lifecycle_publisher(JointState, "/velocity_command", 10)
        self.get_logger().info(f"configured: kp {kp:g} 1/s")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        self.active, self.answered = True, []
        self.states.clear()
        return super().on_activate(state)  # activates the lifecycle publisher

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        self.active = False
        if self.answered:
            first, last = self.answered[0] / 1e9, self.answered[-1] / 1e9
            self.get_logger().info(
                f"deactivated: answered {len(self.answered)} states, t={first:.3f} to {last:.3f} s"
            )
        else:
            self.get_logger().info("deactivated: answered no state")
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        if self.pub is not None:
            self.destroy_lifecycle_publisher(self.pub)
            self.pub = None
        return TransitionCallbackReturn.SUCCESS

    # ------------------------------------------------------------------ the law
    def on_state(self, msg: JointState) -> None:
        if not self.active:
            return
        stamp = stamp_ns(msg)
        if stamp in self.answers:  # re-sent while the plant waits: the same answer again
            self.pub.publish(self.answers[stamp])
            return
        self.states[stamp] = msg
        self.answer(stamp)

    def on_desired(self, msg: JointState) -> None:
        self.desired[stamp_ns(msg)] = msg
        while len(self.desired) > DESIRED_KEPT:
            del self.desired[min(self.desired)]
        self.answer(stamp_ns(msg))

    def answer(self, stamp: int) -> None:
        if not self.active or stamp not in self.states or stamp not in self.desired:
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
        self.answered.append(stamp)
        for old in [s for s in self.desired if s < stamp]:
            del self.desired[old]


def main() -> None:
    rclpy.init()
    node = LifecycleVelocityPD()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
