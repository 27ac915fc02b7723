"""The symmetry-reduced HJI solver (baselines.hji) on coarse grids.

The solves need numba (the ``hji`` extra, in ``.[all]``); without it those tests are skipped and
only the NumPy-only parts (interpolating a shipped grid) run.
"""

from __future__ import annotations

import importlib.util
import math
import sys

import numpy as np
import pytest

from baselines import hji
from baselines.exploit import random_states
from baselines.hji.grid import time_unit
from baselines.hji.step import step_matrix
from pe_env import SCENARIOS, GameParams
from pe_env.policy import make_policy
from pe_env.rollout import batch_rollout

needs_numba = pytest.mark.skipif(
    importlib.util.find_spec("numba") is None,
    reason="numba is not installed (pip install numba): the HJI grid cannot be solved",
)

RADIUS_ONE = SCENARIOS["II"].params.replace(capture_radius=1.0)
TOL = 1e-5


@pytest.fixture(scope="module")
def coarse() -> hji.HJIGrid:
    """Scenario II's bounds, radius 1.0, 80 x 33 x 17 nodes, h = 0.05, 16 x 8 controls."""
    if importlib.util.find_spec("numba") is None:
        pytest.skip("numba is not installed (pip install numba)")
    return hji.solve_grid(
        RADIUS_ONE, n_rho=80, n_speed=16, h=0.05, rho_max=15.0, n_thrust=16, n_evader=8, tol=TOL
    )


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
def test_numpy_step_matches_the_kernel_fixed_point(coarse):
    """The NumPy one-step operator (used by the policies) reproduces the numba sweep's fixed
    point at the nodes: both implement the same scheme."""
    rng = np.random.default_rng(0)
    i = rng.integers(1, coarse.n_rho, 400)
    j = rng.integers(0, 2 * coarse.n_speed + 1, 400)
    k = rng.integers(0, coarse.n_speed + 1, 400)
    rho = coarse.rho_nodes[i]
    vpar = -coarse.params.pursuer_max_speed + coarse.dv * j
    vperp = coarse.dv * k
    for which, pick in (("upper", lambda m: m.max(axis=2).min(axis=1)), ("lower", None)):
        m = step_matrix(coarse, which, rho, vpar, vperp)
        w = m.max(axis=2).min(axis=1) if pick else m.min(axis=1).max(axis=1)
        times = -time_unit(coarse.params) * np.log1p(-w)
        node = getattr(coarse, which)[i, j, k]
        assert np.max(np.abs(times - node)) < 20 * TOL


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


@needs_numba
def test_hji_pursuer_vs_hji_evader_ends_at_the_grid_value(coarse):
    """In the env (dt 0.01, exact dynamics) the two HJI policies end near the grid's value: on the
    80x33x17 grid with 24 x 16 controls, 0.950-1.011 of it on 9 states (docs/hji.md), so 5%."""
    states = np.vstack([SCENARIOS["II"].initial_state, random_states(3, seed=3)])
    fv = hji.feedback_value(states, RADIUS_ONE, grid=coarse)
    pursuer = hji.HJIPursuer(RADIUS_ONE, grid=coarse)
    evader = hji.HJIEvader(RADIUS_ONE, grid=coarse)
    episodes = batch_rollout(RADIUS_ONE, pursuer, evader, states, dt=0.01, max_time=30.0)
    assert episodes.captured.all()
    assert np.all(episodes.capture_time >= 0.95 * fv.lower)
    assert np.all(episodes.capture_time <= 1.05 * fv.upper)
    # A worse evader is caught earlier, a worse pursuer catches later.
    straight = batch_rollout(RADIUS_ONE, pursuer, "straight", states, dt=0.01, max_time=30.0)
    assert np.all(straight.capture_time <= episodes.capture_time + 0.02)
    pure = batch_rollout(RADIUS_ONE, "pure_pursuit", evader, states, dt=0.01, max_time=30.0)
    assert np.all(pure.capture_time >= episodes.capture_time - 0.02)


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


@needs_numba
def test_study_command_prints_the_proved_bounds_and_the_lowered_cap(capsys):
    """``python -m baselines.hji study`` on a tiny grid: the bounds proved without a grid (exact
    at Scenario I's state above the side-step radius, open above at Scenario II's) and the
    lowered cap's condition."""
    assert hji.main(["study", "--scenario", "I", "--radius", "0.2", "--pursuer-speed", "4",
                     "--rho-max", "8", "--grids", "16:3:0.25"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "2.2443 <= value <= 2.2443 (equal: the exact feedback value)" in out
    assert "cap lowered to 4" in out and "(value <= 3 s)" in out
    assert "| 16x7x4 | 0.25 |" in out
    assert hji.main(["study", "--radius", "0.2", "--grids", "16:3:0.25"]) == 0
    out = capsys.readouterr().out
    assert "<= value <= inf" in out and "exact" not in out
