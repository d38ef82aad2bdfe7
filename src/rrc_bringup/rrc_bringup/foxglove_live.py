"""The live Foxglove server's plain side (`rrcsim foxglove`, `rrcsim bringup --foxglove`): which
of the graph's topics it serves, their schemas, where it may listen, and the WebSocket server
itself (the foxglove-sdk package: the foxglove.websocket.v1 protocol, as foxglove_bridge speaks
it). No rclpy: `ros_foxglove` feeds it the graph's serialized messages.

Each topic is one channel, message encoding "cdr" (the bytes exactly as DDS carried them) with
schema encoding "ros2msg": the message's .msg text followed by every type it uses, each after a
line of 80 "=" and "MSG: pkg/Type", as foxglove_bridge and rosbag2's MCAP storage write it; the
text is rosbags' (`TYPESTORE.generate_msgdef`), the one the bag writer puts in every bag, so a
live channel and a recorded one describe a message alike.

A window, not a door: the server advertises no capability (no client publishing, no services, no
parameters), so a client can subscribe and read, nothing else. It sends a client only what it
subscribed to, drops the oldest messages for a client that reads too slowly (foxglove-sdk's
per-client backlog), and never blocks whoever hands it a message.
"""

from __future__ import annotations

import errno
import socket
import threading

from rosbags.interfaces import QosDurability

from rrc_bags.bag_tools import GRAPH_TOPICS, TYPESTORE, message_stamp_ns

__all__ = [
    "DEFAULT_HOST",
    "DEFAULT_PORT",
    "LIVE_TOPICS",
    "LATCHED_TOPICS",
    "BACKLOG",
    "SERVER_NAME",
    "ListenError",
    "schema_text",
    "check_listen",
    "free_port",
    "LiveServer",
]

DEFAULT_HOST = "127.0.0.1"  # this machine only, unless the user names another address
DEFAULT_PORT = 8765  # Foxglove's and foxglove_bridge's default
# What a viewer needs (issue 25) and what foxglove/rrcsim.json shows: the arm (/robot_description,
# /tf, /tf_static), its state, both tool poses, the run and its diagnostics, and the command
# topics the layout plots per joint.
LIVE_TOPICS = (
    "/joint_states",
    "/tf",
    "/tf_static",
    "/robot_description",
    "/desired_pose",
    "/tool_pose",
    "/diagnostics",
    "/run_info",
    "/torque_command",
    "/velocity_command",
)
# published once and latched (TRANSIENT_LOCAL): read from the start and kept, so that every
# client that subscribes later gets the last one at once
LATCHED_TOPICS = tuple(
    t for t in LIVE_TOPICS if GRAPH_TOPICS[t][1].durability == QosDurability.TRANSIENT_LOCAL
)
# messages queued per client before the oldest is dropped: 1 s of /joint_states at the plant's
# 1 kHz tick in real time (foxglove-sdk's default, named here)
BACKLOG = 1024
SERVER_NAME = "rrcsim"


class ListenError(ValueError):
    """The server cannot listen where it was asked to; the message names host and port."""


def schema_text(msgtype: str) -> str:
    """The ros2msg schema of a type ("sensor_msgs/msg/JointState"): its definition and every
    nested one (rosbags' generate_msgdef, as in every rrcsim bag)."""
    return TYPESTORE.generate_msgdef(msgtype, ros_version=2)[0]


def check_listen(host: str, port: int) -> None:
    """Refuse, naming the problem, an address the server cannot listen on: a port outside
    0..65535 (0: any free port), a host that does not resolve or is not an address of this
    machine, a port in use. A trial bind with SO_REUSEADDR, as the server's own (tokio) bind."""
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ListenError(f"Foxglove port {port!r}: expected a TCP port 0..65535 (0: any free)")
    if not host:
        raise ListenError("Foxglove host is empty: name an address, e.g. 127.0.0.1")
    try:
        family, kind, proto, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[
            0
        ]
    except socket.gaierror as exc:
        raise ListenError(f"Foxglove host {host!r} does not resolve ({exc.strerror})") from None
    with socket.socket(family, kind, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(address)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise ListenError(
                    f"Foxglove port {port} on {host} is in use (another Foxglove server or "
                    f"foxglove_bridge?): name another port"
                ) from None
            if exc.errno == errno.EADDRNOTAVAIL:
                raise ListenError(
                    f"Foxglove host {host}: not an address of this machine, cannot listen there"
                ) from None
            if exc.errno == errno.EACCES:
                raise ListenError(
                    f"Foxglove port {port} on {host}: permission denied (ports below 1024 need "
                    f"privileges): name another port"
                ) from None
            raise ListenError(f"cannot listen on {host}:{port}: {exc.strerror}") from None


def free_port(host: str) -> int:
    """A TCP port free on `host` now (the kernel's choice), for a server started elsewhere."""
    family, kind, proto, _, address = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM)[0]
    with socket.socket(family, kind, proto) as probe:
        probe.bind(address)
        return probe.getsockname()[1]


