"""The exact reference :func:`baselines.hji.min_time_to_disk` against a grid with a motionless
evader."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines import hji
from pe_env import GameParams
from tests.baselines.hji._coarse import TOL, needs_numba


@needs_numba
def test_motionless_evader_is_the_minimum_time_to_the_disk():
    """With v̄E -> 0 the value is the pursuer's minimum time to the capture disk; states chosen
    so that full thrust cannot reach the cap before arrival (constant thrust is then optimal)."""
    params = GameParams(1.0, 2.0, 1e-9, 1.0)
    grid = hji.solve_grid(
        params, n_rho=60, n_speed=16, h=0.05, rho_max=8.0, n_thrust=24, n_evader=2, tol=TOL
    )
    rng = np.random.default_rng(1)
    n = 40
    bearing = rng.uniform(0.0, 2.0 * np.pi, n)
    dist = rng.uniform(1.3, 2.6, n)
    speed = rng.uniform(0.0, 0.5, n)
    heading = bearing + rng.uniform(-np.pi, np.pi, n)
    states = np.zeros((n, 6))
    states[:, 2:4] = speed[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)
    states[:, 4:6] = dist[:, None] * np.stack([np.cos(bearing), np.sin(bearing)], axis=1)
    exact = hji.min_time_to_disk(states, params)
    keep = speed + params.pursuer_max_accel * exact < params.pursuer_max_speed
    assert keep.sum() >= 20
    states, exact = states[keep], exact[keep]
    fv = hji.feedback_value(states, params, grid=grid)
    # A first-order scheme: within one time step (measured: 0.011-0.026 s high, h = 0.05).
    np.testing.assert_allclose(fv.upper, exact, rtol=0.0, atol=grid.h)
    np.testing.assert_allclose(fv.lower, exact, rtol=0.0, atol=grid.h)
    # From rest the optimum is the closed form: accelerate straight at the disk.
    rest = np.array([[0.0, 0.0, 0.0, 0.0, 2.5, 0.0]])
    t_rest = math.sqrt(2.0 * (2.5 - 1.0) / params.pursuer_max_accel)
    assert hji.min_time_to_disk(rest, params)[0] == pytest.approx(t_rest, rel=1e-9)
    assert float(hji.feedback_value(rest, params, grid=grid).upper[0]) == pytest.approx(
        t_rest, abs=grid.h
    )
