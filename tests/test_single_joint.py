"""The single-joint sampled closed loops (rrc_studies.single_joint) behind the stability map:
checked against the full plant and against transfer functions computed another way."""

import dataclasses

import numpy as np
import pytest
from scipy.signal import ss2tf

from rrc_control import drive_tf
from rrc_studies.single_joint import discrete_disturbance_gain, period_map


def test_disturbance_numerator_equals_the_state_space_transfer_function(drives):
    """Eq. 3.54's Ts/Tdist over A(s), against ss2tf of the single-joint state space."""
    for d in (drives[0], drives[6]):
        for jl in (0.01, 3.0):
            a, b, c = drive_tf.single_joint_state_space(d, jl)
            num, den = ss2tf(a, b, c, np.zeros((1, 2)), input=1)
            w = np.geomspace(0.1, 1e4, 50)
            want = np.polyval(num[0], 1j * w) / np.polyval(den, 1j * w)
            got = drive_tf.frequency_response(
                drive_tf.rrc_disturbance_numerator(d, jl), drive_tf.rrc_loop(d, jl).den, w
            )
            np.testing.assert_allclose(got, want, rtol=1e-6)


@pytest.mark.parametrize("scheme", ["pd", "ect", "ctcmf", "ctdmf"])
def test_every_scheme_is_stable_on_every_joint_over_its_inertia_range(drives, envelope, scheme):
    """The stability map's claim for the packaged drives: spectral radius per control period < 1,
    unloaded minimum to rated-payload maximum (CTCMF with its fixed gains at the minimum)."""
    for x in np.linspace(0.0, 1.0, 6):
        jl = np.exp((1 - x) * np.log(envelope.minimum) + x * np.log(envelope.maximum))
        radius = period_map(scheme, drives, jl, cmf_design_jl=envelope.minimum).radius
        assert np.all(radius < 1.0), (scheme, jl, radius)


def test_period_map_detects_the_old_stiff_wrist(drives, envelope):
    """The map can fail: joint 7 with joint 1's lead and a 6000 N m/rad drive, CTCMF designed
    unloaded, diverges with the rated payload (the trips the issue measured at 6-7 ms)."""
    stiff = dataclasses.replace(
        drives[6], Kf=6000.0, Bf=2.4, T1=drives[0].T1, T2=drives[0].T2, Kc=0.0196
    )
    ds = type(drives)(tuple(stiff if i == 6 else d for i, d in enumerate(drives.joints)))
    radius = period_map("ctcmf", ds, envelope.maximum, cmf_design_jl=envelope.minimum).radius
    assert radius[6] > 1.0 and np.all(radius[:6] < 1.0)


@pytest.mark.parametrize("joint", [0, 6])
def test_ect_period_map_equals_a_direct_single_joint_simulation(drives, envelope, joint):
    """Four ECT periods from a 10 mrad offset: the map (built on the plant's AnalogStack) against
    an independent 1 ms simulation of drive_tf's single-joint model under Eq. 3.57 at rest."""
    from scipy.linalg import expm

    d, jl = drives[joint], float(envelope.median[joint])
    pm = period_map("ect", drives, np.where(np.arange(7) == joint, jl, envelope.median))
    n = pm.P.shape[0] - 7
    x_aug = np.zeros(pm.P.shape[0])
    x_aug[joint] = 0.01
    for _ in range(4):
        x_aug = pm.P @ x_aug
    a, b, _ = drive_tf.single_joint_state_space(d, jl)
    block = np.zeros((7, 7))
    block[:5, :5], block[:5, 5:] = a * 1e-3, b * 1e-3
    e = expm(block)
    phi, gam = e[:5, :5], e[:5, 5]
    s = drive_tf.disturbance_scale(d)
    x = np.array([0.01, 0.0, 0.0, 0.0, 0.0])
    for k in range(100):
        if k % 25 == 0:
            v = -200.0 * x[0] - 20.0 * x[1]
            tc = s * (jl * v + d.Bl * x[1]) + d.N * d.Jm / d.Kc * v + d.N * d.Bm / d.Kc * x[1]
        x = phi @ x + gam * tc
    got = x_aug[[joint, 7 + joint, 14 + joint, 21 + joint, 28 + joint]]
    np.testing.assert_allclose(got, x, rtol=1e-7, atol=1e-12)
    assert n == 35 and abs(x[0]) < 0.01


def test_discrete_disturbance_gain_design_and_sampled_agree_at_joint_1(drives, envelope):
    """Fig. 4.8 on both models: joint 1 rejects the disturbance on each (|Ts| < 0.05), and the
    Tustin design model and the exactly sampled plant agree there (its dynamics are far below
    the 1 kHz loop's Nyquist frequency)."""
    gain = discrete_disturbance_gain(drives, envelope.median)
    assert abs(gain.sampled[0]) < 0.05
    assert gain.design[0] == pytest.approx(gain.sampled[0], rel=0.05)
