"""The findings' robustness study (issue 24 item 2): the spec's new keys, the Case fields it
varies, and a tiny run on the sweep's Dask path whose share lands in the findings report."""

import json
import shlex

import pytest

from rrc_control.case import case, model_drives, real_drives, with_settings
from rrc_studies.findings import FINDINGS, runs_of
from rrc_studies.reproduce import add_robustness
from rrc_studies.robustness import FINDINGS_SPEC, robustness_section, run_robustness
from rrc_studies.sweep import plan
from rrc_studies.sweep_spec import SpecError, load_spec, parse_spec

pytestmark = pytest.mark.hang_guard(300, "a tiny robustness sweep on a local Dask cluster")

TINY = """
name: tiny_findings
findings: ["Payload: ECT about unchanged"]
repetitions: 1
samples: 2
seed: 3
parameters:
  jm_factor: {uniform: {low: 0.5, high: 2.0}, joints: [5, 6, 7]}
  kf_factor: [{uniform: {low: 0.8, high: 1.5}, joints: [7]}]
  path_speed_m_s: {uniform: {low: 0.2, high: 0.25}}
  motor_inertia_estimate_error: {uniform: {low: -0.3, high: 0.3}, controllers: [ect]}
"""


def test_every_finding_names_its_runs_and_the_shipped_spec_loads():
    assert {s for s, _ in FINDINGS} == set(__import__("rrc_studies.findings").findings.COMPARISONS)
    assert runs_of("100 Hz: CTDMF about unchanged") == [
        ("ctdmf", "rate100"),
        ("ctdmf", "baseline"),
    ]
    spec = load_spec(FINDINGS_SPEC)
    # the 4 that do not hold and the 3 that hold in direction only (`rrcsim reproduce`)
    assert len(spec.findings) == 7 and spec.controllers == ("ctdmf", "ect", "ctcmf", "pd")
    assert len(spec.runs) == 14  # the pairs the seven findings compare, each once
    assert ("pd", "hardware") in spec.runs and ("ect", "hardware_payload") in spec.runs
    assert [rid for rid, *_ in plan(spec)][:2] == ["000000/ctdmf/rate100", "000000/ctdmf/baseline"]
    labels = spec.sampled_labels()
    assert "jm_factor_1" not in labels and "kf_factor_7" in labels and "kf_factor_4" not in labels
    for k in range(20):  # every draw inside its documented range, on the runs it names
        ect, ctcmf = spec.case_of(k, "ect", "baseline"), spec.case_of(k, "ctcmf", "no_acc")
        assert ect.jm_scale == ctcmf.jm_scale and ect.jm_scale[0] == 1.0
        assert all(0.5 <= f <= 2.0 for f in ect.jm_scale[1:])
        assert all(0.6 <= f <= 1.1 for f in ect.kf_scale[4:6]) and 0.8 <= ect.kf_scale[6] <= 1.5
        assert 0.7 <= ect.model_jm_scale[0] <= 1.3 and ctcmf.model_jm_scale == (1.0,) * 7
        assert 0.2 <= ect.speed_m_s <= 0.25 and 0.0 <= ect.friction_scale <= 1.0
        assert not ctcmf.use_acceleration and ect.use_acceleration
        # the hardware runs: the real arm's Kc and friction drawn (their own ranges), the rest
        # of the hardware case kept; the simulation runs keep Kc exact
        hw, pd = spec.case_of(k, "ect", "hardware_payload"), spec.case_of(k, "pd", "hardware")
        assert all(0.8 <= f <= 1.2 for f in hw.kc_scale) and hw.kc_scale == pd.kc_scale
        assert ect.kc_scale == (1.0,) * 7 and hw.model_kc_scale == (1.0,) * 7
        assert 0.0 <= hw.friction_scale <= 2.0 and hw.friction_scale == pd.friction_scale
        assert hw.friction_scale != ect.friction_scale and hw.jm_scale == ect.jm_scale
        assert hw.dac_bits == 12 and hw.resolver_lsb_rad > 0 and hw.payload_scale == 1.0
        assert not hw.use_acceleration and pd.payload_scale == 0.0
    columns = spec.sampled_columns(0, "pd", "hardware")
    assert columns["friction_scale"] != columns["friction_scale"]  # NaN: not this run's
    assert 0.8 <= columns["kc_factor_7[hardware,hardware_payload]"] <= 1.2
    assert spec.sampled_columns(0, "ect", "baseline")["friction_scale"] <= 1.0


