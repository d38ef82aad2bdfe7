"""QoS profiles of docs/interface.md, shared by every node: state, commands and clock RELIABLE,
KEEP_LAST (depth 10; clock depth 1), VOLATILE; /run_info RELIABLE + TRANSIENT_LOCAL.

The command topics take rclpy's default QoS (RELIABLE, KEEP_LAST 10, VOLATILE, the default
liveliness), so a controller written as every ROS 2 tutorial writes one is matched. The plant
tells a dead controller from a slow one by the controller's publishers leaving the graph, which
a killed process's do when its DDS participant's lease ends (3 s for our nodes: the graph's
Fast DDS profile, fastdds_localhost.xml); a slow one stays in it."""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions

__all__ = [
    "STATE_QOS",
    "CLOCK_QOS",
    "LATCHED_QOS",
    "COMMAND_QOS",
    "PROGRESS_QOS",
    "TF_QOS",
    "TF_STATIC_QOS",
    "RECORDABLE",
]

STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)  # rclpy's default
PROGRESS_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
# as tf2_ros's DynamicBroadcasterQoS and StaticBroadcasterQoS (and robot_state_publisher)
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
TF_STATIC_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)

# For a publisher of a recorded topic: it takes rclpy's standard QoS override parameters
# (qos_overrides.<topic>.publisher.history etc.), by which bring-up gives it a KEEP_ALL history
# when the graph is recorded (rrc_bringup.bringup.RECORDED_PUBLISHERS)
RECORDABLE = QoSOverridingOptions.with_default_policies()
