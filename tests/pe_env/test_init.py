"""The package's registrations (:mod:`pe_env`): ``gymnasium.make`` of the registered ids, with and
without the module prefix, and what importing it pulls in."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import pytest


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
