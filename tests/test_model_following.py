"""Pole-placement designs: exact model following, robustness, refusals, gain scheduling."""

import dataclasses

import numpy as np
import pytest

from rrc_control import drive_tf
from rrc_control.disturbance import discrete_disturbance_step
from rrc_control.model_following import (
    CTCMF_BASELINE,
    CTDMF_BASELINE,
    ModelFollowingSpec,
    continuous_design,
    discrete_design,
    robustness_M,
)
from rrc_control.pole_placement import DesignError, solve_diophantine
from rrc_studies.model_facts import disturbance_inertias
from torque_loop_node.discrete_loop import DiscreteModelFollowingLoop

W = np.geomspace(1.0, 1e5, 3000)


@pytest.mark.parametrize("joint", range(7))
def test_continuous_design_follows_the_model(drives, envelope, joint):
    d = drives[joint]
    design = continuous_design(d, envelope.minimum[joint])
    num, den = design.closed_loop()
    got = drive_tf.frequency_response(num, den, W)
    want = drive_tf.frequency_response(design.model_num, design.model_den, W)
    assert np.max(np.abs(got / want - 1.0)) < 1e-6
    assert (
        len(design.R) == 4 and len(design.S) == 4 and len(design.T) == 3
    )  # deg R = S = 3, deg T = 2


@pytest.mark.parametrize("joint", range(7))
def test_discrete_design_follows_the_model(drives, envelope, joint):
    d = drives[joint]
    design = discrete_design(d, envelope.median[joint])
    z = np.exp(1j * np.geomspace(1.0, 3000.0, 2000) * CTDMF_BASELINE.h_s)
    num, den = design.closed_loop()
    got = np.polyval(num, z) / np.polyval(den, z)
    want = np.polyval(design.model_num, z) / np.polyval(design.model_den, z)
    assert np.max(np.abs(got / want - 1.0)) < 1e-6
    assert np.polyval(design.model_num, 1.0) / np.polyval(design.model_den, 1.0) == pytest.approx(
        1.0
    )
    assert len(design.R) == len(design.S) == len(design.T) == 4


@pytest.mark.parametrize("joint", [0, 6])
def test_small_gain_holds_at_joints_1_and_7(drives, envelope, joint):
    """Thesis Figs. 3.18-3.19: 1/|M| > 1 with the fixed design at the minimum Jl. At joint 7 it
    holds because its transducer is compliant and its lead slow (drives.yaml): at Kf = 6000 N m/rad
    with joint 1's lead it was 0.043."""
    d = drives[joint]
    design = continuous_design(d, envelope.minimum[joint])
    assert (1.0 / np.abs(robustness_M(d, design, W))).min() > 1.0
    stiff = dataclasses.replace(d, Kf=6000.0, Bf=2.4, T1=drives[0].T1, T2=drives[0].T2)
    assert (
        1.0 / np.abs(robustness_M(stiff, continuous_design(stiff, envelope.minimum[joint]), W))
    ).min() < 1.0 or joint == 0


@pytest.mark.parametrize("joint", range(7))
def test_small_gain_means_stable_for_larger_inertia(drives, envelope, joint):
    """Every joint passes the small-gain test, so its fixed design stays stable up to the
    rated-payload inertia (what lets CTCMF run the payload cases)."""
    d = drives[joint]
    design = continuous_design(d, envelope.minimum[joint])
    assert (1.0 / np.abs(robustness_M(d, design, W))).min() > 1.0
    for jl in np.geomspace(envelope.minimum[joint], envelope.maximum[joint], 50):
        loop = drive_tf.rrc_loop(d, jl)
        assert np.all(np.roots(design.closed_loop(loop.num, loop.den)[1]).real < 0), jl


def test_singular_sylvester_matrix_is_refused():
    # a = (s + 1)(s + 2) and b = (s + 1) share a root: the poles cannot be placed
    with pytest.raises(DesignError, match="singular"):
        solve_diophantine(np.polymul([1, 1], [1, 2]), [1, 1], [1, 6, 11, 6], deg_x=1, deg_y=1)
    with pytest.raises(DesignError, match="do not fit"):
        solve_diophantine([1, 2, 1], [1, 1], [1, 1], deg_x=2, deg_y=2)


def test_bad_specs_and_unstable_designs_are_refused(drives):
    with pytest.raises(DesignError, match="wn must be positive"):
        continuous_design(drives[0], 1.0, ModelFollowingSpec(wn=-400.0, zeta=1.0, a=800.0))
    with pytest.raises(DesignError, match="unstable"):
        bad = dataclasses.replace(
            drives[0], Bl=-0.5
        )  # zero -Bl/Jl > 0: CTCMF would cancel an unstable zero
        continuous_design(bad, 1.0)
    with pytest.raises(DesignError, match="period"):
        discrete_design(drives[0], 1.0, ModelFollowingSpec(wn=300.0, zeta=1.0, a=600.0, h_s=0.0))


