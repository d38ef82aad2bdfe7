"""`rrcsim sweep SPEC.yaml --out DIR`: many ISO runs with parameters drawn from a spec
(`sweep_spec.py`), on Dask distributed (a LocalCluster here, or `--scheduler` an existing one),
into one Parquet table, a summary and plots (issue 12).

The unit of work is `run_chunk(cases, repetitions)`: a list of Case values -> a list of rows, run
as lanes of one process (batch_run.run_iso_batch, each lane bit for bit its `run_iso`). The driver
plans the runs
(run id = sample index / controller), skips those already in the table (`--resume`), submits
chunks, and writes each finished chunk at once as a part file DIR/parts/*.parquet, so a killed
worker costs only its chunk (Dask reschedules it on another worker; a nanny restarts the dead
one) and a stopped driver costs nothing written; the parts are merged into DIR/runs.parquet at
the end (and on Ctrl-C). A run that trips is a row with its fault. Every row carries the exact
`rrcsim run ... --set ...` command that reproduces its measures.

Not a job system of its own: scheduling, retries and worker restarts are Dask's. `in_process`
runs the same chunks one after another in the driver's own process instead (no cluster to start:
a small sweep, `rrcsim reproduce --jobs 1`), written and resumed alike.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
import json
import logging
import math
import os
import shlex
import socket
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from metrics_node.iso_metrics import KEYS
from rrc_control.case import SETTABLE, VECTOR_FIELDS, Case, case, settings_of

from .sweep_spec import SweepSpec

__all__ = [
    "run_chunk",
    "run_sweep",
    "plan",
    "read_table",
    "influence",
    "explained",
    "SweepError",
    "TABLE",
    "SUMMARY",
    "simulation_build",
]

TABLE = "runs.parquet"
SUMMARY = "summary.json"
PARTS = "parts"
META_KEY = b"rrcsim.sweep"
# default runs per task: they run as lanes of one batch (32 ECT lanes: ~2.8x the aggregate speed
# of one at a time, 16: ~2.3x; docs/speed.md); a killed worker loses at most these (~1 min of
# CPU at 5 repetitions)
MAX_CHUNK = 32
_FLAGS = ("use_acceleration", "use_velocity")


class SweepError(RuntimeError):
    """A sweep that cannot start or go on (an output directory of another sweep, ...)."""


def run_chunk(cases: list[Case], repetitions: int, identify: bool = False) -> list[dict]:
    """Run each Case on the ISO path and return one row per case, in order: the five measures
    (None with a fault), the fault message (None without), simulated and wall seconds (a run's
    share of its batch), the worker (host:pid). The chunk runs as lanes in one process
    (batch_run.run_iso_batch: each lane bit for bit its `run_iso`); if the batch cannot run, the
    cases run one by one, and an exception in a run is that run's fault, never the chunk's."""
    from rrc_description.drive_params import load_drives
    from rrc_sim.batch_run import run_iso_batch
    from rrc_sim.iso_run import run_iso

    drives = load_drives()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    wall0 = time.perf_counter()
    identified = {}
    if identify:  # identify, then re-run (issue 14): each arm's model from its own excitation run
        from .identify import identified_case

        for i, c in enumerate(cases):
            try:
                identified[i] = identified_case(c, drives=drives)[0]
            except Exception as exc:  # noqa: BLE001  a refused identification is that run's fault
                identified[i] = f"error: identification refused: {exc}"
        refused = {i: v for i, v in identified.items() if isinstance(v, str)}
        cases = [identified.get(i, c) if i not in refused else c for i, c in enumerate(cases)]
        if refused:
            rows = run_chunk([c for i, c in enumerate(cases) if i not in refused], repetitions)
            out, it = [], iter(rows)
            for i, c in enumerate(cases):
                out.append(
                    {
                        "metrics": None,
                        "fault": refused[i],
                        "sim_time_s": 0.0,
                        "wall_s": 0.0,
                        "worker": worker,
                        "case": c,
                    }
                    if i in refused
                    else dict(next(it), case=c)
                )
            return out
    try:
        runs = run_iso_batch(cases, repetitions=repetitions, drives=drives)
    except Exception:  # noqa: BLE001  one case the batch cannot take: each alone, its own reason
        runs = None
    if runs is not None:
        share = (time.perf_counter() - wall0) / max(1, len(cases))
        return [
            {
                "metrics": r.metrics,
                "fault": r.fault["message"] if r.fault else None,
                "sim_time_s": float(r.sim_time_s),
                "wall_s": share,
                "worker": worker,
                "case": c,
            }
            for r, c in zip(runs, cases)
        ]
    rows = []
    for c in cases:
        wall0 = time.perf_counter()
        try:
            run = run_iso(c, repetitions=repetitions, drives=drives)
            metrics, fault, sim_s = (
                run.metrics,
                (run.fault["message"] if run.fault else None),
                run.sim_time_s,
            )
        except Exception as exc:  # noqa: BLE001  a run that cannot run is a row with its reason
            metrics, fault, sim_s = None, f"error: {type(exc).__name__}: {exc}", 0.0
        rows.append(
            {
                "metrics": metrics,
                "fault": fault,
                "sim_time_s": float(sim_s),
                "wall_s": time.perf_counter() - wall0,
                "worker": worker,
                "case": c,
            }
        )
    return rows


def run_id(sample: int, controller: str, case_name: str | None = None) -> str:
    return f"{sample:06d}/{controller}" + (f"/{case_name}" if case_name else "")


def plan(spec: SweepSpec) -> list[tuple[str, int, str, str | None]]:
    """Every run (id, sample, controller, named case or None: the spec's base), sample-major:
    the runs of one sample side by side."""
    return [(run_id(k, c, cn), k, c, cn) for k in range(spec.n_samples) for c, cn in spec.run_keys]


def command(spec: SweepSpec, c: Case, case_name: str | None = None) -> str:
    """The `rrcsim run` command that reruns Case `c` (its fields set on the named case: the
    run's, else the spec's base)."""
    base = case_name or spec.base_case
    words = [
        "rrcsim",
        "run",
        "--controller",
        c.scheme,
        "--case",
        base,
        "--repetitions",
        str(spec.repetitions),
    ]
    sets = [f"{k}={v}" for k, v in settings_of(c, case(base, c.scheme)).items()]
    if sets:
        words += ["--set", *sets]
    return " ".join(shlex.quote(w) for w in words)


# What a run's numbers depend on besides its spec: the packages that simulate and score it, the
# bring-up modules that build and draw it, the arm's data files, and the numeric libraries (a
# last-bit change moves the hardware cases' figures by up to a few percent: docs/numerics.md,
# "Re-baselines").
SIMULATION_PACKAGES = (
    "arm_sim_node",
    "ct_controller_node",
    "torque_loop_node",
    "trajectory_node",
    "metrics_node",
    "rrc_control",
    "rrc_description",
)
SIMULATION_MODULES = (
    "rrc_sim.closed_loop",
    "rrc_sim.batch_run",
    "rrc_sim.iso_run",
    "rrc_sim.cases",
    "rrc_studies.identify",
    "rrc_studies.sweep_spec",
)
NUMERIC_LIBRARIES = ("numpy", "scipy", "pin", "numba", "llvmlite")


@functools.cache
def simulation_build() -> str:
    """A digest of the simulation's code and data and of the numeric libraries' versions (16 hex
    digits): rows of two builds are not one sweep's runs (`--resume` refuses to mix them)."""
    files = []  # (name, path) wherever the packages are installed (source tree or colcon)
    for pkg in SIMULATION_PACKAGES:
        root = Path(importlib.util.find_spec(pkg).submodule_search_locations[0])
        files += [
            (f"{pkg}/{f.relative_to(root)}", f)
            for f in root.rglob("*")
            if f.is_file() and "__pycache__" not in f.parts
        ]
    files += [
        (f"{m.replace('.', '/')}.py", Path(importlib.util.find_spec(m).origin))
        for m in SIMULATION_MODULES
    ]
    h = hashlib.sha256()
    for name, f in sorted(files):
        h.update(name.encode() + b"\0" + f.read_bytes())
    for lib in NUMERIC_LIBRARIES:
        h.update(f"{lib}=={importlib.metadata.version(lib)}".encode())
    return h.hexdigest()[:16]


def schema(spec: SweepSpec) -> pa.Schema:
    cols = [("run_id", pa.string()), ("sample", pa.int64()), ("controller", pa.string())]
    if spec.runs:
        cols.append(("case", pa.string()))
    cols += [(f"sampled.{label}", pa.float64()) for label in spec.sampled_labels()]
    for k in SETTABLE:
        kind = (
            pa.list_(pa.float64())
            if k in VECTOR_FIELDS
            else pa.bool_()
            if k in _FLAGS
            else pa.int64()
            if k == "dac_bits"
            else pa.float64()
        )
        cols.append((f"case.{k}", kind))
    cols += [(k, pa.float64()) for k in KEYS]
    cols += [
        ("fault", pa.string()),
        ("sim_time_s", pa.float64()),
        ("wall_s", pa.float64()),
        ("worker", pa.string()),
        ("command", pa.string()),
    ]
    meta = {
        META_KEY: json.dumps(
            {
                "name": spec.name,
                "fingerprint": spec.fingerprint(),
                "build": simulation_build(),
                "spec": spec.text,
            }
        ).encode()
    }
    return pa.schema(cols, metadata=meta)


def full_row(
    spec: SweepSpec, rid: str, k: int, c: Case, row: dict, case_name: str | None = None
) -> dict:
    out = {"run_id": rid, "sample": k, "controller": c.scheme}
    if spec.runs:
        out["case"] = case_name
    out.update(
        {
            f"sampled.{label}": v
            for label, v in spec.sampled_columns(k, c.scheme, case_name).items()
        }
    )
    out.update(
        {
            f"case.{f}": (list(getattr(c, f)) if f in VECTOR_FIELDS else getattr(c, f))
            for f in SETTABLE
        }
    )
    metrics = row["metrics"] or {}
    out.update({m: (float(metrics[m]) if m in metrics else None) for m in KEYS})
    out.update(
        fault=row["fault"],
        sim_time_s=row["sim_time_s"],
        wall_s=row["wall_s"],
        worker=row["worker"],
        command=command(spec, c, case_name),
    )
    return out


def read_table(out_dir: Path | str, spec: SweepSpec | None = None) -> pa.Table | None:
    """Every row written in `out_dir` (runs.parquet and unmerged parts), each run once (the first
    written wins); None if there is none. With `spec`, refuses rows of another sweep."""
    out = Path(out_dir)
    files = ([out / TABLE] if (out / TABLE).exists() else []) + sorted(
        (out / PARTS).glob("*.parquet")
    )
    tables = []
    for f in files:
        t = pq.read_table(f)
        meta = json.loads((t.schema.metadata or {}).get(META_KEY, b"{}"))
        if spec is not None and meta.get("fingerprint") != spec.fingerprint():
            raise SweepError(
                f"{f} holds runs of another sweep ({meta.get('name')!r}, fingerprint "
                f"{meta.get('fingerprint')}); "
                f"this spec's is {spec.fingerprint()}: choose another --out"
            )
        if spec is not None and meta.get("build") != simulation_build():
            raise SweepError(
                f"{f} holds runs of another build of the simulation (build "
                f"{meta.get('build')}, this one {simulation_build()}: its code, data or "
                f"{', '.join(NUMERIC_LIBRARIES)} versions differ, so its rows would not reproduce "
                f"with this one's): choose another --out"
            )
        tables.append(t)
    if not tables:
        return None
    table = pa.concat_tables(tables) if len(tables) > 1 else tables[0]
    ids = table.column("run_id").to_pylist()
    seen: set[str] = set()
    keep = [i for i, r in enumerate(ids) if not (r in seen or seen.add(r))]
    return table.take(keep) if len(keep) < len(ids) else table


def _merge(out: Path, spec: SweepSpec) -> pa.Table | None:
    """Parts + table -> one runs.parquet in plan order (written atomically), parts removed."""
    table = read_table(out, spec)
    if table is None:
        return None
    keys = spec.run_keys
    names = table.column("case").to_pylist() if spec.runs else [None] * table.num_rows
    order = table.column("sample").to_numpy() * len(keys) + np.array(
        [keys.index((c, n)) for c, n in zip(table.column("controller").to_pylist(), names)],
        dtype=int,
    )
    table = table.take(np.argsort(order, kind="stable")).replace_schema_metadata(
        schema(spec).metadata
    )
    tmp = out / (TABLE + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, out / TABLE)
    for f in (out / PARTS).glob("*.parquet"):
        f.unlink()
    return table


def _client(workers: int | None, scheduler: str | None):
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    # one single-threaded process per worker (the runs are numpy-bound and hold the GIL); Dask's
    # nanny sets OPENBLAS/OMP threads to 1 in each (as the Makefile does); its HTTP server on a
    # free port
    # (8787 may be another sweep's);
    # its shutdown logs a heartbeat error of a worker racing the closed scheduler: silenced (a lost
    # chunk is reported by the driver)
    cluster = LocalCluster(
        n_workers=workers or os.cpu_count() or 1,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        scheduler_port=0,
        silence_logs=logging.CRITICAL,
    )
    return Client(cluster), cluster


def _run_here(chunks: list, spec: SweepSpec):
    """(chunk, cases, rows, None) of each chunk run in this process, in order; a chunk that
    raises (not a run: run_chunk keeps a run's error as its fault) is (chunk, cases, None, exc)."""
    for chunk, cases in chunks:
        try:
            rows = run_chunk(cases, spec.repetitions, spec.identify)
        except Exception as exc:  # noqa: BLE001  lost, as a chunk Dask gives up on
            yield chunk, cases, None, exc
            continue
        yield chunk, cases, rows, None


def _run_on_dask(client, chunks: list, spec: SweepSpec, token: str, worker_plugins=()):
    """Submit every chunk to Dask; (chunk, cases, rows, None) of each as it finishes, or
    (chunk, cases, None, exc) for one Dask gave up on (KilledWorker, ...)."""
    from dask.distributed import as_completed

    for plugin in worker_plugins:
        client.register_plugin(plugin)
    futures = {}
    for i, (chunk, cases) in enumerate(chunks):
        fut = client.submit(
            run_chunk,
            cases,
            spec.repetitions,
            spec.identify,
            key=f"{spec.name}-chunk-{i:05d}-{token}",
            pure=False,
        )
        futures[fut] = (chunk, cases)
    for fut in as_completed(futures):
        chunk, cases = futures.pop(fut)
        try:
            rows = fut.result()
        except Exception as exc:  # noqa: BLE001  e.g. KilledWorker: Dask gave up on the chunk
            yield chunk, cases, None, exc
            continue
        yield chunk, cases, rows, None


def run_sweep(
    spec: SweepSpec,
    out_dir: Path | str,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    chunk_size: int | None = None,
    progress: bool = True,
    worker_plugins=(),
    plots: bool = True,
    in_process: bool = False,
) -> dict:
    """Run every run of `spec` not yet in `out_dir` and write the table, summary.json and plots;
    return the summary. `in_process`: the chunks run in this process, one after another, not on
    Dask (no `workers`, `scheduler` or `worker_plugins` then)."""
    wall0 = time.perf_counter()
    out = Path(out_dir)
    if chunk_size is not None and chunk_size < 1:
        raise SweepError(f"--chunk-size must be >= 1, got {chunk_size}")
    if in_process and (scheduler or worker_plugins or (workers or 1) > 1):
        raise SweepError("a sweep in this process has no Dask scheduler, workers or plugins")
    done = read_table(out, spec) if out.exists() else None
    if done is not None and not resume:
        raise SweepError(
            f"{out} already holds {done.num_rows} runs of this sweep: --resume continues it, or "
            f"choose another --out"
        )
    (out / PARTS).mkdir(parents=True, exist_ok=True)
    done_ids = set(done.column("run_id").to_pylist()) if done is not None else set()
    # a chunk's runs share one lane batch when they share a plant loop and control period
    # (batch_run.group_key; ECT's and CTDMF's torque loops share one): chunks are cut from the
    # runs ordered by those, then by controller (the run ids, and so the table, do not depend
    # on it)
    from rrc_control.schemes import SCHEMES

    order = {c: i for i, c in enumerate(spec.controllers)}
    todo = sorted(
        ((r, spec.case_of(r[1], r[2], r[3])) for r in plan(spec) if r[0] not in done_ids),
        key=lambda rc: (
            SCHEMES[rc[0][2]].plant_loop,
            rc[1].hc_s,
            order[rc[0][2]],
            rc[0][3] or "",
            rc[0][1],
        ),
    )
    token = uuid.uuid4().hex[:8]
    executed = lost = faulted = 0
    interrupted = False
    sim_s = 0.0
    lost_ids: list[str] = []
    bar = None
    client = cluster = None
    try:
        if todo:
            from tqdm import tqdm

            if in_process:
                slots = 1
            else:
                client, cluster = _client(workers, scheduler)
                slots = sum(client.nthreads().values()) or 1
            # small tasks: a lost worker costs little, and every worker gets at least two
            size = chunk_size or max(1, min(MAX_CHUNK, len(todo) // (2 * slots)))
            chunks = [
                ([r for r, _ in todo[i : i + size]], [c for _, c in todo[i : i + size]])
                for i in range(0, len(todo), size)
            ]
            finished = (
                _run_here(chunks, spec)
                if in_process
                else _run_on_dask(client, chunks, spec, token, worker_plugins)
            )
            bar = tqdm(
                total=len(todo),
                unit="run",
                desc=f"sweep {spec.name}",
                file=sys.stderr,
                disable=not progress,
                dynamic_ncols=True,
            )
            pending = len(chunks)
            try:
                for chunk, cases, rows, exc in finished:
                    pending -= 1
                    if exc is not None:  # e.g. KilledWorker: Dask gave up on the chunk
                        lost += len(chunk)
                        lost_ids += [rid for rid, *_ in chunk]
                        bar.write(
                            f"lost {len(chunk)} runs ({chunk[0][0]} ...): {type(exc).__name__}: "
                            f"{exc}; --resume retries them"
                        )
                        bar.update(len(chunk))
                        continue
                    # the case run (with identify: its identified model), so the row's command
                    # reproduces it
                    table = pa.Table.from_pylist(
                        [
                            full_row(spec, rid, k, row.pop("case", c), row, cn)
                            for (rid, k, _, cn), c, row in zip(chunk, cases, rows)
                        ],
                        schema=schema(spec),
                    )
                    part = out / PARTS / f"part-{chunk[0][0].replace('/', '-')}-{token}.parquet"
                    pq.write_table(table, part.with_suffix(".tmp"))
                    os.replace(part.with_suffix(".tmp"), part)
                    executed += len(rows)
                    sim_s += sum(r["sim_time_s"] for r in rows)
                    bar.update(len(rows))
                    faulted += sum(r["fault"] is not None for r in rows)
                    if faulted:
                        bar.set_postfix(faulted=faulted, refresh=False)
            except (
                KeyboardInterrupt
            ):  # stop: what is written stays (merged below), --resume goes on
                interrupted = True
                if bar is not None:
                    bar.write(
                        f"interrupted: {pending} tasks not finished; --resume continues the sweep"
                    )
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        table = _merge(out, spec)
    wall_s = time.perf_counter() - wall0
    rows = table.to_pylist() if table is not None else []
    summary = {
        "spec": spec.name,
        "fingerprint": spec.fingerprint(),
        "samples": spec.n_samples,
        "controllers": list(spec.controllers),
        "repetitions": spec.repetitions,
        "interrupted": interrupted,
        "runs": len(rows),
        "planned": len(spec.run_keys) * spec.n_samples,
        "completed": sum(r["fault"] is None for r in rows),
        "faulted": sum(r["fault"] is not None for r in rows),
        "executed": executed,
        "skipped": len(done_ids),
        "lost": lost,
        "lost_runs": lost_ids,
        "wall_s": wall_s,
        "simulated_s": sim_s,
        "aggregate_rtf": sim_s / wall_s if wall_s > 0 else 0.0,
        "workers": 1 if in_process else (scheduler or workers or os.cpu_count()),
        "in_process": in_process,
        "per_controller": statistics(rows, spec),
        "table": str(out / TABLE),
    }
    if plots and rows:
        from .plots import sweep_plots

        summary["plots"] = [
            str(p) for p in sweep_plots(rows, spec, summary["per_controller"], out)
        ]
    (out / SUMMARY).write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _values(rows: list[dict], key: str) -> np.ndarray:
    return np.array([math.nan if r[key] is None else r[key] for r in rows], dtype=float)


def explained(x: np.ndarray, y: np.ndarray) -> float:
    """The share of y's variance that E[y | x] explains (the correlation ratio eta^2), E[y | x]
    taken over x's distinct values when few, else over up to 10 equal-count bins of x. Unlike a
    rank correlation it sees a dependence that is not monotonic (an error least at an estimate
    error of -10% and larger on both sides)."""
    n = len(x)
    if n < 3 or np.ptp(y) == 0:
        return 0.0
    bins = max(2, min(10, n // 10))
    values = np.unique(x)
    if len(values) <= bins:
        groups = [y[x == v] for v in values]
    else:
        groups = np.array_split(y[np.argsort(x, kind="stable")], bins)
    between = sum(len(g) * (g.mean() - y.mean()) ** 2 for g in groups)
    return float(between / (n * y.var()))


def influence(rows: list[dict], labels: list[str], measure: str) -> dict | None:
    """The sampled parameter that explains most of `measure`'s variance over `rows` (completed
    runs of one controller; `explained`), with Spearman's rank correlation for its direction:
    {parameter, explained, spearman}; None if no parameter varies."""
    from scipy.stats import spearmanr

    y = _values(rows, measure)
    best = None
    for label in labels:
        x = _values(rows, f"sampled.{label}")
        ok = np.isfinite(x) & np.isfinite(y)
        if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
            continue
        share = explained(x[ok], y[ok])
        if best is None or share > best["explained"]:
            best = {
                "parameter": label,
                "explained": share,
                "spearman": float(spearmanr(x[ok], y[ok]).statistic),
            }
    return best


def statistics(rows: list[dict], spec: SweepSpec) -> dict:
    """Per controller: runs, faulted, and per measure n, median, 5th/95th percentile, min, max,
    and its most influential parameter."""
    labels = spec.sampled_labels()
    out = {}
    for c in spec.controllers:
        mine = [r for r in rows if r["controller"] == c]
        ok = [r for r in mine if r["fault"] is None]
        entry = {"runs": len(mine), "faulted": len(mine) - len(ok), "measures": {}}
        for m in KEYS:
            v = _values(ok, m)
            if len(v) == 0:
                continue
            p5, p50, p95 = np.percentile(v, [5, 50, 95])
            entry["measures"][m] = {
                "n": len(v),
                "median": float(p50),
                "p5": float(p5),
                "p95": float(p95),
                "min": float(v.min()),
                "max": float(v.max()),
                "influence": influence(ok, labels, m),
            }
        out[c] = entry
    return out
