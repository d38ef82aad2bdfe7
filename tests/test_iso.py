"""The ISO 9283 path, its inverse kinematics, scored runs and the findings table."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from rrc_description.drive_params import DriveSet
from rrc_description.robot_model import build_model, tool_pose
from rrc_sim.iso_run import run_iso
from rrc_studies.findings import evaluate
from trajectory_node.inverse_kinematics import PathError
from trajectory_node.iso_path import CENTRE_M, RADIUS_M, PathSpec, U, V
from trajectory_node.joint_path import StreamingPath, plan


@pytest.fixture(scope="module")
def path(drives):
    return plan(PathSpec(repetitions=2), drives)


def test_path_geometry(path):
    spec = path.spec
    seg = path.segment_ranges
    assert path.duration_s == pytest.approx(
        5.0 + 4.0 + 2 * spec.circle_points * spec.hc_s + spec.hc_s, abs=1e-9
    )
    steps = np.linalg.norm(np.diff(path.p_m, axis=0), axis=1)
    assert steps.max() <= 0.25 * spec.hc_s * 1.001  # continuous in position, at 0.25 m/s at most
    c0, c1 = seg["circle"]
    rel = path.p_m[c0:c1] - CENTRE_M
    np.testing.assert_allclose(np.linalg.norm(rel, axis=1), RADIUS_M, atol=1e-12)
    np.testing.assert_allclose(rel @ np.cross(U, V), 0.0, atol=1e-12)  # in the diagonal plane
    m = spec.circle_points
    np.testing.assert_array_equal(
        path.p_m[c0 : c0 + m], path.p_m[c0 + m : c0 + 2 * m]
    )  # same commanded points per repetition
    assert 2 * np.pi * RADIUS_M / (m * spec.hc_s) == pytest.approx(0.25, rel=2e-3)


def test_ik_reaches_every_point_with_the_tool_upright(path):
    model = build_model()
    data = model.createData()
    for k in range(0, len(path.q), 37):
        pose = tool_pose(model, data, path.q[k])
        np.testing.assert_allclose(pose.translation, path.p_m[k], atol=1e-6)
        np.testing.assert_allclose(pose.rotation, np.eye(3), atol=1e-6)
    assert np.abs(path.q[:, 3]).min() > 0.6 + 0.02  # away from the elbow singularity


def test_streaming_generator_equals_the_table(path, drives):
    stream = StreamingPath(path.spec, drives)
    for k, (point, q) in zip(range(400), stream):
        np.testing.assert_array_equal(q, path.q[k])
        assert point.k == k


def test_unreachable_point_is_refused_before_anything_moves(drives, monkeypatch):
    import trajectory_node.iso_path as iso

    monkeypatch.setattr(iso, "CENTRE_M", np.array([0.0, -0.2, 3.0]))  # 3 m up: out of reach
    with pytest.raises(
        PathError, match=r"path point 0 \(settle\) at t=0.000 s, p=.* unreachable, IK residual"
    ):
        plan(PathSpec(repetitions=1), drives)


def test_path_into_a_singularity_is_refused(drives, monkeypatch):
    import trajectory_node.iso_path as iso

    monkeypatch.setattr(iso, "RADIUS_M", 1.5)  # the square's edge stretches the elbow straight
    with pytest.raises(
        PathError,
        match=r"path point \d+ \(edge1\) at t=[\d.]+ s.*singular configuration at joint_4",
    ):
        plan(PathSpec(repetitions=1), drives)


def test_joint_limit_crossing_is_refused_naming_the_joint(drives):
    tight = DriveSet(
        tuple(
            dataclasses.replace(j, q_max=0.5) if j.name == "joint_1" else j for j in drives.joints
        )
    )
    with pytest.raises(PathError, match=r"joint_1 would reach [\d.]+ rad"):
        plan(PathSpec(repetitions=1), tight)


@pytest.fixture(scope="module")
def short_runs():
    runs = {}
    for controller, case in (
        ("pd", "baseline"),
        ("ect", "baseline"),
        ("pd", "payload"),
        ("ect", "no_acc"),
        ("ect", "no_acc_vel"),
    ):
        runs[(controller, case)] = run_iso(controller, case, repetitions=1)
    return runs


def test_ect_beats_pd_on_translation_and_cornering(short_runs):
    ect, pd = short_runs[("ect", "baseline")].metrics, short_runs[("pd", "baseline")].metrics
    for key in ("L2_T_mm", "Linf_T_mm", "CO_mm"):
        assert ect[key] < 0.5 * pd[key], key


def test_pd_degrades_with_payload(short_runs):
    base, loaded = short_runs[("pd", "baseline")].metrics, short_runs[("pd", "payload")].metrics
    assert loaded["CO_mm"] > 1.2 * base["CO_mm"]
    assert loaded["L2_O_mrad"] > 1.2 * base["L2_O_mrad"]


def test_dropping_desired_velocity_degrades_translation(short_runs):
    no_acc, no_both = (
        short_runs[("ect", "no_acc")].metrics,
        short_runs[("ect", "no_acc_vel")].metrics,
    )
    base = short_runs[("ect", "baseline")].metrics
    assert no_both["L2_T_mm"] > 3 * no_acc["L2_T_mm"] and no_both["L2_T_mm"] > 10 * base["L2_T_mm"]
    assert no_both["CO_mm"] > no_acc["CO_mm"]


def test_a_run_that_trips_reports_the_fault_and_no_metrics(drives):
    """An arm whose shoulder torque limit (100 N m) is far below what ECT asks when the ISO motion
    starts at 5 s: the fault names the joint, the limit and the time; the run has no metrics."""
    weak = type(drives)(
        tuple(
            dataclasses.replace(d, tau_max=100.0) if d.name == "joint_2" else d
            for d in drives.joints
        )
    )
    run = run_iso("ect", "baseline", repetitions=1, drives=weak)
    assert run.metrics is None
    record = run.record()
    assert record["metrics"] is None and record["faults"][0]["joint"] == "joint_2"
    message = record["faults"][0]["message"]
    assert message.startswith("t=5.0250 s: joint_2: commanded torque") and message.endswith(
        "arm disabled"
    )
    assert run.sim_time_s == pytest.approx(5.025, abs=1e-3)


def test_findings_logic_on_a_made_up_table():
    # noqa: E731
    m = lambda s: dict(L2_T_mm=s, Linf_T_mm=2 * s, L2_O_mrad=s, Linf_O_mrad=2 * s, CO_mm=3 * s)
    table = {
        (c, k): m(v)
        for (c, k), v in {
            ("pd", "baseline"): 10.0,
            ("ect", "baseline"): 1.0,
            ("ctcmf", "baseline"): 2.0,
            ("ctdmf", "baseline"): 5.0,
            ("ect", "rate100"): 0.3,
        }.items()
    }
    rows = {r["finding"]: r["status"] for r in evaluate(table)}
    assert rows["Baseline: ECT best on every measure"] == "holds"
    assert rows["Baseline: CTCMF next best"] == "holds"
    assert rows["100 Hz: ECT improves by 60-90% on every measure"] == "holds"
    assert rows["Payload: PD degrades (gravity)"] == "not evaluable"
    table[("ect", "rate100")] = m(0.05)  # 95% better: right sign, beyond the stated range
    assert {r["finding"]: r["status"] for r in evaluate(table)}[
        "100 Hz: ECT improves by 60-90% on every measure"
    ] == "holds in direction, not in size"


def test_rrcsim_run_json(tmp_path):
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "rrc_bringup.cli",
            "run",
            "--controller",
            "ect",
            "--repetitions",
            "1",
            "--json",
            "-",
            "--plot",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    record = json.loads(run.stdout)
    assert (
        record["controller"] == "ect" and record["case"] == "baseline" and record["faults"] == []
    )
    assert set(record["metrics"]) == {"L2_T_mm", "Linf_T_mm", "L2_O_mrad", "Linf_O_mrad", "CO_mm"}
    assert (tmp_path / "ect_baseline_path.png").stat().st_size > 10_000
    assert (tmp_path / "ect_baseline_errors.png").stat().st_size > 10_000
