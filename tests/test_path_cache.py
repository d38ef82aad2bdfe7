"""The path cache (trajectory_node.path_cache): a plan read back is the plan computed, bit for bit;
any input that changes is a new entry; a damaged or unwritable cache only costs the time."""

import numpy as np
import pytest

import trajectory_node.joint_path as jp
from trajectory_node.inverse_kinematics import PathError
from trajectory_node.iso_path import PathSpec
from trajectory_node.path_cache import CACHE_ENV


def _entries(root):
    return sorted((root / "iso_joint_path").glob("*.npy"))


def _same(a, b):
    for field in ("t_s", "p_m", "q"):
        x, y = getattr(a, field), getattr(b, field)
        assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), field
    assert a.segment_ranges == b.segment_ranges and a.spec == b.spec


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    return tmp_path


def test_a_cached_plan_is_the_computed_plan_and_is_not_solved_again(cache, drives, monkeypatch):
    spec = PathSpec(repetitions=1)
    first = jp.plan(spec, drives)
    assert len(_entries(cache)) == 1
    monkeypatch.setenv(CACHE_ENV, "off")
    _same(jp.plan(spec, drives), first)  # solved afresh
    monkeypatch.setenv(CACHE_ENV, str(cache))

    def never(*args):
        raise AssertionError("solved again though the table is cached")

    monkeypatch.setattr(jp, "_solve", never)
    _same(jp.plan(spec, drives), first)


def test_every_input_of_the_plan_is_part_of_its_key(cache, drives, monkeypatch):
    import trajectory_node.iso_path as iso

    jp.plan(PathSpec(repetitions=1), drives)
    jp.plan(PathSpec(repetitions=1, hc_s=0.01), drives)
    jp.plan(PathSpec(repetitions=1), drives, q_start=jp.START_POSTURE + 1e-3)
    monkeypatch.setattr(iso, "CENTRE_M", iso.CENTRE_M + np.array([0.0, 0.0, 0.01]))
    moved = jp.plan(PathSpec(repetitions=1), drives)
    assert len(_entries(cache)) == 4
    assert moved.p_m[0][2] == pytest.approx(1.2 + 0.01 - 0.5 / np.sqrt(2.0), abs=1e-12)


def test_a_damaged_entry_is_solved_again_and_a_failed_plan_is_never_cached(
    cache, drives, monkeypatch
):
    import trajectory_node.iso_path as iso

    spec = PathSpec(repetitions=1)
    good = jp.plan(spec, drives)
    (entry,) = _entries(cache)
    entry.write_bytes(entry.read_bytes()[:1000])  # cut short, as by a full disk
    _same(jp.plan(spec, drives), good)
    assert entry.stat().st_size > 1000  # written whole again
    monkeypatch.setattr(iso, "CENTRE_M", np.array([0.0, -0.2, 3.0]))  # out of reach
    with pytest.raises(PathError, match="unreachable"):
        jp.plan(spec, drives)
    assert _entries(cache) == [entry]


def test_an_unwritable_cache_plans_as_if_there_were_none(tmp_path, drives, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    monkeypatch.setenv(CACHE_ENV, str(blocker / "cache"))
    planned = jp.plan(PathSpec(repetitions=1), drives)
    monkeypatch.setenv(CACHE_ENV, "off")
    _same(planned, jp.plan(PathSpec(repetitions=1), drives))
