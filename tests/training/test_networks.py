"""The line-of-sight policy (:mod:`training.networks`): equivariant actions, invariant values,
and a checkpoint that trains, saves, loads and plays like any other."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

import pe_env  # noqa: F401  (registers the env ids)
from tests.training._tiny import TINY
from training import train
from training.common import PPOPolicy, load_ppo
from training.networks import LineOfSightFeatures, LineOfSightPolicy


def _rotation(theta: float) -> np.ndarray:
    return np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])


def _rotate(obs: np.ndarray, rot: np.ndarray) -> np.ndarray:
    out = obs.copy()
    out[:, :2] = obs[:, :2] @ rot.T
    out[:, 2:] = obs[:, 2:] @ rot.T
    return out.astype(np.float32)


@pytest.fixture(scope="module")
def model():
    config = train.load_config("pursuer", overrides={"policy": "line_of_sight"})
    env = DummyVecEnv([lambda: gym.make("pe_env/Pursuer-v1")])
    m = train.build_model(config, env, seed=0, tb_dir=None)
    torch.manual_seed(0)
    with torch.no_grad():  # weights away from the small initial head, so the test can fail
        for p in m.policy.parameters():
            p.add_(0.5 * torch.randn_like(p))
    return m


def test_the_policy_is_the_line_of_sight_one(model) -> None:
    assert isinstance(model.policy, LineOfSightPolicy)
    assert isinstance(model.policy.features_extractor, LineOfSightFeatures)


def test_mean_action_rotates_with_the_game_and_value_does_not_move(model) -> None:
    rng = np.random.default_rng(1)
    obs = (rng.uniform(-1, 1, (64, 4)) * [4.0, 4.0, 1.4, 1.4]).astype(np.float32)
    policy = model.policy
    with torch.no_grad():
        mean = policy.get_distribution(torch.as_tensor(obs)).distribution.mean.numpy()
        value = policy.predict_values(torch.as_tensor(obs)).numpy()
        for theta in (0.3, 2.0, -2.9):
            rot = _rotation(theta)
            turned = torch.as_tensor(_rotate(obs, rot))
            mean_t = policy.get_distribution(turned).distribution.mean.numpy()
            value_t = policy.predict_values(turned).numpy()
            scale = np.abs(mean).max()
            assert scale > 0.5  # a head that acts
            np.testing.assert_allclose(mean_t, mean @ rot.T, atol=1e-5 * scale)
            np.testing.assert_allclose(value_t, value, rtol=1e-5)
    # a mirror image across the x axis is not a symmetry the network is given: only rotations
    mirrored = obs * np.array([1, -1, 1, -1], np.float32)
    with torch.no_grad():
        mean_m = policy.get_distribution(torch.as_tensor(mirrored)).distribution.mean.numpy()
    assert not np.allclose(mean_m, mean * [1, -1], atol=1e-3)


def test_zero_distance_is_finite(model) -> None:
    obs = np.array([[0.0, 0.0, 1.0, -0.5], [1e-9, 0.0, 0.0, 0.0]], np.float32)
    actions = PPOPolicy(model, "pursuer").act_observations(obs)
    assert np.isfinite(actions).all()


def test_a_line_of_sight_run_saves_loads_and_plays(tmp_path: Path) -> None:
    run_dir = tmp_path / "los"
    args = ["--role", "pursuer", "--run-dir", str(run_dir), "--no-progress", "--set", *TINY]
    assert train.main([*args, "policy=line_of_sight", "n_timesteps=1024"]) == 0
    loaded = load_ppo(run_dir / "final.zip")
    assert isinstance(loaded.policy, LineOfSightPolicy)
    player = PPOPolicy(run_dir / "final.zip", "pursuer")
    states = np.array([[0.0, 0.0, 0.5, 0.0, 3.0, 1.0], [1.0, 2.0, 0.0, -1.0, -2.0, 0.5]])
    direct = player.act(states)
    slow = loaded.predict(
        np.array([[3.0, 1.0, 0.5, 0.0], [-3.0, -1.5, 0.0, -1.0]], np.float32), deterministic=True
    )[0]
    np.testing.assert_allclose(direct, slow, atol=1e-6)
