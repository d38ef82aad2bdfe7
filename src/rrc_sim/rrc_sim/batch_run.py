"""Many closed loops in one process (issue 12): K (case, controller) runs as the lanes of one
`arm_sim_node.lanes.PlantLanes`, each lane's result equal to its single `closed_loop.simulate`
run bit for bit (tests/test_lanes.py: logs, fault and ISO metrics), whatever the batch.

What it is: the tick schedule of `closed_loop.simulate` (at a control instant read the
resolvers, take q_d, check the targets, update the motion law and, for CTDMF, reschedule the
1 kHz loop; every tick the 1 kHz loop, then the plant) with the plant's tick and the 1 kHz
loop's tick (`discrete_loop.loop_tick`) and the motion laws (`ct_controller_node.lanes`: one
Pinocchio CRBA and RNEA per lane at 1/hc, the arithmetic for all) done once for all lanes. Each
lane's blocks are built and started by `closed_loop.start`, as a single run's. What it is not: a
new schedule or a new model.

API (`sweep` runs it inside each worker):
- `Lane(scheme, setup, desired, duration_s, gains=None, q_start=None)`: `simulate`'s arguments.
- `simulate_lanes(lanes)`: one batch. Its lanes must share `group_key`: plant mode (so the
  state layout: pd = velocity; ect and ctdmf = torque, they may share a batch; ctcmf = cmf),
  plant tick, inertia refresh and control period hc; durations may differ.
- `simulate_batch(lanes, max_lanes=MAX_LANES)`: any lanes, grouped by `group_key` and cut into
  batches of at most max_lanes; results in the order given.
- `run_iso_batch(items, repetitions=5)`: `iso_run.run_iso` for every (controller, case).
A lane that faults stops there (its RunResult holds the fault and the log up to it, like a
single run's); the others go on. `wall_time_s` of a result is its batch's tick-loop time up to
that lane's end (`clock`, default wall time).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from arm_sim_node.lanes import PlantLanes
from ct_controller_node.lanes import ControllerLanes
from rrc_control.gains import ControllerGains
from rrc_control.schemes import SCHEMES, Scheme
from rrc_description.drive_params import DriveSet, load_drives
from torque_loop_node.discrete_loop import loop_tick, schedule_design
from trajectory_node.iso_path import PathSpec
from trajectory_node.joint_path import plan

from .cases import arm_setup
from .closed_loop import ArmSetup, DesiredSource, RunLog, RunResult, start
from .iso_run import IsoRun, as_case, iso_result

__all__ = ["Lane", "BatchLog", "group_key", "simulate_lanes", "simulate_batch", "run_iso_batch"]

# Lanes per batch: 64 torque-mode lanes keep their step matrices (35 x 56 each, 1.0 MB), read
# every tick, in one core's 2 MB L2 cache; ECT holding, CPU clock, one hour: 32 lanes 292x, 64
# 303-316x, 96 263-300x, 128 284x (2 MB of step matrices: the tick reads them from L3).
MAX_LANES = 64


class BatchLog:
    """Every lane's `RunLog`, recorded once per control instant for all active lanes: runs of
    instants with one lane set (segments), each stacked once; `arrays(lane)` is what that
    lane's single run's `RunLog.arrays()` gives, bit for bit."""

    FIELDS = tuple(RunLog.__dataclass_fields__)  # t, q_d, q, qd, ts, cmd

    def __init__(self):
        self._segments: list[list] = []  # [lanes, {field: [rows of an instant]}, stacked]

    def record(self, lanes: np.ndarray, t: float, q_d, q, qd, ts, cmd) -> None:
        """One control instant of the lanes `lanes` (sorted; the arrays' rows in that order)."""
        if not self._segments or not np.array_equal(self._segments[-1][0], lanes):
            self._segments.append([lanes.copy(), {k: [] for k in self.FIELDS}, None])
        lists = self._segments[-1][1]
        for k, v in zip(self.FIELDS, (t, q_d, q, qd, ts, cmd)):
            lists[k].append(np.array(v, dtype=float))

    def arrays(self, lane: int) -> dict[str, np.ndarray]:
        """Lane `lane`'s log (call once its lane has left the batch: its segments are closed)."""
        parts: dict[str, list] = {k: [] for k in self.FIELDS}
        for seg in self._segments:
            lanes, lists, stacked = seg
            r = int(np.searchsorted(lanes, lane))
            if r == len(lanes) or lanes[r] != lane:
                continue
            if stacked is None:
                stacked = seg[2] = {k: np.asarray(v) for k, v in lists.items()}
            for k in self.FIELDS:
                parts[k].append(stacked[k] if k == "t" else stacked[k][:, r])
        return {k: np.concatenate(v) if v else np.asarray([]) for k, v in parts.items()}


@dataclass(frozen=True)
class Lane:
    """One run of `closed_loop.simulate`: scheme, arm set-up, desired path q_d(t) (rad),
    duration (s), gains (default the scheme's), start posture (rad; default q_d(0))."""

    scheme: Scheme | str
    setup: ArmSetup
    desired: DesiredSource
    duration_s: float
    gains: ControllerGains | None = None
    q_start: np.ndarray | None = None

    @property
    def scheme_record(self) -> Scheme:
        return SCHEMES[self.scheme] if isinstance(self.scheme, str) else self.scheme


def group_key(lane: Lane) -> tuple:
    """What lanes of one batch share: plant mode, plant tick (s), inertia refresh (s), hc (s)."""
    scheme = lane.scheme_record
    cfg = lane.setup.plant_config
    return (scheme.plant_loop, cfg.dt_s, cfg.inertia_refresh_s, (lane.gains or scheme.gains).hc_s)


def simulate_lanes(
    lanes: Sequence[Lane],
    progress: Callable[[float], None] | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> list[RunResult]:
    """Run one batch of lanes sharing `group_key`; one RunResult per lane, in order.
    `clock` times the tick loop for wall_time_s (time.process_time: this process's CPU time,
    the figure that holds on a shared host)."""
    if not lanes:
        return []
    keys = {group_key(lane) for lane in lanes}
    if len(keys) != 1:
        raise ValueError(
            f"lanes of one batch must share plant mode, tick, refresh and hc; got {sorted(keys)}; "
            f"use simulate_batch"
        )
    schemes = [lane.scheme_record for lane in lanes]
    blocks = [
        start(s, lane.setup, lane.desired, lane.duration_s, lane.gains, lane.q_start)
        for s, lane in zip(schemes, lanes)
    ]
    plants = [b[0] for b in blocks]
    controllers = [b[1] for b in blocks]
    loops = [b[2] for b in blocks]
    schedule = blocks[0][4]  # one group: one tick schedule (rrc_control.schedule)
    n_ticks = np.array([b[5] for b in blocks])
    batch = PlantLanes(plants)
    laws = ControllerLanes(controllers)
    # per-row arrays, rows = batch.lanes (compressed with it when lanes leave)
    cmd = np.array([b[3] for b in blocks], dtype=float)
    demand = np.zeros_like(cmd)
    has_loop = np.array([loop is not None for loop in loops])
    hist = np.array([loop._hist if loop is not None else np.zeros((7, 12)) for loop in loops])
    coef = np.array(
        [loop.coefficients if loop is not None else np.zeros((7, 12)) for loop in loops]
    )
    # the 1 kHz loops' design polynomials, one row per lane (a0, a1, b0, b1 (7, 5), A0 Am, A0 Bm')
    unit = next((loop.design_polynomials for loop in loops if loop is not None), None)
    # (rows without a loop carry a copy of one that exists; they are never scheduled)
    design = (
        [
            np.array([(unit if loop is None else loop.design_polynomials)[k] for loop in loops])
            for k in range(6)
        ]
        if unit
        else []
    )
    log = BatchLog()
    results: list[RunResult | None] = [None] * len(lanes)
    wall0 = clock()

    def finish(lane: int, fault) -> None:
        results[lane] = RunResult(
            schemes[lane].name, log.arrays(lane), fault, plants[lane].t, clock() - wall0
        )

    next_end = int(n_ticks.min())  # no lane is done before this tick
    loops_any, loops_all = bool(has_loop.any()), bool(has_loop.all())
    for k in range(int(n_ticks.max())):
        if k >= next_end:
            done = batch.lanes[n_ticks[batch.lanes] <= k]
            if done.size:
                before = batch.lanes
                batch.retire(done)
                for lane in done:
                    finish(int(lane), None)
                cmd, demand, has_loop, hist, coef, design = _compress(
                    np.isin(before, batch.lanes), laws, cmd, demand, has_loop, hist, coef, design
                )
                loops_any, loops_all = bool(has_loop.any()), bool(has_loop.all())
            if not len(batch):
                break
            next_end = int(n_ticks[batch.lanes].min())
        if schedule.control_instant(k):
            t, q, qd, ts = batch.measure()
            q_d = np.array(
                [np.asarray(lanes[lane].desired(t), dtype=float) for lane in batch.lanes]
            )
            batch.check_targets(q_d)  # latches a fault for a target beyond the joint limits
            outs = laws.update(q_d, q, qd)
            if loops_any:
                rows = np.flatnonzero(has_loop)
                demand[rows] = outs[rows]
                coef[rows] = _schedule(
                    laws.inertia_diag[rows],
                    [d[rows] for d in design],
                    [loops[lane] for lane in batch.lanes[rows]],
                )
            cmd[~has_loop] = outs[~has_loop]
            log.record(batch.lanes, t, q_d, q, qd, ts, outs)
            if progress is not None and k % (schedule.hc_ticks * 40) == 0:
                progress(k / n_ticks.max())
        if loops_any:
            ts_now = batch.transducer_torque()
            if loops_all:
                cmd = loop_tick(hist, coef, demand, ts_now)
            else:
                sub = hist[has_loop]
                cmd[has_loop] = loop_tick(sub, coef[has_loop], demand[has_loop], ts_now[has_loop])
                hist[has_loop] = sub
        before = batch.lanes
        stopped = batch.step(cmd)
        if stopped:
            for lane, fault in stopped:
                finish(lane, fault)
            cmd, demand, has_loop, hist, coef, design = _compress(
                np.isin(before, batch.lanes), laws, cmd, demand, has_loop, hist, coef, design
            )
            loops_any, loops_all = bool(has_loop.any()), bool(has_loop.all())
            if not len(batch):
                break
    if len(batch):
        rest = batch.lanes.copy()
        batch.retire(rest)
        for lane in rest:
            finish(int(lane), None)
    return results  # type: ignore[return-value]


def _schedule(jl: np.ndarray, design: list, loops: list) -> np.ndarray:
    """`DiscreteModelFollowingLoop.schedule` of every 1 kHz-loop lane at once (discrete_loop.
    schedule_design on stacked rows); a lane it would refuse raises its own loop's DesignError."""
    a0, a1, b0, b1, target, t_unit = design
    _, _, _, coef, cond = schedule_design(
        a0, a1, b0, b1, target[:, None, :], t_unit[:, None, :], jl
    )
    good = (np.isfinite(jl) & (jl > 0.0) & np.isfinite(cond) & (cond < 1e13)).all(axis=1)
    for r in np.flatnonzero(~good):
        loops[r].schedule(jl[r])  # raises, naming the joint, as the single run does
    return coef


def _compress(keep, laws, cmd, demand, has_loop, hist, coef, design):
    """The per-row arrays of the lanes still running (`keep`: rows that stay; the controller
    lanes drop theirs too)."""
    laws.drop(keep)
    return (
        cmd[keep],
        demand[keep],
        has_loop[keep],
        hist[keep],
        coef[keep],
        [d[keep] for d in design],
    )


def simulate_batch(lanes: Sequence[Lane], max_lanes: int = MAX_LANES) -> list[RunResult]:
    """Any lanes: grouped by `group_key`, batches of at most max_lanes; results in input order."""
    if max_lanes < 1:
        raise ValueError(f"max_lanes must be >= 1, got {max_lanes}")
    groups: dict[tuple, list[int]] = {}
    for i, lane in enumerate(lanes):
        groups.setdefault(group_key(lane), []).append(i)
    results: list[RunResult | None] = [None] * len(lanes)
    for indices in groups.values():
        for lo in range(0, len(indices), max_lanes):
            chunk = indices[lo : lo + max_lanes]
            for i, result in zip(chunk, simulate_lanes([lanes[i] for i in chunk])):
                results[i] = result
    return results  # type: ignore[return-value]


def run_iso_batch(
    items: Sequence,
    repetitions: int = 5,
    drives: DriveSet | None = None,
    max_lanes: int = MAX_LANES,
) -> list[IsoRun]:
    """`iso_run.run_iso` for every item, a Case value or a (controller, case name) pair, run as
    lanes (each equal to its run_iso bit for bit)."""
    drives = drives or load_drives()
    paths, runs, lanes = {}, [], []
    for item in items:
        c = as_case(*(item if isinstance(item, tuple) else (item,)))
        setup = arm_setup(c, drives)
        key = (c.hc_s, c.speed_m_s)
        if key not in paths:
            paths[key] = plan(
                PathSpec(hc_s=c.hc_s, repetitions=repetitions, speed_m_s=c.speed_m_s), drives
            )
        path = paths[key]
        runs.append((c, setup, path))
        lanes.append(Lane(c.scheme, setup, path.desired, path.duration_s, c.gains))
    wall0 = time.perf_counter()
    results = simulate_batch(lanes, max_lanes)
    return [
        iso_result(c, setup, drives, path, result, repetitions, wall0)
        for (c, setup, path), result in zip(runs, results)
    ]
