"""Watching the arm live (issue 25): the Foxglove WebSocket server on the graph, tested with
Foxglove's own client (@foxglove/ws-protocol under node, tests/js/foxglove_client.mjs, its CDR
decoded by @foxglove/rosmsg2-serialization): its channels and their ros2msg schemas (the text
every bag carries), a window that refuses client publishing and service calls and listens on
127.0.0.1 by default, what a subscribed client gets equal to the recorded bag of the same run at
the same stamps, the bring-up wiring, and refusals that name the port or host."""

import json
import re
import shutil
import socket
import subprocess
import sys
import threading
from pathlib import Path

import psutil
import pytest

from conftest import rclpy_in_test, ros_env, stop_nodes
from rrc_bags.bag_tools import GRAPH_TOPICS, TYPESTORE, bag_messages
from rrc_bringup.foxglove_layout import layout, message_paths
from rrc_bringup.foxglove_live import DEFAULT_HOST, LIVE_TOPICS, schema_text

pytestmark = pytest.mark.hang_guard(
    900,
    "the Foxglove server's start line, a node client's subscription or answer, or a recorded "
    "graph run (two graph runs in this module)",
)

ROOT = Path(__file__).resolve().parents[1]
CLIENT = ROOT / "tests" / "js" / "foxglove_client.mjs"
SERVING = re.compile(r"Foxglove WebSocket server on (ws://\S+):(\d+)")


def _node() -> str:
    node = shutil.which("node")
    assert node, "the live Foxglove test runs Foxglove's client under Node.js: install node 20"
    assert (ROOT / "tests/js/node_modules/@foxglove/ws-protocol").exists(), (
        "Foxglove's client is not installed: `make setup` (npm ci in tests/js)"
    )
    return node


class Lines:
    """A child's merged output, read by a thread; wait_for(pattern) blocks until a line matches
    (an event: no wall-clock wait here, the module's hang guard bounds it) or the child ends."""

    def __init__(self, proc):
        self.proc, self.lines, self.cond = proc, [], threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            with self.cond:
                self.lines.append(line.rstrip("\n"))
                self.cond.notify_all()
        with self.cond:
            self.lines.append(None)  # the end
            self.cond.notify_all()

    def wait_for(self, pattern: str) -> re.Match:
        seen = 0
        with self.cond:
            while True:
                for line in self.lines[seen:]:
                    if line is None:
                        text = "\n".join(x for x in self.lines if x is not None)
                        raise AssertionError(f"ended before a line matching {pattern!r}:\n{text}")
                    match = re.search(pattern, line)
                    if match:
                        return match
                seen = len(self.lines)
                self.cond.wait()

    def text(self) -> str:
        with self.cond:
            return "\n".join(x for x in self.lines if x is not None)


