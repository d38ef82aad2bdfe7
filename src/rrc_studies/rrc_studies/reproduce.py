"""`rrcsim reproduce --out DIR`: every controller on every case, both cores, with a report.

Writes DIR/results.json (one record per run), DIR/report.md (tables, the findings of SPEC
section 8 with holds / does not hold, the wall time) and one bar chart per case (PNG).
"""

from __future__ import annotations

import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from metrics_node.iso_metrics import KEYS
from rrc_control.schemes import CONTROLLERS
from rrc_sim.cases import CASES

from .findings import evaluate
from .plots import LABELS, case_bar_chart

__all__ = ["THESIS_FIGURES", "run_record", "run_matrix", "write_report", "add_robustness"]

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


def run_record(job: tuple[str, str, int]) -> dict:
    """The `rrcsim run --json` record of one (controller, case, repetitions) job (a pool worker's
    unit)."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from rrc_sim.iso_run import run_iso

    controller, case, repetitions = job
    return run_iso(controller, case, repetitions).record()


def _bar(done: int, total: int, t0: float) -> None:
    width = 30
    filled = int(width * done / total)
    sys.stderr.write(
        f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} runs, "
        f"{time.perf_counter() - t0:5.1f} s"
    )
    sys.stderr.flush()


def run_matrix(
    jobs: int = 2,
    repetitions: int = 5,
    controllers=CONTROLLERS,
    cases=CASES,
    progress: bool = True,
) -> tuple[list[dict], float]:
    work = [(c, k, repetitions) for k in cases for c in controllers]
    t0 = time.perf_counter()
    records = []
    if jobs <= 1:
        for i, job in enumerate(work):
            records.append(run_record(job))
            if progress:
                _bar(i + 1, len(work), t0)
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(run_record, job) for job in work]
            for i, fut in enumerate(as_completed(futures)):
                records.append(fut.result())
                if progress:
                    _bar(i + 1, len(work), t0)
    if progress:
        sys.stderr.write("\n")
    order = {(c, k): i for i, (c, k, _) in enumerate(work)}
    records.sort(key=lambda r: order[(r["controller"], r["case"])])
    return records, time.perf_counter() - t0


def write_report(records: list[dict], wall_s: float, out_dir: Path | str, jobs: int) -> Path:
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
        f"{wall_s:.1f} s wall time on {jobs} process(es). Units: mm and 10^-3 rad.",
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
