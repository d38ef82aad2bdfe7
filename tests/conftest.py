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
