"""rrcsim sweep (issue 12 part 1): the spec's gate, the sampling, `rrcsim run --set`, and tiny
sweeps on a local Dask cluster: rows that reproduce through their command, a tripped run as a
row, --resume, a worker killed mid-sweep."""

import json
import math
import os
import shlex
import signal
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from distributed.diagnostics.plugin import WorkerPlugin

from metrics_node.iso_metrics import KEYS
from rrc_control.case import case, setting_text, settings_of, with_settings
from rrc_studies.sweep import (
    TABLE,
    SweepError,
    explained,
    influence,
    plan,
    read_table,
    run_chunk,
    run_sweep,
)
from rrc_studies.sweep_spec import SpecError, load_spec, parse_spec

pytestmark = pytest.mark.hang_guard(600, "tiny sweeps on a local Dask cluster")

BIN = Path(sys.executable).parent
SWEEPS = Path(__file__).resolve().parents[1] / "src" / "rrc_studies" / "config" / "sweeps"
BASE = """
name: tiny
controllers: [ect, pd]
base: hardware
repetitions: 1
samples: 2
seed: 5
"""


def spec_of(parameters: str, head: str = BASE):
    return parse_spec(head + parameters)


# --- the spec's gate: every error names its key ---------------------------------------------


@pytest.mark.parametrize(
    "text, key",
    [
        (BASE + "colour: red\n", "colour: unknown key"),
        (BASE.replace("seed: 5", ""), "seed: required"),
        (BASE.replace("[ect, pd]", "[ect, pid]"), "controllers[1]: unknown controller 'pid'"),
        (BASE.replace("samples: 2", "samples: 0"), "samples: must be an integer >= 1"),
        (BASE.replace("base: hardware", "base: lab"), "base: unknown case 'lab'"),
        (
            BASE.replace("base: hardware", "base: {case: hardware, dac_bit: 3}"),
            "base.dac_bit: not a case field",
        ),
        (BASE + "parameters:\n  stiffness: [1]\n", "parameters.stiffness: unknown parameter"),
        (
            BASE + "parameters:\n  command_rate_hz: [40, 30]\n",
            "parameters.command_rate_hz.grid[1]: 30 Hz",
        ),
        (
            BASE + "parameters:\n  command_rate_hz: {uniform: {low: 10, high: 100}}\n",
            "parameters.command_rate_hz.uniform: the command rate takes a grid",
        ),
        (BASE + "parameters:\n  kp: [1, 2]\n", "parameters.kp: mixes PD (kp in 1/s) and CT/ECT"),
        (
            BASE + "parameters:\n  kd: {controllers: [pd], grid: [1]}\n",
            "parameters.kd.controllers: PD has no kd",
        ),
        (
            BASE + "parameters:\n  kp: {controllers: [ctdmf], grid: [1]}\n",
            "parameters.kp.controllers: 'ctdmf' is not one of the sweep's",
        ),
        (
            BASE
            + "parameters:\n  kp: [{controllers: [ect], grid: [1]}, {controllers: [ect], grid: "
            "[2]}]\n",
            "parameters.kp[1]: controller ect already has a kp entry",
        ),
        (
            BASE + "parameters:\n  friction_scale: {uniform: {low: 1.0, high: 0.5}}\n",
            "parameters.friction_scale.uniform.high: must be > low",
        ),
        (
            BASE + "parameters:\n  friction_scale: {uniform: {low: -0.5, high: 0.5}}\n",
            "parameters.friction_scale.uniform.low: -0.5 is out of range",
        ),
        (
            BASE + "parameters:\n  kc_factor: {normal: {mean: 1, std: 0.1}}\n",
            "parameters.kc_factor.normal.low: required",
        ),
        (
            BASE + "parameters:\n  kc_factor: {normal: {mean: 1, std: 0, low: 0.5}}\n",
            "parameters.kc_factor.normal.std: must be > 0",
        ),
        (
            BASE + "parameters:\n  kc_factor: {uniform: {low: 0.8, hi: 1.2}}\n",
            "parameters.kc_factor.uniform.hi: unknown key",
        ),
        (
            BASE + "parameters:\n  kc_factor: [[1, 1, 1, 1, 1, 1]]\n",
            "parameters.kc_factor.grid[0]: must be one number or 7",
        ),
        (
            BASE + "parameters:\n  kc_factor: [0.9, 0]\n",
            "parameters.kc_factor.grid[1]: 0.0 is out of range",
        ),
        (
            BASE + "parameters:\n  friction_scale: {grid: [1], uniform: {low: 0, high: 1}}\n",
            "parameters.friction_scale: needs exactly one",
        ),
        (
            BASE.replace("base: hardware", "base: baseline")
            + "parameters:\n  payload_estimate_error: [0.1]\n",
            "parameters.payload_estimate_error: the base case has no payload",
        ),
    ],
)
def test_a_bad_spec_is_refused_naming_its_key(text, key):
    with pytest.raises(SpecError) as err:
        parse_spec(text, where="s.yaml")
    assert f"s.yaml: {key}" in str(err.value)


