"""The HJI grid's feedback policies (:mod:`baselines.hji.policies`) in the env."""

from __future__ import annotations

import numpy as np

from baselines import hji
from baselines.exploit import random_states
from pe_env import SCENARIOS
from pe_env.rollout import batch_rollout
from tests.baselines.hji._coarse import RADIUS_ONE, needs_numba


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
