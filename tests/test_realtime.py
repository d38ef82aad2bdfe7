"""Real time (issue 10): SCHED_FIFO and mlockall are tried and a refusal is reported, never fatal;
CTDMF, whose 1 kHz loop answers every tick, runs in real time with the loop composed into the
plant's process and accounts for every tick. Whether it holds real time, its speed and jitter are
the host's, measured (docs/realtime.md), never asserted here."""

import json
import os
import re
import subprocess
import sys

import pytest

from conftest import headless_record, ros_env

pytestmark = [
    pytest.mark.hang_guard(
        400, "a real-time bring-up of the CTDMF graph (21.6 s of wall time) or a probe process"
    ),
    pytest.mark.realtime,
]

PROBE = (
    "import json; from rrc_ros import realtime; "
    "print(json.dumps(realtime.apply_from_environment()))"
)


def _probe(**env) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", PROBE],
        env=dict(os.environ, **env),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_realtime_scheduling_refusals_are_reported_never_fatal():
    assert _probe(RRCSIM_SCHED_FIFO="0", RRCSIM_MLOCKALL="0") == {
        "sched_fifo": "not asked",
        "mlockall": "not asked",
    }
    # a priority no kernel takes, and one that is not a number: refused, the process goes on
    assert _probe(RRCSIM_SCHED_FIFO="1000")["sched_fifo"].startswith("refused (")
    assert (
        _probe(RRCSIM_SCHED_FIFO="high")["sched_fifo"]
        == "refused (RRCSIM_SCHED_FIFO='high' is not an integer priority)"
    )
    granted = _probe(RRCSIM_SCHED_FIFO="10", RRCSIM_MLOCKALL="1")
    assert all(v.startswith(("granted", "refused (")) for v in granted.values()), granted


def test_ctdmf_in_real_time_composed_completes_or_trips_safely_and_accounts_for_every_tick(
    tmp_path,
):
    """Only where the host grants SCHED_FIFO. Whether CTDMF holds real time depends on the host,
    so it is measured (docs/realtime.md), not asserted: on this 2-core VM,
    2026-12-14, the composed run completed 1 of 4 times near idle and 0 of 4 with a core kept
    busy (the 1 kHz loop's answers came late, 2-7% of commands held, and a safety limit tripped,
    joint 7's rate mostly), with this code and the code of before the compiled plant alike. What
    real-time mode promises on any host is asserted: the run either completes, scored within 25%
    of lockstep, or is ended by a named safety limit with the arm disabled at that tick; every
    tick, held command and miss is counted; the scheduling it was granted is reported; the loop
    ran in the plant's process."""
    if not _probe(RRCSIM_SCHED_FIFO="50")["sched_fifo"].startswith("granted"):
        pytest.skip("the host refuses SCHED_FIFO")
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "rrc_bringup.cli",
            "bringup",
            "--controller",
            "ctdmf",
            "--mode",
            "realtime",
            "--repetitions",
            "1",
            "--compose",
            "--logs",
            str(tmp_path / "logs"),
            "--json",
            "-",
        ],
        env=ros_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert "Traceback" not in run.stderr, run.stderr[-2000:]
    record = json.loads(run.stdout)
    summary = record["realtime"]
    assert (
        summary["executor"] == "events"
        and summary["gc"] == "quiet"
        and summary["sched_fifo"].startswith("granted")
    )
    ticks = summary["ticks"]
    assert 0 <= summary["held_commands"] <= ticks and 0 <= summary["deadline_misses"] <= ticks
    assert summary["jitter_p50_us"] <= summary["jitter_p99_us"] <= summary["jitter_max_us"]
    assert summary["latency_p50_ms"] <= summary["latency_p99_ms"] <= summary["latency_max_ms"]
    # one process: the 1 kHz loop's log lines are in the plant's
    assert "handed over at t=0.000 s" in (tmp_path / "logs" / "arm_sim_node.log").read_text()
    if record["faults"]:
        assert run.returncode == 1 and record["metrics"] is None
        (fault,) = record["faults"]
        tripped = re.fullmatch(
            r"t=(\d+\.\d+) s: joint_[1-7]: .+ beyond .+; arm disabled", fault["message"]
        )
        assert tripped, fault
        # counted: the ticks before the one whose step tripped (plant time after it)
        assert ticks == round(float(tripped[1]) * 1000) - 1
    else:
        assert run.returncode == 0 and ticks == 21600
        ref = headless_record("ctdmf")["metrics"]
        assert record["metrics"]["L2_T_mm"] == pytest.approx(ref["L2_T_mm"], rel=0.25)
