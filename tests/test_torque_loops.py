"""Issue 24 item 1: each scheme's torque or velocity loop as the code builds it, its DC gain on a
free and a held link equal to the closed forms, and the step-response figures."""

import math

import pytest

from rrc_control.model_following import CTCMF_BASELINE, CTDMF_BASELINE
from rrc_studies.analysis import dc_gain_table, write_dc_gains
from rrc_studies.torque_loops import LOOPS, dc_gains, joint_loop


@pytest.fixture(scope="module")
def gains(drives, envelope):
    return dc_gains(drives, envelope)


def test_the_table_equals_the_closed_forms(gains, drives, envelope):
    assert len(gains) == len(LOOPS) * 7 * 3
    for g in gains:
        assert g.free == pytest.approx(g.free_closed_form, rel=1e-8, abs=1e-12), g
        assert g.held == pytest.approx(g.held_closed_form, rel=1e-8, abs=1e-12), g
    a, wn = CTCMF_BASELINE.a, CTCMF_BASELINE.wn
    for g in (g for g in gains if g.loop == "ctcmf"):
        d, jl_min = drives[g.joint - 1], envelope.minimum[g.joint - 1]
        delta = d.Kf * d.Bm / (d.T2 * jl_min * d.Jm * a**2 * wn**2)
        assert g.free == pytest.approx(1.0, rel=1e-9)  # free link: 1 at every Jl
        assert g.held == pytest.approx(1.0 / (1.0 - delta), rel=1e-9)  # held: 1/(1 - delta)
    held = {g.joint: g.held for g in gains if g.loop == "ctcmf"}
    assert held[6] == pytest.approx(1.080, abs=5e-4) and held[7] == pytest.approx(1.047, abs=5e-4)
    for g in gains:
        if g.loop in ("pd", "ect+rate", "ctdmf"):
            assert g.free == pytest.approx(1.0, rel=1e-9)
        if g.loop in ("ect", "ect+rate"):
            assert g.held == pytest.approx(1.0, rel=1e-9)  # S cancels N Kc/(1 + N Kc), Eq. 3.56
    # CTDMF: the continuous delta with Tustin's warped frequencies, at the scheduled Jl
    h = CTDMF_BASELINE.h_s
    a_w, wn_w = ((2 / h) * math.tanh(x * h / 2) for x in (CTDMF_BASELINE.a, CTDMF_BASELINE.wn))
    g = next(g for g in gains if g.loop == "ctdmf" and g.joint == 6 and g.jl_case == "min")
    d = drives[5]
    assert g.held == pytest.approx(1 / (1 - d.Kf * d.Bm / (d.T2 * g.jl * d.Jm * a_w**2 * wn_w**2)))


def test_every_loop_is_stable_but_the_1khz_loop_on_a_held_light_wrist(gains):
    """Free links: every loop stable at every Jl. Held links: all but CTDMF's at the unloaded
    wrist (joint 6 at its min = median Jl, joint 7 at its min), where the loop scheduled for a
    light free link diverges against a held one (found here, issue 24)."""
    assert all(g.free_stable for g in gains)
    unstable = {(g.loop, g.joint, g.jl_case) for g in gains if not g.held_stable}
    assert unstable == {("ctdmf", 6, "min"), ("ctdmf", 6, "median"), ("ctdmf", 7, "min")}


def test_the_free_link_has_no_angle_state(drives, envelope):
    """The free link's common angle is removed (g - q), the held link's q and q' dropped."""
    for loop in ("pd", "ect", "ctcmf"):
        free = joint_loop(loop, drives, 0, float(envelope.median[0]), "free", envelope.minimum)
        held = joint_loop(loop, drives, 0, float(envelope.median[0]), "held", envelope.minimum)
        extra = {"pd": 1, "ect": 0, "ctcmf": 3}[loop]
        assert free.nstates == 4 + extra and held.nstates == 3 + extra


def test_the_table_is_written(gains, tmp_path):
    """The CSV and markdown tables (the step figures are checked with the rest of `rrcsim
    analyze`'s output: tests/test_cli_and_layout.py)."""
    csv = write_dc_gains(gains, tmp_path / "dc_gains.csv").read_text().splitlines()
    assert csv[0].startswith("loop,joint,jl_case") and len(csv) == 1 + len(gains)
    md = "\n".join(dc_gain_table(gains))
    assert "| CTCMF: analog model following (designed at min Jl), Td -> Ts | 6 |" in md
    assert "1.0803 / 1.0803 / 1.0803" in md