def test_the_shipped_specs_load_with_the_stated_uncertainties():
    assert (
        load_spec(SWEEPS / "chapter5_identified.yaml").identify
        and not load_spec(SWEEPS / "chapter5.yaml").identify
    )
    c5 = load_spec(SWEEPS / "chapter5.yaml")
    assert c5.controllers == ("pd", "ect", "ctcmf", "ctdmf") and c5.n_samples == 500
    cases = [c5.case_of(k, "ect") for k in range(200)]
    kc = np.array([c.kc_scale for c in cases])
    assert 0.8 <= kc.min() < 0.82 and 1.18 < kc.max() <= 1.2  # +/-20% per joint, each joint drawn
    assert abs(np.corrcoef(kc[:, 0], kc[:, 1])[0, 1]) < 0.2
    friction = np.array([c.friction_scale for c in cases])
    assert 0 <= friction.min() < 0.05 and 1.95 < friction.max() <= 2.0
    ratio = np.array([c.payload_estimate_scale / c.payload_scale for c in cases])
    assert (
        {c.payload_scale for c in cases} == {1.0}
        and 0.75 <= ratio.min() < 0.77
        and 1.23 < ratio.max() <= 1.25
    )
    assert cases[0].resolver_lsb_rad > 0 and cases[0].dac_bits == 12  # the hardware arm
    gains = load_spec(SWEEPS / "gains.yaml")
    points = {
        (c.kp, c.kd, c.hc_s) for c in (gains.case_of(k, "ctcmf") for k in range(gains.n_samples))
    }
    assert (
        len(points) == gains.n_samples == 18
        and (200.0, 20.0, 0.01) in points
        and (400.0, 10.0, 0.025) in points
    )


# --- sampling: a sample depends only on (seed, index) ---------------------------------------


def test_a_sample_depends_only_on_seed_and_index():
    params = (
        "parameters:\n  kc_factor: {uniform: {low: 0.8, high: 1.2}}\n  friction_scale: "
        "{normal: {mean: 1, std: 0.5, low: 0, high: 2}}\n"
    )
    a = spec_of(params)
    more = a.with_samples(7)
    other_params = spec_of(params + "  payload_mass_kg: {uniform: {low: 0, high: 20}}\n")
    for k in range(2):
        assert a.sample(k) == more.sample(k)
        assert {x: other_params.sample(k)[x] for x in a.sample(k)} == a.sample(
            k
        )  # another parameter changes no draw
    assert a.sample(0) != a.sample(1)
    assert spec_of(params, BASE.replace("seed: 5", "seed: 6")).sample(0) != a.sample(0)
    friction = [more.with_samples(300).sample(k)["friction_scale"] for k in range(300)]
    assert (
        0 <= min(friction) and max(friction) <= 2 and abs(np.mean(friction) - 1) < 0.1
    )  # cut to its bounds


