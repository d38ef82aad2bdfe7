"""A runtime swap to PD does not carry the old law's feed-forward (issue: ECT -> PD at 7.050 s
tripped joint_3's rate at 7.134 s in the graph). The velocity loop's integrator takes the static
load S g(q), not the last Tc, which at the ISO path's corners holds a model-based law's
feed-forward of q_d'' for one period. Headless swaps (closed_loop.ClosedLoop, as the lockstep
graph swaps), forked from one unswapped run at each instant (rrc_studies.swap_survey)."""

import numpy as np
import pinocchio as pin
import pytest

from arm_sim_node.plant import FlexibleArmPlant, PlantConfig
from rrc_control.drive_tf import disturbance_scale
from rrc_sim.cases import arm_setup, case
from rrc_studies.swap_survey import survey
from trajectory_node.iso_path import PathSpec
from trajectory_node.joint_path import START_POSTURE, plan

# The path's two corners after the 5 s settle (5.0 s and 7.0 s: q_d'' up to 18 rad/s^2), every
# control instant of the 0.25 s around each: the swaps ECT -> PD at 5.050 s and 7.050 s tripped
# before the fix (ECT's Tc of 5.025 s and 7.025 s held in PD's integrator): at 7.134 s joint_3's
# rate, at 5.400 s joint_3's commanded rate (PD's w_c on the error the held torque had made).
INSTANTS = np.round(np.concatenate([np.arange(4.95, 5.2, 0.025), np.arange(6.95, 7.2, 0.025)]), 3)
# 0.4 s after each swap: both trips came within it (84 ms and 350 ms after the swap).
WINDOW_S = 0.4
# Peak joint rate over the window, fraction of v_max: 1.004 before the fix (a trip); after it the
# largest is 0.32 (ECT -> PD at 7.050 s, joint_3), the path's own rate there ~0.23. 0.4 leaves
# the fixed hand-over margin and fails a kept feed-forward by far.
PEAK_RATE_MAX = 0.4
# Tc's step at the hand-over, fraction of tau_max: the old law's one-period feed-forward dropped
# plus PD's own ask Kv (w_c - q'); at most 0.47 on this grid (ECT's 5.025 s command on joint_2),
# the size of the step the old law itself takes at the next instant. 0.5: no larger step than that.
BUMP_MAX = 0.5


@pytest.fixture(scope="module")
def iso():
    from rrc_description.drive_params import load_drives

    drives = load_drives()
    c = case("baseline", "ect")
    path = plan(PathSpec(hc_s=c.hc_s, repetitions=1, speed_m_s=c.speed_m_s), drives)
    return arm_setup(c, drives), path


@pytest.mark.parametrize("first", ["ect", "ctdmf", "ctcmf"])
def test_a_swap_to_pd_at_the_iso_corners_stays_within_the_limits(iso, first):
    setup, path = iso
    got = survey(first, "pd", INSTANTS, WINDOW_S, setup, path.desired, path.duration_s)
    assert [o.at_s for o in got] == list(INSTANTS)
    assert [(o.at_s, o.fault) for o in got if o.fault] == []
    worst = max(got, key=lambda o: o.rate)
    assert worst.rate < PEAK_RATE_MAX, worst
    assert max(o.bump for o in got) < BUMP_MAX
    assert max(o.torque for o in got) < 0.5  # peak |Ts| / tau_max (0.29 at the trip before)


def test_the_velocity_loops_integrator_takes_the_holding_torque_not_the_last_command(drives):
    """A torque-loop arm whose last Tc carried 300 N m of feed-forward on joint_2 beyond what
    holds it: after the switch Ki z = S g(q) exactly, and the held w_c = q' gives Tc = S g(q)."""
    plant = FlexibleArmPlant(drives, PlantConfig(mode="torque"))
    hold = plant.reset(np.array(START_POSTURE))
    push = hold + np.array([0.0, 300.0, 0, 0, 0, 0, 0])
    for _ in range(5):
        assert plant.step(push) is None
    np.testing.assert_allclose(plant.torque_command(), push)
    cmd = plant.switch_mode("velocity")
    scale = np.array([disturbance_scale(d) for d in drives.joints])
    s_g = scale * pin.computeGeneralizedGravity(plant.model, plant.data, plant.x[:7])
    ki_z = drives.vector("Ki") * plant.x[plant.layout.extra(0)]
    np.testing.assert_allclose(ki_z, s_g, rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(cmd, plant.x[7:14])  # w_c = q' held
    np.testing.assert_allclose(plant.torque_command(), s_g, rtol=1e-12, atol=1e-9)
    assert abs(plant.torque_command()[1] - push[1]) > 299.0  # the feed-forward is not kept


def test_the_survey_prints_its_table(capsys):
    from rrc_studies.swap_survey import main

    assert main(["--pairs", "ect:pd", "--from", "7.025", "--to", "7.075", "--window", "0.2"]) == 0
    rows = capsys.readouterr().out.splitlines()
    assert rows[0].startswith("| pair | trips") and len(rows) == 3
    assert rows[2].startswith("| ect -> pd | 0 () | 0.3")  # 7.050 s: 0.316 of v_max, no trip
