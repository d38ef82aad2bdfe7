"""The plant's side of a runtime swap (issue 5): handing the drives from one analog loop to
another between two ticks is bumpless, and the hold command keeps the arm where it is."""

import numpy as np
import pytest

from arm_sim_node.plant import FlexibleArmPlant, PlantConfig
from trajectory_node.joint_path import START_POSTURE


@pytest.fixture
def holding(drives):
    plant = FlexibleArmPlant(drives, PlantConfig(mode="torque"))
    cmd = plant.reset(np.array(START_POSTURE))
    for _ in range(100):
        assert plant.step(cmd) is None
    return plant


@pytest.mark.parametrize(
    "sequence",
    [("velocity", "torque"), ("cmf", "torque"), ("velocity", "cmf", "velocity", "torque")],
)
def test_switching_loops_keeps_the_torque_command_and_the_arm_still(holding, sequence):
    tc0, q0 = holding.torque_command(), holding.x[:7].copy()
    for mode in sequence:
        cmd = holding.switch_mode(mode)
        assert (
            holding.mode == mode
            and holding.command_kind
            == {"velocity": "velocity", "cmf": "torque_demand", "torque": "torque"}[mode]
        )
        np.testing.assert_allclose(
            holding.torque_command(), tc0, atol=1e-6 * np.abs(tc0).max()
        )  # bumpless
        for _ in range(300):
            assert holding.step(cmd) is None
    assert np.abs(holding.x[:7] - q0).max() < 1e-6  # rad, after 0.3 s in each loop


def test_switching_carries_a_moving_arms_mechanical_state(drives):
    plant = FlexibleArmPlant(drives, PlantConfig(mode="torque"))
    cmd = plant.reset(np.array(START_POSTURE))
    for _ in range(50):
        plant.step(cmd * 1.05)  # push it: the arm moves
    before = plant.x[:35].copy()
    plant.switch_mode("velocity")
    np.testing.assert_array_equal(
        plant.x[:35], before
    )  # q, q', gear, gear rate, lead state unchanged
    assert plant.x.size == 42


# Not "cmf": the analog model-following loop at the wrist is itself unstable away from its design
# inertia (docs/findings.md), so any command but its exact equilibrium runs away within ~70 ms.
@pytest.mark.parametrize("mode", ["torque", "velocity"])
def test_holding_command_holds_the_arm(drives, mode):
    plant = FlexibleArmPlant(drives, PlantConfig(mode=mode))
    plant.reset(np.array(START_POSTURE))
    q0 = plant.x[:7].copy()
    hold = plant.holding_command()
    for _ in range(500):
        assert plant.step(hold) is None
    assert np.abs(plant.x[:7] - q0).max() < 2e-3  # rad after 0.5 s: no collapse under gravity


def test_the_rigid_plant_cannot_switch(drives):
    plant = FlexibleArmPlant(drives, PlantConfig(mode="rigid"))
    plant.reset(np.array(START_POSTURE))
    with pytest.raises(ValueError, match="no drives"):
        plant.switch_mode("torque")