def test_grid_points_times_draws_and_the_mapping_to_case_fields():
    spec = spec_of(
        "parameters:\n  kp: [{controllers: [pd], grid: [3, 9]}, {controllers: [ect], grid: "
        "[100]}]\n"
        "  payload_mass_kg: [6.1]\n  payload_estimate_error: {uniform: {low: -0.25, high: 0.25}}\n"
        "  command_rate_hz: [40, 100]\n"
    )
    assert spec.n_samples == 2 * 2 * 2  # two draws x (2 PD gains x 2 rates)
    # sample k: draw k // 4 at grid point k % 4 (the first grid dimension slowest)
    assert [spec.case_of(k, "pd").kp for k in range(8)] == [3, 3, 9, 9] * 2
    assert [spec.case_of(k, "pd").hc_s for k in range(4)] == [0.025, 0.01, 0.025, 0.01]
    assert {spec.case_of(k, "ect").kp for k in range(8)} == {100.0}
    e0 = spec.sample(0)["payload_estimate_error"]
    assert (
        spec.sample(3)["payload_estimate_error"] == e0 != spec.sample(4)["payload_estimate_error"]
    )  # same arm per draw
    c = spec.case_of(0, "ect")
    assert c.payload_scale == 0.5 and c.payload_estimate_scale == 0.5 * (1 + e0)
    cols = spec.sampled_columns(0, "ect")
    assert (
        math.isnan(cols["kp[pd]"]) and cols["kp[ect]"] == 100.0 and cols["command_rate_hz"] == 40.0
    )


def test_the_most_influential_parameter_is_found_when_its_effect_is_not_monotonic():
    rng = np.random.default_rng(0)
    x1, x2, x3 = rng.uniform(-1, 1, 200), rng.uniform(0, 1, 200), rng.uniform(0, 1, 200)
    y = (
        10 * x1**2 + 0.5 * x2
    )  # a V in x1 (rank correlation ~0), a small slope in x2, nothing in x3
    rows = [
        {"sampled.a": a, "sampled.b": b, "sampled.c": c, "sampled.fixed": 1.0, "m": v}
        for a, b, c, v in zip(x1, x2, x3, y)
    ]
    best = influence(rows, ["a", "b", "c", "fixed"], "m")
    assert best["parameter"] == "a" and best["explained"] > 0.9 and abs(best["spearman"]) < 0.2
    assert explained(x3, y) < 0.1 and explained(x2, y) < explained(x1, y)
    assert explained(np.repeat([1.0, 2.0], 50), np.repeat([3.0, 5.0], 50)) == pytest.approx(
        1.0
    )  # a grid: by its values
    assert influence(rows, ["fixed"], "m") is None


def test_case_settings_round_trip_exactly_and_refuse_bad_input():
    c = replace(
        case("hardware", "ect"),
        kc_scale=(1 / 3, 0.1, 1.2, 1, 1, 1, 0.8),
        friction_scale=2 / 3,
        kp=123.456789012345,
        use_acceleration=False,
        dac_bits=10,
    )
    base = case("hardware", "ect")
    texts = settings_of(c, base)
    assert set(texts) == {"kc_scale", "friction_scale", "kp", "use_acceleration", "dac_bits"}
    assert with_settings(base, texts) == c  # floats by repr: bit-exact
    assert setting_text("friction_scale", 2 / 3) == repr(2 / 3)
    with pytest.raises(ValueError, match="--set kc: not a case field"):
        with_settings(base, {"kc": "1"})
    with pytest.raises(ValueError, match="kc_scale must be 7 positive"):
        with_settings(base, {"kc_scale": "1,1"})
    with pytest.raises(ValueError, match="--set use_velocity='yes'"):
        with_settings(base, {"use_velocity": "yes"})


def test_run_chunk_keeps_order_and_a_tripped_or_failed_run_is_a_row_with_its_fault():
    good = replace(case("baseline", "ect"), name="good")
    bad = replace(
        case("hardware", "ect"), kp=40000.0, name="bad"
    )  # commanded torque beyond the limit at once
    cannot = replace(
        case("baseline", "pd"), hc_s=0.0125, name="cannot"
    )  # not whole plant ticks: the loop refuses it
    rows = run_chunk([bad, good, cannot], repetitions=1)
    assert rows[0]["metrics"] is None and "commanded torque" in rows[0]["fault"]
    assert (
        rows[1]["fault"] is None and 0.3 < rows[1]["metrics"]["L2_T_mm"] < 1.0
    )  # ECT baseline, one turn
    assert rows[1]["sim_time_s"] > 10 > rows[0]["sim_time_s"]
    assert rows[2]["metrics"] is None and rows[2]["fault"].startswith(
        "error: ValueError: hc_s = 0.0125 s must be a whole number of plant ticks"
    )


