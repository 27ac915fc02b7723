"""The Gymnasium role environments (:mod:`pe_env.role_env`): one role against an opponent, through
``gymnasium.make``, Gymnasium's and SB3's env checkers and a PPO smoke run."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

from pe_env import EvaderEnv, PursuerEnv, parallel_env
from pe_env.policy import (
    StraightPolicy,
    make_policy,
)
from tests._common import RADIUS_005_GAME as PARAMS
from tests._common import Recorder

FAR = [0.0, 0.0, 0.0, 0.0, 9.0, 0.0]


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


@pytest.mark.parametrize("env_id", ["pe_env/Pursuer-v1", "pe_env/Evader-v1"])
@pytest.mark.parametrize("opponent", ["straight", "random"])
def test_gymnasium_and_sb3_check_env(env_id, opponent):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id, opponent=opponent, params=PARAMS)
        check_env(env.unwrapped)  # also makes the env in each render mode and closes it twice
        sb3_check_env(env.unwrapped)
        env.close()


def test_sb3_ppo_smoke_run():
    """A few PPO updates through Monitor and DummyVecEnv (infos carry None before capture)."""
    from stable_baselines3 import PPO

    env = gym.make("pe_env/Evader-v1", opponent="straight", params=PARAMS, dt=0.1, max_time=3.0)
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=1, device="cpu", seed=0)
    model.learn(128)
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.shape == action.shape
