"""The Gymnasium role environments and the opponent registry."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence

import pe_env
from pe_env import SCENARIOS, EvaderEnv, GameParams, PursuerEnv, parallel_env
from pe_env.policy import (
    RandomPolicy,
    StraightPolicy,
    make_policy,
    register_opponent,
    registered_opponents,
)

PARAMS = GameParams(capture_radius=0.05)
FAR = [0.0, 0.0, 0.0, 0.0, 9.0, 0.0]


class Recorder:
    """A policy object that stands still and records what it is given."""

    def __init__(self):
        self.resets, self.states = [], []

    def reset(self, states, mask=None):
        self.resets.append(np.array(states))

    def act(self, states):
        self.states.append(np.array(states))
        return np.zeros(2)


class Constant(Recorder):
    def __init__(self, action):
        super().__init__()
        self.action = action

    def act(self, states):
        super().act(states)
        return self.action


def test_opponent_object_is_reset_with_the_raw_state_and_acts_on_raw_states():
    opponent = Recorder()
    env = PursuerEnv(opponent=opponent, params=PARAMS)
    env.reset(options={"state": [1.0, 2.0, 0.1, 0.2, 5.0, 6.0]})
    np.testing.assert_array_equal(opponent.resets[-1], [1.0, 2.0, 0.1, 0.2, 5.0, 6.0])
    before = env.state()
    env.step(np.array([1.0, 0.0], dtype=np.float32))
    np.testing.assert_array_equal(opponent.states[-1], before)
    assert env.opponent is opponent


def test_pursuer_env_matches_the_parallel_env_step_for_step():
    """The role env holds a parallel env: same seed, same opponent actions, same everything."""
    env = PursuerEnv(opponent="straight", params=PARAMS, dt=0.05, max_time=3.0)
    penv = parallel_env(params=PARAMS, dt=0.05, max_time=3.0)
    straight = StraightPolicy(PARAMS)
    obs, _ = env.reset(seed=11)
    pobs, _ = penv.reset(seed=11)
    np.testing.assert_array_equal(obs, pobs["pursuer"])
    straight.reset(penv.state())
    rng = np.random.default_rng(0)
    while penv.agents:
        action = rng.uniform(-1, 1, 2)
        step = env.step(action)
        pstep = penv.step({"pursuer": action, "evader": straight.act(penv.state())})
        assert data_equivalence(step, tuple(part["pursuer"] for part in pstep), exact=True)
    assert step[3] is True  # truncated at max_time
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


def test_evader_rewards_truncation_and_infos():
    env = EvaderEnv(opponent=Constant(np.zeros(2)), params=PARAMS, dt=0.1, max_time=0.5)
    env.reset(options={"state": FAR})
    total = 0.0
    for k in range(5):
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
        total += reward
        assert reward == pytest.approx(0.1) and not terminated
        assert truncated == (k == 4)
    assert total == pytest.approx(0.5)
    assert info == {"time": pytest.approx(0.5), "captured": False, "capture_time": None}
    assert env.params == PARAMS


def test_pursuer_return_is_minus_the_capture_time():
    env = PursuerEnv(opponent=Constant(np.zeros(2)), params=PARAMS, dt=0.01)
    env.reset(options={"state": [0.0, 0.0, 0.0, 0.0, 1.0, 0.0]})
    rewards = []
    terminated = False
    while not terminated:
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
        rewards.append(reward)
        assert not truncated
    expected = math.sqrt(2.0 * (1.0 - PARAMS.capture_radius))
    assert info["capture_time"] == pytest.approx(expected, abs=1e-9)
    assert sum(rewards) == -info["capture_time"]


def test_bad_learner_and_opponent_actions_raise_and_change_nothing():
    env = PursuerEnv(opponent="straight", params=PARAMS)
    env.reset(seed=0)
    before = env.state()
    for bad in ([np.nan, 0.0], [0.0, np.inf], [0.0, 0.0, 0.0]):
        with pytest.raises(ValueError, match="pursuer"):
            env.step(np.array(bad))
    np.testing.assert_array_equal(env.state(), before)

    env = PursuerEnv(opponent=Constant(np.array([np.nan, 0.0])), params=PARAMS)
    env.reset(seed=0)
    before = env.state()
    with pytest.raises(ValueError, match="evader \\(opponent policy\\)"):
        env.step(np.zeros(2))
    np.testing.assert_array_equal(env.state(), before)
    with pytest.raises(RuntimeError, match="reset"):
        PursuerEnv(params=PARAMS).step(np.zeros(2))


def test_random_opponent_is_deterministic_under_reset_seed():
    def run(seed):
        env = EvaderEnv(opponent="random", params=PARAMS, dt=0.1, max_time=3.0)
        out = [env.reset(seed=seed)]
        while True:
            out.append((env.step(np.array([0.0, 1.0])), env.state()))
            if out[-1][0][2] or out[-1][0][3]:
                return out

    assert data_equivalence(run(5), run(5), exact=True)
    assert not data_equivalence(run(5), run(6), exact=True)
    # Reseeding the same env replays the episode too.
    env = PursuerEnv(opponent="random", params=PARAMS)
    env.reset(seed=2)
    first = [env.step(np.zeros(2))[0] for _ in range(5)]
    env.reset(seed=2)
    np.testing.assert_array_equal(first, [env.step(np.zeros(2))[0] for _ in range(5)])


def test_straight_opponents_keep_the_line_of_sight_at_reset():
    state = np.array([1.0, 1.0, 0.0, 0.0, 4.0, 5.0])
    for role in ("pursuer", "evader"):
        policy = make_policy("straight", role, PARAMS)
        policy.reset(state)
        np.testing.assert_allclose(policy.act(state), [0.6, 0.8])
        moved = state + np.array([0, 0, 0, 0, -7.0, 0.0])
        np.testing.assert_allclose(policy.act(moved), [0.6, 0.8])  # fixed at reset
    batch = np.stack([state, np.zeros(6)])
    np.testing.assert_allclose(StraightPolicy().act(batch), [[0.6, 0.8], [1.0, 0.0]])

    env = PursuerEnv(opponent="straight", params=PARAMS, dt=0.1)
    env.reset(options={"state": state})
    env.step(np.zeros(2))
    np.testing.assert_allclose(env.state()[4:6], [4.0 + 0.03, 5.0 + 0.04])


def test_random_policy_draws_in_the_unit_disk_in_both_shapes():
    policy = RandomPolicy(seed=0)
    batch = policy.act(np.zeros((1000, 6)))
    assert batch.shape == (1000, 2)
    assert np.linalg.norm(batch, axis=1).max() <= 1.0
    assert np.linalg.norm(batch, axis=1).mean() == pytest.approx(2 / 3, abs=0.03)
    assert policy.act(np.zeros(6)).shape == (2,)
    policy.seed(1)
    first = policy.act(np.zeros(6))
    policy.seed(1)
    np.testing.assert_array_equal(policy.act(np.zeros(6)), first)


def test_registry_names_errors_and_lazy_imports():
    assert {
        "random",
        "straight",
        "paper_replanned",
        "paper_open_loop",
        "pure_pursuit",
        "pure_evasion",
    } <= set(registered_opponents())
    with pytest.raises(ValueError, match=r"'nashh' \(did you mean 'paper_replanned'\?\)"):
        PursuerEnv(opponent="nashh")
    with pytest.raises(ValueError, match="no evader policy"):
        make_policy("pure_pursuit", "evader", PARAMS)
    with pytest.raises(ValueError, match="no pursuer policy"):
        make_policy("pure_evasion", "pursuer", PARAMS)
    with pytest.raises(TypeError, match="act"):
        PursuerEnv(opponent=object())
    with pytest.raises(TypeError, match=r"instance, e.g. StraightPolicy\(params\)"):
        PursuerEnv(opponent=StraightPolicy)
    with pytest.raises(ValueError, match="role"):
        make_policy("random", "referee", PARAMS)

    register_opponent("ghost", "pe_env_no_such_module:Ghost", None)
    try:
        with pytest.raises(ImportError, match=r"'ghost'.*pe_env_no_such_module"):
            EvaderEnv(opponent="ghost")
    finally:
        pe_env.policy._REGISTRY.pop("ghost")
    with pytest.raises(ValueError, match="module:attr"):
        register_opponent("bad", "no colon here", None)


def test_registered_factory_gets_params_dt_and_kwargs():
    seen = {}

    def factory(params, **kwargs):
        seen.update(params=params, **kwargs)
        return Recorder()

    register_opponent("recorded", "pe_env.policy:StraightPolicy", factory)
    try:
        env = PursuerEnv(opponent="recorded", params=PARAMS, dt=0.02, opponent_kwargs={"k": 3})
        assert seen == {"params": PARAMS, "dt": 0.02, "k": 3}
        EvaderEnv(opponent="recorded", params=PARAMS)  # lazy "module:attr" resolution
        # A scenario switches the bounds: the named opponent is rebuilt for them.
        env.reset(options={"scenario": "II"})
        assert seen["params"] == SCENARIOS["II"].params.replace(capture_radius=0.05)
        assert env.params == seen["params"]
    finally:
        pe_env.policy._REGISTRY.pop("recorded")


def test_factories_without_dt_are_called_without_it():
    class ParamsOnly(Recorder):
        def __init__(self, params):
            super().__init__()
            self.params = params

    register_opponent("params_only", ParamsOnly, lambda params: ParamsOnly(params))
    try:
        assert PursuerEnv(opponent="params_only", params=PARAMS).opponent.params == PARAMS
        assert EvaderEnv(opponent="params_only", params=PARAMS).opponent.params == PARAMS
        with pytest.raises(TypeError):
            make_policy("params_only", "pursuer", PARAMS, seed=1)  # other kwargs are not dropped
    finally:
        pe_env.policy._REGISTRY.pop("params_only")


def test_make_policy_returns_objects_as_given():
    policy = Recorder()
    assert make_policy(policy, "evader", PARAMS, dt=0.01) is policy


def test_role_env_through_gymnasium_make_exposes_params_and_state():
    env = gym.make("pe_env/Evader-v0", opponent="straight", params=PARAMS, max_time=1.0)
    env.reset(options={"state": FAR})
    assert env.unwrapped.params == PARAMS
    np.testing.assert_array_equal(env.unwrapped.state(), FAR)
    steps = 0
    while True:
        *_, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        if terminated or truncated:
            break
    assert truncated and steps == 100
