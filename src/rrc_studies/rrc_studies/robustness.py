"""`rrcsim reproduce --robustness [SPEC]`: each finding of SPEC section 8 that does not fully
hold on our arm, tested on many plausible arms (issue 24 item 2).

The spec (default config/sweeps/findings.yaml) is a sweep spec with `findings:`: its parameters
draw the unknowns the thesis does not state (motor inertias, the wrist drives, friction, path
speed, ECT's motor-inertia feed-forward) and each drawn arm runs every (controller, case) pair
those findings compare. The runs go through the sweep (`sweep.run_sweep`: Dask, one Parquet
table, resumable), then each arm's results are judged by the same checks as the matrix
(`findings.evaluate`). Reported per finding: on how many arms it holds (the share), holds in
direction only, does not hold, or is not evaluable (a run tripped), and the range over the arms
of each change it compares.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from .findings import ALL, COMPARISONS, _run, evaluate
from .sweep import SweepError, read_table, run_sweep
from .sweep_spec import SweepSpec, load_spec

__all__ = ["FINDINGS_SPEC", "STATUSES", "run_robustness", "judge", "robustness_section"]

FINDINGS_SPEC = Path(__file__).resolve().parent.parent / "config" / "sweeps" / "findings.yaml"
STATUSES = ("holds", "holds in direction, not in size", "does not hold", "not evaluable")


def _ranges(spec: SweepSpec) -> list[dict]:
    """What each drawn number is and its range (for the report)."""
    out = []
    for d in spec.dimensions:
        if d.values is not None:
            rng = f"grid {list(d.values)}"
        elif d.kind == "uniform":
            rng = f"uniform [{d.args[0]:g}, {d.args[1]:g}]"
        else:
            rng = f"normal({d.args[0]:g}, {d.args[1]:g}) in [{d.args[2]:g}, {d.args[3]:g}]"
        out.append(
            {
                "label": d.label,
                "range": rng,
                "controllers": list(d.controllers) if d.scoped else "all",
                "cases": list(d.cases) if d.cases else "all",
            }
        )
    return out


def judge(rows: list[dict], spec: SweepSpec) -> list[dict]:
    """Per finding of `spec`: counts of each status over the drawn arms, the share that holds,
    and min / median / max over the arms of each change it compares ((worse - better)/worse,
    as the matrix's numbers)."""
    arms: dict[int, dict] = {}
    for r in rows:
        metrics = None if r["fault"] is not None else {k: r[k] for k in ALL}
        arms.setdefault(r["sample"], {})[(r["controller"], r["case"])] = metrics
    per_arm = {k: {f["finding"]: f for f in evaluate(res)} for k, res in arms.items()}
    out = []
    for statement in spec.findings:
        statuses = [per_arm[k][statement]["status"] for k in sorted(per_arm)]
        counts = {s: statuses.count(s) for s in STATUSES}
        changes = {}
        for better, worse in COMPARISONS[statement]:
            b, w = _run(better), _run(worse)
            values = {key: [] for key in ALL}
            for res in arms.values():
                if res.get(b) is None or res.get(w) is None:
                    continue
                for key in ALL:
                    values[key].append((res[w][key] - res[b][key]) / res[w][key])
            changes[f"{better} vs {worse}"] = {
                key: [float(np.min(v)), float(np.median(v)), float(np.max(v))]
                for key, v in values.items()
                if v
            }
        evaluable = len(statuses) - counts["not evaluable"]
        out.append(
            {
                "finding": statement,
                "arms": len(statuses),
                "counts": counts,
                "share_holds": counts["holds"] / evaluable if evaluable else None,
                "changes": changes,
                "per_arm": statuses,
            }
        )
    return out


def run_robustness(
    out_dir: Path | str,
    spec_path: Path | str = FINDINGS_SPEC,
    samples: int | None = None,
    workers: int | None = 1,
    progress: bool = True,
    chunk_size: int | None = None,
    in_process: bool = False,
) -> dict:
    """Run the spec's arms into out_dir (resuming what is there), judge each finding on each
    arm; write out_dir/robustness.json and return it. `workers` Dask workers, or with
    `in_process` the runs in this process (`sweep.run_sweep`)."""
    spec = load_spec(spec_path)
    if not spec.findings:
        raise SweepError(f"{spec_path}: a robustness spec needs `findings:` (SPEC 8 statements)")
    if samples is not None:
        spec = spec.with_samples(samples)
    out = Path(out_dir)
    wall0 = time.perf_counter()
    summary = run_sweep(
        spec,
        out,
        workers=workers,
        resume=True,
        chunk_size=chunk_size,
        progress=progress,
        plots=False,
        in_process=in_process,
    )
    table = read_table(out, spec)
    rows = table.to_pylist() if table is not None else []
    result = {
        "spec": str(spec_path),
        "name": spec.name,
        "arms": spec.n_samples,
        "runs_per_arm": [f"{c}/{k}" for c, k in spec.runs],
        "repetitions": spec.repetitions,
        "seed": spec.seed,
        "ranges": _ranges(spec),
        "runs": summary["runs"],
        "faulted": summary["faulted"],
        "lost": summary["lost"],
        "executed": summary["executed"],
        "wall_s": time.perf_counter() - wall0,
        "workers": summary["workers"],
        "table": str(out / "runs.parquet"),
        "findings": judge(rows, spec),
    }
    (out / "robustness.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def _pct(v: float) -> str:
    return f"{100 * v:+.0f}%"


def robustness_section(result: dict) -> list[str]:
    """Markdown lines: the share of plausible arms on which each finding holds, with the ranges
    drawn and the spread of what each finding compares."""
    lines = [
        "## Robustness: the findings that do not fully hold, on plausible arms",
        "",
        f"{result['arms']} arms drawn from `{Path(result['spec']).name}` (seed {result['seed']}), "
        f"each run as {', '.join(result['runs_per_arm'])} ({result['repetitions']} circle "
        f"repetitions): {result['runs']} runs, {result['faulted']} faulted, {result['lost']} "
        f"lost, {result['executed']} run now in {result['wall_s']:.0f} s on "
        f"{result['workers']} worker(s). The drawn unknowns:",
        "",
        "| drawn | range | runs it changes |",
        "|---|---|---|",
    ]
    for r in result["ranges"]:
        who = r["controllers"] if r["controllers"] == "all" else ", ".join(r["controllers"])
        if r.get("cases", "all") != "all":
            who += " (cases " + ", ".join(r["cases"]) + ")"
        lines.append(f"| {r['label']} | {r['range']} | {who} |")
    lines += [
        "",
        "| finding | holds on | share | in direction only | does not hold | not evaluable | "
        "what it compares: min / median / max over the arms |",
        "|---|---|---|---|---|---|---|",
    ]
    for f in result["findings"]:
        c = f["counts"]
        share = "-" if f["share_holds"] is None else f"{100 * f['share_holds']:.0f}%"
        spread = "; ".join(
            f"{pair}: "
            + ", ".join(
                f"{k.split('_')[0]}({k.split('_')[1]}) " + " / ".join(_pct(x) for x in v)
                for k, v in keys.items()
            )
            for pair, keys in f["changes"].items()
        )
        lines.append(
            f"| {f['finding']} | {c['holds']} of {f['arms']} | **{share}** | "
            f"{c['holds in direction, not in size']} | {c['does not hold']} | "
            f"{c['not evaluable']} | {spread} |"
        )
    none = [f["finding"] for f in result["findings"] if f["counts"]["holds"] == 0]
    if none:
        lines += [
            "",
            "Holding on no plausible arm: "
            + "; ".join(none)
            + " (the reasons: docs/findings.md).",
        ]
    return lines
