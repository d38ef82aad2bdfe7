"""The plant: its linear assembly against the thesis's equations, its fast integration against a
plain RK4 of the full model, equilibrium, and the safety system."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from arm_sim_node.analog_model import BIAS_GEAR, BIAS_LINK, CMD, N_INPUTS
from arm_sim_node.plant import FlexibleArmPlant, PlantConfig
from arm_sim_node.plant_reference import rk4_run
from rrc_description.drive_params import DriveSet
from rrc_description.robot_model import inertia_matrix

POSE = np.array([0.3, 0.7, 0.2, 1.3, 0.2, 0.9, 0.1])


def _hand_rhs(drives, x, tc, bias_link, bias_gear, minv):
    """Eqs. 3.2, 3.5, 3.9, 3.13 written out per joint, torque mode."""
    v = drives.vector
    q, qd, g, gd, c = (x[k * 7 : (k + 1) * 7] for k in range(5))
    ts = v("Kf") * (g - q) + v("Bf") * (gd - qd)  # Eq. 3.9
    e = tc - ts
    tm = v("Kc") * (
        v("T1") / v("T2") * e + (1 - v("T1") / v("T2")) * c
    )  # Gc = Kc (T1 s + 1)/(T2 s + 1)
    qdd = minv @ (ts - v("Bl") * qd + bias_link)  # Eq. 3.2, vector form
    gdd = (-ts - v("N") ** 2 * v("Bm") * gd + v("N") * tm + bias_gear) / (
        v("N") ** 2 * v("Jm")
    )  # Eq. 3.5
    cd = (e - c) / v("T2")
    return np.concatenate([qd, qdd, gd, gdd, cd])


def test_linear_assembly_matches_the_equations(drives, rng):
    plant = FlexibleArmPlant(drives, PlantConfig(mode="torque"))
    m = inertia_matrix(plant.model, plant.data, POSE)
    minv = np.linalg.inv(m)
    a_mat, b_mat = plant.stack.matrices(minv)
    for _ in range(5):
        x = rng.normal(size=35)
        u = rng.normal(size=N_INPUTS) * 10
        np.testing.assert_allclose(
            a_mat @ x + b_mat @ u,
            _hand_rhs(drives, x, u[CMD], u[BIAS_LINK], u[BIAS_GEAR], minv),
            rtol=1e-10,
            atol=1e-6,
        )


@pytest.mark.parametrize("mode", ["torque", "velocity", "cmf", "rigid"])
def test_reset_holds_the_arm_at_rest(drives, mode):
    plant = FlexibleArmPlant(drives, PlantConfig(mode=mode))
    hold = plant.reset(POSE)
    gravity = pin.computeGeneralizedGravity(plant.model, plant.data, POSE)
    np.testing.assert_allclose(plant.transducer_torque(), gravity, atol=1e-6)
    for _ in range(500):
        assert plant.step(hold) is None
    assert np.abs(plant.x[:7] - POSE).max() < 1e-6
    assert np.abs(plant.x[7:14]).max() < 1e-5


def test_hold_command_of_rrc_loop_is_the_ect_scale(drives):
    """A held link needs Tc = (1 + N Kc)/(N Kc) Ts from the RRC loop (Eq. 3.55)."""
    plant = FlexibleArmPlant(drives, PlantConfig(mode="torque"))
    hold = plant.reset(POSE)
    n_kc = drives.vector("N") * drives.vector("Kc")
    np.testing.assert_allclose(
        hold, (1 + n_kc) / n_kc * plant.transducer_torque(), rtol=1e-9, atol=1e-9
    )


@pytest.mark.parametrize("mode", ["torque", "velocity"])
def test_fast_integration_agrees_with_rk4_of_the_full_model(drives, mode):
    """0.4 s after a command step from rest, the fast scheme (exact discretisation, M(q) frozen
    for 20 ms, h extrapolated) against RK4 at 50 us with M(q), h(q, q') evaluated at every
    stage: joint angles agree to 1e-5 rad on a ~0.09 rad motion (measured 3e-6)."""
    cfg = PlantConfig(mode=mode)
    fast = FlexibleArmPlant(drives, cfg)
    hold = fast.reset(POSE)
    step = hold + (
        np.array([40.0, 60.0, 10.0, 15.0, 1.0, 1.0, 0.2])
        if mode == "torque"
        else np.array([0.2, 0.1, 0.2, 0.2, 0.3, 0.3, 0.3])
    )
    slow = FlexibleArmPlant(drives, cfg)
    slow.reset(POSE)
    for _ in range(400):
        fast.step(step)
    x_ref = rk4_run(slow, lambda t: step, 0.4, 5e-5)
    moved = np.abs(x_ref[:7] - POSE).max()
    assert moved > 5e-3  # the test moves the arm
    np.testing.assert_allclose(fast.x[:7], x_ref[:7], rtol=0, atol=1e-5)
    np.testing.assert_allclose(fast.x[7:14], x_ref[7:14], rtol=0, atol=2e-4)


@pytest.mark.parametrize("mode", ["torque", "velocity", "cmf"])
def test_every_tick_reads_the_transducers_of_its_new_state(drives, mode):
    """The tick forms Ts from the new state's terms (Eq. 3.9, Kf (g - q) + Bf (g' - q'), as
    (column, value) pairs, not as rows of S): after every tick of a moving arm it is the stack's
    ts_x x + ts_u u of that state and the tick's inputs, to rounding (1e-12 of its size)."""
    plant = FlexibleArmPlant(drives, PlantConfig(mode=mode))
    hold = plant.reset(POSE)
    nudge = (  # N m (torque, cmf) or rad/s (velocity) about the hold
        np.full(7, 0.05) if mode == "velocity" else np.array([8.0, 12.0, 2.0, 3.0, 0.2, 0.2, 0.04])
    )
    for k in range(60):
        assert plant.step(hold + nudge * np.sin(k / 7)) is None
        expected = plant.stack.transducer_torque(plant.x, plant._u)
        assert np.abs(plant.transducer_torque() - expected).max() <= 1e-12 * np.abs(expected).max()
    assert np.abs(plant.x[7:14]).max() > 1e-4  # it moved


