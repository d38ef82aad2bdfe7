"""Bags of rrcsim runs (rosbag2 as Jazzy writes it: MCAP, metadata v9): topics, QoS, and the
ISO score of a bag alone (`rrcsim score`, `rrcsim info`). Reads bags with rosbags only; the
JointStates of the graph's own layouts are decoded at rrc_ros.ros_wire's offsets
(`joint_state_values`, whose templates are rclpy's serialization), every other message by rosbags.
"""

from __future__ import annotations

import functools
import json
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import yaml
from rosbags.highlevel import AnyReader
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.typesys import Stores, get_typestore

from metrics_node.iso_metrics import quaternion_matrix, score_path
from rrc_description.k1607_reference import JOINT_NAMES
from rrc_ros.messages import MessageError
from rrc_ros.messages import header_stamp_ns as _header_stamp_ns

from .bag_writer import BagWriter

__all__ = [
    "TYPESTORE",
    "qos",
    "GRAPH_TOPICS",
    "UNSTAMPED",
    "BagError",
    "header_stamp_ns",
    "message_stamp_ns",
    "MCAP_MAGIC",
    "bag_messages",
    "JOINT_STATE_LAYOUTS",
    "joint_state_values",
    "info",
    "bag_distro",
    "tick_gaps",
    "TICK_TOPICS",
    "stamp_gaps",
    "recording_losses",
    "swaps",
    "path_errors",
    "segment_scores",
    "score",
    "write_run_bag",
    "recover",
]

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_NEVER = QosTime(sec=9223372036, nsec=854775807)


def qos(depth: int, latched: bool = False) -> Qos:
    """The offered QoS of CONVENTIONS.md, for the bag's metadata."""
    return Qos(
        QosHistory.KEEP_LAST,
        depth,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        _NEVER,
        _NEVER,
        QosLiveliness.AUTOMATIC,
        _NEVER,
        False,
    )


# topic -> (message type, offered QoS)
GRAPH_TOPICS = {
    "/clock": ("rosgraph_msgs/msg/Clock", qos(1)),
    "/joint_states": ("sensor_msgs/msg/JointState", qos(10)),
    "/desired_joint_states": ("sensor_msgs/msg/JointState", qos(10)),
    "/desired_pose": ("geometry_msgs/msg/PoseStamped", qos(10)),
    "/tool_pose": ("geometry_msgs/msg/PoseStamped", qos(10)),
    "/velocity_command": ("sensor_msgs/msg/JointState", qos(10)),
    "/torque_command": ("sensor_msgs/msg/JointState", qos(10)),
    "/torque_demand": ("sensor_msgs/msg/JointState", qos(10)),
    "/run_info": ("std_msgs/msg/String", qos(1, latched=True)),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", qos(10)),
    # the robot state, as robot_state_publisher and tf2_ros offer it (arm_sim_node.ros_robot_state)
    "/robot_description": ("std_msgs/msg/String", qos(1, latched=True)),
    "/tf": ("tf2_msgs/msg/TFMessage", qos(100)),
    "/tf_static": ("tf2_msgs/msg/TFMessage", qos(1, latched=True)),
}
UNSTAMPED = ("/run_info", "/robot_description")  # std_msgs/String: no header


class BagError(ValueError):
    """A bag that cannot be read or scored; the message names the problem."""


def header_stamp_ns(raw: bytes) -> int:
    """rrc_ros.messages.header_stamp_ns, a short message refused as a BagError."""
    try:
        return _header_stamp_ns(raw)
    except MessageError as exc:
        raise BagError(str(exc)) from None


def message_stamp_ns(topic: str, raw: bytes) -> int | None:
    """The sim-time stamp (ns) of a serialized message of one of GRAPH_TOPICS: its header's, a
    tf2_msgs/TFMessage's first transform's (CDR: the sequence length, then that header), None
    for the topics without a stamp (UNSTAMPED) and an empty TFMessage."""
    if topic in UNSTAMPED:
        return None
    if GRAPH_TOPICS.get(topic, ("",))[0] == "tf2_msgs/msg/TFMessage":
        if len(raw) < 8:
            raise BagError(f"{topic}: message of {len(raw)} bytes is too short for a TFMessage")
        order = "little" if raw[1] & 1 else "big"
        if int.from_bytes(raw[4:8], order) == 0:
            return None
        return header_stamp_ns(raw[:4] + raw[8:])
    return header_stamp_ns(raw)


