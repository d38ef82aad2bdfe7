"""ROS 2 node: the bag recorder (`rrcsim record`, `rrcsim bringup --record`), like
`ros2 bag record` for the graph's topics: raw (serialized) subscriptions written unchanged into
a rosbag2 bag as Jazzy writes it (MCAP, metadata v9, each topic's offered QoS as its publishers
report it).

Timestamps: a message's own stamp (header, /clock, a TFMessage's first transform; sim time), so
a lockstep bag is the same on every run; /run_info and /robot_description (no header) take the
first /clock seen (0 before any): not the newest,
which made its stamp depend on whether it or some /clock arrived first (issue 10). A re-sent state
(the plant
re-sends the due state while it waits in lockstep) is recorded as often as it was sent.

Never losing a message: the recorder's readers keep everything (KEEP_ALL), bring-up starts
every recorded topic's publishers with a KEEP_ALL history (`bringup.RECORDED_PUBLISHERS`,
`qos_overrides.<topic>.publisher.history`), so a sample not yet acknowledged by this reader is
never dropped from the writer (a KEEP_LAST writer did drop them when the recorder fell behind
under load: issue 10, DDS reported them lost; the 40 Hz topics too, 2026-12-14), and
in lockstep the plant waits at each command instant until the recorder reports
(`/recorder/written`, rosgraph_msgs/Clock: every /joint_states up to that sim time is written)
that it is at most `recorder_lag_s` behind. Where a message is lost anyway (a publisher with a
shallow history), it is counted, never hidden: DDS's message-lost events and the missing ticks
of the tick topics (/clock, /joint_states: a step longer than /clock's tick) go into
the summary, the log and the bag's metadata (custom_data `rrcsim.recording`), and `rrcsim info`
reports them.
What it has matched: `/recorder/matched` (std_msgs/String, latched: JSON {topic: publishers its
reader has matched}), published again whenever that changes (checked every MATCHED_EVERY_S). A
recorded plant starts t = 0 only once every publisher it sees on every recorded topic is matched
there, so a VOLATILE topic's first messages are not lost to a late match (issue 22).
Closes the bag on SIGINT/SIGTERM, and by itself (until_done) once the plant reported "done" or
a fault and the graph has been quiet for quiet_s.
"""

from __future__ import annotations

import json
import signal
import sys
import time
from array import array
from pathlib import Path

import rclpy
import rclpy.task
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from rrc_bags.bag_tools import GRAPH_TOPICS, TICK_TOPICS, TYPESTORE, message_stamp_ns, stamp_gaps
from rrc_bags.bag_writer import BagWriter
from rrc_ros.messages import RECORDER_MATCHED, message_type
from rrc_ros.ros_main import run_node
from rrc_ros.ros_parameters import NodeParameters, Param
from rrc_ros.ros_qos import LATCHED_QOS, PROGRESS_QOS
from rrc_ros.summary import finished, write_summary

__all__ = [
    "MATCHED_TOPIC",
    "PROGRESS_TOPIC",
    "PROGRESS_EVERY_NS",
    "CUSTOM_KEY",
    "PARAMETERS",
    "Recorder",
    "main",
]

PROGRESS_TOPIC = "/recorder/written"
MATCHED_TOPIC = RECORDER_MATCHED
MATCHED_EVERY_S = 0.05
CHECK_EVERY_S = 0.05  # the recording loop looks at stop signals and the plant's end this often
# progress every 20 ms of sim time written: five reports in bring-up's RECORDER_LAG_S
PROGRESS_EVERY_NS = 20_000_000
DRAIN_QUIET_S, DRAIN_MAX_S = (
    0.5,
    10.0,
)  # on a stop signal: drain until quiet this long, at most this long
CUSTOM_KEY = "rrcsim.recording"  # the bag metadata's custom_data entry with what was lost


def _bag_qos(profile: QoSProfile) -> Qos:
    def t(d):
        ns = d.nanoseconds
        return QosTime(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)

    return Qos(
        QosHistory(int(profile.history)),
        int(profile.depth),
        QosReliability(int(profile.reliability)),
        QosDurability(int(profile.durability)),
        t(profile.deadline),
        t(profile.lifespan),
        QosLiveliness(int(profile.liveliness)),
        t(profile.liveliness_lease_duration),
        bool(profile.avoid_ros_namespace_conventions),
    )