def _tight(drives, **changes):
    return DriveSet(
        tuple(
            dataclasses.replace(j, **changes) if j.name == "joint_2" else j for j in drives.joints
        )
    )


def test_position_limit_trips_and_brakes(drives):
    lim = _tight(drives, q_max=0.72)
    plant = FlexibleArmPlant(lim, PlantConfig(mode="torque"))
    hold = plant.reset(POSE)
    push = hold.copy()
    push[1] += 150.0
    fault = None
    for _ in range(2000):
        fault = plant.step(push) or fault
        if plant.fault:
            break
    f = plant.fault
    assert f is not None and f is fault
    assert (f.joint, f.limit, f.bound) == ("joint_2", "joint angle", 0.72)
    assert 0.72 < f.value < 0.73 and 0.0 < f.time_s < 2.0
    assert "joint_2" in f.message and "arm disabled" in f.message
    np.testing.assert_array_equal(plant.x[7:14], 0.0)  # brakes: rates zero
    frozen = plant.x.copy()
    plant.step(push * 3)  # commands are ignored once disabled
    np.testing.assert_array_equal(plant.x, frozen)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_command_is_a_fault_never_a_nan_state(drives, bad):
    plant = FlexibleArmPlant(drives, PlantConfig(mode="torque"))
    hold = plant.reset(POSE)
    cmd = hold.copy()
    cmd[3] = bad
    plant.step(hold)
    fault = plant.step(cmd)
    assert (
        fault is not None
        and fault.joint == "joint_4"
        and "non-finite commanded torque" in fault.limit
    )
    assert np.all(np.isfinite(plant.x))
    assert fault.time_s == pytest.approx(0.001)


def test_command_limits_wrong_length_and_velocity_limit(drives):
    plant = FlexibleArmPlant(drives, PlantConfig(mode="velocity"))
    plant.reset(POSE)
    f = plant.step(np.array([0, 0, 0, 0, 0, 5.0, 0]))
    assert (
        (f.joint, f.limit) == ("joint_6", "commanded velocity")
        and f.value == 5.0
        and f.bound == 3.0
    )
    plant.reset(POSE)
    f = plant.step(np.zeros(6))
    assert "wrong length" in f.limit
    torque = FlexibleArmPlant(drives, PlantConfig(mode="torque"))
    torque.reset(POSE)
    # Tc into the RRC loop may reach tau_max (1 + N Kc)/(N Kc) at joint 7 (Eqs. 3.55-3.56)
    tau, nkc = drives[6].tau_max, drives[6].N * drives[6].Kc
    tc_max = tau * (1.0 + nkc) / nkc
    assert torque.step(np.array([0, 0, 0, 0, 0, 0, tau + 1.0])) is None
    torque.reset(POSE)
    f = torque.step(np.array([0, 0, 0, 0, 0, 0, tc_max + 1.0]))
    assert (f.joint, f.limit) == ("joint_7", "commanded torque") and f.bound == pytest.approx(
        tc_max
    )
    ideal = FlexibleArmPlant(drives, PlantConfig(mode="rigid"))
    ideal.reset(POSE)
    f = ideal.step(np.array([0, 0, 0, 0, 0, 0, tau + 1.0]))
    assert (f.joint, f.limit, f.bound) == ("joint_7", "commanded torque_demand", tau)


def test_actual_rate_limit(drives):
    plant = FlexibleArmPlant(_tight(drives, v_max=0.05), PlantConfig(mode="velocity"))
    plant.reset(POSE)
    for _ in range(1000):
        if plant.step(np.array([0, 0.04, 0, 0, 0, 0, 0])) or plant.fault:
            break
    assert plant.fault is None  # 0.04 rad/s commanded stays under 0.05
    for _ in range(1000):
        plant.step(np.array([0, 0.049, 0, 0, 0, 0, 0]) * 1.0)
        plant.link_disturbance[1] = 200.0  # a shove on the link pushes the rate over
        if plant.fault:
            break
    assert plant.fault is not None and (plant.fault.joint, plant.fault.limit) == (
        "joint_2",
        "joint rate",
    )
    assert abs(plant.fault.value) > 0.05
