"""Kick-starting from a teacher (:mod:`training.imitation`): the demonstrations' labels and
returns, the supervised fit, the settings, and the training script's ``pretrain`` entry."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from pe_env import GameParams
from pe_env.vector_env import make_sb3_vec_env
from tests.training._tiny import TINY
from training import imitation, train
from training.common import make_opponent

PARAMS = GameParams()
DT = 0.05


def _env(seed: int = 0):
    return make_sb3_vec_env(6, "pursuer", "straight", seed=seed, params=PARAMS, dt=DT, max_time=8.0)


def test_returns_are_minus_the_time_left_to_capture() -> None:
    """Unshaped rewards sum to minus the time, so with gamma 1 a state's return is minus the time
    from it to its episode's capture: checked against a second, identically seeded env played
    by hand with the same (noise-free) teacher, reading the times from its infos."""
    teacher = make_opponent("pure_pursuit", "pursuer", PARAMS, DT)
    samples = 6 * 200
    demos = imitation.collect(_env(), teacher, samples, 1.0, np.random.default_rng(0))
    assert len(demos) == samples and demos.observations.shape == (samples, 4)

    env = _env()
    obs = env.reset()
    games = env.venv.games
    elapsed = np.zeros(6)
    times = np.empty((200, 6))
    ends: list[list[tuple[int, float | None]]] = [[] for _ in range(6)]
    for k in range(200):
        times[k] = elapsed
        np.testing.assert_array_equal(obs, demos.observations[6 * k : 6 * k + 6])
        action = teacher.act(games.states)
        np.testing.assert_array_equal(action, demos.actions[6 * k : 6 * k + 6])
        obs, _, done, infos = env.step(action.astype(np.float32))
        for i in range(6):
            if done[i]:
                ends[i].append((k, infos[i]["capture_time"]))
                elapsed[i] = 0.0
            else:
                elapsed[i] = infos[i]["time"]
    returns = demos.returns.reshape(200, 6)
    known = demos.has_return.reshape(200, 6)
    checked = 0
    for i in range(6):
        start = 0
        for end, capture_time in ends[i]:
            rows = slice(start, end + 1)
            if capture_time is None:  # cut by the time limit: no return
                assert not known[rows, i].any()
            else:
                assert known[rows, i].all()
                np.testing.assert_allclose(
                    returns[rows, i], -(capture_time - times[rows, i]), rtol=0, atol=1e-5
                )
                checked += end + 1 - start
            start = end + 1
        assert not known[start:, i].any()  # the episode still running at the end
    assert checked > 200


def test_fit_moves_the_policy_mean_to_the_labels() -> None:
    """Labels a fresh model does not produce (the unit vector to the evader, rotated by 90
    degrees): after the fit its mean action is close to them on states it did not see."""
    env = _env()
    config = train.load_config("pursuer", overrides=train.parse_overrides(TINY))
    model = train.build_model(config, env, 0, None)
    rng = np.random.default_rng(1)

    def labelled(n: int) -> imitation.Demonstrations:
        d = rng.uniform(-5.0, 5.0, (n, 2))
        v = rng.uniform(-1.0, 1.0, (n, 2))
        obs = np.concatenate([d, v], axis=1).astype(np.float32)
        u = d / np.linalg.norm(d, axis=1, keepdims=True)
        labels = np.stack([-u[:, 1], u[:, 0]], axis=1)
        return imitation.Demonstrations(obs, labels, -np.linalg.norm(d, axis=1), np.ones(n, bool))

    def mse(demos: imitation.Demonstrations) -> float:
        mean, _ = model.predict(demos.observations, deterministic=True)
        return float(np.mean((np.clip(mean, -1, 1) - demos.actions) ** 2))

    train_set, test_set = labelled(4000), labelled(500)
    before = mse(test_set)
    losses = imitation.fit(model, train_set, 30, 256, 1e-3, rng)
    after = mse(test_set)
    assert before > 0.3 and after < 0.05, (before, after, losses)
    assert losses["value_mse"] < 1.0


@pytest.mark.parametrize(
    ("entry", "match"),
    [
        ({"rounds": 0}, "pretrain.rounds"),
        ({"samples": 2.5}, "pretrain.samples"),
        ({"noise": -1}, "pretrain.noise"),
        ({"learning_rate": 0}, "pretrain.learning_rate"),
        ({"teachr": "expert"}, "unknown keys"),
        ("expert", "mapping"),
    ],
)
def test_bad_pretrain_settings_are_clear(entry: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        imitation.check_pretrain(entry)


def test_training_script_pretrains_a_fresh_model(tmp_path: Path) -> None:
    run_dir = tmp_path / "r"
    entry = "pretrain={teacher: pure_pursuit, samples: 256, rounds: 2, epochs: 2}"
    args = ["--role", "pursuer", "--run-dir", str(run_dir), "--no-progress"]
    assert train.main([*args, "--set", *TINY, "n_timesteps=1024", entry]) == 0
    record = json.loads((run_dir / "pretrain.json").read_text())
    assert [r["samples"] for r in record["rounds"]] == [256, 512]
    assert record["settings"]["teacher"] == "pure_pursuit"
    assert (run_dir / "final.zip").exists()
    # the kick-started policy is validated before PPO starts: the curve's first row
    curve = train.read_curve(run_dir / "curve.csv")
    assert [row["timesteps"] for row in curve] == [0, 1024]
    with pytest.raises(SystemExit, match=r"setting pretrain\.rounds"):
        train.main([*args, "--set", *TINY, "pretrain={rounds: 0}"])
