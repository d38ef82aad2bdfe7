"""QoS profiles of CONVENTIONS.md, shared by every node: state, commands and clock RELIABLE,
KEEP_LAST (depth 10; clock depth 1), VOLATILE; /run_info RELIABLE + TRANSIENT_LOCAL.

We go further for the command topics (and the recorder's progress): AUTOMATIC liveliness with a
lease of LIVELINESS_LEASE_S, offered by every publisher and requested by the plant. DDS asserts it
from its own threads, so a slow controller stays alive and only a process that is gone (or
frozen whole) loses it: in lockstep that is how the plant tells a dead controller, which is a
fault, from a slow one, which it waits for (a reader requesting a lease matches only writers
offering one at most as long)."""

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions

__all__ = [
    "LIVELINESS_LEASE_S",
    "STATE_QOS",
    "CLOCK_QOS",
    "LATCHED_QOS",
    "COMMAND_QOS",
    "PROGRESS_QOS",
    "TF_QOS",
    "TF_STATIC_QOS",
    "RECORDABLE",
]

# long against any scheduling stall of DDS's own threads on a loaded host, short enough that a
# killed controller is noticed within seconds
LIVELINESS_LEASE_S = 3.0

STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
COMMAND_QOS = QoSProfile(
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    liveliness=LivelinessPolicy.AUTOMATIC,
    liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S),
)
PROGRESS_QOS = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    liveliness=LivelinessPolicy.AUTOMATIC,
    liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S),
)
# as tf2_ros's DynamicBroadcasterQoS and StaticBroadcasterQoS (and robot_state_publisher)
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
TF_STATIC_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)

# For a publisher of a recorded topic: it takes rclpy's standard QoS override parameters
# (qos_overrides.<topic>.publisher.history etc.), by which bring-up gives it a KEEP_ALL history
# when the graph is recorded (rrc_bringup.bringup.RECORDED_PUBLISHERS)
RECORDABLE = QoSOverridingOptions.with_default_policies()
