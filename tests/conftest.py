"""Shared fixtures: the packaged drive set and inertia envelope (computed once per session)."""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from rrc_description.drive_params import load_drives  # noqa: E402
from rrc_description.inertia_range import inertia_envelope  # noqa: E402


@pytest.fixture(scope="session")
def drives():
    return load_drives()


@pytest.fixture(scope="session")
def envelope():
    return inertia_envelope()


@pytest.fixture
def rng():
    return np.random.default_rng(1)


_NEXT_DOMAIN = [os.getpid() % 50]


def ros_env() -> dict:
    """Environment for one ROS 2 test: its own DDS domain (0..100: safe ports on Linux, never
    reused within the session), discovery on localhost only, the venv as ament prefix."""
    import sys

    _NEXT_DOMAIN[0] = (_NEXT_DOMAIN[0] + 1) % 100
    return dict(os.environ, ROS_DOMAIN_ID=str(_NEXT_DOMAIN[0] + 1), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                AMENT_PREFIX_PATH=sys.prefix, OPENBLAS_NUM_THREADS="1")


@pytest.fixture(scope="session")
def recorded(tmp_path_factory):
    """A recorded lockstep graph run (ECT, baseline, 1 repetition): (bring-up record, bag path)."""
    import json
    import subprocess
    import sys

    tmp = tmp_path_factory.mktemp("recorded")
    run = subprocess.run([sys.executable, "-m", "rrc_bringup.cli", "bringup", "--controller", "ect", "--repetitions", "1",
                          "--record", str(tmp / "bag"), "--logs", str(tmp / "logs"), "--json", "-"],
                         env=ros_env(), capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout), tmp / "bag"