def _out_check(value: str, _) -> None:
    if not value:
        raise ValueError("the bag directory is required")
    if Path(value).exists():
        raise ValueError(f"{value} exists; a bag is never overwritten")


def _topics_check(value, _) -> None:
    unknown = [t for t in value if t and t not in GRAPH_TOPICS]
    if unknown:
        raise ValueError(
            f"unknown topic(s) {', '.join(unknown)}; the graph's topics are "
            f"{', '.join(GRAPH_TOPICS)}"
        )


PARAMETERS = (  # read once at start
    Param(
        "out",
        "",
        "the bag directory to create",
        check=_out_check,
        constraint="a directory that does not exist yet",
    ),
    Param(
        "topics",
        [""],
        "topics to record (empty: all of the graph's)",
        check=_topics_check,
        constraint="topics of " + ", ".join(GRAPH_TOPICS),
    ),
    Param(
        "until_done",
        False,
        "close the bag once the plant reported done or a fault and the graph has been quiet "
        "quiet_s",
    ),
    Param(
        "summary_path",
        "",
        "where to write the recording's summary (JSON, rrc_ros.summary; empty: none)",
    ),
    Param(
        "quiet_s",
        1.0,
        "how long the graph must be quiet before an until_done recorder closes",
        "s",
        low=0.0,
        low_open=True,
    ),
)


