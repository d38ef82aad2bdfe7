"""`rrcsim replay BAG`: publish a bag's messages again, like `ros2 bag play`, serialized bytes
unchanged, each topic with the reliability and durability its publishers offered.

Timing (the bag's timestamps are sim time):
- default: the original timing on the wall clock, scaled by --rate (2: twice as fast);
  --clock also publishes /clock from the bag's timeline (like `ros2 bag play --clock`), at
  --clock-hz;
- --follow-clock: lockstep with a live plant: a message is released once the graph's /clock
  reaches its timestamp (as trajectory_node releases the path), and the last released instant
  goes out again when the plant re-sends a clock while it waits. /run_info is released at once.
--wait-for-subscribers S: start only once every replayed topic has a subscriber (at most S s).
"""

from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from rrc_bags.bag_tools import GRAPH_TOPICS, BagError, bag_messages
from rrc_control.schemes import COMMAND_TOPICS
from rrc_ros.messages import message_type, to_ns, to_time
from rrc_ros.ros_qos import CLOCK_QOS

__all__ = ["ACK_HANG_GUARD_S", "DEPTH", "Replayer", "main"]

ACK_HANG_GUARD_S = 120.0  # longest wait for every subscriber to acknowledge the last messages
DEPTH = 1000  # best-effort topics only: a whole second at 1 kHz
# reliable topics keep every message until each subscriber has acknowledged it (KEEP_ALL): a
# KEEP_LAST writer drops unacknowledged ones when a subscriber falls behind under load (issue 10)


