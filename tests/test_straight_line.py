"""The straight-line game against an independent convex program (``tests/reference``).

Against an evader committed to a line, the earliest capture by the capped double integrator is a
second-order cone program over piecewise-constant thrust (``straight_line_socp``). Where the
pursuer never reaches its cap, bang-coast (:func:`baselines.intercept.first_reach`) is exact and
the two agree; where it does, a pursuer that keeps thrusting on its cap and turns captures
sooner, so the paper's case-2 value is not the straight-line value of the env's dynamics.
"""

from __future__ import annotations

import numpy as np
import pytest

from baselines.intercept import first_reach
from baselines.nash import solve, time_to_max_speed
from pe_env import SCENARIOS, GameParams

cvxpy = pytest.importorskip("cvxpy")
from tests.reference.straight_line_socp import earliest_capture  # noqa: E402

PARAMS = GameParams(capture_radius=1e-6)  # next to point capture (first_reach's game)


def _case_one_states(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Slow pursuers, near evaders: the interception comes before the cap."""
    rng = np.random.default_rng(seed)
    states = np.zeros((n, 6))
    angle = rng.uniform(-np.pi, np.pi, (n, 3))
    states[:, 2:4] = 0.2 * np.stack([np.cos(angle[:, 0]), np.sin(angle[:, 0])], 1)
    states[:, 4:6] = rng.uniform(1.0, 1.5, (n, 1)) * np.stack(
        [np.cos(angle[:, 1]), np.sin(angle[:, 1])], 1
    )
    w = PARAMS.evader_max_speed * np.stack([np.cos(angle[:, 2]), np.sin(angle[:, 2])], 1)
    return states, w


def test_bang_coast_is_the_earliest_capture_where_the_cap_is_out_of_reach():
    states, w = _case_one_states(4, seed=0)
    time, heading = first_reach(states, w, PARAMS)
    assert np.all(time < time_to_max_speed(states[:, 2:4], heading, PARAMS))  # case 1
    for x, wi, t in zip(states, w, time, strict=True):
        assert earliest_capture(x, wi, PARAMS, n_steps=100, scan=0.1) == pytest.approx(t, abs=1e-4)


def test_on_the_cap_a_turning_pursuer_beats_bang_coast_on_scenario_ii_nash_line():
    """The known answer: the paper's Nash line of Scenario II, radius 0.01, is first reachable at
    5.329 s (200 steps; 5.32903 at 100, 5.32895 at 400), against bang-coast's 5.4073 s at point
    capture (about 5.401 s at 0.01)."""
    sc = SCENARIOS["II"]
    x = sc.initial_state
    heading = float(solve(x, sc.params).evader_heading)  # the paper's point-capture Nash line
    w = sc.params.evader_max_speed * np.array([np.cos(heading), np.sin(heading)])
    params = sc.params.replace(capture_radius=0.01)
    exact = earliest_capture(x, w, params, n_steps=200, scan=0.1)
    assert exact == pytest.approx(5.329, abs=1e-3)
    bang_coast, _ = first_reach(x[None], w[None], sc.params)  # point capture: 5.4073
    assert exact < 0.99 * float(bang_coast[0])  # more than 1% sooner than the paper's V
