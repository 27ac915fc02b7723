"""The feedback game's value from a grid (:mod:`baselines.hji.value`): exact where the guarantee
meets V, invariant under the plane's motions, bad input refused, and the shipped grids (NumPy alone,
and the radius-0.2 grid against the proved bounds)."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from baselines import hji
from baselines.exploit import random_states
from pe_env import SCENARIOS, GameParams
from pe_env.policy import make_policy
from pe_env.rollout import batch_rollout
from tests.baselines.hji._coarse import RADIUS_ONE, needs_numba


def _rotate(states: np.ndarray, angle: float, shift: np.ndarray, mirror: bool) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    if mirror:
        rot = rot @ np.diag([1.0, -1.0])
    out = np.empty_like(states)
    out[:, 0:2] = states[:, 0:2] @ rot.T + shift
    out[:, 2:4] = states[:, 2:4] @ rot.T
    out[:, 4:6] = states[:, 4:6] @ rot.T + shift
    return out


@needs_numba
def test_grid_value_is_the_exact_feedback_value_where_the_guarantee_meets_v(coarse):
    """An exact feedback value with a moving evader: where ``baselines.guarantee`` proves capture
    by ``T`` against every evader and ``T`` equals the straight-line value ``V_r`` (which a
    straight-line evader achieves), the feedback value is ``T``. Radius 1.0 is above the
    side-step radius 0.125, so the guarantee covers whole approaches here."""
    from baselines.guarantee import guaranteed_capture_time
    from baselines.nash import solve

    rng = np.random.default_rng(3)
    n = 400
    states = np.zeros((n, 6))
    heading = rng.uniform(0.0, 2.0 * np.pi, n)
    speed = rng.uniform(0.0, 1.0, n)
    states[:, 2:4] = speed[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)
    bearing = rng.uniform(0.0, 2.0 * np.pi, n)
    dist = rng.uniform(1.2, 4.0, n)
    states[:, 4:6] = dist[:, None] * np.stack([np.cos(bearing), np.sin(bearing)], axis=1)
    t = guaranteed_capture_time(states, RADIUS_ONE)
    states, t = states[np.isfinite(t)][:24], t[np.isfinite(t)][:24]
    straight = np.atleast_1d(solve(states, RADIUS_ONE).capture_time)
    exact = np.abs(t - straight) <= 1e-9 * straight
    assert exact.sum() >= 20
    fv = hji.feedback_value(states[exact], RADIUS_ONE, grid=coarse)
    # First order, as for the motionless evader: measured 0.007-0.025 s high (h = 0.05).
    np.testing.assert_allclose(fv.lower, t[exact], rtol=0.0, atol=coarse.h)
    np.testing.assert_allclose(fv.upper, t[exact], rtol=0.0, atol=coarse.h)


@needs_numba
def test_value_is_invariant_under_rotation_translation_mirror(coarse):
    states = random_states(6, seed=5)
    states = states[np.hypot(states[:, 4], states[:, 5]) < 14.0]
    base = hji.feedback_value(states, RADIUS_ONE, grid=coarse)
    for angle, mirror in ((0.7, False), (-2.1, True), (math.pi, False)):
        moved = _rotate(states, angle, np.array([3.0, -7.5]), mirror)
        fv = hji.feedback_value(moved, RADIUS_ONE, grid=coarse)
        np.testing.assert_allclose(fv.lower, base.lower, rtol=1e-9)
        np.testing.assert_allclose(fv.upper, base.upper, rtol=1e-9)
    one = hji.feedback_value(states[0], RADIUS_ONE, grid=coarse)
    assert np.ndim(one.upper) == 0 and one.upper == pytest.approx(base.upper[0], rel=1e-12)


@needs_numba
def test_bad_input_is_rejected(coarse):
    x0 = SCENARIOS["II"].initial_state
    with pytest.raises(ValueError, match="finite"):
        hji.feedback_value(np.full(6, np.nan), RADIUS_ONE, grid=coarse)
    with pytest.raises(ValueError, match="exceeds pursuer_max_speed"):
        hji.feedback_value([0, 0, 3.0, 0, 5, 5], RADIUS_ONE, grid=coarse)
    with pytest.raises(ValueError, match="beyond the grid's range"):
        hji.feedback_value([0, 0, 0, 0, 50, 0], RADIUS_ONE, grid=coarse)
    with pytest.raises(ValueError, match="shape"):
        hji.feedback_value(np.zeros(5), RADIUS_ONE, grid=coarse)
    with pytest.raises(ValueError, match="does not serve"):
        hji.feedback_value(x0, RADIUS_ONE.replace(evader_max_speed=0.3), grid=coarse)
    with pytest.raises(ValueError, match="no cached HJI grid"):
        hji.feedback_value(x0, GameParams(1.0, 2.0, 0.3, 0.123))
    with pytest.raises(ValueError, match="capture_radius > 0"):
        hji.solve_grid(RADIUS_ONE.replace(capture_radius=0.0))
    assert hji.feedback_value([0, 0, 0, 0, 0.5, 0], RADIUS_ONE, grid=coarse).upper == 0.0


def test_shipped_grids_serve_the_default_game_without_numba(monkeypatch):
    """feedback_value and the policies interpolate a shipped grid with NumPy alone; solving
    without numba is a clear ImportError."""
    monkeypatch.setitem(sys.modules, "numba", None)
    monkeypatch.delitem(sys.modules, "baselines.hji._kernels", raising=False)
    params = GameParams()
    fv = hji.feedback_value(random_states(4, seed=2), params)
    assert np.all(np.isfinite(fv.upper)) and np.all(fv.lower <= fv.upper + 1e-6)
    policy = make_policy("hji", "pursuer", params, dt=0.01)
    action = policy.act(SCENARIOS["II"].initial_state)
    assert action.shape == (2,) and np.hypot(*action) == pytest.approx(1.0)
    with pytest.raises(ImportError, match="numba"):
        hji.solve_grid(params, n_rho=10, n_speed=4)


def test_shipped_radius_two_tenths_grid_sits_on_the_proved_bounds_and_the_policies_capture():
    """Radius 0.2 (above the side-step radius 0.125): the shipped 200x65x33 grid (h = 0.025)
    brackets Scenario II's state within ~1% (5.228-5.279 s), above the proved straight-line
    lower bound of baselines.guarantee (5.187 s); where the guarantee meets V_r (exact values)
    it is first-order high (median +0.05 s, docs/hji.md). In the env HJIPursuer captures
    HJIEvader at 0.995 of the grid's lower value there (5%: the radius-1 test's margin)."""
    from baselines.guarantee import feedback_value_bounds

    params = GameParams(capture_radius=0.2)
    states = np.vstack([SCENARIOS["II"].initial_state, random_states(2, seed=0)])
    fv = hji.feedback_value(states, params)
    lower, upper = feedback_value_bounds(states, params)
    assert np.all(fv.upper - fv.lower <= 0.02 * fv.upper)
    assert np.all(fv.lower >= lower) and np.all(fv.upper <= upper)
    pursuer = hji.HJIPursuer(params, dt=0.05)
    evader = hji.HJIEvader(params, dt=0.05)
    episodes = batch_rollout(params, pursuer, evader, states, dt=0.05, max_time=20.0)
    assert episodes.captured.all()
    np.testing.assert_allclose(episodes.capture_time, fv.lower, rtol=0.05)
