"""K simulated arms stepped together in one process: the lane-vectorised `FlexibleArmPlant.step`.

What it is (issue 12): lanes, each a `FlexibleArmPlant` built and reset exactly as a single run
builds it, sharing the plant mode (so the state layout), the tick dt_s, the inertia refresh and
the start time (so the refresh instants). Per tick, the work whose Python overhead sets a single
run's pace runs once for all active lanes:
- the linear step [x; Ts] = Phi_Gamma z as one stacked matrix-vector product (numpy's matmul
  calls one BLAS gemv per lane: the single plant's numbers, bit for bit);
- the DAC, friction, bias formulas (plant.py's `quantise`, `coulomb_input`, `bias_input`) and the
  safety screen as whole-array operations.
Each lane equals its single run bit for bit (tests/test_lanes.py), so a sweep's numbers do not
depend on how its runs were batched. The bias h(q, q') stays one Pinocchio call per lane (see
`_bias`).
What it is not: a second model. Each lane's matrices and exact discretisation (plant.py's and
analog_model.py's functions on stacked arrays, each lane's own matrix exponential every
inertia_refresh_s: it does not batch below BLAS's per-lane cost), reset, limits and fault texts
are its plant's. A lane whose command or
state leaves the screen is written back into its plant and handed to it (`step`,
`limits.check_state`), so it latches the fault the single run latches, at the same time; it
then leaves the batch and the others go on. Rows of every array are the active lanes, in
`lanes` order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .analog_model import N_INPUTS, frozen_matrices
from .balanced_expm import expm_top_rows
from .plant import (
    FlexibleArmPlant,
    bias_input,
    coulomb_input,
    quantise,
    refresh_configuration,
    step_matrix,
    symmetric,
)
from .safety import Fault

__all__ = ["PlantLanes"]

# Lanes per stacked matrix exponential: 8 lanes of 56 x 56 blocks stay in this host's L2 cache;
# against one lane at a time 8 took 0.70x the CPU time, 4 and 16 0.71-0.73x, 64 1.05x (torque
# mode).
EXPM_CHUNK = 8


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
        self._friction = any(p._friction_on for p in plants)
        no_dac = np.ones(7)
        self._rows: dict[str, np.ndarray] = {
            "x": np.array([p.x for p in plants]),
            "u": np.array([p._u for p in plants]),
            "ts": np.array([p._ts for p in plants]),
            "h_prev": np.array([p._h_prev for p in plants]),
            "disturbance": np.array([p.link_disturbance for p in plants]),
            "coulomb": np.array([p._coulomb * np.ones(7) for p in plants]),
            "smoothing": np.array([[p.config.coulomb_smoothing_rad_s] for p in plants]),
            "has_dac": np.array([p._dac_lsb is not None for p in plants]),
            "dac_lsb": np.array([no_dac if p._dac_lsb is None else p._dac_lsb for p in plants]),
            "resolver_lsb": np.array([[p.config.resolver_lsb_rad] for p in plants]),
            "bound": np.array([p._cmd_bound for p in plants]),
            "q_min": np.array([p.limits.q_min for p in plants]),
            "q_max": np.array([p.limits.q_max for p in plants]),
            "mid": np.array([p._state_mid for p in plants]),
            "half": np.array([p._state_half for p in plants]),
            "step": np.array([p._step_matrix for p in plants]),
            "a_const": np.array([p.stack.a_const for p in plants]),
            "b_const": np.array([p.stack.b_const for p in plants]),
            "link_x": np.array([p.stack.link_x for p in plants]),
            "link_u": np.array([p.stack.link_u for p in plants]),
            "ts_x": np.array([p.stack.ts_x for p in plants]),
            "ts_u": np.array([p.stack.ts_u for p in plants]),
            "expm_outer": np.array([p._expm._outer for p in plants]),
            "expm_unscale": np.array([p._expm._unscale for p in plants]),
        }
        self._expm_work: dict = {}
        self._qd_rows = p0.stack._qd_rows
        self._active_plants = list(self.plants)
        self._any_dac = bool(self._rows["has_dac"].any())
        self._maybe_latched = False
        self._z = np.zeros((0, self._n + N_INPUTS))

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
        q = rows["x"][:, :7].copy()
        lsb = rows["resolver_lsb"]
        quantised = lsb[:, 0] > 0.0
        if quantised.any():
            q[quantised] = quantise(q[quantised], lsb[quantised])
        return self.t, q, rows["x"][:, 7:14].copy(), rows["ts"].copy()

    def transducer_torque(self) -> np.ndarray:
        """Ts (N m) of the active lanes at the current instant."""
        return self._rows["ts"].copy()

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
        cmd = np.asarray(cmd, dtype=float)
        if cmd.shape != (len(self.lanes), 7):
            raise ValueError(f"commands must be {len(self.lanes)} x 7, got {cmd.shape}")
        ok = (np.abs(cmd) <= rows["bound"]).all(axis=1)  # NaN fails
        stopped = []
        if self._maybe_latched or not ok.all():
            # check_targets tripped, a caller held a plant (plant(lane)), or a command is bad
            latched = np.array([p.fault is not None for p in self._active_plants])
            self._maybe_latched = False
            # handed to the plant itself: a bad command trips it (the single run's fault and
            # time), a lane that latched a fault between ticks only advances its clock
            handed = [int(r) for r in np.flatnonzero(~ok | latched)]
            for r in handed:
                lane = int(self.lanes[r])
                self._write_back(r)
                self.plants[lane].step(cmd[r])
                stopped.append((lane, self.plants[lane].fault))
            keep = np.ones(len(self.lanes), dtype=bool)
            keep[handed] = False
            cmd = cmd[keep]
            self._drop(handed)
            rows = self._rows
        if not len(self.lanes):
            self._advance()
            return stopped
        if self._any_dac:
            cmd = np.where(rows["has_dac"][:, None], quantise(cmd, rows["dac_lsb"]), cmd)
        if self._tick % self._refresh_every == 0:
            self._refresh()
        n = self._n
        x = rows["x"]
        if self._z.shape[0] != len(self.lanes):
            self._z = np.zeros(
                (len(self.lanes), n + N_INPUTS)
            )  # friction inputs stay 0 without friction
        z = self._z
        z[:, :n] = x
        z[:, n : n + 7] = cmd
        h = self._bias(x)
        z[:, n + 7 : n + 14] = bias_input(h, rows["h_prev"], rows["disturbance"])
        rows["h_prev"] = h
        if self._friction:
            z[:, n + 14 :] = coulomb_input(rows["coulomb"], x[:, 21:28], rows["smoothing"])
        out = np.matmul(rows["step"], z[:, :, None])[:, :, 0]  # [x_{k+1}; Ts_{k+1}] per lane
        rows["x"] = out[:, :n]
        rows["ts"] = out[:, n:]
        rows["u"] = z[:, n:].copy()
        self._advance()
        good = (np.abs(out[:, self._check_index] - rows["mid"]) <= rows["half"]).all(axis=1)
        if not good.all():
            bad = [int(r) for r in np.flatnonzero(~good)]
            for r in bad:
                lane = int(self.lanes[r])
                self._write_back(r)
                p = self.plants[lane]
                stopped.append(
                    (lane, p.trip(p.limits.check_state(p.t, p.x[:7], p.x[7:14], p._ts)))
                )
            self._drop(bad)
        return stopped

    # ----------------------------------------------------------------- internals
    def _advance(self) -> None:
        self._tick += 1
        self.t = self._t0 + self._tick * self._dt  # the single plant's clock, same expression

    def _refresh(self) -> None:
        """Every lane's exact discretisation at its present state, the single plant's
        `_discretise` on stacked arrays (plant.py's functions; each lane's own BalancedExpm)."""
        rows = self._rows
        q = refresh_configuration(rows["x"], self._refresh_every * self._dt)
        minv = symmetric(
            np.array(
                [
                    pin.computeMinverse(p.model, p.data, q[r])
                    for r, p in enumerate(self._active_plants)
                ]
            )
        )
        a_mat, b_mat = frozen_matrices(
            rows["a_const"], rows["b_const"], rows["link_x"], rows["link_u"], self._qd_rows, minv
        )
        rows["step"] = step_matrix(a_mat, b_mat, rows["ts_x"], rows["ts_u"], self._dt, self._exp)

    def _exp(self, tops: np.ndarray) -> np.ndarray:
        """[Phi Gamma] of every lane: `expm_top_rows` (each lane's own balancing and squarings,
        bit for bit its plant's) over chunks of EXPM_CHUNK lanes."""
        rows, out = self._rows, np.empty_like(tops)
        for lo in range(0, tops.shape[0], EXPM_CHUNK):
            hi = lo + EXPM_CHUNK
            out[lo:hi] = expm_top_rows(
                tops[lo:hi],
                rows["expm_outer"][lo:hi],
                rows["expm_unscale"][lo:hi],
                self._expm_work,
            )
        return out

    def _bias(self, x: np.ndarray) -> np.ndarray:
        """h(q, q') (N m) of every active lane, by its own plant's model and call.

        Per lane, not `pin.rneaInParallel` (0.9 us a lane against 1.5 us here): that RNEA sums in
        another order (~1e-13 N m apart), and a quantised lane (DAC, resolvers) turns such a
        difference into a different rounding step (tried: commands 3.9 N m apart, L2(T) 0.1%); per
        lane, every lane equals its single run bit for bit, whatever the batch it runs in."""
        return np.array(
            [
                pin.nonLinearEffects(p.model, p.data, q, v)
                for p, q, v in zip(self._active_plants, x[:, :7], x[:, 7:14])
            ]
        )

    def _write_back(self, r: int) -> None:
        rows, p = self._rows, self.plants[int(self.lanes[r])]
        p.x = rows["x"][r].copy()
        p._u[:] = rows["u"][r]
        p._ts = rows["ts"][r].copy()
        p._h_prev = rows["h_prev"][r].copy()
        p._tick, p.t = self._tick, self.t

    def _drop(self, rows: Sequence[int]) -> None:
        if not len(rows):
            return
        keep = np.ones(len(self.lanes), dtype=bool)
        keep[list(rows)] = False
        self.lanes = self.lanes[keep]
        self._rows = {k: v[keep] for k, v in self._rows.items()}
        self._active_plants = [self.plants[lane] for lane in self.lanes]
        self._any_dac = bool(self._rows["has_dac"].any())