def _open(bag: Path | str) -> AnyReader:
    path = Path(bag)
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    if path.is_dir() and not (path / "metadata.yaml").exists():
        data = sorted(path.glob("*.mcap"))
        if data:
            size = sum(f.stat().st_size for f in data)
            raise BagError(
                f"{path}: recording was cut short (no metadata.yaml: the recorder was killed "
                f"before it closed the bag; "
                f"{size} bytes of MCAP data in {', '.join(f.name for f in data)}); "
                f"`rrcsim recover {path} --out NEW` keeps its complete chunks"
            )
        raise BagError(f"{path}: not a bag (no metadata.yaml)")
    for data in sorted(path.glob("*.mcap")) if path.is_dir() else ():
        _check_mcap_ends(path, data)
    try:
        reader = AnyReader([path], default_typestore=TYPESTORE)
        reader.open()
    except Exception as exc:  # rosbags raises several types for damaged bags
        raise BagError(f"{path}: cannot read bag ({type(exc).__name__}: {exc})") from exc
    return reader


MCAP_MAGIC = b"\x89MCAP0\r\n"  # an MCAP file starts and ends with it (MCAP spec, "Magic")


def _check_mcap_ends(bag: Path, data: Path) -> None:
    """An MCAP file without its end magic was cut short (the recorder or the disk stopped before
    it closed the file); one without the start magic is not MCAP."""
    size = data.stat().st_size
    with open(data, "rb") as f:
        head = f.read(len(MCAP_MAGIC))
        f.seek(max(size - len(MCAP_MAGIC), 0))
        tail = f.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        raise BagError(
            f"{bag}: {data.name} is not an MCAP file (it does not start with the MCAP magic)"
        )
    if size < 2 * len(MCAP_MAGIC) or tail != MCAP_MAGIC:
        raise BagError(
            f"{bag}: recording was cut short ({data.name} ends after {size} bytes without the "
            f"MCAP end magic); "
            f"`rrcsim recover {bag} --out NEW` keeps its complete chunks"
        )


def _bag_name(bag) -> Path | str:
    """What a message names: the bag's path, also of a reader given for it."""
    return bag.paths[0] if isinstance(bag, AnyReader) else bag


@contextmanager
def _reading(bag):
    """An open reader of `bag` (or the reader given); any failure while reading a damaged bag
    becomes a BagError that names the bag."""
    reader = bag if isinstance(bag, AnyReader) else _open(bag)
    try:
        yield reader
    except BagError:
        raise
    except Exception as exc:  # a chunk or message damaged inside an otherwise whole file
        raise BagError(
            f"{_bag_name(bag)}: damaged bag, cannot read its messages "
            f"({type(exc).__name__}: {exc})"
        ) from exc
    finally:
        if reader is not bag:
            reader.close()


def bag_messages(
    bag: Path | str, topics: list[str] | None = None
) -> tuple[list[tuple[str, int, bytes]], dict, dict]:
    """Every message of `topics` (default all) as (topic, timestamp ns, serialized bytes) in
    time order, /run_info first; with each topic's type and its publishers' offered QoS. `bag`:
    a path, or an open reader (as every reading function here takes)."""
    with _reading(bag) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        missing = sorted(set(topics or ()) - {c.topic for c in conns})
        if missing:
            raise BagError(f"{_bag_name(bag)}: no topic {', '.join(missing)} in the bag")
        types = {c.topic: c.msgtype for c in conns}
        offered = {c.topic: list(getattr(c.ext, "offered_qos_profiles", []) or []) for c in conns}
        out = [
            (conn.topic, ts, bytes(raw))
            for conn, ts, raw in (reader.messages(connections=conns) if conns else ())
        ]
    out.sort(key=lambda m: (m[0] != "/run_info", m[1]))
    return out, types, offered


# the fields the graph's publishers send in their JointStates (rrc_ros.ros_wire.JointStateWire in
# arm_sim_node, torque_loop_node, ct_controller_node and trajectory_node): /joint_states carries
# all three, a command or /desired_joint_states one
JOINT_STATE_LAYOUTS = (
    ("position", "velocity", "effort"),
    ("position",),
    ("velocity",),
    ("effort",),
)


