"""`rrcsim plot BAG --out DIR` (issue 25): a recorded run's PNG time series (q against q_d, the
torques, the path errors) from the bag alone, and a bag that is not there refused by name."""

import subprocess
import sys

import pytest

from rrc_bags.bag_plots import joint_series, plot_bag
from rrc_bags.bag_tools import BagError

pytestmark = pytest.mark.hang_guard(600, "a recorded graph run (the session's `recorded` bag)")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_plot_writes_the_three_figures_of_a_recorded_run(recorded, tmp_path):
    _, bag = recorded
    out = tmp_path / "plots"
    run = subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "plot", str(bag), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    names = ["joints.png", "torques.png", "path_errors.png"]
    assert run.stdout.split() == [str(out / n) for n in names]
    assert sorted(p.name for p in out.iterdir()) == sorted(names)
    for name in names:
        data = (out / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000, name
    # what they show: every tick's state and every control instant's q_d and Tc of the run
    series = joint_series(bag)
    t, state = series["/joint_states"]
    assert len(t) == 21601 and state["position"].shape == (21601, 7)
    assert len(series["/desired_joint_states"][0]) == 865
    assert series["/torque_command"][1]["effort"].shape == (865, 7)


def test_plot_refuses_a_bag_that_is_not_there(tmp_path):
    missing = tmp_path / "no_bag"
    with pytest.raises(BagError, match="no_bag: no such bag"):
        plot_bag(missing, tmp_path / "out")
    run = subprocess.run(
        [sys.executable, "-m", "rrc_bringup.cli", "plot", str(missing), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2 and f"{missing}: no such bag" in run.stderr, run.stderr
    assert not (tmp_path / "out").exists()