class _Subscriptions:
    """foxglove-sdk's listener: which topics clients are subscribed to, and which client has just
    subscribed to a latched topic. Called from the SDK's threads; read with the lock held."""

    def __init__(self, topics: dict[int, str]):
        self.lock = threading.Lock()
        self.topics = topics  # channel id -> topic
        self.clients: dict[str, set[int]] = {}  # topic -> subscribed client ids
        self.joined: list[tuple[int, str]] = []  # (client id, latched topic) not yet sent

    def on_subscribe(self, client, channel) -> None:
        topic = self.topics.get(channel.id)
        if topic is not None:
            with self.lock:
                self.clients.setdefault(topic, set()).add(client.id)
                if topic in LATCHED_TOPICS:
                    self.joined.append((client.id, topic))

    def on_unsubscribe(self, client, channel) -> None:
        topic = self.topics.get(channel.id)
        with self.lock:
            self.clients.get(topic, set()).discard(client.id)


class LiveServer:
    """The WebSocket server and one channel per topic of `topics` (default LIVE_TOPICS).

    Inputs: publish(topic, raw) with each serialized (CDR) message as the graph carried it.
    Outputs: the message to every client subscribed to its channel, its log time the message's
    own sim-time stamp in ns (header, or a TFMessage's first transform: the bag's log time), the
    unstamped ones the last stamp seen (0 before any). wanted(): the topics some client reads.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, topics=LIVE_TOPICS):
        import foxglove

        check_listen(host, port)
        unknown = [t for t in topics if t not in GRAPH_TOPICS]
        if unknown:
            raise ValueError(f"no topic {', '.join(unknown)} in the graph")
        self.context = foxglove.Context()
        self.channels = {}
        for topic in topics:
            msgtype = GRAPH_TOPICS[topic][0]
            schema = foxglove.Schema(
                name=msgtype, encoding="ros2msg", data=schema_text(msgtype).encode()
            )
            self.channels[topic] = foxglove.Channel(
                topic, schema=schema, message_encoding="cdr", context=self.context
            )
        self.listener = _Subscriptions({ch.id(): t for t, ch in self.channels.items()})
        try:
            self.server = foxglove.start_server(
                name=SERVER_NAME,
                host=host,
                port=port,
                capabilities=[],  # a window, not a door: no publishing, services or parameters
                server_listener=self.listener,
                context=self.context,
                message_backlog_size=BACKLOG,
            )
        except RuntimeError as exc:  # a bind lost to another process since check_listen
            raise ListenError(f"cannot listen on {host}:{port}: {exc}") from None
        self.host, self.port = host, self.server.port
        self.latched: dict[str, tuple[bytes, int]] = {}  # last message of each latched topic
        self.stamp_ns = 0
        self.sent = {t: 0 for t in topics}

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"

    def wanted(self) -> set[str]:
        """The topics at least one client is subscribed to now."""
        with self.listener.lock:
            return {t for t, ids in self.listener.clients.items() if ids}

    def publish(self, topic: str, raw: bytes) -> None:
        """One serialized message of `topic` to its subscribers (none: nothing is sent)."""
        stamp = message_stamp_ns(topic, raw)
        if stamp is not None:
            self.stamp_ns = stamp
        stamp = self.stamp_ns if stamp is None else stamp
        if topic in LATCHED_TOPICS:
            self.latched[topic] = (raw, stamp)
        self.channels[topic].log(raw, log_time=stamp)
        self.sent[topic] += 1

    def greet(self) -> int:
        """Send each client that subscribed to a latched topic since the last call that topic's
        last message (a later client would never get it otherwise); returns how many were sent."""
        with self.listener.lock:
            joined, self.listener.joined = self.listener.joined, []
        n = 0
        for client_id, topic in joined:
            if topic in self.latched:
                raw, stamp = self.latched[topic]
                self.channels[topic].log(raw, log_time=stamp, sink_id=client_id)
                n += 1
        return n

    def stop(self) -> None:
        self.server.stop()
