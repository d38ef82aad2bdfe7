"""ISO metrics on synthetic paths whose answers are worked out by hand."""

import numpy as np
import pytest

from metrics_node.iso_metrics import (
    MetricsError,
    PathSamples,
    circle_metrics,
    cornering_overshoot_mm,
    iso_metrics,
    rotation_angle,
)


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _circle(m=100):
    th = np.linspace(0, 2 * np.pi, m, endpoint=False)
    return np.stack(
        [
            0.5 * np.cos(th),
            -0.2 + 0.5 * np.sin(th) / np.sqrt(2),
            1.2 + 0.5 * np.sin(th) / np.sqrt(2),
        ],
        axis=1,
    )


def _eye(m):
    return np.repeat(np.eye(3)[None], m, axis=0)


def test_constant_offset():
    c = _circle()
    rep = PathSamples(c, c + np.array([0.003, 0.0, 0.004]), _eye(len(c)), _eye(len(c)))
    out = circle_metrics([rep])
    assert out["L2_T_mm"] == pytest.approx(5.0) and out["Linf_T_mm"] == pytest.approx(
        5.0
    )  # 3-4-5 mm
    assert out["L2_O_mrad"] == pytest.approx(0.0) and out["Linf_O_mrad"] == pytest.approx(0.0)


def test_repetitions_are_averaged_before_the_error():
    """Offsets +2 mm and -2 mm in x average to zero; +2 and +4 average to 3 mm."""
    c = _circle()
    e = _eye(len(c))
    cancel = [PathSamples(c, c + [0.002, 0, 0], e, e), PathSamples(c, c - [0.002, 0, 0], e, e)]
    assert circle_metrics(cancel)["Linf_T_mm"] == pytest.approx(0.0, abs=1e-9)
    same_side = [PathSamples(c, c + [0.002, 0, 0], e, e), PathSamples(c, c + [0.004, 0, 0], e, e)]
    assert circle_metrics(same_side)["L2_T_mm"] == pytest.approx(3.0)


def test_error_at_one_point_gives_l2_over_root_m():
    """A single 10 mm error among m = 100 points: L_inf = 10 mm, L2 = sqrt(100/100) = 1 mm."""
    c = _circle(100)
    x = c.copy()
    x[17] += [0.0, 0.0, 0.010]
    out = circle_metrics([PathSamples(c, x, _eye(100), _eye(100))])
    assert out["Linf_T_mm"] == pytest.approx(10.0) and out["L2_T_mm"] == pytest.approx(1.0)


def test_constant_rotation_and_angles_near_pi():
    c = _circle(50)
    act = np.repeat(_rot_z(0.002)[None], 50, axis=0)
    out = circle_metrics([PathSamples(c, c, _eye(50), act)])
    assert out["L2_O_mrad"] == pytest.approx(2.0, rel=1e-9) and out[
        "Linf_O_mrad"
    ] == pytest.approx(2.0, rel=1e-9)
    assert rotation_angle(_rot_z(np.pi - 1e-7)) == pytest.approx(np.pi - 1e-7, abs=1e-12)
    assert rotation_angle(_rot_z(1e-9)) == pytest.approx(1e-9, rel=1e-6)


def test_cornering_overshoot():
    """Commanded corner at the origin then along +x; actual overshoots 6 mm in y after it."""
    n = 40
    c = np.stack([np.linspace(0, 0.1, n), np.zeros(n), np.zeros(n)], axis=1)
    x = c.copy()
    x[5:15, 1] = 0.006 * np.sin(np.linspace(0, np.pi, 10))
    assert cornering_overshoot_mm(PathSamples(c, x, _eye(n), _eye(n))) == pytest.approx(
        6.0 * np.sin(4 * np.pi / 9), rel=1e-9
    )  # samples at k pi / 9: the peak sample is k = 4
    out = iso_metrics(
        PathSamples(c, x, _eye(n), _eye(n)),
        [PathSamples(_circle(), _circle(), _eye(100), _eye(100))],
    )
    assert list(out) == ["L2_T_mm", "Linf_T_mm", "L2_O_mrad", "Linf_O_mrad", "CO_mm"]


def test_bad_inputs_are_refused():
    c = _circle(10)
    with pytest.raises(MetricsError, match="repetition 2 has 9 points"):
        circle_metrics(
            [PathSamples(c, c, _eye(10), _eye(10)), PathSamples(c[:9], c[:9], _eye(9), _eye(9))]
        )
    bad = c.copy()
    bad[3, 0] = np.nan
    with pytest.raises(MetricsError, match="p_act holds NaN"):
        circle_metrics([PathSamples(c, bad, _eye(10), _eye(10))])
    with pytest.raises(MetricsError, match="no circle repetitions"):
        circle_metrics([])


def test_the_pose_table_keeps_what_a_dict_would_in_56_bytes_a_pose():
    """metrics_node.pose_table: the same 7 floats back for every stamp, on the period's grid or
    off it, before the period is known or after; a re-sent pose counts once."""
    from metrics_node.pose_table import PoseTable

    table, ref = PoseTable(), {}
    early = (1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0)
    table[25_000_000] = ref[25_000_000] = early  # before /run_info
    table.set_period(25_000_000)
    rng = np.random.default_rng(3)
    for k in rng.permutation(5000):
        pose = tuple(rng.normal(size=7).tolist())
        table[int(k) * 25_000_000] = ref[int(k) * 25_000_000] = pose
    table[12_345] = ref[12_345] = early  # off the grid
    table[0] = ref[0] = early  # re-sent
    assert len(table) == len(ref) == 5001
    assert all(s in table and table[s] == ref[s] for s in ref)
    assert 5000 * 25_000_000 not in table and 7 not in table
    assert table._rows.nbytes <= 2 * 5000 * 56  # rows, not objects
