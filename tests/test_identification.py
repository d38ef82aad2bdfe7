"""Issue 14, headless: identification of the torque-loop gains Kc and the gear friction from a
run's signals alone, its refusals, the excitation path, and the identified model in the loop.
(The graph-recorded bag of the hardware case is in test_identify_graph.py.)"""

from dataclasses import replace

import numpy as np
import pytest

from rrc_control.case import KC_HARDWARE_FACTOR, NODE_FIELDS, Case, case
from rrc_control.identification import IdentificationError, RunSignals, identify
from rrc_sim.iso_run import run_iso
from rrc_studies.identify import identify_and_rerun, identify_case, model_from, run_excitation
from trajectory_node.excitation import ExcitationError, ExcitationSpec, plan_excitation

# A hidden pattern unlike the hardware case's (joint by joint the other side of nominal), with
# 1.5x the drive file's friction: the estimate must follow it, not a constant.
OTHER_KC = (0.9, 1.12, 0.88, 1.08, 0.92, 1.12, 0.9)
SHORT = ExcitationSpec(duration_s=10.0)


def _errors(ident, c: Case, drives):
    kc = [abs(e.kc_scale / k - 1) for e, k in zip(ident.joints, c.kc_scale)]
    fc = [
        abs(e.coulomb_nm / (c.friction_scale * j.coulomb) - 1)
        for e, j in zip(ident.joints, drives.joints)
    ]
    return max(kc), max(fc)


def test_excitation_path_moves_every_joint_within_its_limits(drives):
    path = plan_excitation(SHORT, drives)
    q = path.q
    assert np.allclose(q[0], q[-1]) and np.allclose(
        path.desired(0.0), q[0]
    )  # starts and ends at rest at q_start
    span = q.max(axis=0) - q.min(axis=0)
    assert np.all(span > 0.05), span
    assert np.all(q.min(axis=0) > drives.vector("q_min")) and np.all(
        q.max(axis=0) < drives.vector("q_max")
    )
    with pytest.raises(ExcitationError, match=r"joint_\d would reach .* rad at t="):
        plan_excitation(replace(SHORT, rate_scale=8.0), drives)
    with pytest.raises(ExcitationError, match="duration_s"):
        plan_excitation(ExcitationSpec(duration_s=1.0, ramp_s=1.0), drives)


def test_a_different_hidden_pattern_is_recovered_not_a_constant(drives):
    hidden = replace(case("hardware", "ect"), kc_scale=OTHER_KC, friction_scale=1.5)
    ident = identify_case(hidden, SHORT, drives)
    kc_err, fc_err = _errors(ident, hidden, drives)
    assert kc_err < 0.03 and fc_err < 0.10, (ident.kc_scale, ident.coulomb_nm)
    # it is this pattern, not the hardware case's: every joint sits on the other side of nominal
    assert all((e - 1) * (k - 1) < 0 for e, k in zip(ident.kc_scale, KC_HARDWARE_FACTOR))
    for (
        e
    ) in ident.joints:  # each interval is narrow and the viscous term is the drive file's N^2 Bm
        assert e.kc_scale_ci95[0] < e.kc_scale < e.kc_scale_ci95[1]
    assert np.allclose(
        [e.viscous_nm_s for e in ident.joints], [j.N**2 * j.Bm for j in drives.joints], rtol=0.10
    )


def test_the_1khz_loop_run_identifies_too_and_the_payload_mass_when_carried(drives):
    ident = identify_case(case("hardware_payload", "ctdmf"), SHORT, drives)
    kc_err, fc_err = _errors(ident, case("hardware_payload", "ctdmf"), drives)
    assert kc_err < 0.03 and fc_err < 0.10
    assert ident.payload["identified"] and ident.payload["mass_kg"] == pytest.approx(
        12.2, rel=0.02
    )


def test_a_run_that_does_not_excite_is_refused_naming_joint_and_parameter(drives):
    slow = replace(SHORT, rate_scale=0.05)  # the gears never leave Coulomb's smoothing zone
    with pytest.raises(IdentificationError) as err:
        identify_case(case("hardware", "ect"), slow, drives)
    text = str(err.value)
    for j in range(1, 8):
        assert f"joint_{j}: Coulomb friction not excited: the gear reversed 0 times" in text
    assert "joint_7: Kc not excited enough" in text
    with pytest.raises(IdentificationError, match="needs Tc on the wire"):
        identify_case(case("hardware", "pd"), SHORT, drives)


