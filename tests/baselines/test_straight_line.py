"""The exact straight-line game (:mod:`baselines.straight_line`) against an independent convex
program (``tests/reference/straight_line_socp.py``) and the paper's solution.

The cone program knows nothing of the solver's structure: over piecewise-constant thrust with the
exact hold discretisation every discrete trajectory is a continuous one, so its support function
is a lower bound of the continuous one and its earliest capture an upper bound, both converging
as the steps shrink (second order: the limit lies about a third of the 100-to-200-step change
beyond the 200-step answer). The checks hold the solver within that convergence.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from baselines.intercept import first_reach
from baselines.nash import solve, time_to_max_speed
from baselines.straight_line import intercept, plan_thrust, reachable_support, straight_line_value
from pe_env import SCENARIOS, GameParams

cvxpy = pytest.importorskip("cvxpy")
from tests.reference.straight_line_socp import (  # noqa: E402
    earliest_capture,
    earliest_capture_near,
    support,
)

PARAMS = GameParams(capture_radius=1e-6)  # next to point capture (first_reach's game)
# Bounds (āP, v̄P, v̄E) of the oracle's families: Scenario II's, Scenario I's, a pursuer capped
# at its start speed, a fast evader.
BOUNDS = [(1.0, 2.0, 0.5), (1.0, 10.0, 0.5), (2.0, 1.0, 0.6), (0.5, 3.0, 1.2)]
RADII = [0.01, 0.05, 0.2]  # fractions of v̄P²/(4 āP)


def _game(k: int) -> GameParams:
    a, v, e = BOUNDS[k % len(BOUNDS)]
    with warnings.catch_warnings():  # the small radii are below the side-step radius on purpose
        warnings.simplefilter("ignore", UserWarning)
        return GameParams(
            pursuer_max_accel=a, pursuer_max_speed=v, evader_max_speed=e,
            capture_radius=RADII[k % len(RADII)] * v * v / (4.0 * a),
        )  # fmt: skip


def _state(rng: np.random.Generator, params: GameParams, near: bool) -> np.ndarray:
    """A state with the pursuer on its cap (30%) or anywhere below, the evader at 0.3-2
    ``v̄P²/āP`` (``near``: 0.05-0.4, where capture often comes before the cap)."""
    a, v = params.pursuer_max_accel, params.pursuer_max_speed
    x = np.zeros(6)
    speed = v * (1.0 if rng.random() < 0.3 else rng.random()) * (0.3 if near else 1.0)
    angle = rng.uniform(-np.pi, np.pi, 2)
    x[2:4] = speed * np.array([np.cos(angle[0]), np.sin(angle[0])])
    dist = v * v / a * (rng.uniform(0.05, 0.4) if near else rng.uniform(0.3, 2.0))
    x[4:6] = dist * np.array([np.cos(angle[1]), np.sin(angle[1])])
    return x


def _oracle_cases(n: int, seed: int) -> list[tuple[np.ndarray, GameParams]]:
    rng = np.random.default_rng(seed)
    return [(_state(rng, _game(k), near=k % 4 == 3), _game(k)) for k in range(n)]


def _agrees_with_the_oracle(x: np.ndarray, params: GameParams) -> None:
    """The value, and the earliest capture of its line by the cone program at 100 and 200
    steps: the program is no sooner than the solver, and later by at most its own change.

    Where the optimal thrust turns faster than the steps resolve (a free arc whose costate
    nearly vanishes, a near-instant swing of the thrust), the program is not yet in its
    second-order regime at 100 steps; there the step counts double (up to 3200) until it is."""
    sol = straight_line_value(x, params)
    w = params.evader_max_speed * np.array([np.cos(sol.evader_heading), np.sin(sol.evader_heading)])
    unit = params.pursuer_max_speed / params.pursuer_max_accel
    t = sol.capture_time

    def program(n: int) -> float:
        return earliest_capture_near(
            x, w, params, n, t, halfwidth=1e-3 * unit, scan=0.1 * unit, tol=1e-10 * unit
        )

    n = 100
    coarse = program(n)
    while True:
        fine = program(2 * n)
        assert fine >= t - 1e-8 * unit, (x, params, t, n, fine)
        if fine - t <= abs(coarse - fine) + 1e-8 * unit:
            return
        assert 2 * n < 3200, (x, params, t, coarse, fine)
        n, coarse = 2 * n, fine


@pytest.mark.parametrize("seed", range(3))
def test_support_function_matches_the_cone_program(seed):
    rng = np.random.default_rng(seed)
    for k in range(6):
        params = _game(k)
        a, v = params.pursuer_max_accel, params.pursuer_max_speed
        speed = v * (1.0 if k % 3 == 0 else rng.random())
        angle = rng.uniform(-np.pi, np.pi, 2)
        vel = speed * np.array([np.cos(angle[0]), np.sin(angle[0])])
        horizon = rng.uniform(0.05, 3.0) * v / a
        h = float(reachable_support(vel[None], angle[1], horizon, params)[0])
        d = np.array([np.cos(angle[1]), np.sin(angle[1])])
        coarse, fine = (support(vel, d, horizon, params, n) for n in (200, 400))
        assert h >= fine - 1e-9 * v * v / a  # no discrete thrust beats the continuous optimum
        assert h - fine <= abs(fine - coarse) + 1e-9 * v * v / a


@pytest.mark.parametrize("case", range(10))
def test_value_matches_the_cone_program(case):
    _agrees_with_the_oracle(*_oracle_cases(10, seed=100)[case])


def test_a_gap_that_dips_below_zero_only_on_the_slide():
    """A line met in a flyby where the separating direction's gap is positive at the start and
    where the pursuer reaches its cap, negative only while it slides: its last root is on the
    slide. The cone program's earliest capture (0.5817 s) is the solver's; the first branch's
    quadratic root would end that direction's interval, and the chain, at 0.5753 s."""
    params = GameParams(capture_radius=0.2)
    x = np.array([0.0, 0.0, 1.4775668726915223, -1.347885802553241, 1.0569839904086702,
                  -0.7817487668615715])  # fmt: skip
    w = np.array([0.04860795393311258, 0.49763165776951573])
    t = intercept(x, w, params).capture_time
    unit = params.pursuer_max_speed / params.pursuer_max_accel
    coarse, fine = (
        earliest_capture_near(
            x, w, params, n, t, halfwidth=1e-3 * unit, scan=0.1 * unit, tol=1e-10 * unit
        )
        for n in (100, 200)
    )
    assert fine >= t - 1e-8 * unit
    assert fine - t <= abs(coarse - fine) + 1e-8 * unit


