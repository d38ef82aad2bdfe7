"""Runtime swaps surveyed headless: for one ordered pair of schemes, a swap tried at each of many
control instants of the ISO path, each a fork of one unswapped run of the first scheme
(closed_loop.ClosedLoop, copied at the instant), run for a window after the swap.

Per instant: the fault (if one latched), the peak joint rate over the window as a fraction of
v_max and the peak transducer torque as a fraction of tau_max (the plant's state screen,
arm_sim_node.safety), and the hand-over's torque bump: Tc into the RRC loops in the first tick
after the swap minus Tc in the last tick before, per joint as a fraction of tau_max (and that
first Tc against the one the first scheme would have applied in that tick, unswapped).
`python -m rrc_studies.swap_survey` prints the table of every pair (`main`).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from rrc_description.k1607_reference import JOINT_NAMES
from rrc_sim.closed_loop import ArmSetup, ClosedLoop, DesiredSource, swap_tick

__all__ = ["SwapOutcome", "survey"]


@dataclass(frozen=True)
class SwapOutcome:
    """One swap tried at at_s (s): fault message or None; peaks over the window (fractions of
    the limits, max over joints, and the joint of the rate's); bump |dTc| / tau_max (max over
    joints) and its joint; off_own: |Tc - Tc_own| / tau_max in the first tick, Tc_own the first
    scheme's own Tc there had it not been swapped (what the hand-over keeps or adds that the old
    law itself would have dropped), and its joint."""

    at_s: float
    fault: str | None
    rate: float
    rate_joint: int
    torque: float
    bump: float
    bump_joint: int
    off_own: float
    off_own_joint: int


def survey(
    first: str,
    target: str,
    instants_s,
    window_s: float,
    setup: ArmSetup,
    desired: DesiredSource,
    duration_s: float,
) -> list[SwapOutcome]:
    """Swap `first` -> `target` at each of instants_s (control instants, s), each run for
    window_s (s) after it (cut at duration_s), on one unswapped run of `first` forked at each."""
    base = ClosedLoop(first, setup, desired, duration_s)
    dt, hc = base.plant.config.dt_s, base.controller.period_s
    v_max, tau_max = base.plant.limits.v_max, base.plant.limits.tau_max
    window = int(round(window_s / dt))
    out = []
    for at in sorted(instants_s):
        k = swap_tick(at, hc, dt)
        if base.run(k) is not None:
            break  # the unswapped run itself faulted: no later instant to fork
        own = copy.deepcopy(base)  # the first scheme's own next tick, unswapped
        tc_own = []
        own.run(
            k + 1, on_tick=lambda meas, cmd: tc_own.append(own.plant.torque_command_under(cmd))
        )
        fork = copy.deepcopy(base)
        tc_before = fork.plant.torque_command()
        fork.swap(target)
        peak = {"rate": np.zeros(7), "torque": np.zeros(7), "tc": None}

        def watch(meas, cmd, plant=fork.plant, peak=peak):
            if peak["tc"] is None:
                peak["tc"] = plant.torque_command_under(cmd)
            np.maximum(peak["rate"], np.abs(meas.qd) / v_max, out=peak["rate"])
            np.maximum(peak["torque"], np.abs(meas.ts) / tau_max, out=peak["torque"])

        fault = fork.run(min(k + window, fork.n_ticks), on_tick=watch)
        if fault is not None and fault.limit == "joint rate":  # the state the screen refused
            j = JOINT_NAMES.index(fault.joint)
            peak["rate"][j] = max(peak["rate"][j], abs(fault.value / fault.bound))
        bump = np.abs(peak["tc"] - tc_before) / tau_max
        left = np.abs(peak["tc"] - tc_own[0]) / tau_max
        out.append(
            SwapOutcome(
                float(at),
                None if fault is None else fault.message,
                float(peak["rate"].max()),
                int(peak["rate"].argmax()),
                float(peak["torque"].max()),
                float(bump.max()),
                int(bump.argmax()),
                float(left.max()),
                int(left.argmax()),
            )
        )
    return out


def table_rows(results: dict[str, list[SwapOutcome]]) -> list[str]:
    """One markdown row per pair ("first:target" -> outcomes): trips (instants), the largest peak
    rate (instant, joint), how many instants reach 0.9 v_max, the largest peak Ts, the largest
    bump (instant, joint) and the median bump; fractions of the limits."""
    rows = [
        "| pair | trips (instants) | peak rate / v_max (at s, joint) | instants >= 0.9 v_max "
        "| peak Ts / tau_max | bump dTc / tau_max (at s, joint) | median bump |",
        "|---|---|---|---|---|---|---|",
    ]
    for pair, got in results.items():
        trips = [o for o in got if o.fault]
        at = ", ".join(f"{o.at_s:.3f}" for o in trips)
        if len(trips) > 4:
            at = f"{trips[0].at_s:.3f} .. {trips[-1].at_s:.3f}"
        rate, bump = max(got, key=lambda o: o.rate), max(got, key=lambda o: o.bump)
        rows.append(
            f"| {pair.replace(':', ' -> ')} | {len(trips)} ({at}) | {rate.rate:.3f} "
            f"({rate.at_s:.3f}, {JOINT_NAMES[rate.rate_joint]}) | "
            f"{sum(o.rate >= 0.9 for o in got)} | {max(o.torque for o in got):.3f} | "
            f"{bump.bump:.3f} ({bump.at_s:.3f}, {JOINT_NAMES[bump.bump_joint]}) | "
            f"{float(np.median([o.bump for o in got])):.3f} |"
        )
    return rows


def main(argv=None) -> int:
    """python -m rrc_studies.swap_survey: the table for the baseline arm on one repetition of the
    ISO path (every pair of schemes by default; ~1 min a pair on one core at the defaults)."""
    import argparse

    from rrc_description.drive_params import load_drives
    from rrc_sim.cases import arm_setup, case
    from trajectory_node.iso_path import PathSpec
    from trajectory_node.joint_path import plan

    parser = argparse.ArgumentParser(prog="python -m rrc_studies.swap_survey")
    names = ("pd", "ect", "ctcmf", "ctdmf")
    every = ",".join(f"{a}:{b}" for a in names for b in names if a != b)
    parser.add_argument("--pairs", default=every, help="FIRST:TARGET,... (default: all 12)")
    parser.add_argument("--step", type=float, default=0.025, help="s between swap instants")
    parser.add_argument("--from", dest="t0", type=float, default=0.025, help="first instant, s")
    parser.add_argument("--to", dest="t1", type=float, default=None, help="last instant, s")
    # 0.6 s: every trip the survey found came within 0.35 s of its swap
    parser.add_argument("--window", type=float, default=0.6, help="s run after each swap")
    args = parser.parse_args(argv)
    drives = load_drives()
    c = case("baseline", "ect")
    path = plan(PathSpec(hc_s=c.hc_s, repetitions=1, speed_m_s=c.speed_m_s), drives)
    t1 = path.duration_s - c.hc_s if args.t1 is None else args.t1
    instants = np.round(np.arange(args.t0, t1 + 1e-9, args.step), 6)
    results = {}
    for pair in args.pairs.split(","):
        first, target = pair.split(":")
        results[pair] = survey(
            first,
            target,
            instants,
            args.window,
            arm_setup(c, drives),
            path.desired,
            path.duration_s,
        )
    print("\n".join(table_rows(results)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
