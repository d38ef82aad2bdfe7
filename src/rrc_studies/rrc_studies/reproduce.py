"""`rrcsim reproduce --out DIR`: every controller on every case, with a report.

The matrix is a sweep spec (config/sweeps/matrix.yaml: a grid of controller x named case, one
sample) run on the sweep's path (`sweep.run_sweep`: chunks of runs as lanes, on Dask workers or,
with one job, in this process) into DIR/runs.parquet; a stopped reproduce keeps the rows written
and the next one into DIR runs only the rest. The report is made from that table: DIR/report.md
(tables, the findings of SPEC section 8 with holds / does not hold, the wall time), one bar chart
per case and per controller (PNG), DIR/findings.json and DIR/results.json (one record per run).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from metrics_node.iso_metrics import KEYS

from .findings import evaluate
from .plots import LABELS, case_bar_chart
from .sweep import META_KEY, PARTS, SUMMARY, TABLE, SweepError, read_table, run_sweep
from .sweep_spec import SweepSpec, load_spec

__all__ = [
    "THESIS_FIGURES",
    "MATRIX_SPEC",
    "matrix_spec",
    "run_records",
    "run_matrix",
    "write_report",
    "add_robustness",
]

MATRIX_SPEC = Path(__file__).resolve().parent.parent / "config" / "sweeps" / "matrix.yaml"

THESIS_FIGURES = {
    "baseline": "Fig. 4.6",
    "rate100": "Figs. 4.9-4.11",
    "payload": "Figs. 4.12-4.16",
    "payload_under": "Figs. 4.14-4.16",
    "payload_over": "Figs. 4.14-4.16",
    "no_acc": "Figs. 4.18-4.20",
    "no_acc_vel": "Figs. 4.18-4.20",
    "hardware": "Figs. 5.3-5.5",
    "hardware_payload": "Figs. 5.6-5.8",
}


def matrix_spec(repetitions: int | None = None) -> SweepSpec:
    """The matrix's sweep spec (config/sweeps/matrix.yaml), at `repetitions` circle repetitions
    if given."""
    spec = load_spec(MATRIX_SPEC)
    if repetitions is not None and repetitions != spec.repetitions:
        if isinstance(repetitions, bool) or not isinstance(repetitions, int) or repetitions < 1:
            raise SweepError(f"--repetitions: must be an integer >= 1, got {repetitions!r}")
        spec = SweepSpec(**{**spec.__dict__, "repetitions": repetitions})
    return spec


def run_records(rows: list[dict], spec: SweepSpec) -> list[dict]:
    """The matrix table's rows (plan order) as `rrcsim run --json` records: controller, case,
    description, metrics (None if it tripped), faults ([{message}] if it tripped), sim_time_s,
    wall_time_s (its share of its chunk's wall time), parameters (the named case's true values,
    repetitions, plant tick)."""
    from arm_sim_node.plant import PlantConfig
    from rrc_description.drive_params import load_drives
    from rrc_sim.cases import case

    drives = load_drives()
    out = []
    for r in rows:
        c = case(r["case"], r["controller"])
        params = dict(
            c.parameters_record(drives),
            repetitions=spec.repetitions,
            plant_dt_s=PlantConfig().dt_s,
        )
        out.append(
            {
                "controller": r["controller"],
                "case": r["case"],
                "description": c.description,
                "metrics": None if r["fault"] is not None else {k: r[k] for k in KEYS},
                "faults": [{"message": r["fault"]}] if r["fault"] is not None else [],
                "sim_time_s": r["sim_time_s"],
                "wall_time_s": r["wall_s"],
                "parameters": params,
                "command": r["command"],
            }
        )
    return out


def _clear_older_matrix(out: Path, spec: SweepSpec) -> None:
    """A matrix table in `out` of other repetitions or another build is replaced, as reproduce
    always replaced its results; the table of any other sweep is refused (choose another --out)."""
    import pyarrow.parquet as pq

    try:
        read_table(out, spec)
    except SweepError:
        files = [f for f in [out / TABLE, *sorted((out / PARTS).glob("*.parquet"))] if f.exists()]
        names = {
            json.loads((pq.read_schema(f).metadata or {}).get(META_KEY, b"{}")).get("name")
            for f in files
        }
        if names != {spec.name}:
            raise
        sys.stderr.write(f"{out}: replacing its matrix of other repetitions or another build\n")
        for f in files:
            f.unlink()
        (out / SUMMARY).unlink(missing_ok=True)


def run_matrix(
    out_dir: Path | str,
    jobs: int = 2,
    repetitions: int = 5,
    progress: bool = True,
    spec: SweepSpec | None = None,
) -> tuple[list[dict], dict]:
    """Every controller on every case (the matrix spec at `repetitions`; or `spec`, a spec of
    named cases with `cases:`) into out_dir/runs.parquet on the sweep's path: `jobs` Dask
    workers, or in this process with `jobs` 1; the runs the table already holds are kept.
    Returns the records (plan order: case-major, controllers in CONTROLLERS order; `run_records`)
    and the sweep's summary."""
    spec = spec or matrix_spec(repetitions)
    out = Path(out_dir)
    if out.exists():
        _clear_older_matrix(out, spec)
    summary = run_sweep(
        spec,
        out,
        workers=max(1, jobs),
        resume=True,
        progress=progress,
        plots=False,
        in_process=jobs <= 1,
    )
    table = read_table(out, spec)
    rows = table.to_pylist() if table is not None else []
    return run_records(rows, spec), summary


