"""The headless diagram: plant (continuous, 1 ms ticks), optional 1 kHz model-following loop,
motion controller at 1/hc, wired through DAC + zero-order holds, stepped in one process.

The same blocks run as separate ROS 2 nodes in the graph; here they are called in the order
the hardware runs them: at a control instant the controller reads the resolvers and updates
its command, which the DAC then holds until the next instant.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from arm_sim_node.plant import FlexibleArmPlant, PlantConfig
from arm_sim_node.safety import Fault
from ct_controller_node.control_laws import MotionController
from rrc_control.gains import ControllerGains
from rrc_control.schedule import TickSchedule
from rrc_control.schemes import SCHEMES, Scheme
from rrc_control.swap_timing import swap_instant
from rrc_description.drive_params import DriveSet
from rrc_description.payload import Payload
from torque_loop_node.discrete_loop import DiscreteModelFollowingLoop

__all__ = [
    "RunLog",
    "RunResult",
    "ArmSetup",
    "build",
    "simulate",
    "start",
    "ClosedLoop",
    "swap_tick",
    "take_over",
]

DesiredSource = Callable[[float], np.ndarray]  # t (s) -> q_d (rad)


@dataclass
class RunLog:
    """Samples at every control instant: t (s), q_d and q (rad), qd (rad/s), ts and cmd (SI)."""

    t: list = field(default_factory=list)
    q_d: list = field(default_factory=list)
    q: list = field(default_factory=list)
    qd: list = field(default_factory=list)
    ts: list = field(default_factory=list)
    cmd: list = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class RunResult:
    scheme: str
    log: dict[str, np.ndarray]
    fault: Fault | None
    sim_time_s: float
    wall_time_s: float


@dataclass(frozen=True)
class ArmSetup:
    """What differs between cases: the real arm (drives, payload, plant config) and the
    controllers' model of it (drives, payload estimate)."""

    drives: DriveSet
    payload: Payload | None = None
    model_drives: DriveSet | None = None
    payload_estimate: Payload | None = None
    plant_config: PlantConfig = PlantConfig()
    model_coulomb_nm: tuple[float, ...] | None = (
        None  # the controllers' gear-output Coulomb friction (N m)
    )


def build(scheme: Scheme | str, setup: ArmSetup, gains: ControllerGains | None = None):
    """Instantiate the blocks of one scheme: (plant, controller, discrete loop or None)."""
    scheme = SCHEMES[scheme] if isinstance(scheme, str) else scheme
    gains = gains or scheme.gains
    model_drives = setup.model_drives or setup.drives
    cfg = replace(setup.plant_config, mode=scheme.plant_loop)
    if scheme.analog_loop is not None:
        cfg = replace(cfg, cmf_spec=scheme.analog_loop)
    plant = FlexibleArmPlant(
        setup.drives, cfg, setup.payload, design_drives=model_drives
    )  # CTCMF's analog loop: the model's design
    controller = MotionController(
        scheme.law, gains, model_drives, setup.payload_estimate, setup.model_coulomb_nm
    )
    loop = (
        DiscreteModelFollowingLoop(model_drives, scheme.discrete_loop)
        if scheme.discrete_loop
        else None
    )
    return plant, controller, loop


def simulate(
    scheme: Scheme | str,
    setup: ArmSetup,
    desired: DesiredSource,
    duration_s: float,
    gains: ControllerGains | None = None,
    progress: Callable[[float], None] | None = None,
    q_start: np.ndarray | None = None,
    on_tick: Callable[[object, np.ndarray], None] | None = None,
    swaps: Sequence[tuple[float, str]] = (),
) -> RunResult:
    """Run the closed loop for duration_s (s) from rest at q_start (rad; default desired(0)),
    the controller handed over at desired(0). on_tick(measurement, cmd), if given, sees every
    1 ms tick: the measurement at its start and the command held over it (what /joint_states
    and the command topic carry; rrc_control.identification reads them). swaps: (at_s, scheme)
    runtime controller swaps, each at the first control instant at or after at_s, as the
    lockstep graph does them (`take_over`; `gains` is the first scheme's only, each swapped-to
    scheme runs its baseline gains). RunResult.scheme is the first scheme's name."""
    run = ClosedLoop(scheme, setup, desired, duration_s, gains, q_start, swaps)
    wall0 = time.perf_counter()
    run.run(run.n_ticks, progress, on_tick)
    return run.result(time.perf_counter() - wall0)