def _qos(offered, command: bool = False) -> QoSProfile:
    latched = bool(offered) and all(
        q.durability.value == int(DurabilityPolicy.TRANSIENT_LOCAL) for q in offered
    )
    best_effort = bool(offered) and all(
        q.reliability.value == int(ReliabilityPolicy.BEST_EFFORT) for q in offered
    )
    if command:  # what the plant requests on its command topics, whatever the bag says
        return QoSProfile(
            history=HistoryPolicy.KEEP_ALL,
            reliability=ReliabilityPolicy.RELIABLE,
        )
    if best_effort:
        return QoSProfile(
            depth=DEPTH,
            reliability=ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class Replayer:
    def __init__(self, node, bag: str, topics: list[str] | None, clock_hz: float | None = None):
        self.node = node
        self.messages, types, offered = bag_messages(bag, topics)
        if not self.messages:
            raise BagError(f"{bag}: no messages on {', '.join(topics) if topics else 'any topic'}")
        # a command topic is offered RELIABLE, as the plant requests it, or no plant would match
        self.pubs = {
            t: node.create_publisher(
                message_type(types[t]), t, _qos(offered[t], t in COMMAND_TOPICS)
            )
            for t in types
        }
        self.t0 = min(m[1] for m in self.messages if m[0] != "/run_info")
        # every tick reaches a recorder (a depth-1 /clock dropped the ones it had not acknowledged)
        self.pub_clock = (
            node.create_publisher(
                Clock,
                "/clock",
                QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE),
            )
            if clock_hz
            else None
        )
        self.clock_hz = clock_hz
        self.sent = 0

    def wait_for_subscribers(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        pubs = dict(self.pubs, **({"/clock": self.pub_clock} if self.pub_clock else {}))
        while any(p.get_subscription_count() == 0 for p in pubs.values()):
            if time.monotonic() > deadline:
                lonely = [t for t, p in pubs.items() if p.get_subscription_count() == 0]
                raise RuntimeError(f"no subscriber on {', '.join(lonely)} after {timeout_s:g} s")
            rclpy.spin_once(self.node, timeout_sec=0.05)

    def _publish(self, k: int) -> None:
        topic, _, raw = self.messages[k]
        self.pubs[topic].publish(raw)
        self.sent += 1

    def play_timed(self, rate: float) -> None:
        pub_clock, clock_hz = self.pub_clock, self.clock_hz
        start = time.perf_counter()
        clock_every = int(1e9 / clock_hz) if clock_hz else None
        next_clock = self.t0
        for k, (topic, stamp, _) in enumerate(self.messages):
            due = start + max(0, stamp - self.t0) / 1e9 / rate
            while True:
                now = time.perf_counter()
                if pub_clock is not None:
                    bag_now = self.t0 + int((now - start) * rate * 1e9)
                    while next_clock <= min(bag_now, stamp):
                        pub_clock.publish(Clock(clock=to_time(next_clock / 1e9)))
                        next_clock += clock_every
                if now >= due:
                    break
                rclpy.spin_once(self.node, timeout_sec=min(due - now, 0.01))
            self._publish(k)

    def play_following(self, timeout_s: float) -> None:
        clock = {"ns": -1, "repeat": False}

        def on_clock(msg):
            ns = to_ns(msg.clock)
            clock["repeat"] = ns == clock["ns"]
            clock["ns"] = max(ns, clock["ns"])

        self.node.create_subscription(Clock, "/clock", on_clock, CLOCK_QOS)
        k, last_release, released_at = 0, [], time.monotonic()
        while k < len(self.messages) and self.messages[k][0] == "/run_info":
            self._publish(k)
            k += 1
        while k < len(self.messages):
            rclpy.spin_once(self.node, timeout_sec=0.01)
            if clock["repeat"]:
                clock["repeat"] = False
                for j in (
                    last_release
                ):  # the plant is waiting: a late subscriber gets the instant again
                    self._publish(j)
            batch = []
            while k < len(self.messages) and self.messages[k][1] <= clock["ns"]:
                self._publish(k)
                batch.append(k)
                k += 1
            if batch:
                last_release, released_at = batch, time.monotonic()
            elif time.monotonic() - released_at > timeout_s:
                raise RuntimeError(
                    f"the graph's /clock stopped at {clock['ns'] / 1e9:.3f} s for {timeout_s:g} "
                    f"s; "
                    f"{len(self.messages) - k} messages not replayed"
                )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="rrcsim replay", description=__doc__.split("\n\n")[0])
    parser.add_argument("bag")
    parser.add_argument(
        "--topics", nargs="+", metavar="TOPIC", help="only these topics (default: all in the bag)"
    )
    parser.add_argument(
        "--rate", type=float, default=1.0, help="playback speed factor (default 1)"
    )
    parser.add_argument(
        "--clock",
        nargs="?",
        const=1000.0,
        type=float,
        metavar="HZ",
        help="publish /clock from the bag's timeline (default 1000 Hz)",
    )
    parser.add_argument(
        "--follow-clock",
        action="store_true",
        help="release each message when the live graph's /clock reaches its stamp",
    )
    parser.add_argument(
        "--wait-for-subscribers",
        type=float,
        default=0.0,
        metavar="S",
        help="start once every topic has a subscriber",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=30.0,
        help="--follow-clock: give up when /clock stalls this long, s",
    )
    args = parser.parse_args(argv)
    if not args.rate > 0:
        print("rrcsim replay: error: --rate must be positive", file=sys.stderr)
        return 2
    if args.follow_clock and args.clock:
        print(
            "rrcsim replay: error: --clock and --follow-clock exclude each other (who owns "
            "/clock?)",
            file=sys.stderr,
        )
        return 2
    unknown = [t for t in (args.topics or []) if t not in GRAPH_TOPICS]
    if unknown:
        print(f"rrcsim replay: error: unknown topic(s) {', '.join(unknown)}", file=sys.stderr)
        return 2
    rclpy.init(args=["rrcsim-replay"])
    try:
        node = rclpy.create_node("replay")
        player = Replayer(node, args.bag, args.topics, args.clock)
        if args.wait_for_subscribers > 0:
            player.wait_for_subscribers(args.wait_for_subscribers)
        if args.follow_clock:
            player.play_following(args.timeout)
        else:
            player.play_timed(args.rate)
        # every subscriber must have acknowledged every message before the process goes (its
        # history goes with it): a recorder behind under load takes its time; a hang guard only
        pubs = list(player.pubs.values()) + (
            [player.pub_clock] if player.pub_clock is not None else []
        )
        unacked = [
            p.topic_name
            for p in pubs
            if not p.wait_for_all_acked(Duration(seconds=ACK_HANG_GUARD_S))
        ]
        if unacked:
            print(
                f"rrcsim replay: error: {', '.join(unacked)} not acknowledged by every subscriber "
                f"within {ACK_HANG_GUARD_S:g} s "
                f"(hang guard): a subscriber may have missed messages",
                file=sys.stderr,
            )
            return 1
        print(f"replayed {player.sent} messages from {args.bag}", flush=True)
        return 0
    except (BagError, RuntimeError) as exc:
        print(f"rrcsim replay: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