def write_report(
    records: list[dict], wall_s: float, out_dir: Path | str, jobs: int, kept: int = 0
) -> Path:
    """DIR/results.json, findings.json, report.md and the charts from the matrix's records
    (`run_matrix`); `kept`: how many of them an earlier, stopped reproduce ran (said in the
    report beside the wall time)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(
        json.dumps({"wall_time_s": wall_s, "jobs": jobs, "runs": records}, indent=2) + "\n"
    )
    table = {(r["controller"], r["case"]): r["metrics"] for r in records}
    cases = list(dict.fromkeys(r["case"] for r in records))
    lines = [
        "# rrcsim: the thesis's test matrix",
        "",
        f"{len(records)} runs (ISO 9283 path, {records[0]['parameters']['repetitions']} circle "
        f"repetitions each) in "
        f"{wall_s:.1f} s wall time on {jobs} process(es)"
        + (f" ({kept} of them kept from an earlier run in this directory)" if kept else "")
        + ". Units: mm and 10^-3 rad.",
        "",
    ]
    lines += [
        "## Findings (SPEC section 8)",
        "",
        "| thesis | ours | status | likely reason |",
        "|---|---|---|---|",
    ]
    findings = evaluate(table)
    for f in findings:
        lines.append(f"| {f['finding']} | {f['ours']} | **{f['status']}** | {f['reason']} |")
    counts = {
        s: sum(f["status"] == s for f in findings)
        for s in ("holds", "holds in direction, not in size", "does not hold", "not evaluable")
    }
    lines += ["", ", ".join(f"{v} {k}" for k, v in counts.items()) + f" (of {len(findings)})."]
    lines.append("")
    for case in cases:
        rows = {r["controller"]: r for r in records if r["case"] == case}
        lines += [
            f"## {case} ({THESIS_FIGURES.get(case, '')})",
            "",
            rows[next(iter(rows))]["description"],
            "",
            "| controller | " + " | ".join(LABELS[k] for k in KEYS) + " | fault |",
            "|---" * (len(KEYS) + 2) + "|",
        ]
        for c, r in rows.items():
            m = r["metrics"]
            cells = [f"{m[k]:.3f}" for k in KEYS] if m else ["-"] * len(KEYS)
            fault = r["faults"][0]["message"] if r["faults"] else ""
            lines.append(f"| {c.upper()} | " + " | ".join(cells) + f" | {fault} |")
        png = case_bar_chart(
            case,
            {c: r["metrics"] for c, r in rows.items()},
            out / f"case_{case}.png",
            f"{case}: ISO 9283 measures (style of {THESIS_FIGURES.get(case, '')})",
        )
        lines += ["", f"![{case}]({png.name})", ""]
    lines += ["## Per controller across cases (style of Figs. 4.9-4.20, 5.3-5.8)", ""]
    for controller in dict.fromkeys(r["controller"] for r in records):
        rows = {r["case"]: r["metrics"] for r in records if r["controller"] == controller}
        png = case_bar_chart(
            controller,
            rows,
            out / f"controller_{controller}.png",
            f"{controller.upper()}: ISO 9283 measures per case",
        )
        lines += [f"![{controller}]({png.name})", ""]
    (out / "findings.json").write_text(json.dumps(findings, indent=2) + "\n")
    (out / "report.md").write_text("\n".join(lines) + "\n")
    return out / "report.md"


def add_robustness(out_dir: Path | str, result: dict) -> Path:
    """Append the robustness study (`robustness.run_robustness`) to DIR/report.md after the
    findings table, and each finding's share of plausible arms to DIR/findings.json."""
    from .robustness import robustness_section

    out = Path(out_dir)
    report = out / "report.md"
    lines = report.read_text().split("\n")
    at = next(
        (
            i
            for i, line in enumerate(lines)
            if line.startswith("## ") and i > 0 and "Findings" not in line
        ),
        len(lines),
    )
    lines[at:at] = robustness_section(result) + [""]
    report.write_text("\n".join(lines))
    findings = json.loads((out / "findings.json").read_text())
    by_name = {f["finding"]: f for f in result["findings"]}
    for f in findings:
        if f["finding"] in by_name:
            r = by_name[f["finding"]]
            f["robustness"] = {
                "arms": r["arms"],
                "share_holds": r["share_holds"],
                "counts": r["counts"],
            }
    (out / "findings.json").write_text(json.dumps(findings, indent=2) + "\n")
    return report
