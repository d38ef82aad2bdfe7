"""Control laws in closed loop: Eq. 2.3 on a stiff-drive plant, backward differences, PD
stability with and without payload, the step-halving convergence of the simulator."""

import numpy as np
import pytest

from arm_sim_node.plant import PlantConfig
from ct_controller_node.backward_difference import BackwardDifference
from ct_controller_node.control_laws import MotionController
from metrics_node.iso_metrics import PathSamples, circle_metrics
from rrc_control.gains import ControllerGains, GainError
from rrc_control.schemes import Scheme
from rrc_description.payload import load_payload
from rrc_description.robot_model import build_model, tool_pose
from rrc_sim.closed_loop import ArmSetup, simulate

POSE = np.array([0.3, 0.7, 0.2, 1.3, 0.2, 0.9, 0.1])


def test_backward_differences_and_seeding():
    diff = BackwardDifference(0.025)
    diff.seed(np.ones(7))
    v, a = diff.update(np.ones(7) + 0.025 * 2.0)
    np.testing.assert_allclose(v, 2.0)
    np.testing.assert_allclose(a, 2.0 / 0.025)  # from rest to 2 rad/s in one period
    v, a = diff.update(np.ones(7) + 0.025 * 4.0)
    np.testing.assert_allclose(v, 2.0)
    np.testing.assert_allclose(a, 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="hc must be positive"):
        BackwardDifference(0.0)


@pytest.mark.parametrize(
    "gains, message",
    [
        (ControllerGains(kp=-1.0, kd=20.0), "kp must be positive"),
        (ControllerGains(kp=200.0, kd=float("nan")), "kd must be positive"),
        (
            ControllerGains(kp=200.0, kd=20.0, use_acceleration=True, use_velocity=False),
            "dropping q_d'",
        ),
    ],
)
def test_bad_gains_are_refused(drives, gains, message):
    with pytest.raises(GainError, match=message):
        MotionController("ct", gains, drives)


def test_computed_torque_on_a_stiff_drive_gives_eq_2_3(drives):
    """Rigid drives (ideal torque sources), perfect model, CT at 1 kHz: a joint offset decays as
    e'' + kd e' + kp e = 0 with kp = 200, kd = 20: poles -10 +/- j10 (decay 10 1/s, zeta 0.707)."""
    scheme = Scheme("ct_rigid", "ct", "rigid", ControllerGains(kp=200.0, kd=20.0, hc_s=0.001))
    offset = np.array([0.01, -0.01, 0.01, 0.01, -0.01, 0.01, 0.01])
    result = simulate(scheme, ArmSetup(drives), lambda t: POSE, 1.0, q_start=POSE + offset)
    assert result.fault is None
    t, e = result.log["t"], result.log["q_d"] - result.log["q"]
    # least-squares fit of e(t) = exp(-s t)(A cos(w t) + B sin(w t)) per joint, on a grid of s, w
    best = None
    for sigma in np.linspace(8.0, 12.0, 81):
        for omega in np.linspace(8.0, 12.0, 81):
            basis = np.stack(
                [np.exp(-sigma * t) * np.cos(omega * t), np.exp(-sigma * t) * np.sin(omega * t)],
                axis=1,
            )
            coef, res, *_ = np.linalg.lstsq(basis, e, rcond=None)
            err = np.sum((basis @ coef - e) ** 2)
            if best is None or err < best[0]:
                best = (err, sigma, omega)
    _, sigma, omega = best
    assert sigma == pytest.approx(10.0, abs=0.25)  # decay rate kd / 2
    assert omega == pytest.approx(10.0, abs=0.25)  # sqrt(kp - kd^2 / 4)
    zeta = sigma / np.hypot(sigma, omega)
    assert zeta == pytest.approx(0.707, abs=0.02)
    assert np.abs(e[-1]).max() < 1e-5


@pytest.mark.parametrize("payload", [None, "beam"])
def test_pd_stack_is_stable_with_and_without_payload(drives, payload):
    """kp = 6 with the analog PI velocity loops: after a 0.05 rad step every joint's error
    envelope decays. With the beam the slowest mode is lightly damped (a ~4 s oscillation still
    visible after 15 s): kp = 6 is near the margin, as the thesis found raising it oscillates.
    Joint 7's velocity loop has its PI zero at 0.5 rad/s (drives.yaml: at 2 rad/s it is unstable
    with the rated payload), so its last 2 mrad take a 2 s time constant to go."""
    beam = load_payload() if payload else None
    setup = ArmSetup(drives, payload=beam, payload_estimate=beam)
    result = simulate("pd", setup, lambda t: POSE if t < 0.5 else POSE + 0.05, 18.0)
    assert result.fault is None
    e = np.abs(result.log["q_d"] - result.log["q"])
    early = e[20:160].max(axis=0)  # 0.5-4 s
    late = e[560:].max(axis=0)  # 14-18 s
    assert np.all(late < 0.1 * early)
    assert late.max() < (1e-4 if payload is None else 3e-3)


def _short_run_metrics(drives, dt_s, refresh_s):
    """ECT on a 3 s joint-space S-curve: the circle metrics of the tool path, one repetition."""
    setup = ArmSetup(drives, plant_config=PlantConfig(dt_s=dt_s, inertia_refresh_s=refresh_s))
    amp = np.array([0.3, 0.2, 0.3, 0.3, 0.4, 0.4, 0.5])

    def desired(t):
        s = np.clip((t - 0.25) / 2.5, 0.0, 1.0)
        return POSE + amp * (10 * s**3 - 15 * s**4 + 6 * s**5)

    result = simulate("ect", setup, desired, 3.0)
    assert result.fault is None
    model = build_model()
    data = model.createData()
    cmd = [tool_pose(model, data, q) for q in result.log["q_d"]]
    act = [tool_pose(model, data, q) for q in result.log["q"]]
    samples = PathSamples(
        np.array([p.translation for p in cmd]),
        np.array([p.translation for p in act]),
        np.array([p.rotation for p in cmd]),
        np.array([p.rotation for p in act]),
    )
    return circle_metrics([samples])


def test_step_halving_changes_metrics_by_less_than_one_percent(drives):
    coarse = _short_run_metrics(drives, 1e-3, 0.02)
    fine = _short_run_metrics(drives, 5e-4, 0.01)
    assert coarse["L2_T_mm"] > 0.05  # the run has errors worth measuring
    for key, value in coarse.items():
        assert abs(value - fine[key]) / fine[key] < 0.01, (key, value, fine[key])
