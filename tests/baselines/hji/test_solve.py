"""The HJI grid's solver (:func:`baselines.hji.solve_grid`) on coarse grids: convergence, the
bracket, similar games."""

from __future__ import annotations

import numpy as np
import pytest

from baselines import hji
from pe_env import SCENARIOS, GameParams
from tests.baselines.hji._coarse import RADIUS_ONE, TOL, needs_numba


@needs_numba
def test_coarse_grid_converges_and_brackets(coarse):
    assert coarse.residual <= TOL
    # min_a max_w >= max_w min_a for the same W, and both operators are monotone, so the upper
    # fixed point lies above the lower one at every node (float32 storage aside).
    assert np.all(coarse.upper >= coarse.lower - 1e-6 * np.maximum(coarse.upper, 1.0))
    assert np.all(coarse.lower[0] == 0.0)
    fv = hji.feedback_value(SCENARIOS["II"].initial_state, RADIUS_ONE, grid=coarse)
    # Scenario II at radius 1: 4.87 s on a 31^4 hj_reachability grid ; same scheme on
    # the 4-D grid in docs/hji.md.
    assert 4.3 < fv.lower <= fv.upper < 5.0


@needs_numba
def test_similar_games_have_scaled_values():
    """Lengths in v̄P²/āP and times in v̄P/āP: a game with āP' = 4 āP, v̄P' = 2 v̄P (same v̄E/v̄P
    and r āP/v̄P²) has the value scaled by (v̄P'/āP') / (v̄P/āP) = 1/2, exactly: solving it on the
    similar grid reproduces the rescaled interpolation."""
    base = GameParams(1.0, 2.0, 0.5, 1.0)
    other = GameParams(4.0, 4.0, 1.0, 1.0)  # length unit 4 -> 4 (x1), time unit 2 -> 1 (x0.5)
    assert hji.similarity_key(base) == pytest.approx(hji.similarity_key(other))
    kwargs = {"n_rho": 30, "n_speed": 6, "n_thrust": 8, "n_evader": 4, "tol": TOL}
    g_base = hji.solve_grid(base, h=0.1, rho_max=8.0, **kwargs)
    g_other = hji.solve_grid(other, h=0.05, rho_max=8.0, **kwargs)
    states = np.array([[0.0, 0.0, 0.0, 1.0, 5.0, 5.0], [1.0, 2.0, -1.5, 0.5, -2.0, 0.0]])
    scaled = states.copy()
    scaled[:, 2:4] *= 2.0  # speeds scale by length/time = 1/0.5
    expected = hji.feedback_value(states, base, grid=g_base)
    via_base = hji.feedback_value(scaled, other, grid=g_base)
    solved = hji.feedback_value(scaled, other, grid=g_other)
    np.testing.assert_allclose(via_base.upper, 0.5 * expected.upper, rtol=1e-12)
    np.testing.assert_allclose(solved.upper, via_base.upper, rtol=1e-6)
    np.testing.assert_allclose(solved.lower, via_base.lower, rtol=1e-6)
