"""`rrcsim soak`: one long graph run, and what must not drift over it.

The ISO path repeated until the run lasts `minutes` of sim time (`rrcsim bringup`, one process
per node), then:
- every node's resident memory a minute after t = 0 and at the end (node_cpu): flat within
  RSS_FLAT_PCT, or a leak;
- real time: deadline misses under MISSES_PCT of the ticks, the held commands and the jitter;
- recorded (lockstep): every message the plant sent is in the bag, and the bag scores as the
  headless run of the same case and repetitions (to 1e-9).
Each check is a line with its figures and PASS or FAIL; the exit code is 0 only if all pass.
"""

from __future__ import annotations

import math

from rrc_control.case import case as named_case
from trajectory_node.iso_path import PathSpec, segments

from .bringup import run_graph

__all__ = ["RSS_FLAT_PCT", "MISSES_PCT", "repetitions_for", "soak", "checks"]

RSS_FLAT_PCT = 5.0  # the bound on each node's memory growth after the first minute
MISSES_PCT = 0.5  # real time: deadline misses, % of the ticks
PLANT_ONLY_TOPICS = ("/clock", "/joint_states", "/tool_pose")  # recorded, the plant's alone


def repetitions_for(minutes: float, hc_s: float) -> int:
    """The fewest circle repetitions whose ISO path lasts at least `minutes` of sim time (its
    points counted from the path's layout, one command period each: no IK needed)."""

    def points(reps: int) -> int:
        return segments(PathSpec(hc_s=hc_s, repetitions=reps))["circle"][1]

    per_rep = points(2) - points(1)
    wanted = math.ceil(minutes * 60.0 / hc_s - 1e-9)
    return max(1, 1 + math.ceil((wanted - points(1)) / per_rep))


def soak(
    minutes: float,
    controller: str = "ect",
    case: str = "baseline",
    mode: str = "realtime",
    record_dir: str | None = None,
    say=lambda s: None,
    **graph_options,
) -> dict:
    """The run's record (run_graph's) with `repetitions` and `checks` added."""
    reps = repetitions_for(minutes, named_case(case, controller).hc_s)
    say(f"soak: {controller} on {case}, {mode}, {reps} repetitions")
    record = run_graph(
        controller, case, reps, mode, say=say, record_dir=record_dir, **graph_options
    )
    record["repetitions"] = reps
    record["checks"] = checks(record, controller, case, reps)
    return record


def checks(record: dict, controller: str, case: str, reps: int) -> list[dict]:
    """[{check, passed, figures}] of a soak's record."""
    out = [
        {
            "check": "the run completed",
            "passed": not record["faults"],
            "figures": record["faults"][0]["message"] if record["faults"] else "no fault",
        }
    ]
    memory = record.get("memory") or {}
    grown = {n: m["growth_pct"] for n, m in memory.items() if m["growth_pct"] is not None}
    out.append(
        {
            "check": f"every node's RSS flat within {RSS_FLAT_PCT:g}% after the first minute",
            "passed": bool(grown) and all(abs(g) <= RSS_FLAT_PCT for g in grown.values()),
            "figures": {
                n: f"{m['rss_settled_mb']} -> {m['rss_end_mb']} MB ({m['growth_pct']:+.2f}%)"
                for n, m in memory.items()
                if m["growth_pct"] is not None
            },
        }
    )
    rt = record.get("realtime")
    if rt:
        pct = 100.0 * rt["deadline_misses"] / max(rt["ticks"], 1)
        out.append(
            {
                "check": f"deadline misses under {MISSES_PCT:g}% of the ticks",
                "passed": pct < MISSES_PCT,
                "figures": f"{rt['deadline_misses']} of {rt['ticks']} ({pct:.3f}%), held "
                f"{rt['held_commands']}, jitter p99 {rt['jitter_p99_us']} us, max "
                f"{rt['jitter_max_us']} us",
            }
        )
    bag = record.get("bag")
    if bag:
        from rrc_bags.bag_tools import recording_losses, score

        # the plant's own recorded topics, sent against written (/tf and /diagnostics have other
        # publishers too; /control_joint_states is not recorded), and what the recorder counted
        sent, written = bag.get("sent") or {}, bag.get("written") or {}
        lost = {
            t: sent[t] - written.get(t, 0)
            for t in PLANT_ONLY_TOPICS
            if t in sent and written.get(t, 0) != sent[t]
        }
        losses = recording_losses(bag["path"]) or {}
        lost.update({k: v for k in ("lost", "missing_ticks", "gaps") if (v := losses.get(k))})
        out.append(
            {
                "check": "every message the plant sent is in the bag",
                "passed": bool(sent) and not lost,
                "figures": {"lost": lost}
                if lost
                else {t: written.get(t) for t in PLANT_ONLY_TOPICS if t in sent},
            }
        )
        if not record["faults"] and record["mode"] == "lockstep":
            from rrc_sim.iso_run import run_iso

            ref = run_iso(controller, case, repetitions=reps).record()["metrics"]
            got = score(bag["path"])
            off = {
                k: (got[k], v)
                for k, v in ref.items()
                if not math.isclose(got[k], v, rel_tol=1e-9, abs_tol=1e-12)
            }
            out.append(
                {
                    "check": "the bag scores as the headless run (1e-9)",
                    "passed": not off,
                    "figures": {"differ": off}
                    if off
                    else {k: round(v, 4) for k, v in got.items()},
                }
            )
    return out
