"""The thesis's stated facts about the drives and the RRC torque loop hold with our parameters."""

import dataclasses

import numpy as np
import pytest

from rrc_control import drive_tf


def test_joint1_drive_poles_tend_to_thesis_value(drives):
    """Eq. 3.12: as Jl grows two poles go to -12 +/- j154 rad/s (within 5%)."""
    d = drives[0]
    limit = drive_tf.drive_pole_limit(d)
    upper = limit[np.argmax(limit.imag)]
    assert abs(upper - complex(-12, 154)) / abs(complex(-12, 154)) < 0.05
    # and the full drive polynomial really approaches it: at 1e4 x the max inertia
    roots = np.roots(drive_tf.drive_denominator(d, 1e6))
    closest = roots[np.argmin(np.abs(roots - upper))]
    assert abs(closest - upper) < 0.5
    assert np.min(np.abs(roots)) < 1e-3  # the third pole goes to the origin


def test_link_damping_ratio_joint1_spans_thesis_range(drives, envelope):
    """-Bl/Jl of joint 1: thesis -0.06 to -0.6. Sampled over the central 90% (5th-95th
    percentile of Jl) of non-singular poses within the joint limits; over all poses the span is
    wider (-0.04 to -4), since a folded arm brings Jl1 down to 0.5 kg m^2."""
    bl = drives[0].Bl
    steep, shallow = bl / envelope.unloaded.p05[0], bl / envelope.unloaded.p95[0]
    assert 0.4 <= steep <= 0.9
    assert 0.04 <= shallow <= 0.09


def test_rrc_loop_stable_for_every_inertia(drives, envelope):
    for j, d in enumerate(drives.joints):
        for jl in np.geomspace(envelope.minimum[j], envelope.maximum[j], 120):
            assert drive_tf.is_hurwitz(drive_tf.rrc_loop(d, jl).den), (d.name, jl)


@pytest.mark.parametrize("joint", [0, 6])
def test_rrc_bandwidth_300_to_500_at_joints_1_and_7(drives, envelope, joint):
    """At the median inertia (joint 7: the thesis beam) and at the maximum."""
    d = drives[joint]
    for jl in (envelope.median[joint], envelope.maximum[joint]):
        loop = drive_tf.rrc_loop(d, jl)
        assert 300.0 <= drive_tf.bandwidth_rad_s(loop.num, loop.den) <= 500.0, jl


def test_rrc_closed_loop_coefficients_match_thesis_list(drives):
    """A4, A0, B0, B1, B3 as printed in SPEC section 3."""
    d, jl = drives[0], 7.0
    loop = drive_tf.rrc_loop(d, jl)
    n, kc = d.N, d.Kc
    assert loop.den[0] == pytest.approx(n**2 * d.T2 * jl * d.Jm)
    assert loop.den[-1] == pytest.approx(n**2 * d.Kf * d.Bm + d.Bl * d.Kf + n * kc * d.Bl * d.Kf)
    assert loop.num[-1] == pytest.approx(n * kc * d.Bl * d.Kf)
    assert loop.num[-2] == pytest.approx(n * kc * (d.T1 * d.Bl * d.Kf + jl * d.Kf + d.Bl * d.Bf))
    assert loop.num[0] == pytest.approx(n * kc * d.T1 * jl * d.Bf)


def _low_frequency_coefficients(d, jl):
    """Tc/theta_l = A (Jl s^2 + Bl s) / B = h1 s + h2 s^2 + ..., exactly from the polynomials."""
    loop = drive_tf.rrc_loop(d, jl)
    num = np.polymul(loop.den, [jl, d.Bl, 0.0])[::-1]  # low powers first
    den = loop.num[::-1]
    # power series of num/den: c_k = (num_k - sum_{i<k} c_i den_{k-i}) / den_0
    c = []
    for k in range(3):
        c.append((num[k] - sum(c[i] * den[k - i] for i in range(k) if k - i < len(den))) / den[0])
    return c[1], c[2]


def test_equivalent_damping_is_the_low_frequency_term(drives):
    """Eq. 3.49: Beq = the s-coefficient of Tc/theta_l (steady Tc per unit velocity)."""
    for d in drives.joints:
        h1, _ = _low_frequency_coefficients(d, 3.0)
        assert h1 == pytest.approx(drive_tf.equivalent_damping(d), rel=1e-9)


def test_equivalent_inertia_is_the_low_frequency_term_without_damping(drives):
    """Eq. 3.48: Jeq = the s^2-coefficient with no damping losses (Bm = Bl = 0)."""
    for d in drives.joints:
        lossless = dataclasses.replace(d, Bm=0.0, Bl=0.0)
        for jl in (0.01, 1.0, 50.0):
            # with Bl = 0 the loop has a pole-zero pair at s = 0; cancel it: divide num and den by
            # s
            loop = drive_tf.rrc_loop(lossless, jl)
            num = np.polymul(loop.den, [jl, 0.0, 0.0])
            series_num = np.trim_zeros(num, "b")[::-1]
            series_den = np.trim_zeros(loop.num, "b")[::-1]
            shift = (len(num) - len(np.trim_zeros(num, "b"))) - (
                len(loop.num) - len(np.trim_zeros(loop.num, "b"))
            )
            assert shift == 2  # Tc/theta_l starts at s^2: a pure inertia at low frequency
            assert series_num[0] / series_den[0] == pytest.approx(
                drive_tf.equivalent_inertia(lossless, jl), rel=1e-9
            )