@pytest.mark.slow
@pytest.mark.parametrize("case", range(100))
def test_value_matches_the_cone_program_on_100_states(case):
    _agrees_with_the_oracle(*_oracle_cases(100, seed=200)[case])


@pytest.mark.parametrize("case", range(4))
def test_the_evader_heading_is_its_best_line(case):
    """Turning the evader's line by ±0.05 rad lets the cone program's pursuer capture no later
    than the value."""
    x, params = _oracle_cases(4, seed=300)[case]
    sol = straight_line_value(x, params)
    unit = params.pursuer_max_speed / params.pursuer_max_accel
    for turn in (-0.05, 0.05):
        h = sol.evader_heading + turn
        w = params.evader_max_speed * np.array([np.cos(h), np.sin(h)])
        exact = float(intercept(x, w, params).capture_time)
        assert exact <= sol.capture_time
        fine = earliest_capture_near(
            x, w, params, 200, exact, 1e-3 * unit, 0.1 * unit, 1e-10 * unit
        )
        assert fine >= exact - 1e-8 * unit
        assert fine <= sol.capture_time + 1e-5 * unit


def test_scenario_ii_known_answers():
    """The paper's Nash line of Scenario II at radius 0.01 is first reachable at 5.329 s (the
    cone program: 5.32903 / 5.32895 s at 100 / 400 steps); the straight-line value itself is
    5.3359 s at point capture against the paper's 5.4073, on a line 0.0236 rad off the paper's.
    On the third branch the radius only shifts the value: ``V(r) = V(0) - r / (v̄P - v̄E)``."""
    sc = SCENARIOS["II"]
    x = sc.initial_state
    paper = solve(x, sc.params.replace(capture_radius=0.0))
    w = sc.params.evader_max_speed * np.array(
        [np.cos(paper.evader_heading), np.sin(paper.evader_heading)]
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        at_001 = sc.params.replace(capture_radius=0.01)
        point = sc.params.replace(capture_radius=0.0)
    line = intercept(x, w, at_001)
    assert line.capture_time == pytest.approx(5.329, abs=1e-3)
    assert line.capture_time == pytest.approx(
        earliest_capture(x, w, at_001, 200, scan=0.1), abs=1e-4
    )
    value = straight_line_value(x, point)
    assert value.regime == 3
    assert value.capture_time == pytest.approx(5.3359, abs=1e-4)
    assert value.capture_time < 0.99 * paper.capture_time
    for r in (0.01, 0.2):
        shifted = straight_line_value(x, sc.params.replace(capture_radius=r)).capture_time
        assert shifted == pytest.approx(value.capture_time - r / 1.5, abs=1e-12)


def test_equals_the_paper_where_the_cap_is_out_of_reach():
    """Where the pursuer cannot reach its cap before the paper's value (its case 1 with room to
    spare), the reachable sets agree and so do the values, to 1e-9."""
    rng = np.random.default_rng(5)
    p = GameParams(pursuer_max_accel=1.0, pursuer_max_speed=10.0, evader_max_speed=0.5)
    x = np.zeros((4000, 6))
    speed = rng.uniform(0.0, 3.0, 4000)
    angle = rng.uniform(-np.pi, np.pi, (4000, 2))
    x[:, 2:4] = speed[:, None] * np.stack([np.cos(angle[:, 0]), np.sin(angle[:, 0])], 1)
    x[:, 4:6] = rng.uniform(0.5, 6.0, (4000, 1)) * np.stack(
        [np.cos(angle[:, 1]), np.sin(angle[:, 1])], 1
    )
    paper = solve(x, p)
    clear = speed + p.pursuer_max_accel * paper.capture_time < 0.95 * p.pursuer_max_speed
    assert clear.sum() > 1000
    exact = straight_line_value(x[clear], p)
    np.testing.assert_allclose(exact.capture_time, paper.capture_time[clear], rtol=1e-9)
    assert np.all(exact.regime == 1)


@pytest.mark.parametrize("bounds", BOUNDS)
def test_never_later_than_bang_coast(bounds):
    """The bang-coast region is inside the reachable set: the exact value is at most the
    paper's everywhere, and the exact intercept of any line at most bang-coast's."""
    a, v, e = bounds
    p = GameParams(pursuer_max_accel=a, pursuer_max_speed=v, evader_max_speed=e,
                   capture_radius=0.2 * v * v / (4 * a))  # fmt: skip
    rng = np.random.default_rng(7)
    x = np.stack([_state(rng, p, near=i % 3 == 0) for i in range(600)])
    exact, paper = straight_line_value(x, p), solve(x, p)
    assert np.all(exact.capture_time <= paper.capture_time * (1.0 + 1e-9) + 1e-12)
    h = rng.uniform(-np.pi, np.pi, len(x))
    w = e * rng.uniform(0.0, 1.0, (len(x), 1)) * np.stack([np.cos(h), np.sin(h)], 1)
    point = p.replace(capture_radius=0.0)
    line = intercept(x, w, point)
    bang_coast, _ = first_reach(x, w, p)
    assert np.all(line.capture_time <= bang_coast * (1.0 + 1e-9) + 1e-12)


def test_bang_coast_is_the_earliest_capture_where_the_cap_is_out_of_reach():
    rng = np.random.default_rng(0)
    states = np.zeros((4, 6))
    angle = rng.uniform(-np.pi, np.pi, (4, 3))
    states[:, 2:4] = 0.2 * np.stack([np.cos(angle[:, 0]), np.sin(angle[:, 0])], 1)
    states[:, 4:6] = rng.uniform(1.0, 1.5, (4, 1)) * np.stack(
        [np.cos(angle[:, 1]), np.sin(angle[:, 1])], 1
    )
    w = PARAMS.evader_max_speed * np.stack([np.cos(angle[:, 2]), np.sin(angle[:, 2])], 1)
    time, heading = first_reach(states, w, PARAMS)
    assert np.all(time < time_to_max_speed(states[:, 2:4], heading, PARAMS))  # case 1
    point = PARAMS.replace(capture_radius=0.0)  # first_reach's game
    np.testing.assert_allclose(intercept(states, w, point).capture_time, time, rtol=1e-9)
    for x, wi, t in zip(states, w, time, strict=True):
        assert earliest_capture(x, wi, PARAMS, n_steps=100, scan=0.1) == pytest.approx(t, abs=1e-4)


def test_the_plan_flown_meets_the_line():
    """The open-loop plan, integrated finely with its own thrust, ends within the radius of
    the evader's line point at the capture time (Scenario II: a free arc and a slide; a fold,
    where the best line grazes a flyby and the plan ends the chain of separating intervals)."""
    sc = SCENARIOS["II"]
    p = sc.params
    fold = np.array([0.0, 0.0, 1.75315929, 0.52913657, 1.26234748, 0.16120899])
    for x in (sc.initial_state, np.array([0.0, 0.0, 1.2, -1.6, 3.0, 1.0]), fold):
        sol = straight_line_value(x, p)
        n = 20000
        dt = sol.capture_time / n
        pos, vel = x[0:2].copy(), x[2:4].copy()
        for k in range(n):
            u = plan_thrust(sol, (k + 0.5) * dt)[0]
            vel = vel + u * dt
            speed = np.hypot(*vel)
            if speed > p.pursuer_max_speed:
                vel *= p.pursuer_max_speed / speed
            pos = pos + vel * dt
        w = p.evader_max_speed * np.array([np.cos(sol.evader_heading), np.sin(sol.evader_heading)])
        target = x[4:6] + w * sol.capture_time
        assert np.hypot(*(pos - target)) <= p.capture_radius + 2e-3


def test_bad_input_is_refused():
    p = GameParams()
    x = SCENARIOS["II"].initial_state
    with pytest.raises(ValueError, match="evader_velocity"):
        intercept(x, [1.0, 0.0], p)  # above v̄E
    with pytest.raises(ValueError, match="evader_velocity"):
        intercept(x, [np.nan, 0.0], p)
    with pytest.raises(ValueError):
        straight_line_value(np.array([0.0, 0.0, 3.0, 0.0, 1.0, 1.0]), p)  # above the cap
    with pytest.raises(ValueError, match="horizon"):
        reachable_support([[0.0, 0.0]], 0.0, -1.0, p)


def test_above_the_coarser_bound_proved_without_the_solver():
    """:func:`baselines.guarantee.straight_line_lower_bound` relaxes the reachable set to an
    outer bound of its support function and sphere-traces 96 lines: a lower bound of ``V_r``
    proved with no part of this solver."""
    from baselines.guarantee import straight_line_lower_bound

    p = GameParams()
    rng = np.random.default_rng(11)
    x = np.stack([_state(rng, p, near=i % 2 == 0) for i in range(40)])
    exact = straight_line_value(x, p).capture_time
    bound = straight_line_lower_bound(x, p)
    assert np.all(bound <= exact * (1.0 + 1e-9))
    assert np.median(bound / exact) > 0.9  # the bound is not vacuous


def test_the_feedback_grid_is_above_the_straight_line_value():
    """``W >= V_r`` (the evader may commit to its best line): the shipped default grid's upper
    reading is at least the exact straight-line value less the grid's own error indicator, its
    bracket width (measured: at most 0.006 s below, 10 s from capture), wherever the value is
    continuous. At a fold (the evader's best line grazes a flyby: turned by 1e-3 rad the other
    way it is met at once) the grid blurs the jump and reads lower, by 0.4 s on one of these
    states; :func:`baselines.truth.game_value` clips the grid to ``V_r`` there."""
    from baselines.hji import feedback_value, grid_for, grid_range
    from pe_env import core

    p = GameParams()
    grid = grid_for(p)
    rng = np.random.default_rng(12)
    x = core.sample_initial_states(rng, p, 300)
    x = x[np.hypot(x[:, 4] - x[:, 0], x[:, 5] - x[:, 1]) <= grid_range(grid, p)]
    assert len(x) > 100
    fv = feedback_value(x, p, grid)
    sol = straight_line_value(x, p)
    exact = sol.capture_time
    turned = [
        intercept(x, p.evader_max_speed * np.stack([np.cos(h), np.sin(h)], 1), p).capture_time
        for h in (sol.evader_heading - 1e-3, sol.evader_heading + 1e-3)
    ]
    fold = np.minimum(*turned) < exact - 0.1
    assert fold.sum() < 0.1 * len(x)
    smooth = ~fold
    lower, upper = np.atleast_1d(fv.lower)[smooth], np.atleast_1d(fv.upper)[smooth]
    assert np.all(upper + (upper - lower) >= exact[smooth])
    assert np.mean(upper >= exact[smooth]) > 0.95


def test_a_row_is_solved_alike_alone_and_in_a_batch():
    """Each row's roots start from guesses of its own earlier paths only: a state's value,
    heading and plan are the same, to the bit, alone and in a batch shared over threads (the
    sample holds folds, flybys and tail chases)."""
    from pe_env import core

    p = GameParams()
    rng = np.random.default_rng(13)
    x = core.sample_initial_states(rng, p, 300)
    speed = p.pursuer_max_speed * np.where(rng.random(300) < 0.3, 1.0, np.sqrt(rng.random(300)))
    angle = rng.uniform(-np.pi, np.pi, 300)
    x[:, 2:4] = speed[:, None] * np.stack([np.cos(angle), np.sin(angle)], 1)
    batch = straight_line_value(x, p)
    turn = np.angle(np.exp(1j * (batch.evader_heading - batch.direction)))
    assert np.any(np.abs(turn) > 1e-9)  # folds among them
    for i in range(len(x)):
        alone = straight_line_value(x[i], p)
        assert alone.capture_time == batch.capture_time[i]
        assert alone.evader_heading == batch.evader_heading[i]
        assert np.array_equal(alone.plan[0], batch.plan[i])


def test_the_slide_duration_rate_is_its_derivative():
    """The slide's end is found by Newton with ``dT/dθT`` from the implicit derivative of the
    entry angle's equation: it matches central differences of the path's duration, and the
    support grows at the terminal speed along ``d`` (``dX = cos θT dT``)."""
    from baselines import straight_line as sl

    rng = np.random.default_rng(14)
    checked = 0
    for _ in range(2000):
        speed = 1.0 if rng.random() < 0.3 else np.sqrt(rng.random())
        beta = rng.uniform(0.0, np.pi)
        a0, b = speed * np.cos(beta), speed * np.sin(beta)
        on_cap = speed >= 1.0 - 1e-12
        th_t = rng.uniform(0.0, 1.2)
        rate, _ = sl._duration_rate(th_t, sl._path(th_t, a0, b, on_cap)[3], a0, b, on_cap)
        if not np.isfinite(rate):
            continue
        h = 1e-6
        hi, lo = sl._path(th_t + h, a0, b, on_cap), sl._path(th_t - h, a0, b, on_cap)
        dt = (hi[0] - lo[0]) / (2.0 * h)
        assert abs(dt - rate) <= 1e-7 * (1.0 + abs(rate))
        assert abs((hi[1] - lo[1]) / (2.0 * h) - np.cos(th_t) * dt) <= 1e-7 * (1.0 + abs(dt))
        checked += 1
    assert checked > 500


def test_the_chain_ends_where_every_interval_taken_in_turn_ends_it():
    """The chain of the scanned intervals takes them greatest first and skips those that start
    after its level: its end is the least level that no interval starting before it passes, as
    taking every interval in turn until none moves it finds (lines met in a flyby and not)."""
    from baselines import straight_line as sl

    rng = np.random.default_rng(15)
    p = GameParams(capture_radius=0.2)
    checked = 0
    for _ in range(200):
        x = np.zeros(6)
        speed = 1.0 if rng.random() < 0.3 else np.sqrt(rng.random())
        a = rng.uniform(-np.pi, np.pi, 3)
        x[2:4] = speed * np.array([np.cos(a[0]), np.sin(a[0])])
        x[4:6] = rng.uniform(0.2, 2.0) * np.array([np.cos(a[1]), np.sin(a[1])])
        w = 0.25 * np.array([np.cos(a[2]), np.sin(a[2])])
        r = 0.2 * p.pursuer_max_accel / p.pursuer_max_speed**2
        args = (x[2], x[3], x[4], x[5], w[0], w[1])
        m = 24
        grid = np.empty((m, 4))
        grid[:, 0] = np.arctan2(x[5], x[4]) + 2.0 * np.pi * np.arange(m) / m
        grid[:, 1] = grid[:, 3] = np.nan
        grid[:, 2] = [sl._upper(al, *args, r) for al in grid[:, 0]]
        starts = np.full(m, np.nan)
        level, j = sl._chain(0.0, np.inf, grid, starts, *args, r, np.zeros(sl._PLAN))
        taus = [sl._tau(al, *args, r, np.zeros(sl._PLAN))[0] for al in grid[:, 0]]
        firsts = [sl._first_root(*sl._frame(al, *args), r) for al in grid[:, 0]]
        end, moved = 0.0, True
        while moved:
            moved = False
            for t, a0 in zip(taus, firsts, strict=True):
                if a0 < end < t:
                    end, moved = t, True
        assert abs(level - end) <= 1e-14 * (1.0 + end)
        assert (j < 0) == (end == 0.0)
        checked += end > 0.0
    assert checked > 50
