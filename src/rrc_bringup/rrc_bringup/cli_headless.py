"""rrcsim's headless runs and studies, in this process and its workers (no ROS graph): `run`
(one controller on one case), `demo` (PD and ECT side by side), `reproduce` (every controller on
every case, against the thesis's findings), `sweep` (many runs drawn from a spec) and `bench`
(speed). Each parser beside its command; PARSERS names them for cli."""

from __future__ import annotations

import sys
from pathlib import Path

from .cli_options import add_case_options, parse_settings, with_model
from .cli_output import add_json_option, emit_json, say_on_stderr


def add_run_parser(sub) -> None:
    from rrc_control.case import CASES
    from rrc_control.schemes import CONTROLLERS

    p = sub.add_parser(
        "run", help="one controller on one case of the ISO 9283 test, headless, scored"
    )
    p.add_argument("--controller", required=True, choices=CONTROLLERS)
    p.add_argument("--case", default="baseline", choices=CASES)
    p.add_argument("--repetitions", type=int, default=5, help="circle repetitions (default 5)")
    add_json_option(p, help="write the run record as JSON to FILE or stdout")
    p.add_argument("--plot", metavar="DIR", help="write path and error plots (PNG) into DIR")
    add_case_options(p)
    p.set_defaults(func=cmd_run)


def cmd_run(args) -> int:
    from dataclasses import replace

    from metrics_node.iso_metrics import KEYS
    from rrc_control.case import case, with_settings
    from rrc_sim.iso_run import run_iso

    say = say_on_stderr(args.json == "-")
    settings = parse_settings(args.set or [])
    the_case = with_model(with_settings(case(args.case, args.controller), settings), args)
    if settings:
        the_case = replace(
            the_case, description=f"{the_case.description}; set: {', '.join(settings)}"
        )
    say(
        f"running {args.controller} on "
        f"{args.case}{' with ' + ', '.join(settings) + ' set' if settings else ''} "
        f"({args.repetitions} repetitions)"
    )
    last = [-1]

    def progress(frac: float) -> None:
        pct = int(frac * 100) // 10 * 10
        if pct != last[0]:
            last[0] = pct
            say(f"  {pct:3d}%")

    run = run_iso(the_case, repetitions=args.repetitions, progress=progress)
    record = run.record()
    if args.json != "-":
        print(f"{args.controller.upper()} / {args.case}: {run.description}")
        if run.metrics:
            for k in KEYS:
                print(f"  {k:<12} {run.metrics[k]:10.3f}")
        else:
            print(f"  no metrics: {run.fault['message']}")
        print(
            f"  simulated {run.sim_time_s:.2f} s in {run.wall_time_s:.2f} s wall "
            f"({run.sim_time_s / run.wall_time_s:.1f}x real time)"
        )
    if args.plot:
        from rrc_studies.plots import run_plots

        for path in run_plots(run, args.plot):
            say(f"wrote {path}")
    emit_json(record, args.json)
    return 0 if run.metrics else 1


def add_demo_parser(sub) -> None:
    p = sub.add_parser("demo", help="PD and ECT on the baseline ISO test, side by side")
    p.add_argument("--repetitions", type=int, default=5)
    p.set_defaults(func=cmd_demo)


def _demo_record(job: tuple[str, str, int]) -> dict:
    """The `rrcsim run --json` record of one (controller, case, repetitions): a demo process's
    run."""
    from rrc_sim.iso_run import run_iso

    controller, case, repetitions = job
    return run_iso(controller, case, repetitions).record()


def cmd_demo(args) -> int:
    """PD and ECT on the baseline ISO test, metrics side by side (what `make demo` shows): two
    runs, one process each (PD's and ECT's plant loops differ, so they share no lane batch)."""
    from concurrent.futures import ProcessPoolExecutor

    from metrics_node.iso_metrics import KEYS
    from rrc_studies.plots import LABELS

    say = say_on_stderr(False)
    say(
        f"running PD and ECT on the baseline ISO 9283 test ({args.repetitions} circle "
        f"repetitions, both cores)"
    )
    with ProcessPoolExecutor(max_workers=2) as pool:
        pd, ect = pool.map(
            _demo_record,
            [("pd", "baseline", args.repetitions), ("ect", "baseline", args.repetitions)],
        )
    print(f"{'measure':<14}{'PD':>10}{'ECT':>10}{'ECT vs PD':>12}")
    for k in KEYS:
        a, b = pd["metrics"][k], ect["metrics"][k]
        print(f"{LABELS[k]:<14}{a:10.3f}{b:10.3f}{100 * (b - a) / a:+11.0f}%")
    print(
        f"(simulated {pd['sim_time_s']:.1f} s per run; wall {pd['wall_time_s']:.1f} s PD, "
        f"{ect['wall_time_s']:.1f} s ECT)"
    )
    return 0