def _server(env, *args):
    """`rrcsim foxglove --port 0 ARGS` (any free port) -> (process, its Lines, url)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "rrc_bringup.cli", "foxglove", "--port", "0", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    out = Lines(proc)
    match = out.wait_for(SERVING.pattern)
    return proc, out, f"{match.group(1)}:{match.group(2)}"


def _client(mode, url, out_path, *topics):
    proc = subprocess.Popen(
        [_node(), str(CLIENT), mode, url, str(out_path), *topics],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    return proc, Lines(proc)


def _bag_schema(tmp_path, msgtype: str) -> str:
    """The ros2msg text the project's bag writer puts in a bag for msgtype (read back with the
    independent mcap reader)."""
    from mcap.reader import make_reader

    from rrc_bags.bag_writer import BagWriter

    bag = tmp_path / f"schema-{msgtype.replace('/', '_')}"
    with BagWriter(bag) as writer:
        writer.add_connection("/x", msgtype, typestore=TYPESTORE)
    with open(next(bag.glob("*.mcap")), "rb") as f:
        (schema,) = make_reader(f).get_summary().schemas.values()
    assert schema.encoding == "ros2msg" and schema.name == msgtype
    return schema.data.decode()


def test_a_client_sees_every_channel_and_can_only_read(tmp_path):
    env = ros_env()
    server, out, url = _server(env)
    try:
        # the default host: this machine only
        assert url.startswith(f"ws://{DEFAULT_HOST}:")
        port = int(url.rsplit(":", 1)[1])
        listening = [
            c.laddr
            for c in psutil.Process(server.pid).net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN
        ]
        assert listening == [(DEFAULT_HOST, port)], listening
        client, said = _client("probe", url, tmp_path / "probe.json")
        assert client.wait() == 0, said.text()
        probe = json.loads((tmp_path / "probe.json").read_text())
        # the foxglove.websocket.v1 protocol, under foxglove-sdk's name for it
        assert probe["subprotocol"] in ("foxglove.sdk.v1", "foxglove.websocket.v1")
        assert probe["serverInfo"]["capabilities"] == []  # no publish, services, parameters
        channels = {c["topic"]: c for c in probe["channels"]}
        assert sorted(channels) == sorted(LIVE_TOPICS)
        for topic, c in channels.items():
            msgtype = GRAPH_TOPICS[topic][0]
            assert (c["encoding"], c["schemaEncoding"], c["schemaName"]) == (
                "cdr",
                "ros2msg",
                msgtype,
            ), topic
            assert c["schema"] == schema_text(msgtype), topic
        for msgtype in {GRAPH_TOPICS[t][0] for t in ("/joint_states", "/tf", "/diagnostics")}:
            assert schema_text(msgtype) == _bag_schema(tmp_path, msgtype)
        # a window, not a door: the client's channel, its message and its service call refused
        refusals = [s["message"] for s in probe["statuses"]]
        assert any("clientPublish" in m for m in refusals), refusals
        assert any(s.get("op") == "serviceCallFailure" for s in probe["statuses"]), refusals
        assert probe["services"] == []
        # and nothing reached the ROS graph: no publisher on the topic the client advertised,
        # once the server's own endpoints are seen (its /rosout publisher)
        done = rclpy_in_test(env)
        try:
            import rclpy

            node = rclpy.create_node("probe_graph")
            while not any(
                i.node_name == "foxglove_server"
                for i in node.get_publishers_info_by_topic("/rosout")
            ):
                rclpy.spin_once(node, timeout_sec=0.1)
            assert node.get_publishers_info_by_topic("/velocity_command") == []
            own = dict(node.get_publisher_names_and_types_by_node("foxglove_server", "/"))
            assert set(own) <= {"/rosout", "/parameter_events"}, own
            node.destroy_node()
        finally:
            done()
    finally:
        stop_nodes([server])


def _decoded(topic: str, msg: dict) -> tuple:
    """(stamp ns, values) of a /joint_states or /tf message as the node client decoded it."""
    if topic == "/joint_states":
        s = msg["header"]["stamp"]
        return s["sec"] * 10**9 + s["nanosec"], (
            msg["name"],
            msg["position"],
            msg["velocity"],
            msg["effort"],
        )
    tf = msg["transforms"]
    s = tf[0]["header"]["stamp"]
    return s["sec"] * 10**9 + s["nanosec"], [
        (
            t["header"]["frame_id"],
            t["child_frame_id"],
            [t["transform"]["translation"][k] for k in "xyz"],
            [t["transform"]["rotation"][k] for k in "xyzw"],
        )
        for t in tf
    ]


def _bagged(topic: str, msg) -> tuple:
    """The same (stamp ns, values) of a message rosbags decoded from the bag."""
    if topic == "/joint_states":
        s = msg.header.stamp
        return s.sec * 10**9 + s.nanosec, (
            list(msg.name),
            msg.position.tolist(),
            msg.velocity.tolist(),
            msg.effort.tolist(),
        )
    s = msg.transforms[0].header.stamp
    return s.sec * 10**9 + s.nanosec, [
        (
            t.header.frame_id,
            t.child_frame_id,
            [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z],
            [t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z]
            + [t.transform.rotation.w],
        )
        for t in msg.transforms
    ]


def _key(topic, stamp, values):
    # /tf has two publishers (the plant's links, the trajectory's tool0_desired): by frames too
    return (topic, stamp) if topic == "/joint_states" else (topic, stamp, values[0][1])


def test_what_a_client_gets_equals_the_recorded_bag(tmp_path):
    env = ros_env()
    server, out, url = _server(env)
    client = None
    try:
        got = tmp_path / "live.jsonl"
        client, said = _client("collect", url, got, "/joint_states", "/tf")
        said.wait_for("^subscribed ")
        # the server reads a topic only once a client subscribed to it: wait for both, so the
        # recorded plant (which starts t = 0 once every reader of its topics is matched) counts
        # this one in
        out.wait_for("subscribed to /joint_states")
        out.wait_for("subscribed to /tf")
        bag = tmp_path / "bag"
        run = subprocess.run(
            [
                sys.executable,
                "-m",
                "rrc_bringup.cli",
                "bringup",
                "--controller",
                "ect",
                "--repetitions",
                "1",
                "--record",
                str(bag),
                "--logs",
                str(tmp_path / "logs"),
                "--json",
                "-",
            ],
            env=env,
            capture_output=True,
            text=True,
        )
        assert run.returncode == 0, run.stderr[-3000:]
        stop_nodes([server])  # closes the connection: the client writes what it got and ends
        assert client.wait() == 0, said.text()
    finally:
        stop_nodes([p for p in (server, client) if p is not None])
    messages, types, _ = bag_messages(bag, ["/joint_states", "/tf"])
    recorded = {}
    for topic, _, raw in messages:
        stamp, values = _bagged(topic, TYPESTORE.deserialize_cdr(raw, types[topic]))
        recorded.setdefault(_key(topic, stamp, values), values)
    counts = {"/joint_states": 0, "/tf": 0}
    for line in got.read_text().splitlines():
        item = json.loads(line)
        stamp, values = _decoded(item["topic"], item["msg"])
        assert int(item["log_time"]) == stamp  # the message's own sim-time stamp, as the bag's
        key = _key(item["topic"], stamp, values)
        assert key in recorded, f"{key} is not in the bag"
        assert values == recorded[key], key  # exactly: the same CDR bytes, decoded twice
        counts[item["topic"]] += 1
    # best effort: a busy host may drop some on the way, never change one
    assert counts["/joint_states"] > 0 and counts["/tf"] > 0, counts
    print(f"live messages equal to the bag's: {counts} of {len(recorded)} recorded")


def test_bringup_runs_the_server_with_the_graph(tmp_path):
    """`rrcsim bringup --foxglove 0`: the server is one more process of the graph (its log and
    CPU figure foxglove_server's), ended with it; the run scores as without it."""
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "rrc_bringup.cli",
            "bringup",
            "--controller",
            "ect",
            "--repetitions",
            "1",
            "--foxglove",
            "0",
            "--logs",
            str(tmp_path / "logs"),
            "--json",
            "-",
        ],
        env=ros_env(),
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    record = json.loads(run.stdout)
    assert record["metrics"] and not record["faults"]
    assert "foxglove_server" in record["cpu_us_per_sim_ms"]
    log = (tmp_path / "logs" / "foxglove_server.log").read_text()
    assert SERVING.search(log) and SERVING.search(log).group(1) == f"ws://{DEFAULT_HOST}", log
    assert "Foxglove server stopped" in log  # bring-up's teardown ended it cleanly
    # port 0: bring-up chose a free one and says which
    said = re.search(r"Foxglove WebSocket (ws://\S+)", run.stderr).group(1)
    assert said == "".join(SERVING.search(log).groups()[:1]) + ":" + SERVING.search(log).group(2)