# --- tiny sweeps on a local Dask cluster ------------------------------------------------------

TINY = (
    BASE
    + """parameters:
  kc_factor: {uniform: {low: 0.8, high: 1.2}}
  friction_scale: {uniform: {low: 0.0, high: 2.0}}
  kp: {controllers: [ect], grid: [200, 40000]}
"""
)
# 2 draws x 2 ECT gains = 4 samples x 2 controllers; ECT at kp 40000 trips at once


def _same(a: dict, b: dict) -> bool:
    """Rows equal, NaN equal to NaN (a gain a controller does not take)."""
    return a.keys() == b.keys() and all(
        a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k]))
        for k in a
    )


def _rrcsim(*args):
    return subprocess.run(
        [str(BIN / "rrcsim"), *args], capture_output=True, text=True, timeout=500
    )


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    (d / "tiny.yaml").write_text(TINY)
    run = _rrcsim(
        "sweep",
        str(d / "tiny.yaml"),
        "--out",
        str(d / "out"),
        "--workers",
        "2",
        "--json",
        "-",
        "--no-progress",
    )
    assert run.returncode == 0, run.stderr
    return d, json.loads(run.stdout), pq.read_table(d / "out" / TABLE).to_pylist()


def test_a_sweep_writes_one_row_per_run_a_summary_and_plots(swept):
    d, summary, rows = swept
    assert [r["run_id"] for r in rows] == [rid for rid, *_ in plan(load_spec(d / "tiny.yaml"))]
    assert (summary["runs"], summary["completed"], summary["faulted"], summary["lost"]) == (
        8,
        6,
        2,
        0,
    )
    assert summary["aggregate_rtf"] > 0 and summary["wall_s"] > 0
    assert json.loads((d / "out" / "summary.json").read_text())["runs"] == 8
    tripped = [r for r in rows if r["fault"]]
    assert {(r["controller"], r["case.kp"]) for r in tripped} == {("ect", 40000.0)}
    assert all(r[k] is None for r in tripped for k in KEYS)
    assert all(r["L2_T_mm"] > 0 for r in rows if not r["fault"])
    pd_rows = [r for r in rows if r["controller"] == "pd"]
    assert all(
        math.isnan(r["sampled.kp"]) and r["case.kp"] == 6.0 for r in pd_rows
    )  # the ECT grid is not PD's
    ect0 = next(r for r in rows if r["run_id"] == "000000/ect")
    assert ect0["case.kc_scale"] == [ect0[f"sampled.kc_factor_{j}"] for j in range(1, 8)]
    for name in ("distributions.png", "influence_ect.png", "influence_pd.png"):
        assert (d / "out" / name).stat().st_size > 10_000
    assert not list((d / "out" / "parts").glob("*"))


def test_a_row_reruns_through_its_command_to_1e_9(swept):
    _, _, rows = swept
    row = next(r for r in rows if r["run_id"] == "000002/ect")  # a drawn arm, completed
    words = shlex.split(row["command"])
    assert words[:2] == ["rrcsim", "run"] and "--set" in words
    run = _rrcsim(*words[1:], "--json", "-")
    assert run.returncode == 0, run.stderr
    metrics = json.loads(run.stdout)["metrics"]
    for k in KEYS:
        assert abs(metrics[k] - row[k]) <= 1e-9, (k, metrics[k], row[k])


