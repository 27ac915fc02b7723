"""The ecosystem's own API checkers: PettingZoo (parallel and AEC), Gymnasium and SB3."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings

os.environ["SDL_VIDEODRIVER"] = "dummy"  # check_env also makes the envs in "human" mode

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test
from pettingzoo.test.state_test import test_parallel_env as pettingzoo_state_test
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import pe_env
from pe_env import GameParams, pursuit_evasion_v1

PARAMS = GameParams(capture_radius=0.05)


def _strict():
    """Warnings are errors, except PettingZoo's advice to name agents ``<descriptor>_<number>``
    (the agents are "pursuer" and "evader" by design)."""
    warnings.simplefilter("error")
    warnings.filterwarnings("ignore", message="We recommend agents to be named")


def test_parallel_api_test():
    with warnings.catch_warnings():
        _strict()
        parallel_api_test(pursuit_evasion_v1.parallel_env(params=PARAMS), num_cycles=1000)
        # Short episodes so that both episode ends are exercised.
        parallel_api_test(pe_env.parallel_env(params=PARAMS, dt=0.1, max_time=2.0), num_cycles=100)


def test_parallel_seed_test():
    with warnings.catch_warnings():
        _strict()
        parallel_seed_test(lambda: pe_env.parallel_env(params=PARAMS))


def test_aec_api_test_and_seed_test():
    with warnings.catch_warnings():
        _strict()
        api_test(pursuit_evasion_v1.env(params=PARAMS), num_cycles=1000)
        api_test(pe_env.env(params=PARAMS, dt=0.1, max_time=1.0), num_cycles=100)
        seed_test(lambda: pe_env.env(params=PARAMS), num_cycles=200)
        raw = pursuit_evasion_v1.raw_env(params=PARAMS)
        assert raw.metadata["name"] == "pursuit_evasion_v1"


def test_pettingzoo_state_test():
    with warnings.catch_warnings():
        _strict()
        pettingzoo_state_test(pe_env.parallel_env(params=PARAMS))


@pytest.mark.parametrize("env_id", ["pe_env/Pursuer-v1", "pe_env/Evader-v1"])
@pytest.mark.parametrize("opponent", ["straight", "random"])
def test_gymnasium_and_sb3_check_env(env_id, opponent):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id, opponent=opponent, params=PARAMS)
        check_env(env.unwrapped)  # also makes the env in each render mode and closes it twice
        sb3_check_env(env.unwrapped)
        env.close()


@pytest.mark.parametrize("env_id", ["pe_env:pe_env/Pursuer-v1", "pe_env/Evader-v1"])
def test_gymnasium_make(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    assert obs in env.observation_space
    obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
    assert obs in env.observation_space
    assert isinstance(reward, float) and terminated is False and truncated is False
    assert env.spec.max_episode_steps is None
    env.close()


def test_make_with_module_prefix_and_import_hygiene_in_a_fresh_interpreter():
    """``gymnasium.make("pe_env:...")`` imports the package itself; importing it pulls in no
    rendering library."""
    code = (
        "import sys, gymnasium\n"
        "env = gymnasium.make('pe_env:pe_env/Pursuer-v1')\n"
        "env.reset(seed=0)\n"
        "bad = [m for m in ('pygame', 'matplotlib', 'torch') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_readme_quickstart_runs():
    """The README's quickstart code blocks run as printed."""
    import re
    from pathlib import Path

    readme = (Path(__file__).parents[1] / "README.md").read_text(encoding="utf-8")
    quickstart = readme.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", quickstart, flags=re.S)
    assert len(blocks) >= 2
    namespace: dict = {}
    for block in blocks:
        exec(block, namespace)
    assert namespace["infos"]["pursuer"]["capture_time"] is not None


def test_sb3_ppo_smoke_run():
    """A few PPO updates through Monitor and DummyVecEnv (infos carry None before capture)."""
    from stable_baselines3 import PPO

    env = gym.make("pe_env/Evader-v1", opponent="straight", params=PARAMS, dt=0.1, max_time=3.0)
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=1, device="cpu", seed=0)
    model.learn(128)
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.shape == action.shape
