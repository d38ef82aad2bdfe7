"""Swapping to and from the model-following scheme on a running graph (issue 9): the 1 kHz loop
takes over bumplessly and the arm finishes the ISO run under it."""

import json
import subprocess
import sys

import pytest

from conftest import ros_env, stop_bringup

GRAPH_HANG_GUARD_S = 500


def _swap(env, to):
    """`rrcsim swap --to C` as a user types it: the next control instant; its JSON answer."""
    run = subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "swap", "--to", to, "--wait", "240"],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.stdout.strip(), f"rrcsim swap --to {to} printed no answer: {run.stderr[-2000:]}"
    return json.loads(run.stdout.strip().splitlines()[-1])


@pytest.mark.hang_guard(
    GRAPH_HANG_GUARD_S + 60,
    "a PD graph with ECT and CTDMF standing by, three rrcsim swap answers and the end of the run",
)
def test_pd_ect_ctdmf_pd_through_rrcsim_swap_completes(tmp_path):
    """PD -> ECT -> CTDMF -> PD, each asked with `rrcsim swap` (next control instant) as soon as
    the previous one is answered, while the lockstep graph runs. When each swap lands depends on
    when its request arrives, so only the outcome is asserted: three swaps done, in order, at
    control instants; the run completes with no safety fault. Five repetitions (72 s of sim
    time) leave the three requests room on a slow host: lockstep waits for the controllers, so
    the graph slows with the host and the requests with it."""
    env = ros_env()
    graph = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rrc_bringup.cli",
            "bringup",
            "--repetitions",
            "5",
            "--logs",
            str(tmp_path / "logs"),
            "--json",
            "-",
            "--controller",
            "pd",
            "--standby",
            "ect,ctdmf",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        answers = []
        for to in ("ect", "ctdmf", "pd"):
            answers.append(_swap(env, to))
        out, err = graph.communicate(timeout=GRAPH_HANG_GUARD_S)
    except subprocess.TimeoutExpired:
        pytest.fail(
            f"hang guard: the swapped graph did not end within {GRAPH_HANG_GUARD_S} s of wall time"
        )
    finally:
        stop_bringup(graph)
    assert graph.returncode == 0, err[-3000:]
    assert [a["successful"] for a in answers] == [True, True, True], answers
    record = json.loads(out)
    assert record["faults"] == [] and record["metrics"] is not None
    done = [s for s in record["swaps"] if s["result"] == "ok"]
    assert [(s["from"], s["to"]) for s in done] == [
        ("pd", "ect"),
        ("ect", "ctdmf"),
        ("ctdmf", "pd"),
    ], record["swaps"]
    times = [s["t_s"] for s in done]
    assert times == sorted(times) and all(
        abs(t / 0.025 - round(t / 0.025)) < 1e-6 for t in times
    ), times
