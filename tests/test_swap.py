"""Swapping the controller while the arm runs (issue 5): lifecycle hand-over between two control
ticks, no jump beyond what the new law asks for, tracking back to the unswapped controller's
within 1 s, strict refusal, one swap in real time, swaps recorded and scored per segment."""

import json
import subprocess
import sys

import numpy as np
import pytest

from arm_sim_node.safety import SafetyLimits
from conftest import headless_record, rclpy_in_test, ros_env, run_bringup, stop_bringup
from ct_controller_node.control_laws import MotionController
from rrc_bags.bag_tools import TYPESTORE, path_errors, segment_scores, swaps, write_run_bag
from rrc_control.drive_tf import disturbance_scale
from rrc_control.gains import CT_BASELINE, PD_BASELINE
from rrc_description.drive_params import load_drives
from rrc_description.robot_model import build_model, inertia_matrix
from rrc_sim.iso_run import run_iso
from torque_loop_node.discrete_loop import DiscreteModelFollowingLoop

pytestmark = pytest.mark.hang_guard(
    600,
    "rrcsim bringup of a graph with standby controllers, its swaps and their answers (the "
    "module's fixtures run two graphs)",
)

HC_NS = 25_000_000


def _messages(bag, topic):
    """{stamp ns: message} of one topic (the last copy of a re-sent one)."""
    from rosbags.highlevel import AnyReader

    out = {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, _, raw in reader.messages(connections=conns) if conns else ():
            msg = reader.deserialize(raw, conn.msgtype)
            out[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = msg
    return out


@pytest.fixture(scope="module")
def reference_errors(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("unswapped")
    return {
        c: path_errors(write_run_bag(tmp / c, run_iso(c, "baseline", repetitions=1)))
        for c in ("pd", "ect")
    }


@pytest.fixture(scope="module")
def swapped(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("swapped")
    run, record = run_bringup(
        tmp,
        "--controller",
        "pd",
        "--swap",
        "7:ect",
        "12:pd",
        "15:ect",
        "--record",
        str(tmp / "bag"),
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return record, tmp / "bag"


def test_swaps_happen_at_the_requested_instants_and_are_recorded(swapped):
    record, bag = swapped
    assert record["faults"] == [] and record["metrics"] is not None
    assert [(s["to"], s["result"]) for s in record["swaps"]] == [
        ("ect", "ok"),
        ("pd", "ok"),
        ("ect", "ok"),
    ]
    in_bag = swaps(bag)
    assert [(s["t_s"], s["from"], s["to"], s["result"]) for s in in_bag] == [
        (7.0, "pd", "ect", "ok"),
        (12.0, "ect", "pd", "ok"),
        (15.0, "pd", "ect", "ok"),
    ]
    segments = segment_scores(bag)
    assert [(s["controller"], s["from_s"]) for s in segments] == [
        ("pd", 0.0),
        ("ect", 7.0),
        ("pd", 12.0),
        ("ect", 15.0),
    ]


def test_the_swapped_graph_is_the_headless_swapped_run(swapped):
    """Headless swaps (closed_loop.simulate(swaps=...)) are the lockstep graph's: the same
    metrics to 1e-9, so swaps can be surveyed headless (rrc_studies.swap_survey)."""
    record, _ = swapped
    headless = run_iso(
        "pd", "baseline", repetitions=1, swaps=[(7.0, "ect"), (12.0, "pd"), (15.0, "ect")]
    ).record()
    assert headless["faults"] == []
    for key, value in headless["metrics"].items():
        assert record["metrics"][key] == pytest.approx(value, rel=1e-9, abs=1e-12), key


def test_tracking_returns_to_the_unswapped_controllers_within_1_s(swapped, reference_errors):
    _, bag = swapped
    got = path_errors(bag)
    t = got["t_s"]
    before = t < 7.0
    np.testing.assert_allclose(
        got["T_mm"][before], reference_errors["pd"]["T_mm"][before], rtol=1e-9
    )  # lockstep: identical until the swap
    for at, to in ((7.0, "ect"), (12.0, "pd"), (15.0, "ect")):
        window = (t >= at + 1.0) & (t < at + 1.5)
        mine, own = got["T_mm"][window].mean(), reference_errors[to]["T_mm"][window].mean()
        assert abs(mine - own) <= 0.2 * own, (at, to, mine, own)


def test_commands_stay_within_limits_and_the_first_one_is_the_new_laws_own(swapped):
    """No leftover, zero or stale command: at each swap instant the command on the wire is what
    the new law computes from that instant's measurement and the desired path it was seeded with.
    """
    _, bag = swapped
    limits = SafetyLimits(load_drives())
    torque, velocity = _messages(bag, "/torque_command"), _messages(bag, "/velocity_command")
    assert max(np.max(np.abs(m.effort) / limits.bound("torque")) for m in torque.values()) < 1.0
    assert (
        max(np.max(np.abs(m.velocity) / limits.bound("velocity")) for m in velocity.values()) < 1.0
    )
    states, desired = _messages(bag, "/joint_states"), _messages(bag, "/desired_joint_states")
    for at, law, gains, sent in (
        (7.0, "ect", CT_BASELINE, torque),
        (12.0, "pd", PD_BASELINE, velocity),
        (15.0, "ect", CT_BASELINE, torque),
    ):
        k = int(round(at * 1e9))
        law_now = MotionController(law, gains, load_drives())
        q1, q2 = np.array(desired[k - HC_NS].position), np.array(desired[k - 2 * HC_NS].position)
        law_now.diff.seed(q1, (q1 - q2) / gains.hc_s)
        expected = law_now.update(
            np.array(desired[k].position),
            np.array(states[k].position),
            np.array(states[k].velocity),
        )
        wire = np.array(sent[k].effort if law != "pd" else sent[k].velocity)
        np.testing.assert_allclose(wire, expected, rtol=1e-9, atol=1e-9)
        assert (
            k - HC_NS not in sent
        )  # the old law's topic had the previous instant; this one has only the new


def test_swap_to_ctdmf_hands_over_at_s_ts_then_runs_the_path_like_its_unswapped_run(tmp_path):
    """CTDMF's 1 kHz loop takes over from ECT at 2 s (the arm at rest before the path) with its
    histories at rest at Tc = S Ts (its documented hand-over; the first Tc is that plus what the
    new Td asks, within limits), then runs the ISO path with no fault, its metrics those of
    CTDMF from the start (the 3 s left of the settle let the hand-over die out)."""
    run, record = run_bringup(
        tmp_path, "--controller", "ect", "--swap", "2:ctdmf", "--record", str(tmp_path / "bag")
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert record["swaps"][0]["result"] == "ok", record
    assert record["faults"] == []
    own = headless_record("ctdmf")["metrics"]
    for key, value in own.items():
        assert record["metrics"][key] == pytest.approx(value, rel=0.02), key
    bag = tmp_path / "bag"
    states, torque, demand = (
        _messages(bag, "/joint_states"),
        _messages(bag, "/torque_command"),
        _messages(bag, "/torque_demand"),
    )
    k = 2_000_000_000
    drives = load_drives()
    loop = DiscreteModelFollowingLoop(drives)
    model = build_model()
    q, ts = np.array(states[k].position), np.array(states[k].effort)
    loop.schedule(np.diag(inertia_matrix(model, model.createData(), q)))
    loop.activate(
        np.array([disturbance_scale(d) for d in drives.joints]) * ts, ts
    )  # at rest, holding Tc = S Ts
    np.testing.assert_allclose(
        np.array(torque[k].effort),
        loop.update(np.array(demand[k].effort), ts),
        rtol=1e-9,
        atol=1e-9,
    )
    assert np.all(np.abs(torque[k].effort) < SafetyLimits(drives).bound("torque"))
    assert all(
        s in torque for s in range(k, k + 40_000_000, 1_000_000)
    )  # then a command every 1 ms tick


def test_a_swap_to_a_controller_with_invalid_gains_is_refused_and_the_old_one_keeps_going(
    tmp_path,
):
    """Through the service, as another tool would call it: ask for ECT at the next control
    instant and get the refusal with the reason; then ask for t = 0, which has passed by then,
    and get that rule's refusal (swap_timing.PAST_SWAP_RULE); PD keeps the arm on the path.
    Neither answer depends on when the request arrived (the first is the same at any instant)."""
    import re

    from rrc_bringup.ros_swap import swap
    from rrc_control.swap_timing import PAST_SWAP_RULE

    env = ros_env()
    bad = tmp_path / "bad.yaml"
    bad.write_text("ect_controller:\n  ros__parameters:\n    kp: -5.0\n")
    graph = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rrc_bringup.cli",
            "bringup",
            "--repetitions",
            "1",
            "--logs",
            str(tmp_path / "logs"),
            "--json",
            "-",
            "--controller",
            "pd",
            "--standby",
            "ect",
            "--params",
            str(bad),
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    done = rclpy_in_test(env)
    try:
        first = swap([(None, "ect")], wait_service_s=240.0, timeout_s=300.0)[0]
        late = swap([(0.0, "ect")], wait_service_s=240.0, timeout_s=300.0)[0]
        # no CTDMF nodes in this graph: refused once discovery would have shown them, not after
        # the lifecycle services' 300 s hang guard (the bound here is that guard's, so only the
        # answer's text can fail this)
        absent = swap([(None, "ctdmf")], wait_service_s=240.0, timeout_s=300.0)[0]
        out, err = graph.communicate(timeout=400)
    except subprocess.TimeoutExpired:
        pytest.fail("hang guard: the PD graph did not end within 400 s of wall time")
    finally:
        done()
        stop_bringup(graph)
    assert graph.returncode == 0, err[-2000:]
    assert not first["successful"]
    assert (
        "ect_controller refused to configure" in first["reason"]
        and "kp must be positive" in first["reason"]
    ), first
    at = re.match(r"swap pd -> ect at t=(\d+\.\d{3}) s refused", first["reason"])
    assert (
        at
        and round(float(at.group(1)) / 0.025, 6).is_integer()
        and first["reason"].endswith("pd stays active")
    ), first
    assert not late["successful"] and late["reason"].startswith(
        "swap pd -> ect at t=0.000 s refused: that instant has passed"
    ), late
    assert PAST_SWAP_RULE in late["reason"] and late["reason"].endswith("pd stays active"), late
    assert not absent["successful"] and re.search(
        r"^swap pd -> ctdmf at t=\d+\.\d{3} s refused: no node (ctdmf_controller|"
        r"torque_loop_node) or (ctdmf_controller|torque_loop_node) in the graph within 5 s "
        r"\(ctdmf runs on .*\): start it first, e.g. with bring-up's --standby ctdmf; pd stays "
        r"active$",
        absent["reason"],
    ), absent
    record = json.loads(out)
    ref = headless_record("pd")["metrics"]
    for key, value in ref.items():  # the refused swaps changed nothing
        assert record["metrics"][key] == pytest.approx(value, rel=1e-9), key


def test_the_past_swap_rule():
    """A swap's instant is the first control instant at or after at_s; it has passed once the plant
    has looked for swaps at that instant (it is then refused, never moved)."""
    from rrc_control.swap_timing import swap_has_passed, swap_instant

    hc = HC_NS
    assert (
        swap_instant(5_000_000_000, hc) == 5_000_000_000
        and swap_instant(5_010_000_000, hc) == 5_025_000_000
    )
    assert not swap_has_passed(0, -1, hc)  # before the run: nothing has passed
    assert swap_has_passed(0, 0, hc)  # t = 0 looked at
    assert swap_has_passed(
        5_000_000_000, 5_000_000_000, hc
    )  # asked for the instant the plant is at: too late
    assert not swap_has_passed(
        5_010_000_000, 5_000_000_000, hc
    )  # its instant 5.025 s is still to come
    assert swap_has_passed(5_010_000_000, 5_025_000_000, hc)


@pytest.mark.realtime
def test_one_swap_in_real_time(tmp_path):
    """ECT -> PD in real time at 3 s (queued at start: a request waiting in the plant's service
    costs its 1 kHz loop on this 2-core host, docs/realtime.md). The watchdog is tested
    elsewhere: here a stall of a loaded host (seen: 1.4 s) must not disable the arm."""
    patient = tmp_path / "patient.yaml"
    patient.write_text("arm_sim_node:\n  ros__parameters:\n    watchdog_timeout_s: 60.0\n")
    run, record = run_bringup(
        tmp_path,
        "--controller",
        "ect",
        "--mode",
        "realtime",
        "--swap",
        "3:pd",
        "--params",
        str(patient),
    )
    assert run.returncode == 0, run.stderr[-2000:]
    answer = record["swaps"][0]
    assert answer["result"] == "ok" and "swap ect -> pd at t=3." in answer["reason"]
    ref = headless_record("pd")["metrics"]
    assert record["metrics"]["L2_T_mm"] == pytest.approx(ref["L2_T_mm"], rel=0.2)
    assert record["realtime"]["ticks"] == 21600


def test_rrcsim_swap_errors_are_clear():
    env = ros_env()
    cli = lambda *a: subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "swap", *a],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )  # noqa: E731
    # the next control instant: ros2_control's service; a given instant: the plant's own
    for args, service in (
        (("--to", "ect"), "/controller_manager/list_controllers"),
        (("--to", "ect", "--at", "7"), "/arm_sim_node/switch_controller"),
    ):
        none = cli(*args, "--wait", "1")
        assert (
            none.returncode == 2
            and f"no {service} service after 1 s" in none.stderr
            and "Traceback" not in none.stderr
        ), none.stderr
    bad = cli("--plan", "7ect")
    assert bad.returncode == 2 and "expected TIME_S:CONTROLLER" in bad.stderr
    # a name no node can have (a node's name may be a user controller's, which the graph knows)
    unknown = cli("--to", "l-q-r")
    assert unknown.returncode == 2 and "unknown controller 'l-q-r'" in unknown.stderr
