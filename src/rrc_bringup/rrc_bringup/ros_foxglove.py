"""ROS 2 node: the live Foxglove server (`rrcsim foxglove`, `rrcsim bringup --foxglove`), a
foxglove_bridge for the graph's topics (`foxglove_live.LIVE_TOPICS`): each is read raw
(serialized, never decoded) and handed unchanged to `foxglove_live.LiveServer`, which sends it
to the WebSocket clients subscribed to it.

It never holds the graph (in lockstep no outcome changes; it costs only the CPU it takes):
- a topic is read only while some client is subscribed to it (its ROS subscription is made on
  the client's subscribe and destroyed on the last unsubscribe), so with no viewer the plant has
  no extra reader, and `/joint_states` (sent only while a reader is matched) is not even sent;
- the streaming topics are read BEST_EFFORT (KEEP_LAST 1000), in bursts every BATCH_S: the
  plant's writer never waits for this reader, even with the KEEP_ALL history of a recorded run;
  a server that falls behind loses samples in DDS, and a client that reads too slowly loses the
  oldest in the server (`foxglove_live.BACKLOG`), never the plant's time;
- the latched topics (/robot_description, /tf_static, /run_info) are read from the start as
  they are offered (RELIABLE, TRANSIENT_LOCAL, depth 1: published once), and their last message
  goes to each client when it subscribes;
- it is not a consumer the graph waits for: `ros_main.graph_subscribers` does not count it.

A window, not a door: no client publishing, services or parameters over the WebSocket.
Parameters: host (default 127.0.0.1: this machine only), port (default 8765; 0: any free).
"""

from __future__ import annotations

import sys
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from rrc_bags.bag_tools import GRAPH_TOPICS
from rrc_ros.messages import message_type
from rrc_ros.ros_main import SIGNALLED, QuietCollector, make_executor, run_node
from rrc_ros.ros_parameters import NodeParameters, Param

from .foxglove_live import DEFAULT_HOST, DEFAULT_PORT, LATCHED_TOPICS, LIVE_TOPICS, LiveServer

__all__ = ["NODE_NAME", "STREAM_QOS", "LATCHED_QOS", "PARAMETERS", "FoxgloveServer", "main"]

NODE_NAME = "foxglove_server"  # ros_main.graph_subscribers leaves it out, as the recorder
# a reader the plant never waits for; 1000 samples of slack before DDS drops the oldest for it:
# a batch (BATCH_S) of the 1 kHz state in a lockstep graph running up to ~10x real time is 200
# (depth 10 lost ~24% of /joint_states beside a busy core's tests, when read message by message)
STREAM_QOS = QoSProfile(
    depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE
)
# as /robot_description, /tf_static and /run_info are offered (published once, latched)
LATCHED_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
# The loop's period (wall s): it sleeps, then takes every message DDS holds for it and hands them
# to the WebSocket server in one burst. Message by message, each woke this process and the
# server's sending thread: ~110 us of CPU per message, 6 us in a burst (measured here, foxglove-sdk
# 0.30.3, one client); 50 Hz is a display's rate. Also how soon a client's subscribe reaches the
# graph.
BATCH_S = 0.02

PARAMETERS = (
    Param(
        "host",
        DEFAULT_HOST,
        "the address the WebSocket server listens on (127.0.0.1: this machine only)",
    ),
    Param(
        "port",
        DEFAULT_PORT,
        "the WebSocket server's TCP port (0: any free port, logged)",
        low=0,
        high=65535,
    ),
)


class FoxgloveServer(Node):
    """Inputs: the graph's LIVE_TOPICS (serialized). Outputs: the same bytes to the WebSocket
    clients subscribed to each. Sampled every BATCH_S (wall): the messages DDS delivered since, and
    the subscriptions following the clients."""

    def __init__(self):
        super().__init__(NODE_NAME)
        v = NodeParameters(self, PARAMETERS)
        self.server = LiveServer(v["host"], v["port"])  # ListenError names host and port
        self.readers: dict[str, object] = {}
        self.taken = 0  # messages taken from DDS
        for topic in LATCHED_TOPICS:
            self._read(topic)
        self.get_logger().info(
            f"Foxglove WebSocket server on {self.server.url} (topics: {', '.join(LIVE_TOPICS)}; "
            f"no client publishing, services or parameters)"
        )

    def _read(self, topic: str) -> None:
        qos = LATCHED_QOS if topic in LATCHED_TOPICS else STREAM_QOS
        self.readers[topic] = self.create_subscription(
            message_type(GRAPH_TOPICS[topic][0]),
            topic,
            lambda raw, t=topic: self._on_message(t, raw),
            qos,
            raw=True,
        )

    def _on_message(self, topic: str, raw: bytes) -> None:
        self.taken += 1
        self.server.publish(topic, raw)

    def follow_clients(self) -> None:
        """Read the streaming topics some client is subscribed to, and only those; send the
        latched topics' last messages to the clients that just subscribed to them."""
        wanted = self.server.wanted()
        for topic in LIVE_TOPICS:
            if topic in LATCHED_TOPICS:
                continue
            if topic in wanted and topic not in self.readers:
                self._read(topic)
                self.get_logger().info(f"a client subscribed to {topic}: reading it (best effort)")
            elif topic not in wanted and topic in self.readers:
                self.destroy_subscription(self.readers.pop(topic))
                self.get_logger().info(f"no client reads {topic}: stopped reading it")
        self.server.greet()

    def close(self) -> dict:
        self.server.stop()
        return {"url": self.server.url, "sent": dict(self.server.sent)}


def _serve(node: FoxgloveServer) -> int:
    executor = make_executor(node.context)
    executor.add_node(node)
    collector = QuietCollector()
    try:
        while executor.context.ok() and not SIGNALLED.is_set():
            time.sleep(BATCH_S)  # a wall-clock period, never an outcome: what to send gathers
            _drain(executor, node)
            node.follow_clients()
            collector.maybe_collect()
    finally:
        collector.restore()
        summary = node.close()
        node.get_logger().info(f"Foxglove server stopped: sent {summary['sent']}")
    return 0


def _drain(executor, node: FoxgloveServer) -> None:
    """Run every callback ready now: until a spin takes no message (a non-message event first
    leaves the rest to the next period)."""
    while executor.context.ok():
        before = node.taken
        executor.spin_once(timeout_sec=0)
        if node.taken == before:
            return


def main(argv=None) -> int:
    return run_node(FoxgloveServer, _serve, argv)


if __name__ == "__main__":
    sys.exit(main())
