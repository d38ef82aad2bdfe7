"""`rrcsim reproduce` on the sweep's path (issue 23 item 3): the matrix is a sweep spec
(config/sweeps/matrix.yaml) whose runs are the named cases' own, run as lanes into a Parquet
table that the report is made from; a stopped reproduce keeps its rows."""

import json
from dataclasses import replace

import pyarrow.parquet as pq
import pytest

from metrics_node.iso_metrics import KEYS
from rrc_bringup.cli import build_parser
from rrc_control.schemes import CONTROLLERS
from rrc_sim.cases import CASES, case
from rrc_sim.iso_run import run_iso
from rrc_studies.findings import evaluate
from rrc_studies.reproduce import MATRIX_SPEC, matrix_spec, run_matrix, write_report
from rrc_studies.sweep import TABLE, SweepError, plan, run_sweep
from rrc_studies.sweep_spec import load_spec, parse_spec

pytestmark = pytest.mark.hang_guard(300, "a tiny matrix in this process and on Dask")

TINY = """
name: matrix
controllers: [pd, ect]
cases: [baseline, rate100]
repetitions: 1
seed: 0
"""


def test_the_matrix_spec_is_every_controller_on_every_named_case():
    spec = load_spec(MATRIX_SPEC)
    assert spec.name == "matrix" and spec.n_samples == 1 and spec.repetitions == 5
    assert spec.runs == tuple((c, k) for k in CASES for c in CONTROLLERS)  # case-major
    assert [rid for rid, *_ in plan(spec)][:2] == ["000000/pd/baseline", "000000/ect/baseline"]
    for c, k in spec.runs:  # each run is the named case itself (its name aside)
        mine, named = spec.case_of(0, c, k), case(k, c)
        assert replace(mine, name=named.name, description=named.description) == named
    assert matrix_spec(2).repetitions == 2 and matrix_spec(2).fingerprint() != spec.fingerprint()
    with pytest.raises(SweepError, match="--repetitions"):
        matrix_spec(0)


def test_jobs_says_dask_workers_and_one_runs_in_this_process():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    jobs = next(a for a in sub.choices["reproduce"]._actions if a.dest == "jobs")
    assert jobs.default == 2 and "Dask workers" in jobs.help and "this process" in jobs.help


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    d = tmp_path_factory.mktemp("matrix")
    spec = parse_spec(TINY)
    records, summary = run_matrix(d / "out", jobs=1, progress=False, spec=spec)
    return d, spec, records, summary


def test_a_matrix_run_in_this_process_is_each_named_case_run_alone_bit_for_bit(tiny):
    d, spec, records, summary = tiny
    assert summary["in_process"] and (summary["executed"], summary["lost"]) == (4, 0)
    assert [(r["controller"], r["case"]) for r in records] == list(spec.runs)
    for r in records:
        alone = run_iso(r["controller"], r["case"], repetitions=1).record()
        assert r["metrics"] == alone["metrics"]  # exactly
        assert r["faults"] == [] and r["sim_time_s"] == alone["sim_time_s"]
        assert r["description"] == alone["description"]
        assert r["parameters"] == alone["parameters"]
        assert f"--case {r['case']}" in r["command"]
    rows = pq.read_table(d / "out" / TABLE).to_pylist()
    assert [(r["controller"], r["case"]) for r in rows] == list(spec.runs)


def test_the_report_is_made_from_the_table(tiny):
    d, spec, records, _ = tiny
    report = write_report(records, 1.0, d / "out", 1).read_text()
    for r in records:
        cells = " | ".join(f"{r['metrics'][k]:.3f}" for k in r["metrics"])
        assert f"| {r['controller'].upper()} | {cells} |" in report
    saved = json.loads((d / "out" / "results.json").read_text())["runs"]
    assert [x["metrics"] for x in saved] == [r["metrics"] for r in records]
    findings = json.loads((d / "out" / "findings.json").read_text())
    rows = pq.read_table(d / "out" / TABLE).to_pylist()
    table = {(r["controller"], r["case"]): {k: r[k] for k in KEYS} for r in rows}
    assert findings == evaluate(table)  # judged on the table's runs
    assert any(f["status"] == "not evaluable" for f in findings)  # (runs this matrix lacks)
    assert any(f["status"] != "not evaluable" for f in findings)
    assert (d / "out" / "case_rate100.png").stat().st_size > 10_000


def test_a_stopped_reproduce_keeps_its_rows_and_the_next_runs_the_rest(tiny, tmp_path):
    """On Dask (2 workers) from a table with 3 of the 4 rows: only the missing one runs, and its
    row is the in-process run's."""
    d, spec, records, _ = tiny
    out = tmp_path / "out"
    out.mkdir()
    table = pq.read_table(d / "out" / TABLE)
    pq.write_table(table.take([0, 1, 3]), out / TABLE)
    again, summary = run_matrix(out, jobs=2, progress=False, spec=spec)
    assert not summary["in_process"] and (summary["skipped"], summary["executed"]) == (3, 1)
    assert [r["metrics"] for r in again] == [r["metrics"] for r in records]
    report = write_report(again, summary["wall_s"], out, 2, kept=summary["skipped"]).read_text()
    assert "on 2 process(es) (3 of them kept from an earlier run in this directory)." in report
    # a matrix of other repetitions (or another build) is replaced, as reproduce replaced its
    # results; another sweep's table is refused
    other = parse_spec(TINY.replace("repetitions: 1", "repetitions: 2"))
    pq.write_table(table.take([0]), out / TABLE)
    with pytest.raises(SweepError, match="another sweep"):
        run_sweep(other, out, workers=1, resume=True, progress=False, in_process=True)
    _, summary = run_matrix(out, jobs=1, progress=False, spec=other.with_samples(1))
    assert (summary["skipped"], summary["executed"], summary["runs"]) == (0, 4, 4)
    foreign = parse_spec(TINY.replace("name: matrix", "name: mine"))
    with pytest.raises(SweepError, match="another sweep"):
        run_matrix(out, jobs=1, progress=False, spec=foreign)
