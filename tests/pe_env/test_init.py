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


def test_import_leaves_the_compiled_kernels_to_the_first_step():
    """``import pe_env`` does not import numba (about 0.4 s); the first step does, and its
    kernels, compiled or loaded from numba's cache, give the scalar path's bits."""
    code = (
        "import sys\n"
        "import pe_env\n"
        "from pe_env import GameParams, core\n"
        "assert 'numba' not in sys.modules and 'pe_env._kernels' not in sys.modules\n"
        "state = (0.0, 0.0, 2.0, 0.0, 5.0, 1.0)\n"
        "one = core.transition_one(state, (0.6, 0.8), (1.0, 1.0), 0.1, GameParams())\n"
        "assert 'numba' in sys.modules\n"
        "batch = core.transition([state], [(0.6, 0.8)], [(1.0, 1.0)], 0.1, GameParams())\n"
        "assert tuple(batch.state[0].tolist()) == one[0], (batch.state[0], one[0])\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
