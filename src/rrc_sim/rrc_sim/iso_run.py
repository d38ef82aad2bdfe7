"""`rrcsim run`: one controller on one case of the ISO 9283 test, headless, scored.

The commanded tool points are the path's; the actual ones come from forward kinematics of the
resolver angles at the same command instants (what /tool_pose carries). A run that trips a
safety limit returns the fault and no metrics.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from metrics_node.iso_metrics import score_path
from rrc_description.drive_params import DriveSet, load_drives
from rrc_description.robot_model import build_model, tool_pose
from trajectory_node.iso_path import PathSpec
from trajectory_node.joint_path import TOOL_ROTATION, JointPath, plan

from .cases import Case, arm_setup
from .cases import case as named_case
from .closed_loop import RunResult, simulate

__all__ = ["IsoRun", "score", "as_case", "run_iso", "iso_result"]


@dataclass(frozen=True)
class IsoRun:
    controller: str
    case: str
    description: str
    metrics: dict | None
    fault: dict | None
    sim_time_s: float
    wall_time_s: float
    parameters: dict
    result: RunResult
    path: JointPath

    def record(self) -> dict:
        return {
            "controller": self.controller,
            "case": self.case,
            "description": self.description,
            "metrics": self.metrics,
            "faults": [self.fault] if self.fault else [],
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "parameters": self.parameters,
        }


def score(path: JointPath, q_actual: np.ndarray) -> dict:
    """The five ISO measures from the actual joint angles at the path's command instants."""
    model = build_model()
    data = model.createData()
    poses = [tool_pose(model, data, q) for q in q_actual]
    p_act = np.array([p.translation for p in poses])
    r_act = np.array([p.rotation for p in poses])
    r_cmd = np.broadcast_to(TOOL_ROTATION, r_act.shape)
    return score_path(
        path.p_m[: len(p_act)],
        p_act,
        r_cmd,
        r_act,
        path.segment_ranges,
        path.spec.circle_points,
        path.spec.repetitions,
    )


def as_case(controller: str | Case, case: str = "baseline") -> Case:
    """A Case value as is, or the named case under a controller."""
    return controller if isinstance(controller, Case) else named_case(case, controller)


def run_iso(
    controller: str | Case,
    case: str = "baseline",
    repetitions: int = 5,
    drives: DriveSet | None = None,
    progress=None,
    swaps=(),
) -> IsoRun:
    """The ISO path under `controller` on the named `case`, or under a Case value (any case a
    user writes; `case` is then ignored). swaps: (at_s, scheme) runtime swaps as the lockstep
    graph does them (closed_loop.simulate); the record's controller is the first."""
    drives = drives or load_drives()
    c = as_case(controller, case)
    setup = arm_setup(c, drives)
    path = plan(PathSpec(hc_s=c.hc_s, repetitions=repetitions, speed_m_s=c.speed_m_s), drives)
    wall0 = time.perf_counter()
    result = simulate(
        c.scheme, setup, path.desired, path.duration_s, c.gains, progress, swaps=swaps
    )
    return iso_result(c, setup, drives, path, result, repetitions, wall0)


def iso_result(
    c: Case,
    setup,
    drives: DriveSet,
    path: JointPath,
    result: RunResult,
    repetitions: int,
    wall0: float,
) -> IsoRun:
    """Score a finished run of case `c` (its set-up `setup`) on `path` (the lane batch uses it
    too)."""
    metrics = None
    if result.fault is None:
        metrics = score(path, result.log["q"][: len(path.q)])
    params = dict(
        c.parameters_record(drives), repetitions=repetitions, plant_dt_s=setup.plant_config.dt_s
    )
    return IsoRun(
        c.scheme,
        c.name,
        c.description,
        metrics,
        result.fault.to_dict() if result.fault else None,
        result.sim_time_s,
        time.perf_counter() - wall0,
        params,
        result,
        path,
    )
