"""K simulated arms stepped together in one process: the lane-vectorised `FlexibleArmPlant.step`.

What it is (issue 12): lanes, each a `FlexibleArmPlant` built and reset exactly as a single run
builds it, sharing the plant mode (so the state layout), the tick dt_s, the inertia refresh and
the start time (so the refresh instants). Per tick, once for all active lanes:
- the compiled tick (command screen, DAC, friction, bias, [x; Ts] = S z, state screen) and,
  every inertia_refresh_s, the compiled exact discretisation (`plant_kernels.tick`,
  `plant_kernels.discretise`): the single plant is their one-lane case;
- h(q, q') by one `rneaInParallel` call per distinct arm model (the single plant's `pin.rnea`);
- the resolver formula (plant.py's `quantise`) and the target screen as whole-array operations.
Each lane equals its single run bit for bit (tests/test_lanes.py), so a sweep's numbers do not
depend on how its runs were batched.
What it is not: a second model. Each lane's matrices, balancing, reset, limits and fault texts
are its plant's. A lane whose command or state leaves the screen is written back into its
plant and handed to it (`step`, `limits.check_state`), so it latches the fault the single run
latches, at the same time; it then leaves the batch and the others go on. Rows of every array
are the active lanes, in `lanes` order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from . import plant_kernels
from .analog_model import N_INPUTS
from .plant import FlexibleArmPlant, KernelConstants, quantise, refresh_configuration, symmetric
from .safety import Fault

__all__ = ["PlantLanes"]


class PlantLanes:
    """Active lanes of `plants` (all reset, same mode, tick, refresh and time), stepped together.

    State: one row per active lane of x, the last input u, Ts and h (the plants' own state while
    in the batch; `plant(lane)` writes a lane's row back). Input per tick: the command rows
    (active lanes x 7, each in its plant's unit). Outputs: `measure()` (resolver angles, rates,
    transducer torques of the active lanes) and the faults `step` returns."""

    def __init__(self, plants: Sequence[FlexibleArmPlant]):
        if not plants:
            raise ValueError("a batch needs at least one lane")
        p0 = plants[0]
        for p in plants:
            same = (p.mode, p.config.dt_s, p._refresh_every, p._tick, p.t) == (
                p0.mode,
                p0.config.dt_s,
                p0._refresh_every,
                p0._tick,
                p0.t,
            )
            if not same:
                raise ValueError(
                    "lanes must share plant mode, tick, inertia refresh and start time; group them"
                )
            if p.fault is not None:
                raise ValueError("a faulted plant cannot join a batch")
        self.plants = list(plants)
        self.lanes = np.arange(len(plants))
        self._n = p0.layout.size
        self._dt, self._t0, self._tick, self.t = p0._dt, p0._t0, p0._tick, p0.t
        self._refresh_every = p0._refresh_every
        self._check_index = p0._check_index
        self._size = self._n + N_INPUTS
        kernels = [p.kernel_constants() for p in plants]
        self._qd_rows = kernels[0].qd_rows
        self._rows: dict[str, np.ndarray] = {
            "state": np.array([np.concatenate((p.x, p._u, p._ts, p._h_prev)) for p in plants]),
            "disturbance": np.array([p.link_disturbance for p in plants]),
            "friction": np.concatenate([p._friction_row for p in plants]),
            "dac_lsb": np.concatenate([p._dac_row for p in plants]),
            "resolver_lsb": np.array([[p.config.resolver_lsb_rad] for p in plants]),
            "bound": np.array([p._cmd_bound for p in plants]),
            "q_min": np.array([p.limits.q_min for p in plants]),
            "q_max": np.array([p.limits.q_max for p in plants]),
            "mid": np.concatenate([p._state_mid for p in plants]),
            "half": np.concatenate([p._state_half for p in plants]),
            "step": np.concatenate([p._step_matrix for p in plants]),
            "scale": np.concatenate([k.scale for k in kernels]),
            "ts_cols": _padded([k.ts_cols for k in kernels]),
            "ts_vals": _padded([k.ts_vals for k in kernels]),
        }
        for i, name in enumerate(KernelConstants.MATRICES):
            self._rows[name] = np.concatenate([k.matrices[i] for k in kernels])
        self._active_plants = list(self.plants)
        self._maybe_latched = False
        # one Pinocchio pool per distinct arm model (plants with equal payloads build equal ones)
        self._pools: dict = {}
        for p in plants:
            self._pools.setdefault(p.payload, pin.ModelPool(p.model, 1))
        self._resized()

    # ----------------------------------------------------------------- lanes
    def __len__(self) -> int:
        return len(self.lanes)

    def plant(self, lane: int) -> FlexibleArmPlant:
        """Lane `lane`'s plant with its state up to date (written back from the batch if
        active)."""
        rows = np.flatnonzero(self.lanes == lane)
        if rows.size:
            self._write_back(int(rows[0]))
            self._maybe_latched = True  # the caller may disable it
        return self.plants[lane]

    def retire(self, lanes: Sequence[int]) -> None:
        """Take lanes out of the batch (a finished run): their plants keep their last state."""
        rows = [int(r) for r in np.flatnonzero(np.isin(self.lanes, lanes))]
        for r in rows:
            self._write_back(r)
        self._drop(rows)

    def measure(self) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """t (s) and, per active lane, what `FlexibleArmPlant.measurement` reads: resolver
        angles (rad, quantised where the lane's resolvers are), rates (rad/s), Ts (N m)."""
        rows = self._rows
        state = rows["state"]
        q = state[:, :7].copy()
        lsb = rows["resolver_lsb"]
        quantised = lsb[:, 0] > 0.0
        if quantised.any():
            q[quantised] = quantise(q[quantised], lsb[quantised])
        return self.t, q, state[:, 7:14].copy(), self.transducer_torque()

    def transducer_torque(self) -> np.ndarray:
        """Ts (N m) of the active lanes at the current instant."""
        return self._rows["state"][:, self._size : self._size + 7].copy()

    def check_targets(self, q_target: np.ndarray) -> list[tuple[int, Fault]]:
        """`FlexibleArmPlant.check_targets` for every active lane (rows of q_target, rad): a lane
        whose target leaves its joint range latches its plant's fault; like a single plant it
        then only counts ticks, and leaves the batch at the next `step`."""
        q_target = np.asarray(q_target, dtype=float)
        rows = self._rows
        ok = ((q_target >= rows["q_min"]) & (q_target <= rows["q_max"])).all(axis=1)  # NaN fails
        out = []
        for r in np.flatnonzero(~ok):
            lane = int(self.lanes[r])
            self._write_back(int(r))
            fault = self.plants[lane].check_targets(q_target[r])
            if fault is not None:
                self._maybe_latched = True
                out.append((lane, fault))
        return out

    # ----------------------------------------------------------------- stepping
    def step(self, cmd: np.ndarray) -> list[tuple[int, Fault]]:
        """Advance every active lane one tick with its row of `cmd` held (DAC + ZOH). Returns
        (lane, fault) for the lanes that stopped at this tick (they have left the batch)."""
        rows = self._rows
        cmd = np.ascontiguousarray(cmd, dtype=float)
        if cmd.shape != (len(self.lanes), 7):
            raise ValueError(f"commands must be {len(self.lanes)} x 7, got {cmd.shape}")
        stopped = []
        if self._maybe_latched:
            # check_targets tripped or a caller held a plant (plant(lane)): a lane that latched
            # a fault between ticks is handed to its plant, which only advances its clock
            self._maybe_latched = False
            latched = [r for r, p in enumerate(self._active_plants) if p.fault is not None]
            stopped += [self._step_alone(r, cmd[r]) for r in latched]
            if latched:
                cmd = np.delete(cmd, latched, axis=0)
                self._drop(latched)
                rows = self._rows
        if not len(self.lanes):
            self._advance()
            return stopped
        if self._tick % self._refresh_every == 0:
            self._refresh()
        state, status = rows["state"], self._status
        stopped_now = plant_kernels.tick(
            rows["step"],
            rows["ts_cols"],
            rows["ts_vals"],
            state,
            self._bias(state),
            cmd,
            rows["bound"],
            rows["dac_lsb"],
            rows["friction"],
            rows["disturbance"],
            self._check_index,
            rows["mid"],
            rows["half"],
            self._out,
            status,
        )
        left = []
        if stopped_now:
            # a bad command: handed to the plant, which trips on it (the single run's fault and
            # time); a lane that left the screen: tripped on its new state after the tick
            left = [int(r) for r in np.flatnonzero(status == plant_kernels.BAD_COMMAND)]
            stopped += [self._step_alone(r, cmd[r]) for r in left]
        self._advance()
        if stopped_now:
            for r in np.flatnonzero(status == plant_kernels.LEFT_SCREEN):
                lane = int(self.lanes[r])
                self._write_back(int(r))
                p = self.plants[lane]
                stopped.append(
                    (lane, p.trip(p.limits.check_state(p.t, p.x[:7], p.x[7:14], p._ts)))
                )
                left.append(int(r))
            self._drop(sorted(left))
        return stopped

    # ----------------------------------------------------------------- internals
    def _advance(self) -> None:
        self._tick += 1
        self.t = self._t0 + self._tick * self._dt  # the single plant's clock, same expression

    def _refresh(self) -> None:
        """Every lane's exact discretisation at its present state: the single plant's
        `_discretise` (`plant_kernels.discretise`) over the stacked lanes."""
        rows = self._rows
        q = refresh_configuration(rows["state"][:, : self._n], self._refresh_every * self._dt)
        minv = symmetric(
            np.array(
                [
                    pin.computeMinverse(p.model, p.data, q[r])
                    for r, p in enumerate(self._active_plants)
                ]
            )
        )
        plant_kernels.discretise(
            minv,
            *(rows[name] for name in KernelConstants.MATRICES),
            self._qd_rows,
            self._dt,
            rows["scale"],
            rows["step"],
        )

    def _resized(self) -> None:
        """The work arrays of the active lanes (at the start and when lanes leave): the tick's
        output and status, and per distinct arm model its pool, rows and RNEA arrays."""
        count = len(self.lanes)
        self._out = np.empty((count, self._n + 7))
        self._status = np.empty(count, dtype=np.int8)
        rows: dict = {}
        for r, p in enumerate(self._active_plants):
            rows.setdefault(p.payload, []).append(r)
        # (pool, rows or None for all, zero acceleration, h): (lanes, 7) C order is (7, lanes) F
        self._groups = [
            (
                self._pools[key],
                None if len(r) == count else np.array(r),
                np.zeros((7, len(r)), order="F"),
                np.empty((len(r), 7)),
            )
            for key, r in rows.items()
        ]

    def _bias(self, state: np.ndarray) -> np.ndarray:
        """h(q, q') (N m) of every active lane: RNEA(q, q', 0), one `rneaInParallel` call per
        distinct model (each lane's result is `pin.rnea`'s, the single plant's, bit for bit:
        tests/test_lanes.py; 0.9 us a lane against 1.9 us for a call per lane)."""
        if len(self._groups) == 1 and self._groups[0][1] is None:  # one model: no gather
            pool, _, zero, h = self._groups[0]
            q, v = state[:, :7].copy(), state[:, 7:14].copy()
            pin.rneaInParallel(1, pool, q.T, v.T, zero, h.T)
            return h
        h = np.empty((len(state), 7))
        for pool, rows, zero, tau in self._groups:
            q, v = state[rows, :7], state[rows, 7:14]
            pin.rneaInParallel(1, pool, q.T, v.T, zero, tau.T)
            h[rows] = tau
        return h

    def _step_alone(self, r: int, cmd: np.ndarray) -> tuple[int, Fault | None]:
        """Row r's tick by its own plant (a latched fault or a bad command: the single run's
        outcome and time); (lane, its fault)."""
        lane = int(self.lanes[r])
        self._write_back(r)
        self.plants[lane].step(cmd)
        return lane, self.plants[lane].fault

    def _write_back(self, r: int) -> None:
        p = self.plants[int(self.lanes[r])]
        p.unpack(self._rows["state"][r].copy())
        p._tick, p.t = self._tick, self.t

    def _drop(self, rows: Sequence[int]) -> None:
        if not len(rows):
            return
        keep = np.ones(len(self.lanes), dtype=bool)
        keep[list(rows)] = False
        self.lanes = self.lanes[keep]
        self._rows = {k: v[keep] for k, v in self._rows.items()}
        self._active_plants = [self.plants[lane] for lane in self.lanes]
        self._resized()


def _padded(parts: list[np.ndarray]) -> np.ndarray:
    """(1, 7, K_i) transducer terms stacked into (lanes, 7, max K), padded with (0, 0.0) terms
    (which add exactly zero, so a lane's Ts is its plant's)."""
    width = max(p.shape[2] for p in parts)
    return np.concatenate([np.pad(p, ((0, 0), (0, 0), (0, width - p.shape[2]))) for p in parts])