@pytest.mark.parametrize(
    "text, key",
    [
        (TINY.replace("Payload: ECT", "Payload: PID"), "findings[0]: unknown finding"),
        (TINY + "cases: [baseline]\n", "cases: give `findings` or `cases`"),
        (TINY + "controllers: [ect]\n", "controllers: given by `findings`"),
        (TINY + "base: hardware\n", "base: with `findings` or `cases`"),
        (TINY.replace("joints: [5, 6, 7]", "joints: [5, 8]"), "joints: must be a list"),
        (
            TINY.replace(
                "joints: [7]}]", "joints: [7]}, {uniform: {low: 1, high: 2}, joints: [7]}]"
            ),
            "two entries draw the same joint",
        ),
        (
            TINY + "  kc_factor: {uniform: {low: 0.8, high: 1.2}, cases: [hardware]}\n",
            "kc_factor.cases: 'hardware' is not a case of the spec's runs",
        ),
        (
            TINY
            + "  friction_scale: [{uniform: {low: 0, high: 1}, cases: [payload]},\n"
            + "    {uniform: {low: 0, high: 2}, cases: [baseline, payload]}]\n",
            "case payload is in two entries for friction_scale",
        ),
        (
            TINY
            + "  friction_scale: [{uniform: {low: 0, high: 1}},\n"
            + "    {uniform: {low: 0, high: 2}, cases: [payload, baseline]}]\n",
            "the entry without `cases` for friction_scale is left no runs",
        ),
        (
            TINY
            + "  friction_scale: [{uniform: {low: 0, high: 1}}, {uniform: {low: 0, high: 2}}]\n",
            "two entries draw for the same runs",
        ),
        (  # `cases` is for a spec with runs (findings or cases)
            "controllers: [ect]\nseed: 1\nparameters:\n"
            + "  friction_scale: {uniform: {low: 0, high: 1}, cases: [baseline]}\n",
            "parameters.friction_scale.cases: unknown key",
        ),
    ],
)
def test_a_bad_robustness_spec_is_refused_naming_its_key(text, key):
    with pytest.raises(SpecError, match=key.replace("[", r"\[").replace("]", r"\]")):
        parse_spec(text)


def test_the_new_case_fields_scale_the_drives_the_plant_and_the_controllers_use(drives):
    c = with_settings(
        case("baseline", "ect"),
        {"jm_scale": "1,1,1,1,1,1,2", "kf_scale": "1,1,1,1,1,1,0.5", "model_jm_scale": [1.5] * 7},
    )
    arm = real_drives(drives, c.kc_scale, c.jm_scale, c.kf_scale)[6]
    model = model_drives(drives, c.model_kc_scale, c.jm_scale, c.kf_scale, c.model_jm_scale)[6]
    assert arm.Jm == 2 * drives[6].Jm and arm.Kf == 0.5 * drives[6].Kf
    assert arm.Bf == 0.5 * drives[6].Bf  # Kf/Bf kept
    assert model.Jm == pytest.approx(3 * drives[6].Jm) and model.Kf == arm.Kf
    assert real_drives(drives, (1.0,) * 7) is drives  # the nominal arm untouched


def test_a_tiny_robustness_run_reports_the_share_in_the_findings_report(tmp_path):
    """Two drawn arms, one finding, one circle repetition: through the sweep (Dask, one worker),
    judged by the matrix's own check, written into report.md and findings.json."""
    spec = tmp_path / "tiny.yaml"
    spec.write_text(TINY)
    result = run_robustness(tmp_path / "robustness", spec, workers=1, progress=False)
    assert result["runs"] == 4 and result["lost"] == 0 and result["arms"] == 2
    (f,) = result["findings"]
    assert f["finding"] == "Payload: ECT about unchanged" and f["arms"] == 2
    assert sum(f["counts"].values()) == 2 and len(f["per_arm"]) == 2
    evaluable = 2 - f["counts"]["not evaluable"]
    assert f["share_holds"] == (f["counts"]["holds"] / evaluable if evaluable else None)
    change = f["changes"]["ect/payload vs ect"]
    assert set(change) == {"L2_T_mm", "Linf_T_mm", "L2_O_mrad", "Linf_O_mrad", "CO_mm"}
    assert all(lo <= mid <= hi for lo, mid, hi in change.values())
    table = __import__("pyarrow.parquet").parquet.read_table(
        tmp_path / "robustness" / "runs.parquet"
    )
    rows = table.to_pylist()
    assert {r["case"] for r in rows} == {"baseline", "payload"}
    assert all(f"--case {r['case']}" in r["command"] for r in rows)
    assert all("speed_m_s=" in r["command"] and "jm_scale=" in r["command"] for r in rows)
    ect = [r for r in rows if r["controller"] == "ect"]
    assert all("model_jm_scale=" in r["command"] for r in ect)
    assert shlex.split(rows[0]["command"])[:2] == ["rrcsim", "run"]
    # the findings report: a section after the findings table, the share in findings.json
    (tmp_path / "report.md").write_text(
        "# r\n\n## Findings (SPEC section 8)\n\n| x |\n\n## baseline\n"
    )
    (tmp_path / "findings.json").write_text(
        json.dumps([{"finding": "Payload: ECT about unchanged"}, {"finding": "other"}])
    )
    add_robustness(tmp_path, result)
    report = (tmp_path / "report.md").read_text()
    assert report.index("## Robustness") < report.index("## baseline")
    assert "\n".join(robustness_section(result)) in report
    saved = json.loads((tmp_path / "findings.json").read_text())
    assert saved[0]["robustness"]["arms"] == 2 and "robustness" not in saved[1]
