"""`rrcsim soak`'s arithmetic and verdicts (rrc_bringup.soak): the path is long enough, and each
check fails on the drift it is there for (a leak, misses, a lost message, a bag off the headless
run). The long runs themselves are a command, not a suite test (docs/soak.md: their figures)."""

import pytest

from rrc_bringup.bringup import iso_duration_s
from rrc_bringup.soak import MISSES_PCT, RSS_FLAT_PCT, checks, repetitions_for


@pytest.mark.parametrize("minutes", [0.1, 0.5])
def test_the_soak_runs_the_fewest_repetitions_that_last_its_minutes(minutes):
    """Against the planned path's own duration (through the IK, as bring-up plans it)."""
    reps = repetitions_for(minutes, 0.025)
    assert iso_duration_s(0.025, reps) >= minutes * 60.0 - 1e-9
    assert reps == 1 or iso_duration_s(0.025, reps - 1) < minutes * 60.0
    assert repetitions_for(10.0, 0.025) == 47  # 10 min at 40 Hz: 47 circles, 600.05 s of path


def _record(**changes):
    record = {
        "faults": [],
        "mode": "realtime",
        "memory": {
            "arm_sim_node": {
                "rss_settled_mb": 200.0,
                "rss_end_mb": 201.0,
                "rss_max_mb": 201.5,
                "growth_pct": 0.5,
            }
        },
        "realtime": {
            "ticks": 600_000,
            "deadline_misses": 100,
            "held_commands": 3,
            "jitter_p99_us": 90.0,
            "jitter_max_us": 9000.0,
        },
    }
    record.update(changes)
    return record


def test_a_steady_run_passes_and_each_drift_fails_its_own_check(tmp_path):
    assert all(c["passed"] for c in checks(_record(), "ect", "baseline", 1))
    leak = _record(
        memory={
            "trajectory_node": {
                "rss_settled_mb": 100.0,
                "rss_end_mb": 100.0 * (1 + (RSS_FLAT_PCT + 0.1) / 100),
                "rss_max_mb": 106.0,
                "growth_pct": RSS_FLAT_PCT + 0.1,
            }
        }
    )
    late = _record(
        realtime=dict(_record()["realtime"], deadline_misses=int(600_000 * MISSES_PCT / 100))
    )
    lost = _record(
        bag={
            "path": str(tmp_path),
            "sent": {"/joint_states": 600_000, "/tf": 10, "/control_joint_states": 5},
            "written": {"/joint_states": 599_999, "/tf": 20},  # /tf: the trajectory's too
        },
        mode="realtime",
    )
    (tmp_path / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    tripped = _record(faults=[{"message": "t=3.0 s: joint_4 rate beyond 2; arm disabled"}])
    for record, failing in (
        (leak, "RSS flat"),
        (late, "deadline misses"),
        (lost, "every message"),
        (tripped, "the run completed"),
    ):
        failed = [c["check"] for c in checks(record, "ect", "baseline", 1) if not c["passed"]]
        assert len(failed) == 1 and failing in failed[0], (failing, failed)
    figures = [c for c in checks(lost, "ect", "baseline", 1) if "message" in c["check"]][0]
    assert figures["figures"] == {"lost": {"/joint_states": 1}}


def test_memory_is_read_over_a_run_shorter_than_its_settling_minute_too():
    """A 5 s run (every graph test's kind): its end stands for the settled figure."""
    from rrc_bringup.node_cpu import CpuSamples

    samples = CpuSamples()
    walls = [100.0 + 0.05 * k for k in range(100)]
    samples.series["plant"] = (walls, [0.0] * 100, [200.0 + k for k in range(100)])
    short = samples.memory(100.0, 104.0)["plant"]
    assert short["rss_end_mb"] == 280.0 and short["growth_pct"] == 0.0
    walls = [100.0 + 1.0 * k for k in range(200)]
    rss = [200.0] * 61 + [210.0] * 139  # +5% after the first minute
    samples.series["plant"] = (walls, [0.0] * 200, rss)
    long = samples.memory(100.0, 299.0)["plant"]
    assert long["rss_settled_mb"] == 200.0 and long["growth_pct"] == 5.0
