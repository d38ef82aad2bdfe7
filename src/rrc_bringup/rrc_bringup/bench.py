"""`rrcsim bench`: speed figures (a benchmark, never a test).

plant_rtf: simulated seconds per wall second of the plant holding its hold command;
closed_loop_rtf: the same for each scheme holding the reference's nominal pose (where every
scheme, the model-following ones included, holds without a fault); rhs_us: one evaluation of
the continuous model's right-hand side (``plant_reference.continuous_rhs``), microseconds.
One process, one core (BLAS single-threaded).
"""
from __future__ import annotations

import time

import numpy as np

from arm_sim_node.plant import FlexibleArmPlant, PlantConfig
from arm_sim_node.plant_reference import continuous_rhs
from rrc_description import k1607_reference as ref
from rrc_description.drive_params import load_drives

from .closed_loop import ArmSetup, simulate
from rrc_control.schemes import CONTROLLERS

BENCH_POSE = np.array(ref.CHECK_POSE_NOMINAL)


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
    return {"rtf": result.sim_time_s / result.wall_time_s, "fault": result.fault.message if result.fault else None}


def rhs_us(n: int = 2000) -> float:
    plant = FlexibleArmPlant(load_drives(), PlantConfig(mode="torque"))
    hold = plant.reset(BENCH_POSE)
    x = plant.x.copy()
    t0 = time.perf_counter()
    for _ in range(n):
        continuous_rhs(plant, x, hold)
    return (time.perf_counter() - t0) / n * 1e6


def run_bench(duration_s: float = 5.0, progress=None) -> dict:
    out = {"plant_rtf": plant_rtf(duration_s), "closed_loop_rtf": {}, "closed_loop_faults": {}}
    for scheme in CONTROLLERS:
        if progress:
            progress(f"closed loop {scheme}")
        r = closed_loop_rtf(scheme, duration_s)
        out["closed_loop_rtf"][scheme] = r["rtf"]
        out["closed_loop_faults"][scheme] = r["fault"]
    out["rhs_us"] = rhs_us()
    out["duration_s"] = duration_s
    return out
