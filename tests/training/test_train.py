"""PPO training (:mod:`training.train`): tiny end-to-end runs of the real script, checkpoints,
resume, signals, self-play, the opponents and settings, run directories."""

from __future__ import annotations

import csv
import dataclasses
import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines.nash import value
from pe_env import GameParams, core
from tests._common import DEFAULT_GAME, ROOT
from tests.training._tiny import TINY
from training import evaluate, train
from training.common import (
    CheckpointError,
    PPOPolicy,
    checkpoint_paths,
    load_ppo,
)


def test_tiny_run_writes_everything(tiny_run: Path) -> None:
    meta = json.loads((tiny_run / "run.json").read_text())
    assert meta["seed"] == 3 and meta["role"] == "pursuer"
    assert meta["num_timesteps"] == 3072
    assert meta["config"]["n_envs"] == 8  # the override is recorded
    # the last K=2 periodic checkpoints only, named by their timestep
    assert [p.name for p in checkpoint_paths(tiny_run)] == [
        "ckpt_0000002048.zip",
        "ckpt_0000003072.zip",
    ]
    for name in ("best.zip", "final.zip"):
        model = load_ppo(tiny_run / name)
        assert model.num_timesteps > 0
        # the checkpoint records its role and game; the other role refuses it
        assert model.pe_env["role"] == "pursuer"
        assert model.pe_env["params"] == dataclasses.asdict(GameParams(capture_radius=0.2))
        with pytest.raises(ValueError, match="trained as the pursuer"):
            PPOPolicy(tiny_run / name, "evader")
    with open(tiny_run / "curve.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["timesteps"]) for r in rows] == [1024, 2048, 3072]
    for row in rows:
        assert 0.0 <= float(row["capture_rate"]) <= 1.0
        assert float(row["ratio_mean"]) > 0.0
    assert any((tiny_run / "tb").rglob("events.out.tfevents.*"))


def test_resume_continues_counter_and_schedule(tiny_run: Path, tmp_path: Path) -> None:
    import shutil

    run_dir = tmp_path / "resumed"
    shutil.copytree(tiny_run, run_dir)
    (run_dir / "final.zip").unlink()
    before = load_ppo(run_dir / "ckpt_0000002048.zip")
    assert before.num_timesteps == 2048
    rc = train.main(
        [
            "--resume",
            str(run_dir / "ckpt_0000002048.zip"),
            "--no-progress",
            "--set",
            "n_timesteps=4096",
        ]
    )
    assert rc == 0
    after = load_ppo(run_dir / "final.zip")
    assert after.num_timesteps == 4096
    # the linear schedule went on from 2048/4096 to the end: the last update's progress was
    # 1 - 4096/4096 = 0, and the rate there is the schedule's end value
    assert after._current_progress_remaining == pytest.approx(0.0, abs=1e-9)
    assert after.lr_schedule(0.5) == pytest.approx(0.5 * 3e-4)
    with open(run_dir / "curve.csv") as f:
        steps = [int(r["timesteps"]) for r in csv.DictReader(f)]
    assert steps == [1024, 2048, 3072, 3072, 4096]  # the old curve kept, the resumed one appended


def test_sigterm_saves_a_checkpoint(tmp_path: Path) -> None:
    run_dir = tmp_path / "sig"
    overrides = [s for s in TINY if not s.startswith("n_timesteps")]
    overrides += ["n_timesteps=10000000", "shaping=none"]
    cmd = [sys.executable, "-m", "training.train", "--run-dir", str(run_dir), "--no-progress"]
    proc = subprocess.Popen(
        [*cmd, "--set", *overrides], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT
    )
    try:
        deadline = time.monotonic() + 60
        while not (run_dir / "curve.csv").exists():  # training is under way
            assert proc.poll() is None, proc.stdout.read().decode()
            assert time.monotonic() < deadline, "training did not start within 60 s"
            time.sleep(0.2)
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, out.decode()
    latest = checkpoint_paths(run_dir)[-1]
    model = load_ppo(latest)
    assert 1024 <= model.num_timesteps < 10_000_000
    assert latest.name == f"ckpt_{model.num_timesteps:010d}.zip"
    assert not (run_dir / "final.zip").exists()
    assert not [p for p in run_dir.iterdir() if p.name.endswith(".tmp")]


def test_self_play_alternates(tmp_path: Path) -> None:
    from training import curves

    run_dir = tmp_path / "sp"
    overrides = [s for s in TINY if not s.startswith("eval.freq")] + [
        "eval.freq=100000",
        "shaping=none",
        # the shipped self_play.keep=best, one validation a round (its end): its best is its end
    ]
    rc = train.main(
        ["--self-play", "--rounds", "1", "--round-steps", "1024", "--run-dir", str(run_dir),
         "--no-progress", "--gap-states", "1", "--gap-max-time", "4", "--set", *overrides]
    )  # fmt: skip
    assert rc == 0
    # each round's NashConv-style gap: Scenario II's state and one random state, capped at 4 s
    gap = list(csv.DictReader(open(run_dir / "gap.csv")))
    assert [int(r["round"]) for r in gap] == [0]
    values = {k: float(gap[0][k]) for k in ("scenario_II", "mean", "max")}
    assert 0.0 <= values["mean"] <= values["max"] and values["scenario_II"] >= 0.0
    for role in ("pursuer", "evader"):
        assert load_ppo(run_dir / role / "round_0.zip").num_timesteps == 1024
        assert load_ppo(run_dir / role / "round_best.zip").num_timesteps == 1024
    # round 0: the pursuer against the configured evaders, then the evader against that pursuer
    assert json.loads((run_dir / "pursuer" / "run.json").read_text())["opponent"].startswith("[")
    assert json.loads((run_dir / "evader" / "run.json").read_text())["opponent"] == "ppo_pursuer"
    out = tmp_path / "curves.png"
    curves.main([str(run_dir / "pursuer"), str(run_dir / "evader"), "--out", str(out)])
    assert out.stat().st_size > 0


def test_self_play_mixes_frozen_and_configured_opponents() -> None:
    frozen = object()
    pursuer = train.load_config("pursuer", train.HYPERPARAMS, {"self_play.mix": 0.5})
    mixed = train.self_play_opponents(frozen, pursuer)
    fixed = pursuer["opponent"]
    assert mixed[len(mixed) - len(fixed) :] == fixed
    assert mixed[: len(mixed) - len(fixed)] == [frozen] * len(fixed)  # mix 0.5: half the envs
    quarter = train.self_play_config("pursuer", train.HYPERPARAMS)  # the entry's 0.25
    assert train.self_play_opponents(frozen, quarter) == [frozen, *quarter["opponent"]]
    evader = train.load_config("evader", train.HYPERPARAMS, {"self_play": {"mix": 0.25}})
    assert train.self_play_opponents(frozen, evader) == [frozen, evader["opponent"]]
    only = train.load_config("evader", train.HYPERPARAMS, {"self_play": {"mix": 1.0}})
    assert train.self_play_opponents(frozen, only) is frozen
    assert train.self_play_opponents(None, pursuer) is None
    bad = train.load_config("evader", train.HYPERPARAMS, {"self_play": {"mix": 0.0}})
    with pytest.raises(SystemExit, match=r"self_play\.mix"):
        train.self_play_opponents(frozen, bad)


def test_a_self_play_pool_shares_the_frozen_share_among_its_policies() -> None:
    older, latest = object(), object()
    pursuer = train.self_play_config("pursuer", train.HYPERPARAMS)  # mix 0.25, 3 opponents
    fixed = pursuer["opponent"]
    assert train.self_play_opponents([latest], pursuer) == [latest, *fixed]
    pooled = train.self_play_opponents([latest, older], pursuer)
    assert pooled == [latest, older, *fixed, *fixed]
    assert (pooled.count(older), pooled.count(latest)) == (1, 1)  # together a quarter
    only = train.load_config("evader", train.HYPERPARAMS, {"self_play": {"mix": 1.0}})
    assert train.self_play_opponents([latest, older], only) == [latest, older]
    assert train.self_play_opponents([], pursuer) is None
    assert train.self_play_pool(pursuer) == 3  # the shipped entry's league
    assert train.self_play_pool({}) == 1
    assert train.self_play_pool({"self_play": {"pool": 3}}) == 3
    for bad in (0, 1.5, True, "2"):
        with pytest.raises(SystemExit, match=r"self_play\.pool"):
            train.self_play_pool({"self_play": {"pool": bad}})


class FakeModel(str):
    """A model of the self-play fakes: its name, and a step count."""

    num_timesteps = 0


def fake_self_play(
    monkeypatch: pytest.MonkeyPatch, run_dir: Path, rounds: int, settings: list[str], best: bool
) -> tuple[list[dict], dict[str, object]]:
    """``--self-play`` with training, the frozen policies, saving and loading faked: the
    arguments of each ``train_role`` call and what each save got. ``best``: whether a round
    has a best validation (else it hands on its last model)."""
    calls: list[dict] = []
    saved: dict[str, object] = {}

    class FakeRun:
        call_best = (1.0,) if best else None

    def fake_train_role(role, config, seed, run_dir, **kwargs):
        calls.append({"role": role, **kwargs})
        model = FakeModel(f"{role}@{len(calls)}")
        model.num_timesteps = 8 * len(calls)
        return model, FakeRun(), False

    class FakePolicy:
        def __init__(self, model, role, name="ppo"):
            self.model, self.name = model, name

    def save(model, path):
        saved[f"{path.parent.name}/{path.name}"] = model
        return path

    monkeypatch.setattr(train, "train_role", fake_train_role)
    monkeypatch.setattr(train, "PPOPolicy", FakePolicy)
    monkeypatch.setattr(train, "save_atomic", save)
    monkeypatch.setattr(train, "load_ppo", lambda path: FakeModel(f"best of {path.parent.name}"))
    rc = train.main(
        ["--self-play", "--rounds", str(rounds), "--round-steps", "8", "--run-dir", str(run_dir),
         "--gap-states", "-1", "--no-progress", "--set", *settings]
    )  # fmt: skip
    assert rc == 0
    return calls, saved


def test_self_play_trains_each_role_against_the_pool_of_the_other_roles_rounds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls, _ = fake_self_play(
        monkeypatch, tmp_path, 3, ["self_play.pool=2", "self_play.mix=0.5"], best=False
    )
    played = [(c["role"], [getattr(o, "name", o) for o in c["opponent"] or []]) for c in calls]
    # each frozen policy's first place in the list (mix 0.5: repeated as often as the others)
    frozen = [list(dict.fromkeys(n for n in names if n.startswith("ppo_"))) for _, names in played]
    assert [role for role, _ in played] == ["pursuer", "evader"] * 3
    assert frozen == [
        [],  # round 0: the configured evaders only
        ["ppo_pursuer"],
        ["ppo_evader"],  # the evader has one round so far
        ["ppo_pursuer", "ppo_pursuer_round_0"],  # the latest first, then the one before
        ["ppo_evader", "ppo_evader_round_0"],
        ["ppo_pursuer", "ppo_pursuer_round_1"],  # a pool of 2: round 0 has left it
    ]


def test_self_play_can_hand_on_each_rounds_best_checkpoint_validated_by_the_configured(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls, saved = fake_self_play(
        monkeypatch, tmp_path, 2, ["self_play.keep=best", "self_play.validate=configured"], True
    )
    pursuer = train.self_play_config("pursuer", train.HYPERPARAMS)
    assert [c["validation"] for c in calls[:2]] == [pursuer["opponent"][0], "paper_replanned"]
    assert [c["call_best"].name for c in calls] == ["round_best.zip"] * 4
    assert not any(c["validate_first"] for c in calls)
    # the next round plays, and the round's checkpoint is, the round's best: not the last model
    assert calls[2]["opponent"][0].model == "best of evader"
    assert calls[2]["model"] == "best of pursuer"
    # its step count is the steps trained so far, so the schedules go on from there
    assert calls[2]["model"].num_timesteps == 8
    assert saved["pursuer/round_0.zip"] == "best of pursuer"
    assert saved["evader/round_0.zip"] == "best of evader"
    for key, choices in train.SELF_PLAY_CHOICES.items():
        assert train.self_play_option({}, key) == choices[0]
        with pytest.raises(SystemExit, match=rf"self_play\.{key}"):
            train.self_play_option({"self_play": {key: "sometimes"}}, key)


def test_self_play_validates_against_a_list_and_can_keep_the_model_a_round_started_from(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    settings = ["self_play.keep=improved", "self_play.validate=[frozen, side_step, expert]"]
    calls, _ = fake_self_play(monkeypatch, tmp_path, 2, settings, best=True)
    names = [[getattr(v, "name", v) for v in c["validation"]] for c in calls]
    assert names == [
        ["side_step", "expert"],  # round 0's pursuer: no frozen evader yet
        ["ppo_pursuer", "side_step", "expert"],
        ["ppo_evader", "side_step", "expert"],
        ["ppo_pursuer", "side_step", "expert"],
    ]
    assert all(c["validate_first"] for c in calls)
    assert all(c["call_best"].name == "round_best.zip" for c in calls)
    assert calls[2]["model"] == "best of pursuer"
    assert train.self_play_option({"self_play": {"validate": ["expert"]}}, "validate") == ["expert"]
    for bad in (["configured"], [1], "expert"):
        with pytest.raises(SystemExit, match=r"self_play\.validate"):
            train.self_play_option({"self_play": {"validate": bad}}, "validate")


def test_validation_against_a_list_pools_the_games_against_each_opponent(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = train.load_config("pursuer", overrides=train.parse_overrides(TINY))
    run = train.Run("pursuer", config, 0, tmp_path, "side_step")
    n = len(run.val_states)
    times = {"side_step": run.val_values * 1.5, "pure_evasion": run.val_values * 1.1}

    def fake_play(pursuer, evader, states, params, dt, max_time):
        return SimpleNamespace(capture_time=times[evader])

    class Model:
        num_timesteps = 7

    monkeypatch.setattr(train, "play_batch", fake_play)
    monkeypatch.setattr(train, "PPOPolicy", lambda model, role: None)
    monkeypatch.setattr(train, "save_atomic", lambda model, path: path)
    run.val_opponent = ["pure_evasion", "side_step"]
    scores = run.validate(Model())
    assert scores["ratio_mean"] == pytest.approx(1.3)  # the mean over both opponents' games
    assert (scores["ratio_min"], scores["ratio_max"]) == pytest.approx((1.1, 1.5))
    times["pure_evasion"] = np.full(n, np.inf)  # escapes everywhere: half of the games
    assert run.validate(Model())["capture_rate"] == 0.5


def test_validate_first_scores_the_model_a_call_starts_from(tmp_path: Path) -> None:
    config = train.load_config(
        "pursuer", overrides=train.parse_overrides([*TINY, "eval.freq=100000"])
    )
    model, _, _ = train.train_role("pursuer", config, 0, tmp_path / "a", progress_bar=False)
    start = model.num_timesteps
    model, run, _ = train.train_role(
        "pursuer", config, 0, tmp_path / "a", progress_bar=False, steps=1024, model=model,
        call_best=tmp_path / "round_best.zip", validate_first=True,
    )  # fmt: skip
    steps = [int(r["timesteps"]) for r in train.read_curve(tmp_path / "a" / "curve.csv")]
    assert steps == [start, start, model.num_timesteps]  # the first call's end, then this one's
    assert (tmp_path / "round_best.zip").exists() and run.call_best is not None


def test_self_play_entries_apply_their_overrides_under_the_command_lines(tmp_path: Path) -> None:
    pursuer = train.self_play_config("pursuer", train.HYPERPARAMS)
    extra = train.load_config("pursuer")["self_play"]["overrides"]
    assert pursuer["opponent"] == extra["opponent"] != train.load_config("pursuer")["opponent"]
    assert pursuer["curriculum"] == extra["curriculum"]
    cli = train.self_play_config("pursuer", train.HYPERPARAMS, {"opponent": "pure_evasion"})
    assert cli["opponent"] == "pure_evasion" and cli["curriculum"] == extra["curriculum"]
    bad = tmp_path / "bad.yml"
    entry = train.load_config("pursuer", overrides={"self_play": {"overrides": [1]}})
    bad.write_text(__import__("yaml").safe_dump({"pe_env/Pursuer-v1": entry}))
    with pytest.raises(SystemExit, match=r"self_play\.overrides must be a mapping"):
        train.self_play_config("pursuer", bad)


def test_a_horizon_spreads_the_curriculum_over_later_calls(tmp_path: Path) -> None:
    config = train.load_config(
        "pursuer",
        overrides=train.parse_overrides(
            [*TINY, "eval.freq=100000", "curriculum={start: 0.6, end: 0.2, fraction: 1.0}"]
        ),
    )
    model, run, _ = train.train_role(
        "pursuer", config, 0, tmp_path / "a", progress_bar=False, steps=1024, horizon=4096
    )
    assert run.radius == pytest.approx(0.6 - 0.4 * 1024 / 4096, abs=0.4 * 8 / 4096)
    # the learning rate, lin_3e-4, anneals over the horizon too: 3/4 of it left, not 0
    assert model.lr_schedule(model._current_progress_remaining) == pytest.approx(
        3e-4 * (1 - model.num_timesteps / 4096)
    )
    _, run, _ = train.train_role(
        "pursuer", config, 0, tmp_path / "a", progress_bar=False, steps=1024, model=model
    )  # no horizon: the schedule ends with this call
    assert run.radius == pytest.approx(0.2)


def test_mixed_policy_rows_and_one_call_per_distinct_policy() -> None:
    class Tag:
        def __init__(self, value: float) -> None:
            self.value, self.calls = value, 0

        def reset(self, states, mask=None) -> None:
            pass

        def act(self, states):
            self.calls += 1
            return np.full((len(states), 2), self.value)

    frozen, other = Tag(1.0), Tag(2.0)
    mixed = train.MixedPolicy([frozen, frozen, other], ["a", "a", "b"])
    actions = mixed.act(np.zeros((7, 6)))
    # row i is played by entry i % 3; the repeated object is called once, on all its rows
    np.testing.assert_array_equal(actions[:, 0], [1, 1, 2, 1, 1, 2, 1])
    assert (frozen.calls, other.calls) == (1, 1)


def test_validation_and_evaluation_sets_differ() -> None:
    config = train.load_config("pursuer")
    val = train.validation_states(config, train.final_params(config))
    ev = evaluate.evaluation_states(len(val), evaluate.EVAL_SEED, DEFAULT_GAME)
    assert not np.isclose(val[:, None, :], ev[None, :, :]).all(axis=2).any()


def test_config_overrides_and_errors() -> None:
    config = train.load_config(
        "evader", overrides=train.parse_overrides(["ppo.gamma=0.9", "n_envs=4"])
    )
    assert config["ppo"]["gamma"] == 0.9 and config["n_envs"] == 4
    assert config["ppo"]["n_steps"] == 128  # untouched keys keep the YAML value
    with pytest.raises(SystemExit, match="unknown hyperparameter"):
        train.load_config("pursuer", overrides={"n_env": 3})
    with pytest.raises(SystemExit, match="key=value"):
        train.parse_overrides(["gamma"])
    assert train.radius_at({"curriculum": {"start": 0.2, "end": 0.05, "fraction": 0.5}}, 0.25) == (
        pytest.approx(0.125)
    )


def test_mixed_opponent_assigns_rows() -> None:
    opponent = train.build_opponent(["straight", "pure_evasion"], "pursuer", DEFAULT_GAME, 0.01)
    states = core.sample_initial_states(np.random.default_rng(2), DEFAULT_GAME, 6)
    opponent.reset(states)
    moved = states.copy()
    moved[:, 4:6] += 1.0  # straight keeps its reset heading, pure evasion follows the new line
    actions = opponent.act(moved)
    los0 = states[:, 4:6] / np.linalg.norm(states[:, 4:6], axis=1, keepdims=True)
    los1 = moved[:, 4:6] / np.linalg.norm(moved[:, 4:6], axis=1, keepdims=True)
    np.testing.assert_allclose(actions[0::2], los0[0::2])
    np.testing.assert_allclose(actions[1::2], los1[1::2])


def test_shaping_potential_is_minus_the_value_table() -> None:
    from baselines.straight_line import straight_line_value

    config = train.load_config("pursuer", overrides={"n_envs": 4})
    assert config["shaping"] == "line_table"  # the default: the exact straight-line value
    env = train.build_vec_env(config, "pursuer", "paper_open_loop", seed=0)
    env.reset()
    games = env.games
    point = games.params.replace(capture_radius=0.0)  # the table holds the point-capture value
    exact = straight_line_value(games.states, point).capture_time
    np.testing.assert_allclose(games.potentials, -exact, atol=0.02)
    assert games.shaping_gamma == config["ppo"]["gamma"]  # as potential-based shaping needs
    paper = train.load_config("pursuer", overrides={"n_envs": 4, "shaping": "nash_table"})
    env = train.build_vec_env(paper, "pursuer", "paper_open_loop", seed=0)
    env.reset()
    np.testing.assert_allclose(env.games.potentials, -value(env.games.states, point), atol=0.02)


def test_checkpoint_selection_rule() -> None:
    def s(capture: float, mean: float) -> dict[str, float]:
        return {"capture_rate": capture, "ratio_mean": mean}

    better = train.is_better
    assert better("pursuer", s(0.5, 9.0), None)
    # at or above the capture target the mean decides: one missed state of 256 does not keep an
    # early checkpoint with a worse mean
    assert better("pursuer", s(255 / 256, 1.09), s(1.0, 1.14))
    assert not better("pursuer", s(1.0, 1.14), s(255 / 256, 1.09))
    # below the target, capturing more comes first, then the mean
    assert better("pursuer", s(0.99, 1.5), s(0.98, 1.05))
    assert better("pursuer", s(0.97, 1.5), s(0.96, 1.05))
    assert better("pursuer", s(0.97, 1.2), s(0.97, 1.3))
    assert not better("pursuer", s(0.97, 1.2), s(0.97, 1.2))
    assert better("pursuer", s(1.0, 1.14), s(255 / 256, 1.09), capture_target=1.0)
    assert better("evader", s(0.2, 1.3), s(0.1, 1.2)) and not better("evader", s(1, 1.2), s(0, 1.3))


# ---- run directories, settings and resume bookkeeping ------------------------------------------


def test_a_fresh_run_refuses_a_directory_that_holds_a_run(tiny_run: Path, tmp_path: Path) -> None:
    import shutil

    run_dir = tmp_path / "taken"
    shutil.copytree(tiny_run, run_dir)
    before = sorted(p.name for p in run_dir.iterdir())
    args = ["--role", "pursuer", "--run-dir", str(run_dir), "--no-progress", "--set", *TINY]
    assert train.main(args) == 2  # a clear error, nothing touched
    assert sorted(p.name for p in run_dir.iterdir()) == before
    assert train.main([*args, "--overwrite"]) == 0  # started clean
    meta = json.loads((run_dir / "run.json").read_text())
    assert meta["seed"] == 0 and meta["num_timesteps"] == 3072
    with open(run_dir / "curve.csv") as f:
        assert [int(r["timesteps"]) for r in csv.DictReader(f)] == [1024, 2048, 3072]


def test_a_second_live_training_on_one_directory_is_refused(tmp_path: Path) -> None:
    run_dir = tmp_path / "locked"
    with train.run_lock(run_dir):
        with pytest.raises(CheckpointError, match="in use by a running training"):
            with train.run_lock(run_dir):
                pass
        # the command says so in one line and exits with 2
        args = ["--role", "pursuer", "--run-dir", str(run_dir), "--no-progress", "--set", *TINY]
        assert train.main(args) == 2
    with train.run_lock(run_dir):  # released
        pass


def test_resume_survives_a_torn_last_row_of_the_curve(tiny_run: Path, tmp_path: Path) -> None:
    import shutil

    run_dir = tmp_path / "torn"
    shutil.copytree(tiny_run, run_dir)
    (run_dir / "final.zip").unlink()
    curve = run_dir / "curve.csv"
    text = curve.read_text()
    curve.write_text(text[: text.rstrip("\n").rfind("\n") + 1] + "3072,0.5,1.")  # a torn row
    args = ["--resume", str(run_dir / "ckpt_0000002048.zip"), "--no-progress"]
    assert train.main([*args, "--set", "n_timesteps=4096"]) == 0
    rows = list(csv.DictReader(open(curve)))
    assert [int(r["timesteps"]) for r in rows] == [1024, 2048, 3072, 4096]
    # the clocks go on from the earlier run's
    walls = [float(r["wall_s"]) for r in rows]
    assert walls == sorted(walls) and walls[-1] > walls[1]
    # resuming the finished run trains nothing and adds no row
    assert train.main(["--resume", str(run_dir), "--no-progress"]) == 0
    assert len(list(csv.DictReader(open(curve)))) == 4


@pytest.mark.parametrize(
    "setting",
    [
        "checkpoint.freq=0",
        "eval.freq=0",
        "env_kwargs.dt=0",
        "n_timesteps=-5",
        "eval.n_states=0",
        "policy=cnn",
    ],
)
def test_bad_settings_are_one_clear_line(setting: str, tmp_path: Path) -> None:
    key = setting.split("=")[0]
    args = ["--role", "pursuer", "--run-dir", str(tmp_path / "r"), "--no-progress"]
    with pytest.raises(SystemExit, match=f"setting {key.replace('.', '[.]')}"):
        train.main([*args, "--set", *TINY, setting])
    assert not (tmp_path / "r" / "final.zip").exists()


def test_resume_errors_name_what_is_wrong(tiny_run: Path, tmp_path: Path) -> None:
    import shutil

    assert train.main(["--resume", str(tmp_path / "nope")]) == 2
    run_dir = tmp_path / "corrupt"
    shutil.copytree(tiny_run, run_dir)
    (run_dir / "run.json").write_text("{ not json")
    assert train.main(["--resume", str(run_dir)]) == 2
