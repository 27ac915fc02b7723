"""The shared training helpers (:mod:`training.common`): PPO checkpoints (the shipped models, a
corrupt file, atomic saves), PPOPolicy, play_batch against pe_env.rollout, the Nash value table."""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines.nash import value
from pe_env import GameParams, core
from pe_env.rollout import rollout
from tests._common import DEFAULT_GAME, ROOT
from training import train
from training.common import (
    CheckpointError,
    PPOPolicy,
    load_ppo,
    play_batch,
)


def test_shipped_models_load_against_default_envs() -> None:
    import gymnasium as gym

    for role, env_id in (("pursuer", "pe_env/Pursuer-v1"), ("evader", "pe_env/Evader-v1")):
        path = ROOT / "training" / "pretrained" / f"{role}_ppo.zip"
        if not path.exists():
            pytest.skip(f"{path} not shipped")
        env = gym.make(env_id)
        model = load_ppo(path, env=env)  # SB3 checks the spaces against the env's
        obs, _ = env.reset(seed=0)
        action, _ = model.predict(obs, deterministic=True)
        assert env.action_space.contains(action.astype(np.float32))


@pytest.mark.parametrize(("role", "other"), [("pursuer", "evader"), ("evader", "pursuer")])
def test_shipped_agents_record_their_role_and_the_default_game(role: str, other: str) -> None:
    import dataclasses

    path = ROOT / "training" / "pretrained" / f"{role}_ppo.zip"
    if not path.exists():
        pytest.skip(f"{path} not shipped")
    model = load_ppo(path)
    assert model.pe_env["role"] == role
    assert model.pe_env["params"] == dataclasses.asdict(DEFAULT_GAME)
    with pytest.raises(ValueError, match=f"trained as the {role}"):
        PPOPolicy(path, other)