def test_resume_runs_only_what_the_table_lacks(swept, tmp_path):
    d, _, rows = swept
    out = tmp_path / "out"
    out.mkdir()
    table = pq.read_table(d / "out" / TABLE)
    keep = [i for i, r in enumerate(rows) if r["run_id"] not in ("000002/pd", "000003/ect")]
    pq.write_table(table.take(keep), out / TABLE)
    spec = load_spec(d / "tiny.yaml")
    with pytest.raises(SweepError, match="already holds 6 runs of this sweep: --resume"):
        run_sweep(spec, out, workers=1, progress=False, plots=False)
    summary = run_sweep(spec, out, workers=1, resume=True, progress=False, plots=False)
    assert (summary["skipped"], summary["executed"], summary["runs"]) == (6, 2, 8)
    again = pq.read_table(out / TABLE).to_pylist()
    assert [r["run_id"] for r in again] == [r["run_id"] for r in rows]  # each once, in plan order
    before = {r["run_id"]: r for r in rows}
    for r in again:
        if r["run_id"] in ("000002/pd", "000003/ect"):
            assert (
                r["command"] == before[r["run_id"]]["command"]
                and r["fault"] == before[r["run_id"]]["fault"]
            )
            assert all(
                r[k] == pytest.approx(before[r["run_id"]][k], abs=1e-9)
                for k in KEYS
                if r[k] is not None
            )
        else:
            assert _same(r, before[r["run_id"]])  # untouched, not run again
    more = run_sweep(
        spec.with_samples(3), out, workers=1, resume=True, progress=False, plots=False
    )
    assert (more["skipped"], more["executed"], more["runs"]) == (
        8,
        4,
        12,
    )  # more draws only append
    other = parse_spec(TINY.replace("seed: 5", "seed: 6"))
    with pytest.raises(SweepError, match="holds runs of another sweep"):
        run_sweep(other, out, workers=1, resume=True, progress=False)


def test_a_sweep_in_this_process_writes_the_rows_the_dask_path_does(swept, tmp_path):
    """`in_process` (no cluster: `rrcsim reproduce --jobs 1`): the same chunks of lanes, the same
    rows (the worker and wall time aside), and it resumes as the Dask path does."""
    d, _, rows = swept
    spec = load_spec(d / "tiny.yaml")
    out = tmp_path / "out"
    out.mkdir()
    table = pq.read_table(d / "out" / TABLE)
    pq.write_table(table.take([0, 3, 4]), out / TABLE)  # a stopped sweep's rows
    summary = run_sweep(
        spec, out, workers=1, resume=True, progress=False, plots=False, in_process=True
    )
    assert (summary["skipped"], summary["executed"], summary["runs"]) == (3, 5, 8)
    assert summary["in_process"] and summary["workers"] == 1 and summary["lost"] == 0
    again = pq.read_table(out / TABLE).to_pylist()
    assert [r["run_id"] for r in again] == [r["run_id"] for r in rows]
    here = f":{os.getpid()}"
    for i, (r, before) in enumerate(zip(again, rows)):
        if i in (0, 3, 4):
            assert _same(r, before)  # kept, not run again
            continue
        assert r["worker"].endswith(here)
        assert _same(
            {k: v for k, v in r.items() if k not in ("worker", "wall_s")},
            {k: v for k, v in before.items() if k not in ("worker", "wall_s")},
        )  # bit for bit the Dask worker's row
    with pytest.raises(SweepError, match="no Dask scheduler, workers or plugins"):
        run_sweep(spec, out, workers=2, resume=True, progress=False, in_process=True)


def test_resume_refuses_rows_of_another_build_of_the_simulation(swept, tmp_path):
    """A table written by other code or other numeric libraries (its `build` stamp) is not
    resumed into: its rows would not reproduce with this build's (docs/numerics.md,
    "Re-baselines": a last-bit change moves the hardware cases' figures)."""
    from rrc_studies.sweep import META_KEY, simulation_build

    d, _, _ = swept
    table = pq.read_table(d / "out" / TABLE)
    meta = json.loads(table.schema.metadata[META_KEY])
    assert meta["build"] == simulation_build() and len(meta["build"]) == 16
    out = tmp_path / "out"
    out.mkdir()
    older = {**meta, "build": "0123456789abcdef"}
    pq.write_table(
        table.replace_schema_metadata({META_KEY: json.dumps(older).encode()}), out / TABLE
    )
    spec = load_spec(d / "tiny.yaml")
    with pytest.raises(
        SweepError, match="another build of the simulation .build 0123456789abcdef"
    ):
        run_sweep(spec, out, workers=1, resume=True, progress=False, plots=False)


