"""The coarse HJI grid, solved once for the tests of :mod:`baselines.hji` that need one.

The solves need numba (a core dependency); without it those tests are skipped and only the
NumPy-only parts (interpolating a shipped grid) run.
"""

from __future__ import annotations

import importlib.util

import pytest

from baselines import hji
from tests.baselines.hji._coarse import RADIUS_ONE, TOL


@pytest.fixture(scope="session")
def coarse() -> hji.HJIGrid:
    """Scenario II's bounds, radius 1.0, 80 x 33 x 17 nodes, h = 0.05, 16 x 8 controls."""
    if importlib.util.find_spec("numba") is None:
        pytest.skip("numba is not installed (pip install numba)")
    return hji.solve_grid(
        RADIUS_ONE, n_rho=80, n_speed=16, h=0.05, rho_max=15.0, n_thrust=16, n_evader=8, tol=TOL
    )