class ClosedLoop:
    """One headless run: its blocks, where it is (tick k, the held command, the newest Td) and
    its log; `run` steps it as the hardware runs (module docstring). A copy (copy.deepcopy) is
    an independent run from the same instant: rrc_studies.swap_survey forks one at each swap
    instant it tries."""

    def __init__(
        self,
        scheme: Scheme | str,
        setup: ArmSetup,
        desired: DesiredSource,
        duration_s: float,
        gains: ControllerGains | None = None,
        q_start: np.ndarray | None = None,
        swaps: Sequence[tuple[float, str]] = (),
    ):
        self.scheme = SCHEMES[scheme] if isinstance(scheme, str) else scheme
        self.setup, self.desired = setup, desired
        self.plant, self.controller, self.loop, self.cmd, self.schedule, self.n_ticks = start(
            self.scheme, setup, desired, duration_s, gains, q_start
        )
        self.pending = sorted(  # by tick alone: swaps at one tick keep their given order
            (
                (swap_tick(at_s, self.controller.period_s, self.plant.config.dt_s), SCHEMES[name])
                for at_s, name in swaps
            ),
            key=lambda swap: swap[0],
        )
        self.k = 0
        self.demand = None
        self.fresh_loop = False  # a swapped-to 1 kHz loop before its first Td
        self.log = RunLog()

    def swap(self, target: Scheme | str) -> None:
        """Swap to `target` now (a control instant, before its work), as `take_over` does."""
        target = SCHEMES[target] if isinstance(target, str) else target
        self.controller, self.loop, self.schedule = take_over(
            self.plant, target, self.setup, self.desired, self.controller.period_s
        )
        self.fresh_loop = self.loop is not None

    def run(
        self,
        until_tick: int,
        progress: Callable[[float], None] | None = None,
        on_tick: Callable[[object, np.ndarray], None] | None = None,
    ) -> Fault | None:
        """Step ticks k .. until_tick - 1 (or to a fault); the plant's fault, if one latched."""
        plant, controller, loop, schedule = self.plant, self.controller, self.loop, self.schedule
        desired, log, pending, n_ticks = self.desired, self.log, self.pending, self.n_ticks
        cmd, demand = self.cmd, self.demand
        for k in range(self.k, until_tick):
            while pending and pending[0][0] == k:
                self.swap(pending.pop(0)[1])
                controller, loop, schedule = self.controller, self.loop, self.schedule
            if schedule.control_instant(k):
                meas = plant.measurement()
                q_d = np.asarray(desired(meas.t_s), dtype=float)
                plant.check_targets(q_d)  # latches a fault for a target beyond the joint limits
                out = controller.update(q_d, meas.q, meas.qd)
                if loop is not None:
                    demand = out
                    loop.schedule(controller.last_inertia_diag)
                    if self.fresh_loop:  # its node's first Td: Tc = S Ts, histories at rest
                        loop.hand_over(meas.ts)
                        self.fresh_loop = False
                else:
                    cmd = out
                _record(log, meas, q_d, out)
                if progress is not None and k % (schedule.hc_ticks * 40) == 0:
                    progress(k / n_ticks)
            if loop is not None:
                cmd = loop.update(demand, plant.transducer_torque())
            if on_tick is not None:
                on_tick(plant.measurement(), cmd)
            plant.step(cmd)
            self.k = k + 1
            if plant.fault is not None:
                break
        self.cmd, self.demand = cmd, demand
        return plant.fault

    def result(self, wall_time_s: float = 0.0) -> RunResult:
        return RunResult(
            self.scheme.name, self.log.arrays(), self.plant.fault, self.plant.t, wall_time_s
        )


