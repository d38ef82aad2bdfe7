"""Lanes (issue 12): K closed loops in one process, each equal to its single run.

Every lane of a batch, whatever its case (drives Kc, friction, DAC and resolver quantisation,
payload and its estimate, gains) and scheme, must give the log, fault, end time and ISO metrics
of `closed_loop.simulate` / `iso_run.run_iso` run alone. The batch is built to be exact (each lane
takes the single plant's arithmetic), so the tests compare to 1e-9 and also count exact equality.
Durations are short; speed is measured by `rrcsim bench`, never here."""

from dataclasses import replace

import numpy as np
import pytest

from arm_sim_node.lanes import PlantLanes
from arm_sim_node.plant import FlexibleArmPlant, PlantConfig
from rrc_control.schemes import SCHEMES
from rrc_sim.batch_run import Lane, group_key, run_iso_batch, simulate_batch, simulate_lanes
from rrc_sim.cases import arm_setup
from rrc_sim.cases import case as named_case
from rrc_sim.closed_loop import simulate
from rrc_sim.iso_run import run_iso
from torque_loop_node.discrete_loop import loop_tick

POSE = np.array([0.0, -1.2, 0.1, 1.4, 0.2, 1.3, 0.1])
JOINT_7_BEYOND = 3.2  # rad, past q_max = 2.9


def _wave(amplitude: float, freq_hz: float):
    """A smooth desired motion about POSE on every joint (rad)."""
    phase = np.arange(7) * 0.7
    return lambda t: (
        POSE + amplitude * np.sin(2 * np.pi * freq_hz * t + phase) * np.minimum(t / 0.2, 1.0)
    )


def _lane(scheme: str, case: str, drives, desired, duration_s: float, **kw) -> Lane:
    c = named_case(case, scheme)
    gains = kw.pop("gains", c.gains)
    return Lane(scheme, arm_setup(c, drives), desired, duration_s, gains, **kw)


def _assert_same(batched, single):
    assert batched.scheme == single.scheme
    assert batched.sim_time_s == single.sim_time_s
    assert (batched.fault is None) == (single.fault is None)
    if single.fault is not None:
        assert batched.fault.to_dict() == single.fault.to_dict()
    assert batched.log.keys() == single.log.keys()
    for key, value in single.log.items():
        assert batched.log[key].shape == value.shape, key
        np.testing.assert_allclose(batched.log[key], value, rtol=1e-9, atol=1e-9, err_msg=key)
        assert np.array_equal(batched.log[key], value), f"{key}: equal to 1e-9 but not bit for bit"


def _single(lane: Lane):
    return simulate(
        lane.scheme, lane.setup, lane.desired, lane.duration_s, lane.gains, q_start=lane.q_start
    )


def test_lanes_of_different_cases_and_schemes_equal_their_single_runs(drives):
    """One torque-mode batch mixing ECT and CTDMF (its 1 kHz loop in some lanes only) over
    baseline, hardware (Kc off, friction, 12-bit DACs, 16-bit resolvers), payload with a wrong
    estimate and the hardware payload case; different motions and durations."""
    lanes = [
        _lane("ect", "baseline", drives, _wave(0.05, 1.0), 0.6),
        _lane("ctdmf", "hardware", drives, _wave(0.04, 1.5), 0.6),
        _lane("ect", "hardware_payload", drives, _wave(0.03, 0.8), 0.45),
        _lane("ctdmf", "payload_over", drives, _wave(0.05, 1.2), 0.6),
    ]
    assert len({group_key(lane) for lane in lanes}) == 1
    batched = simulate_lanes(lanes)
    for lane, result in zip(lanes, batched):
        _assert_same(result, _single(lane))