def add_reproduce_parser(sub) -> None:
    p = sub.add_parser(
        "reproduce", help="every controller on every case, report with the thesis's findings"
    )
    p.add_argument(
        "--out",
        required=True,
        help="output directory: DIR/runs.parquet (the matrix's table, as `rrcsim sweep`'s), "
        "report.md, findings.json, results.json, charts; a stopped reproduce keeps the runs it "
        "wrote and the next into DIR runs the rest",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=2,
        help="Dask workers, one process each (default 2: both cores); 1: the runs in this "
        "process, no Dask cluster",
    )
    p.add_argument(
        "--repetitions", type=int, default=5, help="circle repetitions per run (default 5)"
    )
    p.add_argument(
        "--robustness",
        nargs="?",
        const=True,  # the shipped spec, robustness.FINDINGS_SPEC (its module is not imported
        # here: it imports the plant, which every command's parser would then wait for)
        metavar="SPEC",
        help="then test each finding that does not fully hold on plausible arms: a sweep spec "
        "with `findings:` (default config/sweeps/findings.yaml) into DIR/robustness, the share "
        "per finding in report.md and findings.json",
    )
    p.add_argument(
        "--samples", type=int, help="arms to draw for --robustness (default: the spec's)"
    )
    p.add_argument(
        "--workers",
        type=int,
        help="Dask workers for --robustness (default: --jobs; 1: in this process, no cluster)",
    )
    p.set_defaults(func=cmd_reproduce)


def cmd_reproduce(args) -> int:
    from rrc_studies.reproduce import run_matrix, write_report

    records, summary = run_matrix(args.out, jobs=args.jobs, repetitions=args.repetitions)
    table = Path(args.out) / "runs.parquet"
    if summary["interrupted"] or summary["lost"] or len(records) < summary["planned"]:
        print(
            ("interrupted; " if summary["interrupted"] else "")
            + f"{len(records)} of {summary['planned']} runs in {table}"
            + (f", {summary['lost']} lost" if summary["lost"] else "")
            + ": no report; the same command again runs the rest",
            file=sys.stderr,
        )
        return 130 if summary["interrupted"] else 1
    wall = summary["wall_s"]
    report = write_report(records, wall, args.out, args.jobs, kept=summary["skipped"])
    print(
        f"{len(records)} runs in {wall:.1f} s"
        + (f" ({summary['skipped']} already there)" if summary["skipped"] else "")
        + f"; wrote {report}, {Path(args.out) / 'results.json'}, {table}"
    )
    if args.robustness:
        from rrc_studies.reproduce import add_robustness
        from rrc_studies.robustness import FINDINGS_SPEC, run_robustness

        workers = args.workers or args.jobs
        result = run_robustness(
            Path(args.out) / "robustness",
            FINDINGS_SPEC if args.robustness is True else args.robustness,
            samples=args.samples,
            workers=max(1, workers),
            in_process=workers <= 1,
        )
        add_robustness(args.out, result)
        for f in result["findings"]:
            share = "-" if f["share_holds"] is None else f"{100 * f['share_holds']:.0f}%"
            print(
                f"  holds on {f['counts']['holds']} of {f['arms']} arms ({share}): {f['finding']}"
            )
        print(f"robustness: {result['runs']} runs in {result['wall_s']:.1f} s; added to {report}")
    return 0