def test_a_port_in_use_or_a_foreign_host_is_refused_by_name(tmp_path):
    env = ros_env()
    with socket.socket() as taken:
        taken.bind((DEFAULT_HOST, 0))
        taken.listen()
        port = taken.getsockname()[1]
        cases = [
            (["bringup", "--controller", "ect", "--foxglove", str(port)], f"port {port} on"),
            (["foxglove", "--port", str(port)], f"port {port} on"),
            (
                ["bringup", "--controller", "ect", "--foxglove-host", "192.0.2.1", "--foxglove"],
                "192.0.2.1: not an address of this machine",
            ),
            (["foxglove", "--host", "no-such-host.invalid"], "'no-such-host.invalid' does not"),
        ]
        for k, (args, said) in enumerate(cases):
            logs = tmp_path / f"logs{k}"
            extra = ["--logs", str(logs)] if args[0] == "bringup" else []
            run = subprocess.run(
                [sys.executable, "-m", "rrc_bringup.cli", *args, *extra],
                env=env,
                capture_output=True,
                text=True,
            )
            assert run.returncode == 2 and said in run.stderr, (args, run.stderr[-2000:])
            if args[0] == "bringup":
                assert not logs.exists(), args  # refused before any node started


def test_the_shipped_layout_reads_only_served_topics():
    """foxglove/rrcsim.json works against the server unchanged: every graph topic it names, and
    the 3D panel's /tf and /tf_static, is a served channel."""
    named = {p.split(".")[0] for p in message_paths(layout())} | set(
        re.findall(r'"(/[a-z_]+)"', json.dumps(layout()))
    )
    graph = {t for t in named if t in GRAPH_TOPICS} | {"/tf", "/tf_static"}
    assert graph >= {"/robot_description", "/tool_pose", "/desired_pose", "/torque_command"}
    assert graph <= set(LIVE_TOPICS), graph - set(LIVE_TOPICS)