def test_corrupt_checkpoint_gives_clear_error(tiny_run: Path, tmp_path: Path) -> None:
    good = tiny_run / "ckpt_0000003072.zip"
    bad = tmp_path / "ckpt_0000003072.zip"
    data = good.read_bytes()
    bad.write_bytes(data[: len(data) // 2])  # truncated mid-write
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        load_ppo(bad)
    garbage = tmp_path / "garbage.zip"
    garbage.write_bytes(b"not a zip at all")
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        load_ppo(garbage)
    with pytest.raises(CheckpointError, match="does not exist"):
        load_ppo(tmp_path / "missing.zip")
    # through the command: exit code 2, nothing written beside the bad file
    (tmp_path / "run.json").write_text((tiny_run / "run.json").read_text())
    listing = sorted(p.name for p in tmp_path.iterdir())
    assert train.main(["--resume", str(bad), "--no-progress"]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == listing


def test_play_batch_equals_rollout(tiny_run: Path) -> None:
    states = core.sample_initial_states(np.random.default_rng(11), DEFAULT_GAME, 5)
    for pursuer, evader in (("guidance", "paper_open_loop"), ("pure_pursuit", "pure_evasion")):
        batch = play_batch(pursuer, evader, states, DEFAULT_GAME, 0.01, 8.0)
        single = [rollout(DEFAULT_GAME, pursuer, evader, s, 0.01, 8.0).capture_time for s in states]
        np.testing.assert_array_equal(batch.capture_time, single)
    # memoryless pairs drop ended games from the batch: the games stay the same to the bit
    wide = GameParams(capture_radius=0.8)
    states = core.sample_initial_states(np.random.default_rng(12), wide, 8)
    batch = play_batch("pure_pursuit", "pure_evasion", states, wide, 0.01, 8.0)
    single = [
        rollout(wide, "pure_pursuit", "pure_evasion", s, 0.01, 8.0).capture_time for s in states
    ]
    assert 4 <= np.isfinite(batch.capture_time).sum() < 8  # half end early, the rest go on
    np.testing.assert_array_equal(batch.capture_time, single)
    ppo = PPOPolicy(tiny_run / "final.zip", "pursuer")
    batch = play_batch(ppo, "straight", states, DEFAULT_GAME, 0.01, 3.0)
    single = [rollout(DEFAULT_GAME, ppo, "straight", s, 0.01, 3.0).capture_time for s in states]
    assert len(single) == 8
    np.testing.assert_array_equal(batch.capture_time, single)


def test_ppo_policy_matches_model_predict(tiny_run: Path) -> None:
    ppo = PPOPolicy(tiny_run / "final.zip", "pursuer")
    states = core.sample_initial_states(np.random.default_rng(5), DEFAULT_GAME, 32)
    obs = core.observe(states).astype(np.float32)
    expected, _ = ppo.model.predict(obs, deterministic=True)
    # the direct path to the Gaussian head's mean is the one taken, and it is predict's own
    assert ppo._plain_mean
    np.testing.assert_array_equal(ppo.act(states), expected.astype(np.float64))
    ppo._plain_mean = False
    np.testing.assert_array_equal(ppo.act(states), expected.astype(np.float64))


@pytest.mark.parametrize("source", ["straight_line", "paper"])
def test_value_table_is_exact_on_its_grid_and_invariant(source: str) -> None:
    from baselines.straight_line import straight_line_value
    from training.common import NashValueTable, ValueTable

    grid = {"r_max": 12.0, "n_distance": 9, "n_speed": 5, "n_angle": 7}
    table = ValueTable(DEFAULT_GAME, source, **grid)
    rng = np.random.default_rng(8)
    i, j, k = rng.integers(1, 9, 6), rng.integers(0, 5, 6), rng.integers(0, 7, 6)
    r, s, a = table.distance[i], table.speed[j], table.angle[k]
    # grid nodes, rotated by a random angle, reflected (angle -> -angle) and translated
    turn = rng.uniform(-np.pi, np.pi, 6)
    sign = rng.choice([-1.0, 1.0], 6)
    offset = rng.normal(size=(6, 2))
    states = np.zeros((6, 6))
    states[:, 0:2] = offset
    states[:, 2] = s * np.cos(turn + sign * a)
    states[:, 3] = s * np.sin(turn + sign * a)
    states[:, 4:6] = offset + r[:, None] * np.stack([np.cos(turn), np.sin(turn)], axis=1)
    np.testing.assert_allclose(table(states), table.values[i, j, k], rtol=1e-9, atol=1e-9)
    point = DEFAULT_GAME.replace(capture_radius=0.0)  # the table holds the point-capture value
    exact = straight_line_value(states, point).capture_time if source == "straight_line" else None
    want = exact if exact is not None else value(states, point)
    np.testing.assert_allclose(table(states), want, rtol=1e-6, atol=1e-6)
    far = np.array([[0.0, 0.0, 0.0, 0.0, 30.0, 0.0]])  # beyond r_max: the closing speed
    edge = np.array([[0.0, 0.0, 0.0, 0.0, 12.0, 0.0]])
    assert table(far)[0] == pytest.approx(table(edge)[0] + 18.0 / 1.5)
    if source == "paper":
        np.testing.assert_array_equal(NashValueTable(DEFAULT_GAME, **grid).values, table.values)
    else:  # the exact value is never above the paper's (its pursuer may thrust on the cap)
        paper = ValueTable(DEFAULT_GAME, "paper", **grid)
        assert np.all(table.values <= paper.values + 1e-9)
        assert np.any(table.values < paper.values - 1e-3)


def test_a_shaping_setting_names_its_potential() -> None:
    from training.common import SHAPINGS, shaping_potential

    assert set(SHAPINGS) == {
        "none", "line_table", "line_value", "nash_table", "nash_value", "hji_table",
    }  # fmt: skip
    assert shaping_potential("none", DEFAULT_GAME) is None
    states = core.sample_initial_states(np.random.default_rng(3), DEFAULT_GAME, 5)
    solved = shaping_potential("line_value", DEFAULT_GAME)(states)
    tabled = shaping_potential("line_table", DEFAULT_GAME)(states)
    np.testing.assert_allclose(tabled, solved, rtol=0.02)  # the table interpolates the value
    with pytest.raises(ValueError, match="line_table"):
        shaping_potential("exact", DEFAULT_GAME)


def test_the_feedback_potential_is_minus_w_and_extrapolates_beyond_the_grid() -> None:
    from baselines.hji import feedback_value
    from training.common import shaping_potential

    potential = shaping_potential("hji_table", DEFAULT_GAME)
    states = core.sample_initial_states(np.random.default_rng(5), DEFAULT_GAME, 64)
    w = feedback_value(states, DEFAULT_GAME)
    np.testing.assert_allclose(potential(states), -(w.lower + w.upper) / 2, rtol=1e-12)
    # a pursuer about to overshoot at its cap: W (it knows the dodge) far above the close range
    overshoot = np.array([[0.0, 0.0, 2.0, 0.0, 0.6, 0.3]])
    slow = np.array([[0.0, 0.0, 0.3, 0.15, 0.6, 0.3]])
    assert potential(overshoot)[0] < potential(slow)[0] - 1.0
    reach = feedback_value(np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0]), DEFAULT_GAME).grid.rho_max
    edge = np.array([[0.0, 0.0, 0.0, 0.0, reach, 0.0]])
    far = edge + np.array([0.0, 0.0, 0.0, 0.0, 15.0, 0.0])  # beyond: the closing speed
    assert potential(far)[0] == pytest.approx(potential(edge)[0] - 15.0 / 1.5, rel=1e-9)
    with pytest.raises(ValueError, match="grid"):
        shaping_potential("hji_table", DEFAULT_GAME.replace(evader_max_speed=0.4))


def test_atomic_save_leaves_old_file_on_failure(tmp_path: Path, tiny_run: Path) -> None:
    from training.common import save_atomic

    model = load_ppo(tiny_run / "final.zip")
    target = tmp_path / "m.zip"
    save_atomic(model, target)
    original = target.read_bytes()

    class Broken:
        def save(self, f):  # writes half a file, then dies
            f.write(b"PK\x03\x04 half")
            raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        save_atomic(Broken(), target)
    assert target.read_bytes() == original
    assert zipfile.is_zipfile(target)
    assert [p.name for p in tmp_path.iterdir()] == ["m.zip"]
    os.remove(target)
