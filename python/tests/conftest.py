"""Shared fixtures of the dvio Python tests (run by CTest: python.test_*)."""
import os
import pathlib

import numpy as np
import pytest


def data_dir():
    """../shared/data (or $DVIO_DATA_DIR), as for the C++ tests."""
    for var in ("DVIO_DATA_DIR", "DVIO_DEFAULT_DATA_DIR"):
        value = os.environ.get(var)
        if value:
            return pathlib.Path(value)
    return pathlib.Path(__file__).resolve().parents[2] / ".." / "shared" / "data"


def require_data(relative):
    """The path of a data file; skips the test with a clear message when it is absent."""
    path = data_dir() / relative
    if not path.exists():
        pytest.skip(f"data file {path} not found (set DVIO_DATA_DIR to the shared data folder)")
    return path


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