def test_a_driver_killed_mid_sweep_leaves_parts_that_resume_keeps(swept, tmp_path):
    d, _, rows = swept
    (tmp_path / "out" / "parts").mkdir(
        parents=True
    )  # what a killed driver leaves: parts, no runs.parquet
    table = pq.read_table(d / "out" / TABLE)
    pq.write_table(table.take([0, 1, 2]), tmp_path / "out" / "parts" / "part-a.parquet")
    pq.write_table(
        table.take([2, 5, 6]), tmp_path / "out" / "parts" / "part-b.parquet"
    )  # 2 twice: kept once
    spec = load_spec(d / "tiny.yaml")
    summary = run_sweep(
        spec, tmp_path / "out", workers=1, resume=True, progress=False, plots=False
    )
    assert (summary["skipped"], summary["executed"], summary["runs"]) == (5, 3, 8)
    again = pq.read_table(tmp_path / "out" / TABLE).to_pylist()
    assert [r["run_id"] for r in again] == [r["run_id"] for r in rows]
    assert all(_same(again[i], rows[i]) for i in (0, 1, 2, 5, 6))
    assert not list((tmp_path / "out" / "parts").glob("*"))


def test_a_sweep_stopped_by_ctrl_c_keeps_its_rows_and_resume_finishes_it(tmp_path):
    """Ctrl-C once the first run is written, as in a terminal: the sweep starts with SIGINT's
    default action even where this test's process ignores it (a suite started in the background
    by a non-interactive shell: there the sweep inherited the ignore and ran all its runs)."""
    import time

    n = 6
    (tmp_path / "s.yaml").write_text(
        BASE.replace("[ect, pd]", "[pd]").replace("samples: 2", f"samples: {n}")
    )
    args = [
        str(BIN / "rrcsim"),
        "sweep",
        str(tmp_path / "s.yaml"),
        "--out",
        str(tmp_path / "out"),
        "--workers",
        "1",
        "--chunk-size",
        "1",
        "--no-progress",
        "--json",
        str(tmp_path / "first.json"),
    ]
    proc = subprocess.Popen(
        args,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        while not list(
            (tmp_path / "out" / "parts").glob("*.parquet")
        ):  # the first run is written: stop
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.05)
        written = len(list((tmp_path / "out" / "parts").glob("*.parquet")))
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=300)
        assert code == 130, (
            f"exit {code}; {written} parts written when SIGINT was sent; "
            f"{(tmp_path / 'first.json').read_text()[:300]}; stderr: {proc.stderr.read()[-3000:]}"
        )
    finally:
        if proc.poll() is None:
            proc.kill()
    first = json.loads((tmp_path / "first.json").read_text())
    kept = pq.read_table(tmp_path / "out" / TABLE).to_pylist()
    assert first["interrupted"] and 1 <= first["runs"] == len(kept) < n
    run = _rrcsim(
        "sweep",
        str(tmp_path / "s.yaml"),
        "--out",
        str(tmp_path / "out"),
        "--workers",
        "1",
        "--resume",
        "--no-progress",
        "--json",
        "-",
    )
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout)
    assert (summary["skipped"], summary["executed"], summary["runs"]) == (
        len(kept),
        n - len(kept),
        n,
    )
    rows = pq.read_table(tmp_path / "out" / TABLE).to_pylist()
    assert [r["run_id"] for r in rows] == [f"{k:06d}/pd" for k in range(n)]
    after = {r["run_id"]: r for r in rows}
    assert all(
        _same(after[k["run_id"]], k) for k in kept
    )  # the rows written before the stop are kept, not rerun