def test_scheduled_loop_equals_joint_by_joint_design(drives, envelope, rng):
    loop = DiscreteModelFollowingLoop(drives)
    for _ in range(3):
        jl = np.exp(rng.uniform(np.log(envelope.minimum), np.log(envelope.maximum)))
        loop.schedule(jl)
        for j, d in enumerate(drives.joints):
            ref = discrete_design(d, jl[j])
            scale = ref.R[0]
            for got, want in ((loop.R[j], ref.R), (loop.S[j], ref.S), (loop.T[j], ref.T)):
                np.testing.assert_allclose(
                    got / scale, want / scale, rtol=1e-7, atol=1e-9 * np.abs(want / scale).max()
                )


def test_scheduled_loop_refuses_bad_inertia(drives):
    loop = DiscreteModelFollowingLoop(drives)
    with pytest.raises(DesignError, match="7 positive finite"):
        loop.schedule(np.array([1.0, 1.0, 1.0, np.nan, 1.0, 1.0, 1.0]))


def test_scheduled_loop_hand_over_has_no_jump(drives, envelope):
    loop = DiscreteModelFollowingLoop(drives)
    loop.schedule(envelope.median)
    tc, ts = np.linspace(-50, 50, 7), np.linspace(-30, 30, 7)
    loop.activate(tc, ts)
    td_hold = (loop.R.sum(1) * tc + loop.S.sum(1) * ts) / loop.T.sum(1)
    np.testing.assert_allclose(loop.update(td_hold, ts), tc, rtol=1e-9, atol=1e-9)


def test_disturbance_rejection_matches_figs_4_8_and_4_17(drives, envelope):
    """Fig. 4.8: unit link-disturbance step, Td = 0: Ts returns to ~0 at joint 1 but keeps a
    steady value many times joint 1's at joints 6 and 7 unloaded (the figure gives no absolute
    value). Fig. 4.17: with the beam on, 6 and 7 are robust."""
    jl = disturbance_inertias(envelope)
    final = {
        case: {
            j: discrete_disturbance_step(drives[j], float(jl[case][j]), duration_s=1.0)[1][-1]
            for j in (0, 5, 6)
        }
        for case in jl
    }
    assert abs(final["unloaded"][0]) < 0.05
    assert abs(final["unloaded"][5]) > 10 * abs(final["unloaded"][0])
    assert abs(final["unloaded"][6]) > 10 * abs(final["unloaded"][0])
    assert abs(final["payload"][5]) < 0.05 and abs(final["payload"][6]) < 0.05
    assert abs(final["payload"][6]) < abs(final["unloaded"][6]) / 10


def _held_link_loop(d):
    """The RRC loop Ts/Tc with the link held still (Jl -> infinity): the drive of Eq. 3.12."""
    b = d.N * d.Kc * np.polymul([d.T1, 1.0], [d.Bf, d.Kf])
    a = np.polyadd(np.polymul([d.T2, 1.0], [d.N**2 * d.Jm, d.N**2 * d.Bm + d.Bf, d.Kf]), b)
    return b, a


def _dc(num, den):
    return np.polyval(num, 0.0) / np.polyval(den, 0.0)


@pytest.mark.parametrize("joint", range(7))
def test_continuous_dc_gain_is_one_on_a_free_link_and_not_on_a_held_one(drives, envelope, joint):
    """Issue 24 item 1. On the plant it is designed for (Eq. 3.25: a free link) CTCMF's Td -> Ts
    DC gain is 1 at every Jl of the range, since A(0) and B(0) do not depend on Jl. On a held
    link (a posture held against gravity: zero link rate) it is 1 / (1 - delta),
    delta = Kf Bm / (T2 Jl_min Jm a^2 wn^2): R = B / A4 cancels the free link's DC, where the
    motor's damping Bm absorbs torque, and a held link has no motor rate. The same delta is the
    free link's Ts per unit disturbance torque: the thesis's "not robust with respect to
    disturbance torques" at joints 6 and 7 (Sec. 4.3.2, as Fig. 4.8 for CTDMF)."""
    d = drives[joint]
    jl_min = envelope.minimum[joint]
    design = continuous_design(d, jl_min)
    for jl in (jl_min, envelope.median[joint], envelope.maximum[joint]):
        loop = drive_tf.rrc_loop(d, jl)
        assert _dc(*design.closed_loop(loop.num, loop.den)) == pytest.approx(1.0, rel=1e-9)

    def delta(d, jl):
        return d.Kf * d.Bm / (d.T2 * jl * d.Jm * CTCMF_BASELINE.a**2 * CTCMF_BASELINE.wn**2)

    held = _dc(*design.closed_loop(*_held_link_loop(d)))
    assert held == pytest.approx(1.0 / (1.0 - delta(d, jl_min)), rel=1e-9)
    if joint in (5, 6):  # the wrist: 8.0% (joint 6) and 4.7% (joint 7), 3-6x joint 1's 1.3%
        assert delta(d, jl_min) > 3.0 * delta(drives[0], envelope.minimum[0])