@functools.lru_cache(maxsize=None)
def _joint_state_wire(fields: tuple[str, ...]):
    from rrc_ros.ros_wire import JointStateWire  # rclpy's serialization makes its template

    return JointStateWire(fields)


def joint_state_values(
    raws: list[bytes], fields: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The `fields` of serialized sensor_msgs/JointStates, at once for those of a layout of
    JOINT_STATE_LAYOUTS that carries them (joint_1..joint_7, 7 values a field: ros_wire's
    read_many): (decoded (n,) bool, header stamps ns (n,), {field: (n, 7) float64}). The rows of
    the others are not decoded: another publisher's layout, a damaged message, are for rosbags'
    deserializer and the caller's checks, as any message."""
    n = len(raws)
    done = np.zeros(n, dtype=bool)
    stamps = np.zeros(n, dtype=np.int64)
    values = {f: np.zeros((n, len(JOINT_NAMES))) for f in fields}
    for layout in JOINT_STATE_LAYOUTS:
        left = np.flatnonzero(~done)
        if not len(left):
            break
        if not set(fields) <= set(layout):
            continue
        wire = _joint_state_wire(layout)
        ok, st, vals = wire.read_many([raws[i] for i in left])
        # rclpy reads trailing padding of up to 7 bytes, rosbags up to 3: refused by rosbags
        ok &= np.fromiter((len(raws[i]) for i in left), dtype=np.int64) <= wire.size + 3
        at = left[ok]
        done[at] = True
        stamps[at] = st[ok]
        for f in fields:
            values[f][at] = vals[f][ok]
    return done, stamps, values


def info(bag: Path | str) -> dict:
    """Topics with types and counts, duration, rates, and the run description."""
    with _reading(bag) as reader:
        duration = (reader.end_time - reader.start_time) / 1e9 if reader.message_count else 0.0
        topics = {}
        for c in reader.connections:
            t = topics.setdefault(c.topic, {"type": c.msgtype, "count": 0})
            t["count"] += c.msgcount
        for t in topics.values():
            t["rate_hz"] = t["count"] / duration if duration > 0 else None
        run_info = _run_info(reader, required=False)
        return {
            "path": str(bag),
            "duration_s": duration,
            "messages": reader.message_count,
            "topics": topics,
            "run_info": run_info,
            "swaps": swaps(reader),
            "gaps": tick_gaps(reader),
            "recording": recording_losses(bag),
            "ros_distro": bag_distro(bag),
        }


def bag_distro(bag: Path | str) -> str | None:
    """The ROS 2 distribution the bag's metadata names (rosbag2's ros_distro)."""
    meta = yaml.safe_load((Path(bag) / "metadata.yaml").read_text()).get(
        "rosbag2_bagfile_information", {}
    )
    return meta.get("ros_distro")


def tick_gaps(reader: AnyReader) -> dict:
    """Missing ticks of the topics the plant publishes every tick (/clock, /joint_states), from
    the bag's own stamps (`stamp_gaps`); a bag without /clock (headless) has no tick grid."""
    stamps = {}
    for topic in TICK_TOPICS:
        conns = [c for c in reader.connections if c.topic == topic]
        if conns:
            stamps[topic] = [ts for _, ts, _ in reader.messages(connections=conns)]
    return stamp_gaps(stamps) if "/clock" in stamps else {}


TICK_TOPICS = (
    "/clock",
    "/joint_states",
)  # published every plant tick: a skipped stamp is a lost message


def stamp_gaps(stamps: dict) -> dict:
    """{topic: stamps ns} of the tick topics -> {topic: {"missing": n, "spans_s": [[last s, next s,
    n], ...]}} for the topics with missing ticks. The tick is /clock's smallest step (1 ms from the
    plant, 10 ms from `rrcsim replay --clock 100`); a re-sent stamp is no gap."""
    clock = np.unique(np.asarray(stamps.get("/clock", ()), dtype=np.int64))
    if len(clock) < 2:
        return {}
    tick = int(np.diff(clock).min())
    out = {}
    for topic, values in stamps.items():
        st = np.unique(np.asarray(values, dtype=np.int64))
        steps = np.diff(st)
        jumps = np.nonzero(steps > tick)[0]
        if len(jumps):
            spans = [
                [int(st[i]) / 1e9, int(st[i + 1]) / 1e9, int(steps[i] // tick - 1)] for i in jumps
            ]
            out[topic] = {"missing": int(sum(sp[2] for sp in spans)), "spans_s": spans[:20]}
    return out


def recording_losses(bag: Path | str) -> dict | None:
    """What the live recorder counted as lost (ros_recorder: DDS message-lost events, missing
    ticks), from the bag's metadata custom_data; None for a bag it did not write."""
    meta = yaml.safe_load((Path(bag) / "metadata.yaml").read_text()).get(
        "rosbag2_bagfile_information", {}
    )
    raw = (meta.get("custom_data") or {}).get("rrcsim.recording")
    return json.loads(raw) if raw else None


def _run_info(reader: AnyReader, required: bool = True) -> dict | None:
    conns = [c for c in reader.connections if c.topic == "/run_info"]
    # (an empty connection list means "every connection" to rosbags: check first)
    for conn, _, raw in reader.messages(connections=conns) if conns else ():
        return yaml.safe_load(reader.deserialize(raw, conn.msgtype).data)
    if required:
        raise BagError(
            "bag has no /run_info: it does not say which path it ran, so it cannot be scored"
        )
    return None


def _path_samples(reader: AnyReader) -> tuple[dict, list[int], dict]:
    """The run description, the control instants (ns) of the path, and the commanded and actual
    poses at each: {topic: {stamp: (p m, R)}}. Raises BagError for a bag that cannot be scored."""
    run = _run_info(reader)
    if not isinstance(run, dict):
        raise BagError(
            f"/run_info is not a mapping ({type(run).__name__}): not a run of this robot's ISO "
            f"test"
        )
    for key in ("hc_s", "segments", "circle_points", "repetitions"):
        if key not in run:
            raise BagError(f"/run_info lacks {key!r}: not a run of this robot's ISO test")
    seg = run["segments"]
    if not (
        isinstance(seg, dict)
        and all(
            isinstance(seg.get(k), list)
            and len(seg[k]) == 2
            and all(isinstance(i, int) for i in seg[k])
            for k in ("edge1", "corner", "circle")
        )
    ):
        raise BagError(
            f"/run_info segments {seg!r}: expected edge1, corner and circle as [start, stop) "
            f"sample ranges"
        )
    for key in ("circle_points", "repetitions"):
        if isinstance(run[key], bool) or not isinstance(run[key], int) or run[key] < 1:
            raise BagError(f"/run_info {key} = {run[key]!r}: expected an integer >= 1")
    if (
        isinstance(run["hc_s"], bool)
        or not isinstance(run["hc_s"], (int, float))
        or not run["hc_s"] > 0
        or not np.isfinite(run["hc_s"])
    ):
        raise BagError(f"/run_info hc_s = {run['hc_s']!r}: expected a positive period in s")
    states = [c for c in reader.connections if c.topic == "/joint_states"]
    for conn, _, raw in reader.messages(connections=states) if states else ():
        names = list(reader.deserialize(raw, conn.msgtype).name)
        if names != list(JOINT_NAMES):
            raise BagError(f"/joint_states names {names}: a bag of another robot")
        break
    period = int(round(run["hc_s"] * 1e9))
    need = run["segments"]["circle"][0] + run["circle_points"] * run["repetitions"]
    poses = {"/desired_pose": {}, "/tool_pose": {}}
    conns = [c for c in reader.connections if c.topic in poses]
    for conn, _, raw in reader.messages(connections=conns) if conns else ():
        msg = reader.deserialize(raw, conn.msgtype)
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        p, o = msg.pose.position, msg.pose.orientation
        poses[conn.topic][stamp] = (
            np.array([p.x, p.y, p.z]),
            quaternion_matrix(o.x, o.y, o.z, o.w),
        )
    stamps = [k * period for k in range(need)]
    missing = [
        t for t in ("/desired_pose", "/tool_pose") if any(s not in poses[t] for s in stamps)
    ]
    if missing:
        got = min(len(poses[t]) for t in missing)
        raise BagError(
            f"bag is incomplete: {', '.join(missing)} has {got} of the {need} path samples (cut "
            f"short or a run that tripped)"
        )
    return run, stamps, poses


def _path_arrays(bag: Path | str) -> tuple[dict, list[int], tuple[np.ndarray, ...]]:
    """The run description, the path's control instants (ns) and, at each, the commanded and
    actual positions (m) and rotations: (p_cmd, p_act, r_cmd, r_act)."""
    with _reading(bag) as reader:
        run, stamps, poses = _path_samples(reader)
    cmd = [poses["/desired_pose"][s] for s in stamps]
    act = [poses["/tool_pose"][s] for s in stamps]
    return (
        run,
        stamps,
        (
            np.array([c[0] for c in cmd]),
            np.array([a[0] for a in act]),
            np.array([c[1] for c in cmd]),
            np.array([a[1] for a in act]),
        ),
    )


def swaps(bag_or_reader) -> list[dict]:
    """The controller swaps the plant reported on /diagnostics: t_s, from, to, result, reason."""
    with _reading(bag_or_reader) as reader:
        out = []
        conns = [c for c in reader.connections if c.topic == "/diagnostics"]
        for conn, _, raw in reader.messages(connections=conns) if conns else ():
            for st in reader.deserialize(raw, conn.msgtype).status:
                if st.name == "arm_sim_node" and st.message.startswith("controller swap"):
                    v = {kv.key: kv.value for kv in st.values}
                    out.append(
                        {
                            "t_s": float(v["t_s"]),
                            "from": v["from"],
                            "to": v["to"],
                            "result": v["result"],
                            "reason": v["reason"],
                        }
                    )
        return out


def path_errors(bag: Path | str) -> dict:
    """Per control instant of the path: t_s (s), translation error (mm) and orientation error
    (10^-3 rad) between /desired_pose and /tool_pose."""
    from metrics_node.iso_metrics import orientation_error

    run, stamps, (p_cmd, p_act, r_cmd, r_act) = _path_arrays(bag)
    err_t = np.linalg.norm(p_cmd - p_act, axis=1) * 1e3
    err_o = orientation_error(r_cmd, r_act) * 1e3
    return {"t_s": np.array(stamps) / 1e9, "T_mm": err_t, "O_mrad": err_o, "run_info": run}


def segment_scores(bag: Path | str) -> list[dict]:
    """Tracking per controller segment of a run with swaps: RMS and max of the translation (mm)
    and orientation (10^-3 rad) errors over the segment's control instants (segments do not
    align with the ISO circles, so these are not the ISO L2/Linf)."""
    errors = path_errors(bag)
    done = [s for s in swaps(bag) if s["result"] == "ok"]
    t = errors["t_s"]
    bounds = [(errors["run_info"].get("controller", "?"), -np.inf)] + [
        (s["to"], s["t_s"]) for s in done
    ]
    out = []
    for k, (name, start) in enumerate(bounds):
        end = bounds[k + 1][1] if k + 1 < len(bounds) else np.inf
        sel = (t >= start) & (t < end)
        if not sel.any():
            continue
        et, eo = errors["T_mm"][sel], errors["O_mrad"][sel]
        out.append(
            {
                "controller": name,
                "from_s": float(t[sel][0]),
                "to_s": float(t[sel][-1]),
                "samples": int(sel.sum()),
                "rms_T_mm": float(np.sqrt(np.mean(et**2))),
                "max_T_mm": float(et.max()),
                "rms_O_mrad": float(np.sqrt(np.mean(eo**2))),
                "max_O_mrad": float(eo.max()),
            }
        )
    return out


def score(bag: Path | str) -> dict:
    """The five ISO measures from the bag's /run_info, /desired_pose and /tool_pose alone."""
    from metrics_node.iso_metrics import MetricsError

    run, _, samples = _path_arrays(bag)
    try:
        return score_path(*samples, run["segments"], run["circle_points"], run["repetitions"])
    except MetricsError as exc:
        raise BagError(f"{bag}: cannot be scored: {exc}") from exc


def write_run_bag(path: Path | str, run) -> Path:
    """A bag (MCAP, v9) of a headless `iso_run.IsoRun` at its command instants: /run_info,
    /desired_pose, /tool_pose (FK of the resolver angles) and /joint_states, stamped on sim time.
    """
    import pinocchio as pin

    from rrc_description.robot_model import build_model, tool_pose

    ts = TYPESTORE
    String = ts.types["std_msgs/msg/String"]
    Pose = ts.types["geometry_msgs/msg/PoseStamped"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    Point, Quaternion, PoseT = (
        ts.types[f"geometry_msgs/msg/{n}"] for n in ("Point", "Quaternion", "Pose")
    )
    JointState = ts.types["sensor_msgs/msg/JointState"]
    path_obj = run.path
    info_text = yaml.safe_dump(
        {
            "path": "ISO 9283 corner + circle",
            "hc_s": path_obj.spec.hc_s,
            "repetitions": path_obj.spec.repetitions,
            "controller": run.controller,
            "case": run.case,
            "q_start": [float(v) for v in path_obj.q[0]],
            "segments": {k: list(v) for k, v in path_obj.segment_ranges.items()},
            "circle_points": path_obj.spec.circle_points,
            "duration_s": path_obj.duration_s,
        }
    )
    model = build_model()
    data = model.createData()
    out = Path(path)
    with BagWriter(out) as writer:
        conns = {
            t: writer.add_connection(
                t, GRAPH_TOPICS[t][0], typestore=ts, offered_qos_profiles=[GRAPH_TOPICS[t][1]]
            )
            for t in ("/run_info", "/desired_pose", "/tool_pose", "/joint_states")
        }
        writer.write(
            conns["/run_info"], 0, ts.serialize_cdr(String(data=info_text), "std_msgs/msg/String")
        )
        log = run.result.log
        for k, (t, q, qd, tq) in enumerate(zip(log["t"], log["q"], log["qd"], log["ts"])):
            ns = int(round(t * 1e9))
            header = Header(
                stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                frame_id="base_link",
            )
            idx = min(k, len(path_obj.p_m) - 1)
            cmd = PoseT(
                position=Point(*map(float, path_obj.p_m[idx])),
                orientation=Quaternion(0.0, 0.0, 0.0, 1.0),
            )
            pose = tool_pose(model, data, q)
            quat = pin.Quaternion(pose.rotation)
            act = PoseT(
                position=Point(*map(float, pose.translation)),
                orientation=Quaternion(quat.x, quat.y, quat.z, quat.w),
            )
            writer.write(
                conns["/desired_pose"],
                ns,
                ts.serialize_cdr(Pose(header=header, pose=cmd), "geometry_msgs/msg/PoseStamped"),
            )
            writer.write(
                conns["/tool_pose"],
                ns,
                ts.serialize_cdr(Pose(header=header, pose=act), "geometry_msgs/msg/PoseStamped"),
            )
            js = JointState(
                header=header,
                name=list(JOINT_NAMES),
                position=np.asarray(q, float),
                velocity=np.asarray(qd, float),
                effort=np.asarray(tq, float),
            )
            writer.write(
                conns["/joint_states"], ns, ts.serialize_cdr(js, "sensor_msgs/msg/JointState")
            )
    return out


def recover(bag: Path | str, out: Path | str) -> dict:
    """A new, complete bag from one cut short (no metadata.yaml): every message of its complete
    MCAP chunks, read sequentially with the `mcap` reader up to the damage. Returns counts per
    topic and where the data ended."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    src = Path(bag)
    files = sorted(src.glob("*.mcap")) if src.is_dir() else []
    if not files:
        raise BagError(f"{src}: no MCAP file to recover")
    if Path(out).exists():
        raise BagError(f"{out} exists; a bag is never overwritten")
    schemas, channels, messages, stopped = {}, {}, [], "end of data"
    with open(files[0], "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
                elif isinstance(record, Message) and record.channel_id in channels:
                    messages.append((record.channel_id, record.log_time, record.data))
        except Exception as exc:  # the cut: a partial record or chunk
            stopped = f"{type(exc).__name__} at the cut"
    counts: dict[str, int] = {}
    with BagWriter(Path(out)) as writer:
        conns = {}
        for cid, (topic, msgtype) in channels.items():
            offered = [GRAPH_TOPICS[topic][1]] if topic in GRAPH_TOPICS else []
            conns[cid] = writer.add_connection(
                topic, msgtype, typestore=TYPESTORE, offered_qos_profiles=offered
            )
        for cid, stamp, data in messages:
            writer.write(conns[cid], stamp, data)
            counts[channels[cid][0]] = counts.get(channels[cid][0], 0) + 1
    return {"bag": str(out), "messages": counts, "stopped": stopped}