def test_simulate_batch_groups_by_mode_and_rate_and_keeps_the_order(drives):
    lanes = [
        _lane("pd", "hardware", drives, _wave(0.05, 1.0), 0.3),
        _lane("ctcmf", "baseline", drives, _wave(0.05, 1.0), 0.3),
        _lane("ect", "rate100", drives, _wave(0.05, 1.0), 0.3),
        _lane("pd", "payload", drives, _wave(0.04, 1.3), 0.3),
        _lane("ctcmf", "hardware_payload", drives, _wave(0.03, 1.0), 0.3),
    ]
    assert len({group_key(lane) for lane in lanes}) == 3
    with pytest.raises(ValueError, match="share plant mode"):
        simulate_lanes(lanes)
    for lane, result in zip(lanes, simulate_batch(lanes, max_lanes=1 + len(lanes) // 2)):
        _assert_same(result, _single(lane))


def test_a_faulted_lane_stops_with_its_fault_and_the_others_go_on(drives):
    """A target beyond joint 7's limit at 0.2 s (the target check), absurd gains (a command
    beyond its bound, 75 ms), an arm started past joint 6's limit (its state, first tick) and a
    healthy lane: each ends as its single run does, the healthy one at its full duration."""
    # noqa: E731
    beyond = lambda t: POSE + (t >= 0.2) * np.array([0, 0, 0, 0, 0, 0, JOINT_7_BEYOND - POSE[6]])
    step = lambda t: POSE + (t >= 0.1) * 0.2  # noqa: E731
    ect = SCHEMES["ect"].gains
    lanes = [
        _lane("ect", "baseline", drives, beyond, 0.5),
        _lane("ect", "baseline", drives, step, 0.5, gains=replace(ect, kp=1e7, kd=1e4)),
        _lane(
            "ect",
            "hardware",
            drives,
            lambda t: POSE,
            0.5,
            q_start=POSE + np.array([0, 0, 0, 0, 0, 0.9, 0]),
        ),
        _lane("ect", "baseline", drives, _wave(0.05, 1.0), 0.5),
    ]
    batched = simulate_lanes(lanes)
    for lane, result in zip(lanes, batched):
        _assert_same(result, _single(lane))
    assert [r.fault is not None for r in batched] == [True, True, True, False]
    assert batched[0].fault.limit == "desired joint angle"
    assert batched[1].fault.limit.startswith("commanded")
    assert batched[2].fault.limit == "joint angle"
    assert batched[3].sim_time_s == pytest.approx(0.5)


def test_iso_metrics_of_lanes_equal_single_runs(drives):
    """The ISO path (one repetition) as lanes: metrics, faults and logs equal `rrcsim run`'s."""
    items = [("ect", "baseline"), ("ctdmf", "hardware"), ("ect", "payload_under")]
    batched = run_iso_batch(items, repetitions=1, drives=drives)
    for (controller, case), run in zip(items, batched):
        single = run_iso(controller, case, repetitions=1, drives=drives)
        assert (run.controller, run.case) == (controller, case)
        assert run.fault == single.fault
        assert run.metrics.keys() == single.metrics.keys()
        for key, value in single.metrics.items():
            assert run.metrics[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
        assert run.parameters == single.parameters
        _assert_same(run.result, single.result)


def test_plant_lanes_refuse_lanes_that_cannot_share_a_tick(drives):
    a = FlexibleArmPlant(drives, PlantConfig(mode="torque"))
    b = FlexibleArmPlant(drives, PlantConfig(mode="velocity"))
    a.reset(POSE)
    b.reset(POSE)
    with pytest.raises(ValueError, match="share plant mode"):
        PlantLanes([a, b])
    with pytest.raises(ValueError, match="at least one lane"):
        PlantLanes([])


def test_the_1khz_loop_tick_on_stacked_lanes_equals_each_loop(rng):
    hist = rng.normal(size=(5, 7, 12))
    coef = rng.normal(size=(5, 7, 12))
    td, ts = rng.normal(size=(5, 7)), rng.normal(size=(5, 7))
    singles = [hist[k].copy() for k in range(5)]
    tc = loop_tick(hist, coef, td, ts)
    for k in range(5):
        assert np.array_equal(loop_tick(singles[k], coef[k], td[k], ts[k]), tc[k])
        assert np.array_equal(singles[k], hist[k])


@pytest.mark.parametrize("mode", ["torque", "velocity", "cmf"])
def test_compiled_discretisation_is_the_full_algorithm(drives, rng, mode):
    """The plant's exact discretisation (`plant_kernels.discretise`) forms only the top rows of
    the exponential, compiled; they must be the full algorithm's (`BalancedExpm`: the same sums
    but for the order of a few terms, so to 1e-12 of the largest entry) for any inertia and
    squaring count; stacked lanes must be the one-lane results bit for bit."""
    import pinocchio as pin

    from arm_sim_node import plant_kernels
    from arm_sim_node.plant import symmetric

    plant = FlexibleArmPlant(drives, PlantConfig(mode=mode))
    plant.reset(POSE)
    k = plant.kernel_constants()
    stack, n = plant.stack, plant.layout.size
    size = n + stack.b_const.shape[1]
    minvs = np.array(
        [
            symmetric(pin.computeMinverse(plant.model, plant.data, POSE + rng.normal(size=7) / 2))
            * 10 ** rng.uniform(-2, 1)
            for _ in range(6)
        ]
    )
    squarings = set()
    for minv in minvs:
        for dt_s in 1e-3 * 10 ** rng.uniform(-1, 1.5, size=2):
            step = np.empty((1, n, size))
            plant_kernels.discretise(minv[None], *k.matrices, k.qd_rows, dt_s, k.scale, step)
            a_mat, b_mat = stack.matrices(minv)
            block = np.zeros((size, size))
            block[:n] = np.concatenate([a_mat * dt_s, b_mat * dt_s], axis=1)
            full = k.expm(block)[:n]
            assert np.abs(step[0] - full).max() <= 1e-12 * np.abs(full).max()
            balanced = block * k.expm._outer
            squarings.add(
                k.expm.squarings(balanced, balanced @ balanced, balanced @ balanced @ balanced)
            )
    assert len(squarings) >= 3  # the cases differ in their squaring count
    stacked = np.empty((len(minvs), n, size))
    lanes = [np.concatenate([m] * len(minvs)) for m in k.matrices]
    scale = np.concatenate([k.scale] * len(minvs))
    plant_kernels.discretise(minvs, *lanes, k.qd_rows, 1e-3, scale, stacked)
    for minv, lane in zip(minvs, stacked):
        one = np.empty((1, n, size))
        plant_kernels.discretise(minv[None], *k.matrices, k.qd_rows, 1e-3, k.scale, one)
        assert np.array_equal(one[0], lane)
