"""Policies used by hand, in a user's own loop, play as they do through the registered names.

A policy that estimates the evader's motion needs ``dt`` and says so; a policy object reused for
a second episode without ``reset``, or fed the canonical states of the observations, acts as a
fresh one on the raw states; the loop of the README gives the registered rollout's numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.guidance import InterceptGuidance
from baselines.policies import GovernedNashPursuer, NashPursuer, PureEvasion
from pe_env.core import observe, state_from_observation, transition
from pe_env.params import SCENARIOS
from pe_env.rollout import batch_rollout
from tests._common import DEFAULT_GAME as PARAMS  # Scenario II's bounds, capture radius 0.2
from tests._common import DT
from tests._common import X0_II as X0


def _play(pursuer, evader, x0, *, canonical=False, reset=True, max_time=30.0):
    """The by-hand loop: the policies act, :func:`pe_env.core.transition` steps the game."""
    x = np.asarray(x0, dtype=np.float64).reshape(1, 6)
    if reset:
        pursuer.reset(x)
        evader.reset(x)
    t = 0.0
    for _ in range(round(max_time / DT)):
        seen = state_from_observation(observe(x)) if canonical else x
        step = transition(x, pursuer.act(seen), evader.act(x), DT, PARAMS)
        x, t = step.state, t + float(step.elapsed[0])
        if step.captured[0]:
            return t
    return math.inf


@pytest.mark.parametrize("cls", [NashPursuer, GovernedNashPursuer, InterceptGuidance])
def test_a_policy_that_needs_dt_requires_it(cls):
    with pytest.raises(TypeError, match="needs dt"):
        cls(PARAMS)
    with pytest.raises(ValueError, match="dt must be"):
        cls(PARAMS, dt=-0.01)


@pytest.mark.parametrize("name", ["paper_replanned", "paper_governed", "guidance"])
def test_the_by_hand_loop_gives_the_registered_rollouts_time(name):
    from pe_env.policy import make_policy

    registered = batch_rollout(PARAMS, name, "pure_evasion", X0[None], dt=DT, max_time=30.0)
    by_hand = _play(make_policy(name, "pursuer", PARAMS, dt=DT), PureEvasion(PARAMS), X0)
    assert math.isfinite(by_hand)
    assert by_hand == pytest.approx(float(registered.capture_time[0]), abs=1e-9)


@pytest.mark.parametrize("cls", [NashPursuer, InterceptGuidance])
def test_canonical_states_act_as_the_raw_states(cls):
    raw = _play(cls(PARAMS, dt=DT), PureEvasion(PARAMS), X0)
    canonical = _play(cls(PARAMS, dt=DT), PureEvasion(PARAMS), X0, canonical=True)
    assert math.isfinite(raw)
    assert canonical == pytest.approx(raw, abs=1e-9)


@pytest.mark.parametrize("cls", [NashPursuer, InterceptGuidance])
def test_a_reused_policy_without_reset_plays_a_second_episode_as_a_fresh_one(cls):
    other = np.array([1.0, -2.0, 0.5, 0.3, 6.0, 4.0])
    fresh = _play(cls(PARAMS, dt=DT), PureEvasion(PARAMS), other)
    reused = cls(PARAMS, dt=DT)
    _play(reused, PureEvasion(PARAMS), X0)
    again = _play(reused, PureEvasion(PARAMS), other, reset=False)
    assert math.isfinite(fresh)
    assert again == pytest.approx(fresh, abs=1e-9)


def test_a_truncated_episode_ends_at_max_time_exactly():
    """6000 steps of 0.01 s end at 60.0, not at a running sum of dt (59.99999999999663)."""
    import gymnasium as gym

    import pe_env

    far = [0.0, 0.0, 0.0, 0.0, 1.0e6, 0.0]  # no capture within the time limit
    env = gym.make("pe_env/Evader-v1", opponent="straight", max_time=60.0, max_distance=1e7)
    env.reset(options={"state": far})
    done, info, truncated = False, {}, False
    while not done:
        _, _, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
        done = terminated or truncated
    assert truncated and info["time"] == 60.0
    vec = pe_env.PursuitEvasionVectorEnv(2, "evader", "straight", max_time=60.0, max_distance=1e7)
    vec.reset(options={"state": np.array([far] * 2)})
    for _ in range(6000):
        *_, truncated, infos = vec.step(np.array([[1.0, 0.0]] * 2))
    assert np.all(truncated) and np.all(infos["time"] == 60.0)


def test_point_capture_is_refused_by_envs_and_rollouts_and_taken_by_the_solver():
    import gymnasium as gym

    import pe_env
    from baselines.nash import solve

    paper = SCENARIOS["II"].params  # capture_radius 0: the paper's point capture
    with pytest.raises(ValueError, match="point capture"):
        pe_env.parallel_env(params=paper)
    with pytest.raises(ValueError, match="point capture"):
        gym.make("pe_env/Evader-v1", opponent="paper_replanned", params=paper)
    with pytest.raises(ValueError, match="point capture"):
        batch_rollout(paper, "paper_replanned", "pure_evasion", X0[None], dt=DT)
    assert float(solve(X0, paper).capture_time) == pytest.approx(5.4073, abs=1e-4)