class Recorder(Node):
    def __init__(self):
        super().__init__("recorder")
        v = NodeParameters(self, PARAMETERS)
        out, self.until_done, self.quiet_s, self.summary_path = (
            v["out"],
            v["until_done"],
            v["quiet_s"],
            v["summary_path"],
        )
        topics = [t for t in v["topics"] if t] or list(GRAPH_TOPICS)
        self.writer = BagWriter(Path(out))
        self.writer.open()
        self.out = out
        self.connections: dict[str, object] = {}
        self.subscriptions_by_topic: dict[str, object] = {}
        self.matched: dict[str, int] | None = None  # as last published on MATCHED_TOPIC
        self.next_matched_check = 0.0
        self.counts = {t: 0 for t in topics}
        self.clock_ns = None  # the first /clock stamp seen
        self.written_ns = -1
        self.reported_ns = -PROGRESS_EVERY_NS
        self.last_message = time.monotonic()
        self.plant_finished = False
        for topic in topics:
            msgtype = GRAPH_TOPICS[topic][0]
            latched = GRAPH_TOPICS[topic][1].durability == QosDurability.TRANSIENT_LOCAL
            # KEEP_ALL, reliable: the reader never drops what the writer delivered
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_ALL,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL
                if latched
                else DurabilityPolicy.VOLATILE,
            )
            self.subscriptions_by_topic[topic] = self.create_subscription(
                message_type(msgtype),
                topic,
                lambda raw, t=topic: self._on_message(t, raw),
                qos,
                raw=True,
                event_callbacks=SubscriptionEventCallbacks(
                    message_lost=lambda i, t=topic: self._on_lost(t, i)
                ),
            )
        # its liveliness lease: the plant tells a dead recorder from a slow one
        self.pub_progress = self.create_publisher(Clock, PROGRESS_TOPIC, PROGRESS_QOS)
        self.pub_matched = self.create_publisher(String, MATCHED_TOPIC, LATCHED_QOS)
        self.closed = False
        self.lost = {
            t: 0 for t in topics
        }  # DDS message-lost events (samples the writer no longer had)
        self.tick_stamps = {
            t: array("q") for t in TICK_TOPICS if t in topics
        }  # for the missing ticks, at close

    def report_matched(self, now: float) -> None:
        """Publish what the readers have matched when it changed (at most every
        MATCHED_EVERY_S)."""
        if now < self.next_matched_check:
            return
        self.next_matched_check = now + MATCHED_EVERY_S
        matched = {t: sub.get_publisher_count() for t, sub in self.subscriptions_by_topic.items()}
        if matched != self.matched:
            self.matched = matched
            self.pub_matched.publish(String(data=json.dumps(matched, sort_keys=True)))

    def _on_lost(self, topic: str, info) -> None:
        self.lost[topic] = int(info.total_count)
        self.get_logger().error(
            f"messages lost: DDS reports {info.total_count_change} of {topic} lost before they "
            f"reached the "
            f"recorder (total {info.total_count}); the bag will say so"
        )

    def losses(self) -> dict:
        """What did not reach the bag: {"lost": {topic: n}, "missing_ticks": {topic: n}, "gaps":
        {topic: [[from s, to s, n]]}}."""
        gaps = stamp_gaps(self.tick_stamps)
        return {
            "lost": {t: n for t, n in self.lost.items() if n},
            "missing_ticks": {t: g["missing"] for t, g in gaps.items()},
            "gaps": {t: g["spans_s"] for t, g in gaps.items()},
        }

    def _connection(self, topic: str):
        conn = self.connections.get(topic)
        if conn is None:
            offered = [_bag_qos(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]
            conn = self.writer.add_connection(
                topic,
                GRAPH_TOPICS[topic][0],
                typestore=TYPESTORE,
                offered_qos_profiles=offered or [GRAPH_TOPICS[topic][1]],
            )
            self.connections[topic] = conn
        return conn

    def _on_message(self, topic: str, raw: bytes) -> None:
        if self.closed:
            return
        stamp = message_stamp_ns(topic, raw)
        if topic == "/clock":
            self.clock_ns = stamp if self.clock_ns is None else self.clock_ns
        self.writer.write(
            self._connection(topic), (self.clock_ns or 0) if stamp is None else stamp, raw
        )
        self.counts[topic] += 1
        self.last_message = time.monotonic()
        if topic in self.tick_stamps:
            self.tick_stamps[topic].append(stamp)
        if topic == "/joint_states" and stamp > self.written_ns:
            self.written_ns = stamp
            if stamp - self.reported_ns >= PROGRESS_EVERY_NS:
                self.reported_ns = stamp
                self.pub_progress.publish(Clock(clock=_time(stamp)))
        elif topic == "/diagnostics" and not self.plant_finished:
            msg = deserialize_message(raw, DiagnosticArray)
            self.plant_finished = any(s.name == "arm_sim_node" and finished(s) for s in msg.status)

    def close(self) -> dict:
        if not self.closed:
            self.closed = True
            losses = self.losses()
            for topic, spans in losses["gaps"].items():
                self.get_logger().error(
                    f"messages lost: {topic} misses {losses['missing_ticks'][topic]} ticks: "
                    + ", ".join(f"{a:.3f} -> {b:.3f} s ({n})" for a, b, n in spans[:5])
                    + "; the bag says so"
                )
            self.writer.set_custom_data(
                CUSTOM_KEY, json.dumps(dict(losses, written=dict(self.counts)))
            )
            self.writer.close()
        return dict({"bag": self.out, "written": dict(self.counts)}, **self.losses())


def _time(ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _record(node: Recorder) -> int:
    stop = []
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.append(True))
    # rclpy's EventsExecutor (C++): ~25 000 messages/s here, against ~600/s for the default
    # SingleThreadedExecutor with the recorder's ten subscriptions (it rebuilds its wait set for
    # every message); at 2 kHz of state and clock only the former keeps up.
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    # spin_once takes one message per Python round; this takes every message of 50 ms in C++,
    # and the stop signal, the matches and the end are looked at between those spans
    never = rclpy.task.Future()
    try:
        while rclpy.ok() and not stop:
            executor.spin_until_future_complete(never, timeout_sec=CHECK_EVERY_S)
            node.report_matched(time.monotonic())
            if (
                node.until_done
                and node.plant_finished
                and time.monotonic() - node.last_message > node.quiet_s
            ):
                break
        # take what DDS already delivered before closing (a clean stop loses nothing in flight):
        # until nothing has come for DRAIN_QUIET_S (a recorder behind under load has a backlog),
        # at most DRAIN_MAX_S (a publisher that keeps going)
        start = time.monotonic()
        while (
            rclpy.ok()
            and time.monotonic() - max(node.last_message, start) < DRAIN_QUIET_S
            and time.monotonic() - start < DRAIN_MAX_S
        ):
            executor.spin_until_future_complete(never, timeout_sec=0.02)
    finally:
        summary = node.close()
        executor.shutdown()
        node.get_logger().info("recorder summary: " + json.dumps(summary))
        if node.summary_path:
            write_summary(node.summary_path, dict(summary, node="recorder"))
    return 0


def main(argv=None) -> int:
    return run_node(Recorder, _record, argv, own_signals=True)


if __name__ == "__main__":
    sys.exit(main())
