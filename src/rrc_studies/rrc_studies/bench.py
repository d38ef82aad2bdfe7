"""`rrcsim bench`: speed figures (a benchmark, never a test).

plant_rtf: simulated seconds per wall second of the plant holding its hold command;
closed_loop_rtf: the same for each scheme holding the reference's nominal pose (where every
scheme, the model-following ones included, holds without a fault); rhs_us: one evaluation of
the continuous model's right-hand side (``plant_reference.continuous_rhs``), microseconds;
batch_rtf: {lanes: aggregate real-time factor} of K lanes of one scheme in one process
(``batch_run.simulate_lanes``: K x simulated seconds per wall second of the tick loop, build and
start excluded as in closed_loop_rtf); batch_cpu_rtf: the same per second of this process's CPU
time (a second run; what holds on a shared host), batch_cpu_share (process CPU / wall time of
the wall-timed batch: below 1 means the host's other load took the core) and the load average.
One process, one core (BLAS single-threaded). kernels_load_s: loading (on a fresh install,
compiling) the compiled kernels first, apart from every timed figure (warm_up; `make setup` runs
it, so a user's first run does not compile either).

`--graph`: the node graph's figures instead (rrc_bringup.graph_bench).
"""

from __future__ import annotations

import os
import time

import numpy as np

from arm_sim_node.plant import FlexibleArmPlant, PlantConfig
from arm_sim_node.plant_reference import continuous_rhs
from rrc_control.schemes import CONTROLLERS
from rrc_description import k1607_reference as ref
from rrc_description.drive_params import load_drives
from rrc_sim.closed_loop import ArmSetup, simulate

__all__ = [
    "BENCH_POSE",
    "warm_up",
    "plant_rtf",
    "closed_loop_rtf",
    "rhs_us",
    "BATCH_LANES",
    "batch_rtf",
    "run_bench",
]

BENCH_POSE = np.array(ref.CHECK_POSE_NOMINAL)


def warm_up() -> float:
    """Load every compiled kernel the figures use (numba's on-disk cache; compiled first on a
    fresh install, ~1 min here) before any is timed. Returns how long that took (s): a fresh
    install's first bench timed the compile into its plant figure (2.8x, against 34x after)."""
    t0 = time.perf_counter()
    plant = FlexibleArmPlant(load_drives(), PlantConfig(mode="torque"))
    plant.step(plant.reset(BENCH_POSE))
    for scheme in CONTROLLERS:
        simulate(scheme, ArmSetup(load_drives()), lambda t: BENCH_POSE, 0.05)
    return time.perf_counter() - t0


def plant_rtf(duration_s: float = 5.0) -> float:
    plant = FlexibleArmPlant(load_drives(), PlantConfig(mode="torque"))
    hold = plant.reset(BENCH_POSE)
    n = int(round(duration_s / plant.config.dt_s))
    t0 = time.perf_counter()
    for _ in range(n):
        plant.step(hold)
    return duration_s / (time.perf_counter() - t0)


def closed_loop_rtf(scheme: str, duration_s: float = 5.0) -> dict:
    result = simulate(scheme, ArmSetup(load_drives()), lambda t: BENCH_POSE, duration_s)
    return {
        "rtf": result.sim_time_s / result.wall_time_s,
        "fault": result.fault.message if result.fault else None,
    }


def rhs_us(n: int = 2000) -> float:
    plant = FlexibleArmPlant(load_drives(), PlantConfig(mode="torque"))
    hold = plant.reset(BENCH_POSE)
    x = plant.x.copy()
    t0 = time.perf_counter()
    for _ in range(n):
        continuous_rhs(plant, x, hold)
    return (time.perf_counter() - t0) / n * 1e6


BATCH_LANES = (1, 8, 32, 64, 128)


def batch_rtf(
    lane_counts=BATCH_LANES, duration_s: float = 5.0, scheme: str = "ect", progress=None
) -> dict:
    """Aggregate real-time factor of K identical-cost lanes holding BENCH_POSE, per K."""
    from rrc_sim.batch_run import Lane, simulate_lanes

    drives = load_drives()
    rtf, cpu_rtf, share = {}, {}, {}
    for k in lane_counts:
        if progress:
            progress(f"batch {scheme} x {k}")
        for clock, table in ((time.perf_counter, rtf), (time.process_time, cpu_rtf)):
            lanes = [
                Lane(scheme, ArmSetup(drives), lambda t: BENCH_POSE, duration_s) for _ in range(k)
            ]
            cpu0, wall0 = time.process_time(), time.perf_counter()
            results = simulate_lanes(lanes, clock=clock)
            table[str(k)] = sum(r.sim_time_s for r in results) / max(
                r.wall_time_s for r in results
            )
            if clock is time.perf_counter:
                share[str(k)] = (time.process_time() - cpu0) / (time.perf_counter() - wall0)
    return {
        "batch_rtf": rtf,
        "batch_cpu_rtf": cpu_rtf,
        "batch_cpu_share": share,
        "batch_scheme": scheme,
    }


def run_bench(
    duration_s: float = 5.0, progress=None, lane_counts=None, batch_scheme: str = "ect"
) -> dict:
    """All figures; lane_counts None: BATCH_LANES, () : no batch."""
    lane_counts = BATCH_LANES if lane_counts is None else lane_counts
    if progress:
        progress("loading the compiled kernels")
    out = {"kernels_load_s": warm_up()}  # apart: never inside a timed figure
    out.update(plant_rtf=plant_rtf(duration_s), closed_loop_rtf={}, closed_loop_faults={})
    out["load_average"] = list(os.getloadavg())
    for scheme in CONTROLLERS:
        if progress:
            progress(f"closed loop {scheme}")
        r = closed_loop_rtf(scheme, duration_s)
        out["closed_loop_rtf"][scheme] = r["rtf"]
        out["closed_loop_faults"][scheme] = r["fault"]
    out["rhs_us"] = rhs_us()
    if lane_counts:
        out.update(batch_rtf(lane_counts, duration_s, batch_scheme, progress))
    out["duration_s"] = duration_s
    out["load_average_end"] = list(os.getloadavg())
    return out