def add_sweep_parser(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="many runs with parameters drawn from a spec (YAML), on Dask, into a Parquet table",
    )
    p.add_argument("spec", help="the sweep's YAML (see src/rrc_studies/config/sweeps/)")
    p.add_argument(
        "--out", required=True, metavar="DIR", help="DIR/runs.parquet, DIR/summary.json, plots"
    )
    p.add_argument("--samples", type=int, help="random draws (overrides the spec's samples)")
    p.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on an existing Dask cluster (tcp://host:8786) instead",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the sweep in DIR: skip the runs its table holds",
    )
    p.add_argument(
        "--chunk-size",
        type=int,
        help="runs per task (default: up to 32, sweep.MAX_CHUNK, at least two tasks per worker): "
        "a killed worker costs at most this many",
    )
    add_json_option(p, help="write the summary as JSON to FILE or stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args) -> int:
    from metrics_node.iso_metrics import KEYS
    from rrc_studies.plots import LABELS
    from rrc_studies.sweep import run_sweep
    from rrc_studies.sweep_spec import load_spec

    spec = load_spec(args.spec)
    if args.samples is not None:
        spec = spec.with_samples(args.samples)
    say = say_on_stderr(args.json == "-")
    say(
        f"sweep {spec.name}: {spec.n_samples} samples x {len(spec.controllers)} controllers, "
        f"{spec.repetitions} repetitions, on "
        f"{args.scheduler or str(args.workers or 'one per core') + ' local workers'}"
    )
    summary = run_sweep(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        chunk_size=args.chunk_size,
        progress=not args.no_progress,
    )
    if args.json != "-":
        print(
            ("interrupted; " if summary["interrupted"] else "")
            + f"{summary['runs']} runs in {args.out}/runs.parquet: {summary['completed']} "
            f"completed, {summary['faulted']} faulted, "
            f"{summary['lost']} lost; {summary['executed']} run now in {summary['wall_s']:.1f} s "
            f"({summary['aggregate_rtf']:.1f}x real time in all), {summary['skipped']} already "
            f"there"
        )
        for c, entry in summary["per_controller"].items():
            cells = ", ".join(
                f"{LABELS[k]} {entry['measures'][k]['median']:.3g} "
                f"[{entry['measures'][k]['p5']:.3g}, "
                f"{entry['measures'][k]['p95']:.3g}]"
                for k in KEYS
                if k in entry["measures"]
            )
            print(
                f"  {c.upper():<6} median [5%, 95%]: {cells}"
                + (f"; {entry['faulted']} faulted" if entry["faulted"] else "")
            )
    emit_json(summary, args.json)
    if summary["interrupted"]:
        return 130
    return 0 if summary["lost"] == 0 else 1


def add_bench_parser(sub) -> None:
    from rrc_control.schemes import CONTROLLERS

    p = sub.add_parser("bench", help="speed: real-time factors and right-hand-side cost")
    add_json_option(p, help="write the figures as JSON to FILE or stdout")
    p.add_argument(
        "--duration", type=float, default=5.0, help="simulated seconds per measurement (default 5)"
    )
    p.add_argument(
        "--lanes",
        type=int,
        nargs="*",
        metavar="K",
        help="lane counts of the batched closed loop (batch_rtf; default 1 8 32 128; none given: "
        "skip)",
    )
    p.add_argument(
        "--batch-scheme",
        default="ect",
        choices=CONTROLLERS,
        help="scheme of the batch lanes (default ect)",
    )
    p.add_argument(
        "--graph",
        action="store_true",
        help="instead: the lockstep node graph of each scheme (and CTDMF composed), one ISO "
        "repetition each: graph_rtf, startup_s and each node's CPU per simulated ms",
    )
    p.set_defaults(func=cmd_bench)


def cmd_bench(args) -> int:
    from rrc_studies.bench import run_bench

    from .graph_bench import graph_costs

    if args.graph:
        costs = graph_costs(progress=say_on_stderr(args.json == "-"))
        if args.json != "-":
            _print_graph_costs(costs)
        emit_json({"graph": costs}, args.json)
        return 0
    result = run_bench(
        args.duration,
        progress=say_on_stderr(args.json == "-"),
        lane_counts=None if args.lanes is None else tuple(args.lanes),
        batch_scheme=args.batch_scheme,
    )
    if args.json != "-":
        print(
            f"kernels_load_s       {result['kernels_load_s']:8.1f} s to load (or first compile) "
            f"the compiled kernels, before any timing"
        )
        print(
            f"plant_rtf            {result['plant_rtf']:8.1f} x real time (hold command, torque "
            f"mode)"
        )
        for k, v in result["closed_loop_rtf"].items():
            fault = result["closed_loop_faults"][k]
            print(
                f"closed_loop_rtf.{k:<5}{v:8.1f} x real time"
                + (f"  FAULT: {fault}" if fault else "")
            )
        print(f"rhs_us               {result['rhs_us']:8.1f} us per continuous right-hand side")
        for k, v in result.get("batch_rtf", {}).items():
            share = result["batch_cpu_share"][k]
            print(
                f"batch_rtf.{k:<11}{v:8.1f} x real time, {k} {result['batch_scheme']} lanes in "
                f"one process (cpu share {share:.2f}; "
                f"{result['batch_cpu_rtf'][k]:.1f} x per CPU second)"
            )
    emit_json(result, args.json)
    return 0


def _print_graph_costs(costs: dict) -> None:
    nodes = list(dict.fromkeys(n for r in costs.values() for n in r["cpu_us_per_sim_ms"]))
    print(f"{'lockstep graph':<16}{'graph_rtf':>10}{'startup_s':>10}  us CPU per simulated ms:")
    print(f"{'':<36}" + "".join(f"{n.replace('_node', ''):>15}" for n in nodes))
    for label, r in costs.items():
        cpu = r["cpu_us_per_sim_ms"]
        print(
            f"{label:<16}{r['graph_rtf'] or 0:10.2f}{r['startup_s'] or 0:10.2f}  "
            + "".join(f"{cpu[n]:15.0f}" if n in cpu else f"{'-':>15}" for n in nodes)
            + (f"  FAULT: {r['fault']}" if r["fault"] else "")
        )


PARSERS = {
    "run": add_run_parser,
    "demo": add_demo_parser,
    "reproduce": add_reproduce_parser,
    "sweep": add_sweep_parser,
    "bench": add_bench_parser,
}
SELF_PARSING = {}  # none of these parses its own options