def test_the_same_sweep_runs_on_an_existing_cluster_given_by_its_address(tmp_path):
    from dask.distributed import Client, LocalCluster

    spec = parse_spec(BASE.replace("[ect, pd]", "[pd]")).with_samples(1)
    with (
        LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=":0") as cluster,
        Client(cluster) as client,
    ):
        pids = set(client.run(os.getpid).values())
        summary = run_sweep(
            spec,
            tmp_path / "out",
            scheduler=cluster.scheduler_address,
            progress=False,
            plots=False,
        )
    rows = pq.read_table(tmp_path / "out" / TABLE).to_pylist()
    assert summary["workers"] == cluster.scheduler_address and summary["completed"] == 1
    assert int(rows[0]["worker"].split(":")[1]) in pids  # ran on that cluster's worker
    assert rows[0]["L2_T_mm"] == pytest.approx(
        run_chunk([spec.case_of(0, "pd")], 1)[0]["metrics"]["L2_T_mm"], abs=1e-9
    )


class KillOnce(WorkerPlugin):
    """A Dask worker plugin: the worker that starts the task whose key holds `target` kills its
    own process (SIGKILL, no clean-up), once: the marker file records it (and the pid)."""

    name = "kill-once"

    def __init__(self, target: str, marker: str):
        self.target, self.marker = target, marker

    def setup(self, worker):
        pass

    def teardown(self, worker):
        pass

    def transition(self, key, start, finish, **kwargs):
        if finish == "executing" and self.target in str(key):
            try:
                fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                return
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            os.kill(os.getpid(), signal.SIGKILL)


def test_a_worker_killed_mid_sweep_costs_only_its_runs_which_are_retried(tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(
        sys.modules[__name__]
    )  # the workers need not import this test file
    spec = parse_spec(
        BASE.replace("[ect, pd]", "[ect]")
        + "parameters:\n  friction_scale: {uniform: {low: 0, high: 2}}\n"
    ).with_samples(4)
    marker = tmp_path / "killed"
    summary = run_sweep(
        spec,
        tmp_path / "out",
        workers=2,
        chunk_size=1,
        progress=False,
        plots=False,
        worker_plugins=[KillOnce("-chunk-00001-", str(marker))],
    )
    killed_pid = marker.read_text()
    rows = pq.read_table(tmp_path / "out" / TABLE).to_pylist()
    assert [r["run_id"] for r in rows] == [
        f"{k:06d}/ect" for k in range(4)
    ]  # every run, each once
    assert (summary["lost"], summary["completed"], summary["executed"]) == (0, 4, 4)
    assert rows[1]["worker"].split(":")[1] != killed_pid  # chunk 1 ran again on a live worker
    assert read_table(tmp_path / "out").num_rows == 4


def test_identify_then_rerun_gives_each_sampled_arm_its_own_model_and_reproduces(tmp_path):
    """identify: true (issue 14 in the sweep): each sampled arm's controllers' model comes from
    its own excitation run, so the row's model_kc_scale follows that arm's drawn Kc (within 3%, a
    different draw per sample), and the row's command (with the identified model) reproduces it."""
    spec = parse_spec("""
name: ident
controllers: [ect]
base: hardware
repetitions: 1
samples: 2
seed: 3
identify: true
parameters:
  kc_factor: {uniform: {low: 0.85, high: 1.15}}
""")
    run_sweep(spec, tmp_path / "out", workers=1, progress=False, plots=False)
    rows = sorted(pq.read_table(tmp_path / "out" / TABLE).to_pylist(), key=lambda r: r["sample"])
    assert [r["fault"] for r in rows] == [None, None]
    for r in rows:
        np.testing.assert_allclose(r["case.model_kc_scale"], r["case.kc_scale"], rtol=0.03)
    assert not np.allclose(rows[0]["case.kc_scale"], rows[1]["case.kc_scale"], rtol=0.01)
    again = subprocess.run(
        shlex.split(rows[1]["command"]) + ["--json", "-"],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ, PATH=f"{BIN}:{os.environ['PATH']}"),
    )
    assert again.returncode == 0, again.stderr
    metrics = json.loads(again.stdout)["metrics"]
    for k in KEYS:
        assert metrics[k] == pytest.approx(rows[1][k], rel=1e-9), k