def test_identification_reads_only_the_signals(drives):
    """The same signals give the same answer whatever case object made them: identify takes
    RunSignals and the drive file, nothing else (the hidden pattern is not looked up)."""
    sig, fault = run_excitation(replace(case("hardware", "ect"), name="anything"), SHORT, drives)
    assert fault is None
    a = identify(sig, drives, payload=False)
    b = identify(RunSignals(sig.t_s, sig.q, sig.qd, sig.ts, sig.tc), drives, payload=False)
    assert a.kc_scale == b.kc_scale
    with pytest.raises(IdentificationError, match="not uniform"):
        keep = np.r_[0:500, 600 : len(sig.t_s)]
        identify(
            RunSignals(sig.t_s[keep], sig.q[keep], sig.qd[keep], sig.ts[keep], sig.tc[keep]),
            drives,
        )


def test_case_carries_the_model_friction_to_the_controller_node_and_back():
    c = replace(
        case("hardware", "ect"),
        model_kc_scale=OTHER_KC,
        model_coulomb_nm=(1.0, 2.0, 3.0, 4.0, 0.5, 0.25, 0.1),
    )
    assert "model_coulomb_nm" in NODE_FIELDS["ct_controller_node"]
    assert Case.from_parameters(c.to_parameters(), c.description) == c
    with pytest.raises(ValueError, match="model_coulomb_nm must be 7 finite torques >= 0"):
        replace(c, model_coulomb_nm=(-1.0,) * 7)


def test_run_record_lists_the_true_values_under_the_identify_keys(drives):
    rec = case("hardware", "ect").parameters_record(drives)
    assert rec["kc_scale"] == list(KC_HARDWARE_FACTOR)
    assert rec["coulomb_nm"] == [j.coulomb for j in drives.joints]
    assert rec["viscous_nm_s"] == [j.N**2 * j.Bm for j in drives.joints]


def test_the_identified_model_closes_the_ect_hardware_gap(drives):
    """ECT with the identified Kc and friction on the hardware arm: the orientation error the
    unknown friction caused (thesis Ch. 5) falls by most of its gap to the baseline."""
    hw = case("hardware", "ect")
    ident = identify_case(hw, SHORT, drives)
    nominal = run_iso(hw, repetitions=1, drives=drives).metrics
    identified = run_iso(model_from(hw, ident), repetitions=1, drives=drives).metrics
    base = run_iso(case("baseline", "ect"), repetitions=1, drives=drives).metrics
    for k in ("L2_T_mm", "L2_O_mrad"):
        recovered = (nominal[k] - identified[k]) / (nominal[k] - base[k])
        assert recovered > 0.8, (k, nominal[k], identified[k], base[k])
    rec = model_from(hw, ident.record())
    assert (
        rec.model_kc_scale == pytest.approx(ident.kc_scale) and rec.kc_scale == hw.kc_scale
    )  # the arm unchanged


def test_identify_and_rerun_is_what_a_sweep_calls_per_sampled_arm(drives):
    arm = replace(case("hardware", "ect"), kc_scale=OTHER_KC, friction_scale=0.5)
    out = identify_and_rerun(arm, controllers=("ect",), repetitions=1, spec=SHORT, drives=drives)
    est = [out["identification"][f"joint_{j + 1}"]["kc_scale"] for j in range(7)]
    assert est == pytest.approx(list(OTHER_KC), rel=0.03) and out["truth"]["kc_scale"] == list(
        OTHER_KC
    )
    ect = out["runs"]["ect"]
    assert (
        ect["faults"] == [] and ect["identified"]["L2_O_mrad"] < 0.5 * ect["nominal"]["L2_O_mrad"]
    )


def test_the_graph_runs_the_excitation_without_a_metrics_node():
    from rrc_bringup.bringup import graph_nodes

    nodes, duration = graph_nodes("ect", "hardware", 1, "unused.json", excitation=SHORT)
    modules = [m for m, _ in nodes]
    assert (
        "metrics_node.metrics_node" not in modules and modules[-1] == "arm_sim_node.arm_sim_node"
    )
    assert (
        "path:=excitation" in nodes[0][1] and "require_pose_subscriber:=true" not in nodes[-1][1]
    )
    assert duration == pytest.approx(
        SHORT.hold_s + SHORT.duration_s + 0.5 + SHORT.hc_s, abs=SHORT.hc_s
    )


def test_the_motor_inertia_fits_too_except_at_the_tool_roll_where_only_kc_over_jm_is_identifiable(
    drives,
):
    sig, _ = run_excitation(case("hardware", "ect"), SHORT, drives)
    with pytest.raises(IdentificationError) as err:
        identify(sig, drives, payload=False, fit_motor_inertia=True)
    text = str(err.value)
    assert "joint_7: Kc not excited enough" in text and "only Kc/Jm is identifiable" in text
    # joints 1-4 and 6 keep their Kc interval within 1% with Jm free (joint 5's widens to ~1.1% in
    # 10 s)
    assert not any(f"joint_{j}: Kc" in text for j in (1, 2, 3, 4, 6))
    known = identify(sig, drives, payload=False)
    assert known.joints[6].ts_share < 0.1 < min(e.ts_share for e in known.joints[:6])
