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


@needs_numba
@pytest.mark.parametrize(("n_thrust", "n_evader"), [(7, 5), (8, 4)])
def test_pruned_sweep_is_the_full_double_loop(n_thrust, n_evader):
    """``sweep3`` computes a control pair's step only where its min-max reads it and drops the
    controls that cannot win: its floats are those of the plain double loop over every pair
    (``_solve_node`` on the full matrices), sweep after sweep, in both games."""
    from baselines.hji import _kernels
    from baselines.hji.grid import time_unit
    from baselines.hji.solve import _SWEEP_ORDERS
    from baselines.hji.step import directions, pursuer_tables

    params = GameParams(1.0, 2.0, 0.5, 0.5)
    n_rho, n_speed, h = 8, 3, 0.1
    start = hji.solve_grid(
        params, n_rho=n_rho, n_speed=n_speed, h=h, rho_max=6.0, n_thrust=n_thrust,
        n_evader=n_evader, max_sweeps=0,
    )  # fmt: skip
    tau = time_unit(params)
    vg, dv = params.pursuer_max_speed, start.dv
    nodes = np.stack(
        np.meshgrid(
            -vg + dv * np.arange(2 * n_speed + 1), dv * np.arange(n_speed + 1), indexing="ij"
        ),
        axis=-1,
    )
    disp, vnew = pursuer_tables(nodes, params, n_thrust, h)
    evader_step = params.evader_max_speed * h * directions(n_evader)
    rho = start.rho_nodes
    r, q, du, hk = params.capture_radius, start.stretch, start.du, h / tau
    slope = 1.0 / ((params.pursuer_max_speed - params.evader_max_speed) * tau)
    tables = (disp, vnew, evader_step)
    scalars = (r, q, du, vg, dv, hk, slope, np.exp(-hk))
    for upper in (True, False):
        w = np.ascontiguousarray(start.kruzkov("upper" if upper else "lower"))
        w[0] = 0.0
        plain = w.copy()
        choice = np.full((*w.shape, 2), -1, np.int32)
        for sweep in range(4):
            order = _SWEEP_ORDERS[sweep]
            _kernels.sweep3(
                w, disp, vnew, evader_step, rho, r, q, du, vg, dv, hk, slope, order, upper, choice
            )
            for ii in range(1, n_rho):
                i = n_rho - ii if order & 1 else ii
                for jj in range(2 * n_speed + 1):
                    j = 2 * n_speed - jj if order & 2 else jj
                    for kk in range(n_speed + 1):
                        k = n_speed - kk if order & 4 else kk
                        own = plain[i, j, k]
                        pairs = [
                            _kernels._pair(plain, i, j, k, a, e, own, *tables, rho[i], *scalars)
                            for a in range(n_thrust)
                            for e in range(n_evader)
                        ]
                        a_mat = np.array([p[0] for p in pairs]).reshape(n_thrust, n_evader)
                        b_mat = np.array([p[1] for p in pairs]).reshape(n_thrust, n_evader)
                        plain[i, j, k] = _kernels._solve_node(a_mat, b_mat, own, upper)
            np.testing.assert_array_equal(w, plain)