def start(
    scheme: Scheme,
    setup: ArmSetup,
    desired: DesiredSource,
    duration_s: float,
    gains: ControllerGains | None = None,
    q_start: np.ndarray | None = None,
):
    """The blocks of one run at t = 0, as `simulate` starts them (the lane batch too):
    (plant, controller, loop or None, the command held at t = 0, the tick schedule, ticks)."""
    plant, controller, loop = build(scheme, setup, gains)
    schedule = TickSchedule.of(
        scheme, controller.period_s, plant.config.dt_s
    )  # the graph's pacers step the same
    q0 = np.asarray(desired(0.0), dtype=float)
    cmd = plant.reset(q0 if q_start is None else np.asarray(q_start, dtype=float))
    controller.hand_over(0, q0)  # nothing heard before the run: at rest at q_d(0)
    if loop is not None:
        # scheduled at what the 1 kHz loop reads, the resolver angles, as the graph's loop does
        # at its first control instant (never the plant's true, hidden q)
        meas = plant.measurement()
        loop.schedule(np.diag(_inertia(controller, meas.q)))
        cmd = loop.hand_over(meas.ts)
    return plant, controller, loop, cmd, schedule, schedule.ticks(duration_s)


def swap_tick(at_s: float, hc_s: float, tick_s: float) -> int:
    """The plant tick of a swap asked for at_s (s): its control instant
    (rrc_control.swap_timing.swap_instant) on the tick grid."""
    hc_ns, tick_ns = int(round(hc_s * 1e9)), int(round(tick_s * 1e9))
    return swap_instant(int(round(at_s * 1e9)), hc_ns) // tick_ns


def take_over(
    plant: FlexibleArmPlant,
    target: Scheme,
    setup: ArmSetup,
    desired: DesiredSource,
    hc_s: float,
):
    """A runtime swap to `target` at the present control instant, as the lockstep graph does it
    (ros_controller_manager.swap_lockstep, then the new nodes' first answer): the plant's analog
    loop handed over between two ticks (FlexibleArmPlant.switch_mode); the new motion law seeded
    from the two desired samples published before the instant (MotionController.hand_over with
    what its node heard while standing by); a new 1 kHz loop (not yet handed over: its node does
    that at its first Td, this instant's, from this instant's Ts, as `simulate` does). Returns
    (controller, loop or None, schedule)."""
    plant.switch_mode(target.plant_loop)
    model_drives = setup.model_drives or setup.drives
    controller = MotionController(
        target.law, target.gains, model_drives, setup.payload_estimate, setup.model_coulomb_nm
    )
    now_ns = int(round(plant.t * 1e9))
    hc_ns = int(round(hc_s * 1e9))
    heard = [
        (t_ns, np.asarray(desired(t_ns / 1e9), dtype=float))
        for t_ns in (now_ns - 2 * hc_ns, now_ns - hc_ns)
        if t_ns >= 0
    ]
    controller.hand_over(now_ns, np.asarray(desired(plant.t), dtype=float), heard)
    loop = None
    if target.discrete_loop:
        loop = DiscreteModelFollowingLoop(model_drives, target.discrete_loop)
    return controller, loop, TickSchedule.of(target, hc_s, plant.config.dt_s)


def _inertia(controller: MotionController, q: np.ndarray) -> np.ndarray:
    from rrc_description.robot_model import inertia_matrix

    return inertia_matrix(controller.model, controller.data, q)


def _record(log: RunLog, meas, q_d, out) -> None:
    log.t.append(meas.t_s)
    log.q_d.append(q_d)
    log.q.append(meas.q)
    log.qd.append(meas.qd)
    log.ts.append(meas.ts)
    log.cmd.append(np.array(out))
