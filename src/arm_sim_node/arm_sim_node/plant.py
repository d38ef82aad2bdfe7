"""The simulated RRC K-1607: rigid-body arm, seven flexible drives and their analog loops.

Block (Drake style): continuous. State: ``AnalogStack`` layout (link q, qd; gear g, gd; RRC
lead state; velocity-loop integrator or model-following states by mode). Input: one command
vector per tick through the DAC and a zero-order hold: Tc (N m, modes torque/rigid), w_c
(rad/s, mode velocity) or Td (N m, mode cmf). Outputs: resolver angle (rad), joint rate
(rad/s), transducer torque Ts (N m), tool pose (m, rotation matrix).

Integration: each tick of dt_s the linear analog stack is advanced by its exact discretisation
(matrix exponential, so the stiff drive and lead modes cost nothing extra) with the link
inertia M(q) frozen (at the window's predicted mid-point configuration), the bias -h(q, q') held at
its mid-tick extrapolation and the friction
held over the tick. M(q) is
refreshed every inertia_refresh_s. The step-halving test in tests/ shows what these choices
cost in accuracy (see PlantConfig).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rrc_control.case import model_drives, payload_of, real_drives
from rrc_control.drive_tf import disturbance_scale
from rrc_control.model_following import CTCMF_BASELINE, ModelFollowingSpec, continuous_design
from rrc_control.schemes import PLANT_LOOPS
from rrc_description.drive_params import DriveSet
from rrc_description.payload import Payload
from rrc_description.robot_model import (
    build_model,
    inertia_matrix,
    symmetric_from_upper,
    tool_pose,
)

from . import plant_kernels
from .analog_model import BIAS_LINK, CMD, N_INPUTS, AnalogStack, miso_realisation
from .balanced_expm import BalancedExpm
from .safety import Fault, SafetyLimits

__all__ = [
    "quantise",
    "refresh_configuration",
    "KernelConstants",
    "PlantConfig",
    "Measurement",
    "FlexibleArmPlant",
    "dac_lsb",
    "arm_of_case",
]


# Formulas for any leading lane axes: the single plant calls them on (7,) vectors,
# `lanes.PlantLanes` on (lanes, 7) arrays; the tick itself is `plant_kernels.tick`.
def quantise(value: np.ndarray, lsb: np.ndarray | float) -> np.ndarray:
    """A DAC's or resolver's output for `value`, steps of `lsb` (same unit)."""
    return np.round(value / lsb) * lsb


def refresh_configuration(x: np.ndarray, window_s: float) -> np.ndarray:
    """q (rad) at which M(q) is frozen for the next window: the configuration predicted for its
    middle (second order in the window length instead of first); x (..., n) plant states."""
    return x[..., 0:7] + 0.5 * window_s * x[..., 7:14]


symmetric = symmetric_from_upper  # M^-1 from computeMinverse's upper triangle, (..., 7, 7)


class KernelConstants:
    """One mode's constants of `plant_kernels.discretise` and `tick` for one plant, each with a
    leading lane axis of 1 (the lanes stack them): the `AnalogStack`'s matrices (`MATRICES`, in
    `discretise`'s order), the balancing of its first block (`BalancedExpm`: its scale) and its
    transducer rows [ts_x | ts_u] as (column, value) terms (`ts_cols`, `ts_vals`, (1, 7, K):
    the nonzero terms of each row in column order, padded with (0, 0.0) to the longest row)."""

    MATRICES = ("a_const", "b_const", "link_x", "link_u")

    def __init__(self, stack: AnalogStack, template_top: np.ndarray):
        n, size = template_top.shape
        expm = BalancedExpm(np.vstack([template_top, np.zeros((size - n, size))]))
        one = lambda a: np.ascontiguousarray(a, dtype=float)[None]  # noqa: E731
        self.expm = expm
        self.matrices = tuple(one(getattr(stack, name)) for name in self.MATRICES)
        self.qd_rows = np.ascontiguousarray(stack._qd_rows, dtype=np.int64)
        self.scale = one(expm.scale)
        rows = np.concatenate([stack.ts_x, stack.ts_u], axis=1)
        terms = [np.flatnonzero(row) for row in rows]
        width = max(len(t) for t in terms)
        self.ts_cols = np.zeros((1, len(rows), width), dtype=np.int64)
        self.ts_vals = np.zeros((1, len(rows), width))
        for j, t in enumerate(terms):
            self.ts_cols[0, j, : len(t)], self.ts_vals[0, j, : len(t)] = t, rows[j, t]


@dataclass(frozen=True)
class PlantConfig:
    """How the plant is simulated. Times in s."""

    mode: str = "torque"
    # 1 ms: the 1 kHz tick of the discrete torque loop and of the hardware's analog-to-digital
    # sampling; the linear stack is exact at any step, the tick only sets how long -h and friction
    # are held.
    dt_s: float = 1e-3
    # 20 ms, with M taken at the window's predicted mid-point: against RK4 of the full model a
    # 0.4 s, 0.09 rad transient is off by 3e-6 rad (1e-6 at 10 ms, 2e-5 at 50 ms;
    # tests/test_plant.py),
    # and halving dt and this together changes the run metrics by < 1% (tests/test_control.py,
    # test_step_halving_changes_metrics_by_less_than_one_percent).
    inertia_refresh_s: float = 0.02
    # 0 in the Chapter 4 simulations (the thesis's model has viscous damping only); 1 for the
    # Chapter 5 hardware-like arm, which carries the drive file's Coulomb friction.
    friction_scale: float = 0.0
    # Coulomb friction is smoothed as tanh(gd / w): 0.02 rad/s keeps it resolvable by a 1 ms tick.
    coulomb_smoothing_rad_s: float = 0.02
    resolver_lsb_rad: float = 0.0  # 0: ideal resolver
    dac_lsb: float | tuple[float, ...] = (
        0.0  # 0: ideal DAC; else per-joint (or one) LSB in the command's unit (N m or rad/s)
    )
    cmf_spec: ModelFollowingSpec = CTCMF_BASELINE
    cmf_design_inertia: tuple[float, ...] | None = (
        None  # default: each joint's minimum Jl (SPEC 4)
    )


@dataclass(frozen=True)
class Measurement:
    """What the hardware reads at time t_s: resolver angle (rad), rate (rad/s), transducer torque
    (N m)."""

    t_s: float
    q: np.ndarray
    qd: np.ndarray
    ts: np.ndarray


class FlexibleArmPlant:
    """The arm with its analog loops; see the module docstring for state, inputs and outputs."""

    def __init__(
        self,
        drives: DriveSet,
        config: PlantConfig = PlantConfig(),
        payload: Payload | None = None,
        design_drives: DriveSet | None = None,
    ):
        """drives: the real arm's; design_drives: what the analog model-following loops were
        designed on (the controllers' model of the drives; default `drives`)."""
        self.drives, self.config, self.payload = drives, config, payload
        self.design_drives = design_drives or drives
        self.model = build_model(payload)
        self.data = self.model.createData()
        self._cmf_designs = None
        self._stacks: dict[str, tuple[AnalogStack, KernelConstants | None]] = {}
        self.limits = SafetyLimits(drives)
        self._hold_scale = np.array([disturbance_scale(d) for d in drives.joints])  # S, Eq. 3.55
        self._use_stack(config.mode)
        self._disturbance = np.zeros((1, 7))
        self.x = np.zeros(self.layout.size)
        self._u = np.zeros(N_INPUTS)
        self.t = self._t0 = 0.0
        self._tick = 0
        self._refresh_every = max(1, int(round(config.inertia_refresh_s / config.dt_s)))
        self.fault: Fault | None = None
        self._h_prev = np.zeros(7)
        self._step_matrix = None  # (1, n, n + 21): this window's tick matrix S
        self._ts = np.zeros(7)
        self._dt = config.dt_s
        # the safety screen on [q, q', Ts]: |value - mid| <= half
        self._state_mid = np.concatenate(
            [(self.limits.q_min + self.limits.q_max) / 2, np.zeros(14)]
        )[None]
        self._state_half = np.concatenate(
            [(self.limits.q_max - self.limits.q_min) / 2, self.limits.v_max, self.limits.tau_max]
        )[None]
        self._h = np.zeros((1, 7))
        self._zero_acc = np.zeros(7)
        self._status = np.zeros(1, dtype=np.int8)
        # the kernel's per-lane inputs: DAC steps (0: ideal), [Coulomb (7) N m | smoothing rad/s]
        self._dac_row = np.broadcast_to(np.asarray(config.dac_lsb, dtype=float), (1, 7)).copy()
        coulomb = config.friction_scale * drives.vector("coulomb")
        self._friction_row = np.concatenate([coulomb, [config.coulomb_smoothing_rad_s]])[None]

    # ----------------------------------------------------------------- set-up
    @property
    def cmf_designs(self):
        """The analog model-following designs (one per joint, at each joint's minimum Jl by
        default)."""
        if self._cmf_designs is None:
            jl = self.config.cmf_design_inertia
            if jl is None:
                from rrc_description.inertia_range import inertia_envelope

                jl = tuple(inertia_envelope().minimum)
            self._cmf_designs = [
                continuous_design(d, j, self.config.cmf_spec)
                for d, j in zip(self.design_drives.joints, jl)
            ]
        return self._cmf_designs

    def _use_stack(self, mode: str) -> None:
        if mode not in self._stacks:
            self._stacks[mode] = (
                AnalogStack(self.drives, mode, self.cmf_designs if mode == "cmf" else None),
                None,
            )
        self.mode = mode
        self.stack, self._kernel = self._stacks[mode]
        self.layout = self.stack.layout
        self._kind = PLANT_LOOPS[mode]
        self._cmd_bound = np.ascontiguousarray(self.limits.bound(self._kind), dtype=float)
        n = self.layout.size
        # the kernels' state row [x | u | Ts | h_prev] and their work row [x_{k+1}; Ts_{k+1}]
        self._state = np.zeros((1, n + N_INPUTS + 14))
        self._out = np.zeros((1, n + 7))
        # [q, qd] are out[:14], Ts is out[n:]: one centred comparison checks them all (NaN fails)
        self._check_index = np.concatenate([np.arange(14), n + np.arange(7)])

    @property
    def link_disturbance(self) -> np.ndarray:
        """N m on the links (an input for disturbance tests); writable in place."""
        return self._disturbance[0]

    @link_disturbance.setter
    def link_disturbance(self, value) -> None:
        self._disturbance[0] = value

    @property
    def command_kind(self) -> str:
        """What the plant takes now: torque (Tc), torque_demand (Td) or velocity (w_c)."""
        return self._kind

    def switch_mode(self, mode: str) -> np.ndarray:
        """Hand the drives to another analog loop between two ticks (a runtime controller swap).

        The link, gear and RRC-lead states carry over. The new loop's own states start at rest
        where they hold what is a load, not a command the old law will not continue: the velocity
        loop's integrator at the holding torque, Ki z = S g(q), with w_c = q' held (so Tc = S g);
        model following at the steady state of R Tc = T Td - S Ts for Tc_prev and the present Ts.
        Returns that held command in the new loop's unit (w_c rad/s, Tc or Td N m), which the DAC
        holds until the new controller's first (real time; lockstep takes that first at once).
        """
        if mode == self.mode:
            return (
                self.stack.torque_command(self.x, self._u)
                if self._kind == "torque"
                else self._u[CMD].copy()
            )
        if self.config.mode == "rigid" or mode == "rigid":
            raise ValueError("the rigid plant has no drives to hand over")
        tc_prev = self.stack.torque_command(self.x, self._u)
        ts = self._ts.copy()
        old_x = self.x
        self._expm_store()
        self._use_stack(mode)
        lay = self.layout
        x = np.zeros(lay.size)
        x[: 5 * 7] = old_x[: 5 * 7]
        v = self.drives.vector
        if mode == "torque":
            cmd = tc_prev
        elif mode == "velocity":
            # The integrator takes the static load, the holding torque S g(q), not Tc_prev: a
            # PI velocity loop's integrator carries the slowly varying load (over the ISO run,
            # unswapped PD keeps Ki z within 0.06 tau_max of S g(q), rms 0.02), while Tc_prev of a
            # model-based law also carries its feed-forward of q_d'' (ECT's at 7.025 s, the ISO
            # corner: 0.39 tau_max on joint_3 beyond S g), which PD does not continue and which
            # the integrator would hold as a load (ECT -> PD at 7.050 s then tripped joint_3's
            # rate 84 ms later; tests/test_swap_handover.py).
            ki = v("Ki")
            hold = self._static_load()
            x[lay.extra(0)] = np.divide(hold, ki, out=np.zeros(7), where=ki > 0)
            cmd = x[lay.qd].copy()
        else:
            # cmf: Tc = (T Td - S Ts) / R at steady state, solved for Td; then the filter's
            # rest state
            cmd = np.zeros(7)
            for j, d in enumerate(self.cmf_designs):
                g_t, g_s, g_r = np.polyval(d.T, 0.0), np.polyval(d.S, 0.0), np.polyval(d.R, 0.0)
                cmd[j] = (g_r * tc_prev[j] + g_s * ts[j]) / g_t
            x[lay.extra(0)[0] :] = self._cmf_rest(cmd, ts)
        self.x = x
        self._u[CMD] = cmd
        self._discretise()
        return cmd

    def _static_load(self) -> np.ndarray:
        """Tc (N m) that holds the links where they are against gravity: S g(q) (Eq. 3.55 at
        rest, S = (1 + N Kc) / (N Kc))."""
        gravity = pin.computeGeneralizedGravity(self.model, self.data, self.x[:7])
        return self._hold_scale * gravity

    def holding_command(self) -> np.ndarray:
        """The command, in the present loop's unit, that holds the arm where it is (rad/s or N m):
        w_c = 0 into the velocity loops; Tc = S g(q) into the RRC loops (Eq. 3.55 at rest);
        Td = g(q) into the model-following loops. Used while no controller is active."""
        if self._kind == "velocity":
            return np.zeros(7)
        if self._kind == "torque_demand":
            return pin.computeGeneralizedGravity(self.model, self.data, self.x[:7])
        return self._static_load()

    def _expm_store(self) -> None:
        self._stacks[self.mode] = (self.stack, self._kernel)

    def _cmf_rest(self, td: np.ndarray, ts: np.ndarray) -> np.ndarray:
        """Filter states of the analog model-following loops at rest for constant Td, Ts (N m)."""
        rest = []
        for j, d in enumerate(self.cmf_designs):
            a, b, _, _ = miso_realisation(d.R, d.S, d.T)
            rest.append(-np.linalg.solve(a, b @ np.array([td[j], ts[j]])))
        return np.concatenate(rest)

    def reset(self, q0: np.ndarray, t0: float = 0.0) -> np.ndarray:
        """Put the arm at rest at q0 (rad), holding gravity; return the command that holds it
        there."""
        q0 = np.asarray(q0, dtype=float)
        self.t, self._t0, self._tick, self.fault = t0, t0, 0, None
        gravity = pin.computeGeneralizedGravity(self.model, self.data, q0)
        minv = np.linalg.inv(inertia_matrix(self.model, self.data, q0))
        a_mat, b_mat = self.stack.matrices(minv)
        n = self.layout.size
        u = np.zeros(N_INPUTS)
        u[BIAS_LINK] = -gravity
        x = np.zeros(n)
        x[self.layout.q] = q0
        if self.config.mode == "rigid":
            cmd = gravity + 0.0
        else:
            # Solve A x + B u = 0 for every state but q, and for the command: a square linear
            # system.
            free = np.setdiff1d(np.arange(n), np.arange(7))
            lhs = np.hstack([a_mat[:, free], b_mat[:, CMD]])
            rhs = -(a_mat[:, :7] @ q0 + b_mat[:, BIAS_LINK] @ u[BIAS_LINK])
            sol = np.linalg.solve(lhs, rhs)
            x[free] = sol[: free.size]
            cmd = sol[free.size :]
        self.x = x
        self._u[:] = u
        self._u[CMD] = cmd
        self._ts = self.stack.transducer_torque(x, self._u)
        self._h_prev = gravity.copy()
        self._discretise()
        return cmd

    def _discretise(self) -> None:
        q = refresh_configuration(self.x, self._refresh_every * self.config.dt_s)
        minv = symmetric(pin.computeMinverse(self.model, self.data, q))
        kernel = self.kernel_constants(minv)
        step = np.empty((1, self.layout.size, self.layout.size + N_INPUTS))
        plant_kernels.discretise(
            minv[None],
            *kernel.matrices,
            kernel.qd_rows,
            self.config.dt_s,
            kernel.scale,
            step,
        )
        self._step_matrix = step

    def kernel_constants(self, minv: np.ndarray | None = None) -> KernelConstants:
        """This mode's `KernelConstants`, balanced on its first block (built with `minv`, M^-1
        1/(kg m^2), when not yet built)."""
        if self._kernel is None:
            a_mat, b_mat = self.stack.matrices(minv)
            top = np.concatenate([a_mat, b_mat], axis=1) * self.config.dt_s
            self._kernel = KernelConstants(self.stack, top)
        return self._kernel

    # ----------------------------------------------------------------- stepping
    def step(self, cmd: np.ndarray) -> Fault | None:
        """Advance one tick with `cmd` held (DAC + ZOH). Returns the fault if one latches now."""
        if self.fault is not None:
            self._tick += 1
            self.t = self._t0 + self._tick * self._dt
            return None
        cmd = np.ascontiguousarray(cmd, dtype=float)
        if cmd.shape != (7,):
            return self.trip(self.limits.check_command(self.t, cmd, self._kind))
        if self._tick % self._refresh_every == 0:
            self._discretise()
        x, state = self.x, self._state
        np.concatenate((x, self._u, self._ts, self._h_prev), out=state[0])
        # h(q, q') = RNEA(q, q', 0): the lanes' `rneaInParallel` per lane, bit for bit
        self._h[0] = pin.rnea(self.model, self.data, x[:7], x[7:14], self._zero_acc)
        kernel = self._kernel
        plant_kernels.tick(
            self._step_matrix,
            kernel.ts_cols,
            kernel.ts_vals,
            state,
            self._h,
            cmd[None],
            self._cmd_bound[None],
            self._dac_row,
            self._friction_row,
            self._disturbance,
            self._check_index,
            self._state_mid,
            self._state_half,
            self._out,
            self._status,
        )
        if self._status[0] == plant_kernels.BAD_COMMAND:
            return self.trip(self.limits.check_command(self.t, cmd, self._kind))
        self.unpack(state[0].copy())
        self._tick += 1
        self.t = self._t0 + self._tick * self._dt  # no drift from summing dt
        if self._status[0] == plant_kernels.LEFT_SCREEN:
            return self.trip(self.limits.check_state(self.t, self.x[:7], self.x[7:14], self._ts))
        return None

    def unpack(self, row: np.ndarray) -> None:
        """Take the plant's state from a kernel state row [x | u | Ts | h_prev] (owned by it)."""
        n, size = self.layout.size, self.layout.size + N_INPUTS
        self.x, self._u, self._ts, self._h_prev = (
            row[:n],
            row[n:size],
            row[size : size + 7],
            row[size + 7 :],
        )

    def check_targets(self, q_target: np.ndarray) -> Fault | None:
        """Desired joint angles a controller is about to track (rad), checked before its command
        is used (the safety layer checks commanded values before a command is issued, Ch. 5.1);
        a violation latches like any fault. The headless loop and the graph's plant both call this.
        """
        fault = self.limits.check_position_targets(self.t, np.asarray(q_target, dtype=float))
        return None if fault is None else self.trip(fault)

    def disable(
        self, limit: str, value: float = float("nan"), bound: float = float("nan")
    ) -> Fault:
        """Disable the arm for a reason outside the plant (a watchdog, a lost controller)."""
        return self.trip(Fault(self.t, "all", limit, value, bound))

    def trip(self, fault: Fault) -> Fault:
        """Latch the fault and apply the brakes: link and gear rates to zero, commands ignored."""
        self.fault = fault
        self._ts = np.where(np.isfinite(self._ts), self._ts, 0.0)
        if np.all(np.isfinite(self.x)):
            self.x[self.layout.qd] = 0.0
            self.x[self.layout.gd] = 0.0
        else:
            self.x[~np.isfinite(self.x)] = 0.0
        return fault

    # ----------------------------------------------------------------- outputs
    def transducer_torque(self) -> np.ndarray:
        """Ts (N m) at the current instant."""
        return self._ts.copy()

    def torque_command(self) -> np.ndarray:
        """Tc (N m) entering the RRC loops during the last tick."""
        return self.stack.torque_command(self.x, self._u)

    def torque_command_under(self, cmd: np.ndarray) -> np.ndarray:
        """Tc (N m) the RRC loops would take now with `cmd` (the present loop's unit) held: what
        the next tick starts from (a swap's bump is measured with it)."""
        u = self._u.copy()
        u[CMD] = cmd
        return self.stack.torque_command(self.x, u)

    def measurement(self) -> Measurement:
        return Measurement(
            self.t, self.resolver_angles().copy(), self.x[7:14].copy(), self.transducer_torque()
        )

    def measured_views(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What measurement() holds, as views into the plant's state where it can (q rad, q'
        rad/s, Ts N m): for a caller that copies them at once (the node's 1 kHz publish)."""
        return self.resolver_angles(), self.x[7:14], self._ts

    def resolver_angles(self) -> np.ndarray:
        """q (rad) as the resolvers give it: quantised when they are (a view otherwise)."""
        lsb = self.config.resolver_lsb_rad
        return quantise(self.x[:7], lsb) if lsb > 0.0 else self.x[:7]

    def tool_pose(self) -> pin.SE3:
        """Tool pose from forward kinematics of the resolver angles (m, rotation matrix), as
        CONVENTIONS.md defines /tool_pose (quantised like the resolvers when they are)."""
        return tool_pose(self.model, self.data, self.measurement().q)

    @property
    def enabled(self) -> bool:
        return self.fault is None


def dac_lsb(drives: DriveSet, plant_loop: str, bits: int) -> tuple[float, ...]:
    """Per-joint DAC quantum (N m or rad/s) of a `bits`-bit DAC spanning +/- the command limit of
    the drive file's `drives` for what `plant_loop` takes (0.0 each for bits = 0: ideal)."""
    if bits == 0:
        return (0.0,) * 7
    return tuple(
        float(v) for v in 2 * SafetyLimits(drives).bound(PLANT_LOOPS[plant_loop]) / 2**bits
    )


def arm_of_case(values, drives: DriveSet, plant_loop: str, dt_s: float = PlantConfig.dt_s) -> dict:
    """FlexibleArmPlant's arguments (drives, config, payload, design_drives) for the simulated arm
    of a case's plant part (keys of rrc_control.case.NODE_FIELDS["arm_sim_node"]: kc_scale,
    friction_scale, resolver_lsb_rad, dac_bits, payload_scale, model_kc_scale, jm_scale, kf_scale,
    model_jm_scale) and the drive
    file's `drives`: what the headless runner and the plant node both build. The analog
    model-following loop (CTCMF) is designed on the controllers' model of the drives, as the
    real circuit was designed on the data its designers had, never on the arm's hidden Kc."""
    config = PlantConfig(
        mode=plant_loop,
        dt_s=dt_s,
        friction_scale=float(values["friction_scale"]),
        resolver_lsb_rad=float(values["resolver_lsb_rad"]),
        dac_lsb=dac_lsb(drives, plant_loop, int(values["dac_bits"])),
    )
    return {
        "drives": real_drives(drives, values["kc_scale"], values["jm_scale"], values["kf_scale"]),
        "config": config,
        "payload": payload_of(float(values["payload_scale"])),
        "design_drives": model_drives(
            drives,
            values["model_kc_scale"],
            values["jm_scale"],
            values["kf_scale"],
            values["model_jm_scale"],
        ),
    }
