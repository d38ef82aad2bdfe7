"""Property-based tests (hypothesis, issue 10) of the input gates: the plant's command and desired
gates, the plant's own command check, the bag reader and the parameter loaders. Arbitrary
lengths, names, NaN/Inf, huge values, stamps, truncated and corrupted files never raise anything
but a named refusal, and a refused input leaves the plant's state untouched.

Deterministic (tests/conftest.py: profile "ci", derandomized, no database); the node-level gates
are called in-process (no DDS traffic), as the node's callbacks would be."""

import math
import os
import re
import shutil

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from rrc_description.k1607_reference import JOINT_NAMES

NAMES = list(JOINT_NAMES)
floats = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, 1e308, -1e308, 5e-324, 1e6, -1e6]
)
# the well-formed case is drawn often (one_of picks its branches about evenly), so both outcomes
# are exercised
names = (
    st.just(NAMES)
    | st.just(NAMES)
    | st.lists(st.sampled_from(NAMES + ["j1", "", "joint_0", "joint_8"]), max_size=9)
    | st.permutations(NAMES)
)
values = st.lists(floats, min_size=0, max_size=9) | st.lists(
    st.floats(-50, 50), min_size=7, max_size=7
)
stamps = (
    st.tuples(st.integers(-(2**31), 2**31 - 1), st.integers(0, 2**32 - 1))
    | st.sampled_from([(0, 0), (0, 25_000_000), (0, 1)])
    | st.just((0, 0))
)
FAST = settings(
    max_examples=60,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.fixture(scope="module")
def plant_node():
    """An arm_sim_node built in-process at rest at the start posture, lockstep, at t = 0."""
    import rclpy

    from arm_sim_node.arm_sim_node import ArmSimNode
    from conftest import ros_env
    from trajectory_node.joint_path import START_POSTURE

    env = ros_env()
    old = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    os.environ.update({k: env[k] for k in old})
    rclpy.init(args=["arm_sim_node"])
    try:
        node = ArmSimNode()
        node.q_start = np.array(START_POSTURE, dtype=float)
        node.plant.reset(node.q_start)
        yield node
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
        for k, v in old.items():
            os.environ.pop(k, None) if v is None else os.environ.__setitem__(k, v)


def _msg(name, vals, stamp, field):
    from sensor_msgs.msg import JointState

    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.name = list(name)
    setattr(m, field, [float(v) for v in vals])
    return m


def _snapshot(plant):
    return plant.x.copy(), plant.t, plant.fault, plant._u.copy()


def _same(plant, snap):
    x, t, fault, u = snap
    np.testing.assert_array_equal(plant.x, x)
    np.testing.assert_array_equal(plant._u, u)
    assert plant.t == t and plant.fault is fault


@FAST
@given(
    name=names,
    vals=values,
    stamp=stamps,
    topic=st.sampled_from(["/torque_command", "/velocity_command"]),
)
def test_command_gate_refuses_by_name_and_never_touches_the_plant(
    plant_node, name, vals, stamp, topic
):
    from rclpy.serialization import serialize_message

    node = plant_node
    node.gate.pending.clear()
    before, snap = node.gate.rejected, _snapshot(node.plant)
    # as it comes off the wire (serialized); never raises
    node._on_command(serialize_message(_msg(name, vals, stamp, "effort")), topic)
    _same(node.plant, snap)
    stamp_ns = stamp[0] * 1_000_000_000 + stamp[1]
    valid = (
        topic == "/torque_command"
        and list(name) == NAMES
        and len(vals) == 7
        and all(math.isfinite(v) for v in vals)
        and stamp_ns == 0
    )
    event("taken" if valid else "refused")
    if valid:
        assert node.gate.rejected == before and list(node.gate.pending) == [0]
        np.testing.assert_array_equal(node.gate.pending[0], vals)
    else:
        assert node.gate.rejected == before + 1 and not node.gate.pending
        why = node.gate.rejections[-1]
        assert why.startswith("command refused: ") and re.search(
            r"/velocity_command while|joint names|effort has \d+ values|not finite at joint_\d|in "
            r"the future|in the past",
            why,
        ), why


@FAST
@given(name=names, vals=values, stamp=stamps)
def test_desired_gate_refuses_by_name_and_never_touches_the_plant(plant_node, name, vals, stamp):
    node = plant_node
    node.gate.targets.clear()
    before, snap = node.gate.rejected, _snapshot(node.plant)
    node._on_desired(_msg(name, vals, stamp, "position"))
    _same(node.plant, snap)
    stamp_ns = stamp[0] * 1_000_000_000 + stamp[1]
    if list(name) == NAMES and len(vals) == 7 and stamp_ns == -1:
        assert (
            node.gate.rejected == before and not node.gate.targets
        )  # the instant last checked, re-sent: nothing new
    elif (
        list(name) == NAMES and len(vals) == 7 and 0 <= stamp_ns <= node.hc_ns
    ):  # kept for plant.check_targets, NaN/Inf included: the plant is at t = 0 and takes the
        # angles of the next control instant too (the trajectory publishes one instant ahead)
        assert node.gate.rejected == before and list(node.gate.targets) == [stamp_ns]
    else:
        assert node.gate.rejected == before + 1 and not node.gate.targets
        assert re.match(
            r"desired joint angles refused: (joint names|position has \d+ values|stamp .* in the "
            r"(future|past))",
            node.gate.rejections[-1],
        ), node.gate.rejections[-1]


@FAST
@given(
    cmd=st.lists(floats, min_size=7, max_size=7), target=st.lists(floats, min_size=7, max_size=7)
)
def test_plant_checks_refuse_with_a_named_fault(drives, cmd, target):
    """Past the gate: the plant's own checks (command bounds, targets) fault naming joint and
    limit, before the arm moves (a fault only brakes it)."""
    from arm_sim_node.plant import FlexibleArmPlant
    from trajectory_node.joint_path import START_POSTURE

    plant = _PLANT.setdefault("p", FlexibleArmPlant(drives))
    plant.reset(np.array(START_POSTURE))
    q0 = plant.x[:7].copy()
    fault = plant.check_targets(np.array(target))
    lim = plant.limits
    inside = all(math.isfinite(v) for v in target) and np.all(
        (np.array(target) >= lim.q_min) & (np.array(target) <= lim.q_max)
    )
    assert (fault is None) == bool(inside)
    if fault is not None:
        assert (
            re.match(r"t=0\.0000 s: joint_\d: (non-finite )?desired joint angle", fault.message)
            and plant.fault is fault
        )
        np.testing.assert_array_equal(plant.x[:7], q0)
        return
    fault = plant.step(np.array(cmd))
    ok = all(math.isfinite(v) for v in cmd) and np.all(np.abs(cmd) <= lim.bound("torque"))
    if not ok:
        assert fault is not None and re.match(
            r"t=0\.0000 s: joint_\d: (non-finite )?commanded torque", fault.message
        )
        np.testing.assert_array_equal(
            plant.x[:7], q0
        )  # refused before the step: the arm did not move


_PLANT: dict = {}


# ------------------------------------------------------------------------------------- bags
@pytest.fixture(scope="module")
def small_bag(tmp_path_factory):
    """A small rosbag2 MCAP bag of the graph's types: /run_info, /joint_states, /tool_pose,
    /desired_pose."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from rrc_bags.bag_tools import GRAPH_TOPICS, TYPESTORE

    ts = TYPESTORE
    Header, Time = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    JointState, String = ts.types["sensor_msgs/msg/JointState"], ts.types["std_msgs/msg/String"]
    Pose, PoseT = ts.types["geometry_msgs/msg/PoseStamped"], ts.types["geometry_msgs/msg/Pose"]
    Point, Quat = ts.types["geometry_msgs/msg/Point"], ts.types["geometry_msgs/msg/Quaternion"]
    out = tmp_path_factory.mktemp("small") / "bag"
    info = {
        "hc_s": 0.025,
        "segments": {"edge1": [0, 1], "corner": [1, 2], "circle": [2, 4]},
        "circle_points": 2,
        "repetitions": 1,
        "controller": "ect",
    }
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = {
            t: w.add_connection(
                t, GRAPH_TOPICS[t][0], typestore=ts, offered_qos_profiles=[GRAPH_TOPICS[t][1]]
            )
            for t in ("/run_info", "/joint_states", "/tool_pose", "/desired_pose")
        }
        w.write(
            c["/run_info"],
            0,
            ts.serialize_cdr(String(data=yaml.safe_dump(info)), "std_msgs/msg/String"),
        )
        for k in range(4):
            ns = k * 25_000_000
            h = Header(stamp=Time(sec=0, nanosec=ns), frame_id="base_link")
            js = JointState(
                header=h,
                name=NAMES,
                position=np.full(7, 0.1 * k),
                velocity=np.zeros(7),
                effort=np.zeros(7),
            )
            w.write(c["/joint_states"], ns, ts.serialize_cdr(js, "sensor_msgs/msg/JointState"))
            for topic, dx in (("/tool_pose", 0.001), ("/desired_pose", 0.0)):
                pose = Pose(
                    header=h,
                    pose=PoseT(
                        position=Point(0.1 * k + dx, 0.0, 1.0),
                        orientation=Quat(0.0, 0.0, 0.0, 1.0),
                    ),
                )
                w.write(c[topic], ns, ts.serialize_cdr(pose, "geometry_msgs/msg/PoseStamped"))
    return out


def _read_all(bag):
    """Every reader of the CLI on one bag: each returns or raises BagError, nothing else."""
    from rrc_bags.bag_tools import BagError, bag_messages, info, score, swaps

    for read in (info, score, bag_messages, swaps):
        try:
            read(bag)
        except BagError as exc:
            assert str(exc), read
            assert "Traceback" not in str(exc)


def test_small_bag_reads(small_bag, tmp_path):
    from rrc_bags.bag_tools import info, score

    assert info(small_bag)["messages"] == 13
    assert score(small_bag)["L2_T_mm"] == pytest.approx(
        1.0
    )  # the tool 1 mm off the path throughout
    # found by the property test: a /run_info without the ISO segments was a KeyError in the scorer
    assert "segments" in info(small_bag)["run_info"]


@settings(max_examples=40, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    cut=st.integers(0, 100_000),
    edits=st.lists(
        st.tuples(st.integers(0, 100_000), st.binary(min_size=1, max_size=8)), max_size=4
    ),
)
def test_bag_reader_refuses_cut_and_corrupted_bags_by_name(
    small_bag, tmp_path_factory, cut, edits
):
    from rrc_bags.bag_tools import BagError, score

    bag = tmp_path_factory.mktemp("damaged") / "bag"
    shutil.copytree(small_bag, bag)
    mcap = next(bag.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    for at, blob in edits:
        at %= len(data)
        data[at : at + len(blob)] = blob
    cut %= len(data) + 1
    if cut:
        del data[len(data) - cut :]
    mcap.write_bytes(bytes(data))
    from rrc_bags.bag_tools import MCAP_MAGIC

    if (
        cut and data[:8] == MCAP_MAGIC
    ):  # any cut loses the end magic: named as cut short, with the way out
        with pytest.raises(BagError, match=r"recording was cut short .*rrcsim recover"):
            score(bag)
    _read_all(bag)


@settings(max_examples=30, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    text=st.text(max_size=200)
    | st.sampled_from(["", "rosbag2_bagfile_information: 3\n", "- a\n- b\n", "x: [unclosed\n"])
)
def test_bag_reader_refuses_a_bad_metadata_file_by_name(small_bag, tmp_path_factory, text):
    bag = tmp_path_factory.mktemp("meta") / "bag"
    shutil.copytree(small_bag, bag)
    (bag / "metadata.yaml").write_text(text)
    _read_all(bag)


# ------------------------------------------------------------------------------ parameters
param_names = st.sampled_from(
    [
        "watchdog_timeout_s",
        "tick_s",
        "mode",
        "kc_scale",
        "dac_bits",
        "duration_s",
        "swap_plan",
        "payload_scale",
        "limits_file",
        "switch_controllers",
        "recorder_lag_s",
        "no_such_param",
        "watchdog_timeot_s",
        "Mode",
    ]
) | st.from_regex(r"[a-z][a-z0-9_]{0,20}", fullmatch=True)
param_values = (
    st.floats(allow_nan=True, allow_infinity=True)
    | st.integers(-(2**63), 2**63 - 1)
    | st.booleans()
    | st.text(max_size=12)
    | st.sampled_from(["lockstep", "realtime", "beam", "ect", "1.5:pd", "/nope.yaml"])
    | st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=9)
    | st.lists(st.sampled_from(["1.0:ect", "x:pd", "2.0:nope", ""]), min_size=1, max_size=3)
)


good_params = st.sampled_from(
    [
        ("watchdog_timeout_s", 1.5),
        ("mode", "realtime"),
        ("kc_scale", [1.1] * 7),
        ("dac_bits", 12),
        ("duration_s", 3.0),
        ("payload_scale", 1.0),
        ("swap_plan", ["1.0:ect"]),
        ("switch_controllers", True),
        ("recorder_lag_s", 0.1),
        ("tick_s", 0.0005),
        ("require_pose_subscriber", True),
    ]
)


def _yaml_value(v):
    if isinstance(v, float) and not math.isfinite(v):
        return ".nan" if math.isnan(v) else (".inf" if v > 0 else "-.inf")
    if isinstance(v, list):
        return "[" + ", ".join(_yaml_value(x) for x in v) + "]"
    return yaml.safe_dump(v, default_flow_style=True).strip().removesuffix("...").strip()


@settings(max_examples=50, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    params=st.lists(
        good_params | good_params | st.tuples(param_names, param_values), max_size=4
    ).map(dict)
)
def test_parameter_file_is_taken_or_refused_naming_node_and_parameter(tmp_path_factory, params):
    """arm_sim_node's table through rcl's own parameter-file parser: an unknown name, a wrong type,
    NaN/Inf, a value out of range or a bad file is refused in one line naming the node and the
    parameter; a good file sets exactly its values."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    from arm_sim_node.arm_sim_node import PARAMETERS
    from rrc_description.validation import ParameterError
    from rrc_ros.ros_parameters import NodeParameters, refuse_unknown

    path = tmp_path_factory.mktemp("params") / "p.yaml"
    body = "".join(f"    {k}: {_yaml_value(v)}\n" for k, v in params.items())
    path.write_text("arm_sim_node:\n  ros__parameters:\n" + (body or "    {}\n"))
    ctx = Context()
    try:
        rclpy.init(args=["x", "--ros-args", "--params-file", str(path)], context=ctx, domain_id=0)
    except RuntimeError as exc:  # rcl cannot parse it (run_node prints its first line, exit 2)
        event("rcl refused the file")
        assert "params file" in str(exc).splitlines()[0]
        return
    try:
        node = Node("arm_sim_node", context=ctx, start_parameter_services=False)
        try:
            p = NodeParameters(node, PARAMETERS)
            refuse_unknown(node)
        except ParameterError as exc:
            text = str(exc)
            assert "\n" not in text and text.startswith("arm_sim_node: ")
            event(
                "refused: " + text.split(" refused: ")[-1].split(";")[0][:30]
                if " refused: " in text
                else "refused: unknown name"
            )
            named = re.match(
                r"arm_sim_node: (parameter (\S+) = |unknown parameters? ([^\s;,(]+))", text
            )
            assert named and (named.group(2) or named.group(3)) in params, text
            return
        finally:
            node.destroy_node()
        event("taken")
        table = {t.name for t in PARAMETERS}
        assert set(params) <= table | {"use_sim_time", "start_type_description_service"}
        for k, v in params.items():
            if k in table:
                got = p[k]
                assert (list(got) if not isinstance(got, (str, bool, int, float)) else got) == v
    finally:
        rclpy.try_shutdown(context=ctx)


drive_keys = st.sampled_from(
    ["Kc", "Jm", "N", "q_min", "q_max", "v_max", "tau_max", "T1", "T2", "Kf", "Bl", "Kcc", "nope"]
)
drive_values = (
    st.floats(allow_nan=True, allow_infinity=True)
    | st.integers()
    | st.text(max_size=8)
    | st.none()
    | st.lists(st.integers(), max_size=3)
    | st.booleans()
)


@settings(max_examples=80)
@given(
    edits=st.lists(
        st.tuples(st.sampled_from([f"joint_{i}" for i in range(1, 9)]), drive_keys, drive_values),
        min_size=1,
        max_size=3,
    )
)
def test_drive_file_loader_refuses_by_joint_and_key(edits, tmp_path_factory):
    from rrc_description.drive_params import DRIVES_PATH, load_drives
    from rrc_description.validation import ParameterError

    raw = yaml.safe_load(DRIVES_PATH.read_text())
    for joint, key, value in edits:
        raw.setdefault(joint, {})[key] = value
    path = tmp_path_factory.mktemp("drives") / "drives.yaml"
    path.write_text(yaml.safe_dump(raw))
    try:
        drives = load_drives(path)
    except ParameterError as exc:
        assert re.match(r"(joint_\d: |.*(missing key|unknown key|unknown joint))", str(exc)), str(
            exc
        )
        return
    assert len(drives) == 7  # taken: every value it holds is a finite number the loader accepts
    for j in drives.joints:
        assert all(
            math.isfinite(getattr(j, k))
            for k in ("Kc", "Jm", "N", "q_min", "q_max", "v_max", "tau_max")
        )


@settings(max_examples=40)
@given(data=st.text(max_size=300).map(str.encode) | st.binary(max_size=300))
def test_drive_file_loader_refuses_any_text(data, tmp_path_factory):
    from rrc_description.drive_params import load_drives
    from rrc_description.validation import ParameterError

    path = tmp_path_factory.mktemp("drives_text") / "drives.yaml"
    path.write_bytes(data)
    with pytest.raises(ParameterError):
        load_drives(path)


@FAST
@given(
    behind=st.integers(1, 12),
    same=st.booleans(),
)
def test_a_late_copy_of_checked_desired_angles_is_nothing_new_any_other_past_stamp_is_refused(
    behind, same
):
    """The trajectory re-sends its points when the plant re-sends a state it waits on; a copy can
    arrive after the plant moved on. A copy of angles checked at one of the last CHECKED_KEPT
    instants is no refusal; other angles, or an instant further back, are refused as past."""
    from arm_sim_node.command_gate import CHECKED_KEPT, CommandGate

    hc = 25_000_000
    gate = CommandGate("lockstep", 0.1)
    path = {k * hc: np.full(7, 0.01 * k) for k in range(20)}
    for k in range(15):
        assert gate.desired(k * hc, k * hc, hc, path[k * hc]) == (True, None)
        gate.targets[k * hc] = path[k * hc]
        gate.target_checked(k * hc)
    stamp = (14 - behind) * hc
    q_d = path[stamp] if same else path[stamp] + 1e-12
    new, why = gate.desired(stamp, 14 * hc, hc, q_d)
    assert not new
    if same and behind < CHECKED_KEPT:
        assert why is None and gate.rejected == 0
    else:
        assert gate.rejected == 1 and why.startswith(
            f"desired joint angles refused: stamp {stamp / 1e9:.6f} s is in the past"
        ), why


param_values = (
    st.floats(allow_nan=True, allow_infinity=True)
    | st.integers(-(2**63), 2**63 - 1)
    | st.booleans()
    | st.text(max_size=12)
    | st.lists(st.floats(allow_nan=True), max_size=9)
    | st.sampled_from(["lockstep", "realtime", "ect", "pd", [1.0] * 7])
)


def _same_type_as(value):
    """Values of a parameter's own type, so that the table's checks (not rclpy's type check)
    decide about half the examples."""
    if isinstance(value, bool):
        return st.booleans()
    if isinstance(value, int):
        return st.integers(-5, 10_000)
    if isinstance(value, float):
        return st.floats(-1e4, 1e4) | st.sampled_from([0.0, math.nan, math.inf, 1e-9])
    if isinstance(value, str):
        return st.sampled_from([value, "", "lockstep", "realtime", "ect", "ctdmf", "xyz"])
    if isinstance(value, list):
        return st.lists(st.floats(-10, 10) | st.just(math.nan), min_size=0, max_size=9)
    return st.nothing()


@pytest.fixture(scope="module")
def controller_node(plant_node):
    """A motion controller built in-process beside plant_node (its rclpy context), configured."""
    from ct_controller_node.ct_controller_node import CtControllerNode

    node = CtControllerNode()
    node.trigger_configure()
    yield node
    node.destroy_node()


@FAST
@given(data=st.data())
@pytest.mark.parametrize("which", ["plant_node", "controller_node"])
def test_a_parameter_set_on_a_running_node_is_taken_or_refused_by_name(
    request, plant_node, which, data
):
    """Any value of any type for any parameter of the plant (all read once at start) or of a
    configured controller (its gains and scheme may change) (issue 22 item 8): rclpy and the
    node's table take it or refuse it with a reason naming the parameter; a refusal leaves the
    parameter as it was, and nothing of either touches the arm."""
    from rclpy.parameter import Parameter

    node = request.getfixturevalue(which)
    names = sorted(node._parameters)
    name = data.draw(st.sampled_from(names))
    before = node.get_parameter(name).value
    value = data.draw(param_values | _same_type_as(before))
    snap = _snapshot(plant_node.plant)
    try:
        result = node.set_parameters([Parameter(name, value=value)])[0]
    except Exception as exc:  # rclpy refuses a value of no parameter type before the node sees it
        event("refused by rclpy's Parameter")
        assert type(exc).__name__ in ("TypeError", "InvalidParameterTypeException"), exc
        assert node.get_parameter(name).value == before
        _same(plant_node.plant, snap)
        return
    if result.successful:
        event("taken")
        got = node.get_parameter(name).value
        assert got == value or (isinstance(got, float) and math.isnan(got) and math.isnan(value))
    else:
        event("refused")
        # the node's table names the parameter; rclpy's own type check says the types only
        assert (
            name in result.reason
            or "read-only" in result.reason
            or result.reason.startswith("Wrong parameter type, expected")
        ), result.reason
        now = node.get_parameter(name).value
        assert now == before or (now != now and before != before), (name, now, before)
    _same(plant_node.plant, snap)
