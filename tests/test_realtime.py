"""Real time that holds (issue 10): SCHED_FIFO and mlockall are tried and a refusal is reported,
never fatal; CTDMF, whose 1 kHz loop answers every tick, completes in real time with the loop
composed into the plant's process. Speed and jitter are measured (README), never asserted here."""

import json
import os
import subprocess
import sys

import pytest

from conftest import ros_env
from rrc_bringup.iso_run import run_iso

pytestmark = pytest.mark.hang_guard(
    400, "a real-time bring-up of the CTDMF graph (21.6 s of wall time) or a probe process"
)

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


def test_ctdmf_completes_in_real_time_composed(tmp_path):
    """Only where the host grants SCHED_FIFO: without it, on a loaded 2-core host, the 1 kHz
    loop's answers come late and CTDMF's wrist trips (measured, README); that is the host's
    limit, not a result to assert."""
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
    assert run.returncode == 0, run.stderr[-2000:] + run.stdout[-2000:]
    record = json.loads(run.stdout)
    assert record["faults"] == [] and record["realtime"]["ticks"] == 21600
    summary = record["realtime"]
    assert (
        summary["executor"] == "events"
        and summary["gc"] == "quiet"
        and summary["sched_fifo"].startswith("granted")
    )
    # one process: the 1 kHz loop's log lines are in the plant's
    assert "handed over at t=0.000 s" in (tmp_path / "logs" / "arm_sim_node.log").read_text()
    ref = run_iso("ctdmf", "baseline", repetitions=1).record()["metrics"]
    assert record["metrics"]["L2_T_mm"] == pytest.approx(ref["L2_T_mm"], rel=0.25)
