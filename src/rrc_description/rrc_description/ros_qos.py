"""QoS profiles of CONVENTIONS.md, shared by every node: state, commands and clock RELIABLE,
KEEP_LAST (depth 10; clock depth 1), VOLATILE; /run_info RELIABLE + TRANSIENT_LOCAL."""
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
