"""The coarse grid's game and tolerance, and the mark of the tests that solve a grid (numba)."""

from __future__ import annotations

import importlib.util

import pytest

from pe_env import SCENARIOS

needs_numba = pytest.mark.skipif(
    importlib.util.find_spec("numba") is None,
    reason="numba is not installed (pip install numba): the HJI grid cannot be solved",
)

RADIUS_ONE = SCENARIOS["II"].params.replace(capture_radius=1.0)
TOL = 1e-5
