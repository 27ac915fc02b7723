"""Train a PPO pursuer or evader against a fixed opponent, or both in alternating self-play.

```bash
python -m training.train --role pursuer --seed 0 --run-dir runs/pursuer_s0
python -m training.train --role evader --opponent expert --set n_timesteps=500000 ppo.gamma=0.99
python -m training.train --resume runs/pursuer_s0            # latest checkpoint of that run
python -m training.train --self-play --rounds 4 --run-dir runs/selfplay
```

Hyperparameters come from ``training/hyperparams/ppo.yml`` (one entry per env id, rl-zoo3 style);
``--set key=value`` overrides any of them (dotted keys, YAML values). The run directory receives
``run.json`` (the resolved configuration, the seed, versions), ``tb/`` (TensorBoard),
``curve.csv`` (the validation callback's learning curve), ``ckpt_<timesteps>.zip`` (the last ``K``
periodic checkpoints, written atomically), ``best.zip`` (best on the validation set) and
``final.zip``. Ctrl-C or SIGTERM stops at the next step and saves a checkpoint; ``--resume``
continues the timestep counter, the learning-rate schedule and the TensorBoard run.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import fcntl
import json
import os
import platform
import shutil
import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from pe_env import core
from pe_env.params import GameParams, quiet_construction
from pe_env.policy import Policy
from pe_env.role_env import OTHER_ROLE
from training.common import (
    SHAPINGS,
    CheckpointError,
    PPOPolicy,
    checkpoint_paths,
    load_ppo,
    make_opponent,
    nested_update,
    parse_overrides,
    play_batch,
    policy_name,
    save_atomic,
    shaping_potential,
)
from training.imitation import check_pretrain, pretrain
from training.networks import POLICIES

HYPERPARAMS = Path(__file__).parent / "hyperparams" / "ppo.yml"
ENV_IDS = {"pursuer": "pe_env/Pursuer-v1", "evader": "pe_env/Evader-v1"}


class LinearSchedule:
    """Learning rate decaying linearly from ``start`` (progress 1) to ``end`` (progress 0).

    SB3 passes ``progress_remaining = 1 - num_timesteps / total``; a resumed run keeps the total, so
    the schedule carries on where it stopped."""

    def __init__(self, start: float, end: float = 0.0) -> None:
        self.start, self.end = float(start), float(end)

    def __call__(self, progress_remaining: float) -> float:
        return self.end + (self.start - self.end) * progress_remaining

    def __repr__(self) -> str:
        return f"LinearSchedule({self.start}, {self.end})"


class SpannedSchedule:
    """A schedule stretched over ``horizon`` steps when a call of ``learn`` ends at ``total``:
    SB3's ``progress_remaining`` of the call, ``1 - n / total``, becomes ``1 - n / horizon``, so
    self-play's rounds anneal the learning rate once over all of them, not within each."""

    def __init__(self, base: float | Callable[[float], float], total: int, horizon: int) -> None:
        self.base, self.ratio = base, float(total) / float(horizon)

    def __call__(self, progress_remaining: float) -> float:
        if not callable(self.base):
            return float(self.base)
        return float(self.base(1.0 - (1.0 - progress_remaining) * self.ratio))

    def __repr__(self) -> str:
        return f"SpannedSchedule({self.base!r}, ratio={self.ratio:g})"


class MixedPolicy:
    """Several opponent policies over one batch: row ``i`` is played by ``policies[i % k]``.

    An object listed several times (self-play's frozen policy, weighted by repetition) is called
    once per step, on all of its rows."""

    def __init__(self, policies: Sequence[Policy], names: Sequence[str]) -> None:
        self.policies = list(policies)
        self.names = list(names)
        self._players = list({id(p): p for p in self.policies}.values())
        self._rows: list[npt.NDArray[np.intp]] | None = None
        self._n = -1

    def _rows_for(self, n: int) -> list[npt.NDArray[np.intp]]:
        """The rows of each distinct policy (in :attr:`_players` order), for a batch of ``n``."""
        if self._rows is None or self._n != n:
            owner = np.array([self._players.index(p) for p in self.policies])[
                np.arange(n) % len(self.policies)
            ]
            self._rows = [np.flatnonzero(owner == j) for j in range(len(self._players))]
            self._n = n
        return self._rows

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        states = np.asarray(states)
        for policy, rows in zip(self._players, self._rows_for(len(states)), strict=True):
            if len(rows):
                sub_mask = None if mask is None else np.asarray(mask)[rows]
                if sub_mask is None or sub_mask.any():
                    policy.reset(states[rows], sub_mask)

    def act(self, states: npt.ArrayLike) -> npt.NDArray[np.float64]:
        states = np.asarray(states)
        actions = np.zeros((len(states), 2))
        for policy, rows in zip(self._players, self._rows_for(len(states)), strict=True):
            if len(rows):
                actions[rows] = policy.act(states[rows])
        return actions


# ---- configuration ----------------------------------------------------------------------------


def load_config(
    role: str, hyperparams: str | Path = HYPERPARAMS, overrides: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The YAML entry for ``role``'s env id with ``overrides`` applied."""
    with open(hyperparams) as f:
        table = yaml.safe_load(f)
    env_id = ENV_IDS[role]
    if env_id not in table:
        raise SystemExit(f"{hyperparams} has no entry for {env_id!r} (has {sorted(table)})")
    config = nested_update(dict(table[env_id]), overrides or {})
    known = {
        "opponent", "n_envs", "n_timesteps", "shaping", "curriculum", "env_kwargs", "features",
        "policy", "policy_kwargs", "ppo", "eval", "checkpoint", "self_play", "pretrain",
    }  # fmt: skip
    unknown = set(config) - known
    if unknown:
        raise SystemExit(f"unknown hyperparameter(s) {sorted(unknown)}; known: {sorted(known)}")
    if config.get("shaping", "none") not in SHAPINGS:
        raise SystemExit(f"shaping must be one of {tuple(SHAPINGS)}, got {config['shaping']!r}")
    check_config(config)
    return config


def check_config(config: dict[str, Any]) -> None:
    """``SystemExit`` with one line naming the setting, for a value that would crash later or
    train nothing (a zero frequency, a non-positive budget or time step)."""

    def need(key: str, value: Any, ok: bool, what: str) -> None:
        if not ok:
            raise SystemExit(f"setting {key} must be {what}, got {value!r}")

    def positive_int(key: str, value: Any) -> None:
        ok = isinstance(value, int) and not isinstance(value, bool) and value >= 1
        need(key, value, ok, "a positive integer")

    def positive(key: str, value: Any) -> None:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0
        need(key, value, ok and np.isfinite(value), "a positive number")

    positive_int("n_timesteps", config.get("n_timesteps"))
    policy = config.get("policy", "mlp")
    need(
        "policy",
        policy,
        isinstance(policy, str) and policy in POLICIES,
        f"one of {sorted(POLICIES)}",
    )
    positive_int("n_envs", config.get("n_envs"))
    for group, keys in (("checkpoint", ("freq", "keep")), ("eval", ("freq", "n_states"))):
        for key in keys:
            positive_int(f"{group}.{key}", (config.get(group) or {}).get(key))
    positive("eval.max_time", (config.get("eval") or {}).get("max_time"))
    kwargs = config.get("env_kwargs") or {}
    for key in ("dt", "max_time"):
        if key in kwargs:
            positive(f"env_kwargs.{key}", kwargs[key])
    if "dt" in (config.get("eval") or {}):
        positive("eval.dt", config["eval"]["dt"])
    try:
        params = final_params(config)
    except (TypeError, ValueError) as error:
        raise SystemExit(f"setting env_kwargs.params is not a game: {error}") from error
    try:
        core.check_dt(float(kwargs.get("dt", 0.01)), params)
    except ValueError as error:
        raise SystemExit(f"setting env_kwargs.dt: {error}") from error
    if config.get("pretrain") is not None:
        try:
            check_pretrain(config["pretrain"])
        except ValueError as error:
            raise SystemExit(f"setting {error}") from error


def game_params(config: dict[str, Any]) -> GameParams:
    return GameParams(**config["env_kwargs"].get("params", {}))


def final_params(config: dict[str, Any]) -> GameParams:
    """The game at the end of the curriculum (the one validated and shipped)."""
    params = game_params(config)
    curriculum = config.get("curriculum")
    if curriculum:
        params = dataclasses.replace(params, capture_radius=float(curriculum["end"]))
    return params


def radius_at(config: dict[str, Any], progress: float) -> float | None:
    """The curriculum's capture radius after ``progress`` (0..1) of training, or None."""
    curriculum = config.get("curriculum")
    if not curriculum:
        return None
    fraction = max(float(curriculum.get("fraction", 1.0)), 1e-9)
    x = min(max(progress / fraction, 0.0), 1.0)
    return float(curriculum["start"]) + (float(curriculum["end"]) - float(curriculum["start"])) * x


def configured_opponents(config: dict[str, Any]) -> list[Any]:
    """The entry's ``opponent`` as a list (one name or checkpoint, or several)."""
    spec = config["opponent"]
    return list(spec) if isinstance(spec, (list, tuple)) else [spec]


def build_opponent(spec: Any, role: str, params: GameParams, dt: float) -> Policy:
    if isinstance(spec, (list, tuple)):
        policies = [make_opponent(s, OTHER_ROLE[role], params, dt) for s in spec]
        return MixedPolicy(policies, [policy_name(s) for s in spec])
    return make_opponent(spec, OTHER_ROLE[role], params, dt)


def build_vec_env(
    config: dict[str, Any], role: str, opponent: Any, seed: int, progress: float = 0.0
):
    """The batched SB3 VecEnv for training: ``n_envs`` games, shaping, the default env's
    observation bounds (so the model also loads against ``pe_env/Pursuer-v1`` defaults)."""
    from pe_env.vector_env import make_sb3_vec_env

    kwargs = dict(config["env_kwargs"])
    params = game_params(config)
    radius = radius_at(config, progress)
    if radius is not None:
        params = dataclasses.replace(params, capture_radius=radius)
    kwargs["params"] = params
    dt = float(kwargs.get("dt", 0.01))
    if "max_distance" not in kwargs:  # the bounds of the default env (max_time 60 s)
        kwargs["max_distance"] = core.default_max_distance(
            params, core.horizon_steps(dt, 60.0) * dt, core.DEFAULT_INITIAL_DISTANCE[1]
        )
    shaping = config.get("shaping", "none")
    if shaping != "none":
        # the final game's potential (only hji_table reads the radius: its grid's game)
        kwargs["reward_shaping"] = shaping_potential(shaping, final_params(config))
        kwargs["shaping_gamma"] = float(config["ppo"].get("gamma", 0.99))
    if not isinstance(opponent, (str, list, tuple)):
        opp = opponent
    else:
        opp = build_opponent(opponent, role, params, dt)
    env = make_sb3_vec_env(int(config["n_envs"]), role, opp, **kwargs)
    env.seed(seed)
    return env


def build_model(config: dict[str, Any], env: Any, seed: int, tb_dir: Path | None):
    from stable_baselines3 import PPO

    ppo = dict(config["ppo"])
    lr = ppo.get("learning_rate", 3e-4)
    if isinstance(lr, str):
        if not lr.startswith("lin_"):
            raise SystemExit(f"learning_rate must be a number or 'lin_<x>', got {lr!r}")
        ppo["learning_rate"] = LinearSchedule(float(lr[4:]))
    policy, features = POLICIES[config.get("policy", "mlp")]
    policy_kwargs = dict(config.get("policy_kwargs") or {})
    policy_kwargs["features_extractor_class"] = features
    policy_kwargs["features_extractor_kwargs"] = dict(config.get("features") or {})
    return PPO(
        policy,
        env,
        policy_kwargs=policy_kwargs,
        seed=seed,
        device="cpu",
        tensorboard_log=None if tb_dir is None else str(tb_dir),
        verbose=0,
        **ppo,
    )


# ---- validation -------------------------------------------------------------------------------


def validation_states(config: dict[str, Any], params: GameParams) -> npt.NDArray[np.float64]:
    ev = config["eval"]
    rng = np.random.default_rng(int(ev["seed"]))
    # the evaluation's start distribution unless `eval.initial_distance` says otherwise, whatever
    # the training envs draw from
    distance = tuple(ev.get("initial_distance", core.DEFAULT_INITIAL_DISTANCE))
    return core.sample_initial_states(rng, params, int(ev["n_states"]), distance)


def score_games(
    capture_time: npt.NDArray[np.float64], values: npt.NDArray[np.float64], max_time: float
) -> dict[str, float]:
    """Capture rate and ``T / V`` statistics (``T`` = ``max_time`` where not captured)."""
    t = np.where(np.isfinite(capture_time), capture_time, max_time)
    ratio = t / values
    return {
        "capture_rate": float(np.mean(np.isfinite(capture_time))),
        "ratio_mean": float(np.mean(ratio)),
        "ratio_median": float(np.median(ratio)),
        "ratio_max": float(np.max(ratio)),
        "ratio_min": float(np.min(ratio)),
    }


CAPTURE_TARGET = 0.99
"""The validation capture rate at which a pursuer checkpoint counts as capturing (>= 99% on the
evaluation set is the goal); override with ``eval.capture_target``."""


def is_better(
    role: str,
    new: dict[str, float],
    old: dict[str, float] | None,
    capture_target: float = CAPTURE_TARGET,
) -> bool:
    """Whether ``new`` validation scores beat ``old``.

    Pursuer: a checkpoint at or above ``capture_target`` beats one below it; among those above,
    the lower mean ``T / V`` wins; among those below, the higher capture rate, then the lower mean
    (so one uncaptured validation state does not keep an early checkpoint with a worse mean;
    ``docs/training.md``). Evader: the higher mean ``T / V``.
    """
    if old is None:
        return True
    if role == "pursuer":

        def key(s: dict[str, float]) -> tuple[bool, float, float]:
            met = s["capture_rate"] >= capture_target
            return (met, 0.0 if met else s["capture_rate"], -s["ratio_mean"])

        return key(new) > key(old)
    return new["ratio_mean"] > old["ratio_mean"]


# ---- the callback -----------------------------------------------------------------------------


def _callback_class():
    from stable_baselines3.common.callbacks import BaseCallback

    class TrainingCallback(BaseCallback):
        """Validation, atomic checkpoints (last ``keep``), the radius curriculum, stop on signal."""

        def __init__(self, run: Run) -> None:
            super().__init__()
            self.run = run
            self.next_eval = 0
            self.next_ckpt = 0

        def _on_training_start(self) -> None:
            n = self.model.num_timesteps
            ev, ck = (
                int(self.run.config["eval"]["freq"]),
                int(self.run.config["checkpoint"]["freq"]),
            )
            self.next_eval = (n // ev + 1) * ev
            self.next_ckpt = (n // ck + 1) * ck

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            radius = radius_at(self.run.config, n / self.run.horizon)
            if radius is not None and radius != self.run.radius:
                self.run.set_radius(self.training_env, radius)
            if n >= self.next_eval:
                self.next_eval += int(self.run.config["eval"]["freq"])
                self.run.validate(self.model, self.logger)
            if n >= self.next_ckpt:
                self.next_ckpt += int(self.run.config["checkpoint"]["freq"])
                self.run.checkpoint(self.model)
            return not self.run.stop_requested

    return TrainingCallback


# ---- a run ------------------------------------------------------------------------------------


class Run:
    """One training run of one role: its directory, configuration, validation set and state."""

    def __init__(
        self, role: str, config: dict[str, Any], seed: int, run_dir: Path, opponent_label: str
    ) -> None:
        self.role = role
        self.config = config
        self.seed = seed
        self.dir = run_dir
        self.total = int(config["n_timesteps"])
        self.horizon = self.total  # the curriculum's span (train_role's ``horizon``)
        self.opponent_label = opponent_label
        self.stop_requested = False
        self.radius: float | None = None
        self.best: dict[str, float] | None = None
        # the best validation of this call alone, saved to `call_best_path` where one is given
        self.call_best: dict[str, float] | None = None
        self.call_best_path: Path | None = None
        self.params = final_params(config)
        self.dt = float(config["eval"].get("dt", config["env_kwargs"].get("dt", 0.01)))
        self.capture_target = float(config["eval"].get("capture_target", CAPTURE_TARGET))
        self.val_states = validation_states(config, self.params)
        from baselines.nash import value

        self.val_values = np.asarray(value(self.val_states, self.params))
        self.val_opponent: Any = None
        self.t0 = time.perf_counter()
        self.cpu0 = time.process_time()
        # The clocks of the earlier runs of a resumed run, added to this one's.
        self.wall0 = 0.0
        self.cpu_prev = 0.0
        self.last_validated = -1

    def set_radius(self, env: Any, radius: float) -> None:
        params = env.get_attr("params")[0]
        # the curriculum's start warned if it is below the side-step radius; its steps do not
        with quiet_construction():
            env.set_attr("params", dataclasses.replace(params, capture_radius=radius))
        self.radius = radius

    def validate(self, model: Any, logger: Any = None) -> dict[str, float]:
        start = time.perf_counter()
        learner = PPOPolicy(model, self.role)
        opponents = self.val_opponent
        if opponents is None:
            opponents = configured_opponents(self.config)[0]
        if not isinstance(opponents, list):
            opponents = [opponents]
        max_time = float(self.config["eval"]["max_time"])
        times = []
        for opponent in opponents:  # a list: the games against all of them, pooled
            pair = (learner, opponent) if self.role == "pursuer" else (opponent, learner)
            times.append(play_batch(*pair, self.val_states, self.params, self.dt, max_time))
        scores = score_games(
            np.concatenate([t.capture_time for t in times]),
            np.tile(self.val_values, len(opponents)),
            max_time,
        )
        scores["timesteps"] = model.num_timesteps
        self.last_validated = model.num_timesteps
        scores["wall_s"] = self.wall0 + time.perf_counter() - self.t0
        # CPU seconds of this process (all threads): the cost on a machine shared with other jobs
        scores["cpu_s"] = self.cpu_prev + time.process_time() - self.cpu0
        if logger is not None:
            for key in ("capture_rate", "ratio_mean", "ratio_median"):
                logger.record(f"eval/{key}", scores[key])
        curve = self.dir / "curve.csv"
        new = not curve.exists()
        fields = list(scores)
        if not new:  # a resumed run keeps the columns its curve started with
            with open(curve, newline="") as f:
                fields = next(csv.reader(f), fields)
        with open(curve, "a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
            if new:
                writer.writeheader()
            writer.writerow(scores)
        if is_better(self.role, scores, self.best, self.capture_target):
            self.best = scores
            save_atomic(model, self.dir / "best.zip")
        if self.call_best_path is not None and is_better(
            self.role, scores, self.call_best, self.capture_target
        ):
            self.call_best = scores
            save_atomic(model, self.call_best_path)
        took = time.perf_counter() - start
        against = ""
        if len(opponents) > 1:  # each opponent's capture rate
            rates = (np.isfinite(t.capture_time).mean() for t in times)
            against = " vs " + ", ".join(
                f"{policy_name(o)} {rate:.2f}" for o, rate in zip(opponents, rates, strict=True)
            )
        print(
            f"[{self.role} {model.num_timesteps}{against}] capture {scores['capture_rate']:.3f} "
            f"T/V mean {scores['ratio_mean']:.4f} median {scores['ratio_median']:.4f} "
            f"(validation {took:.1f} s, wall {scores['wall_s']:.0f} s, "
            f"cpu {scores['cpu_s']:.0f} s)",
            flush=True,
        )
        return scores

    def checkpoint(self, model: Any) -> Path:
        path = save_atomic(model, self.dir / f"ckpt_{model.num_timesteps:010d}.zip")
        keep = int(self.config["checkpoint"]["keep"])
        for old in checkpoint_paths(self.dir)[:-keep]:
            old.unlink()
        self.write_metadata(model)
        return path

    def write_metadata(self, model: Any) -> None:
        import stable_baselines3
        import torch

        meta = {
            "role": self.role,
            "env_id": ENV_IDS[self.role],
            "seed": self.seed,
            "opponent": self.opponent_label,
            "num_timesteps": int(model.num_timesteps),
            "config": self.config,
            "best_validation": self.best,
            "versions": {
                "python": platform.python_version(),
                "numpy": np.__version__,
                "torch": torch.__version__,
                "stable_baselines3": stable_baselines3.__version__,
            },
            "command": sys.argv,
        }
        tmp = self.dir / ".run.json.tmp"
        tmp.write_text(json.dumps(meta, indent=2, default=str))
        tmp.replace(self.dir / "run.json")


def _install_signal_handlers(runs: list[Run]) -> dict[int, Any]:
    def handler(signum: int, frame: Any) -> None:
        print(f"\nsignal {signum}: stopping after this step and saving a checkpoint", flush=True)
        for run in runs:
            run.stop_requested = True

    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, handler)
    return previous


def _seed_everything(seed: int) -> None:
    import torch

    torch.manual_seed(seed)  # SB3 seeds its own generators from the model's ``seed``


@contextlib.contextmanager
def run_lock(run_dir: Path):
    """Hold ``run_dir/.lock`` (an exclusive ``flock``) while training: a second live process on the
    same directory is refused, and the lock goes with the process however it ends."""
    run_dir.mkdir(parents=True, exist_ok=True)
    with open(run_dir / ".lock", "a+") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            raise CheckpointError(
                f"{run_dir} is in use by a running training ({holder}): wait for it to end, or "
                f"train into another --run-dir"
            ) from error
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()}")
        handle.flush()
        try:
            yield
        finally:
            (run_dir / ".lock").unlink(missing_ok=True)
            fcntl.flock(handle, fcntl.LOCK_UN)


def _start_clean(run_dir: Path, overwrite: bool) -> None:
    """A fresh run needs an empty directory: refuse one that holds a run unless ``overwrite``,
    which empties it first."""
    if not run_dir.exists():
        return
    held = [p for p in run_dir.iterdir() if p.name != ".lock"]
    if not held:
        return
    if not overwrite:
        names = ", ".join(sorted(p.name for p in held)[:6])
        raise CheckpointError(
            f"{run_dir} already holds a run ({names}{', ...' if len(held) > 6 else ''}): pass "
            f"--resume {run_dir} to continue it, --overwrite to start it again, or another "
            f"--run-dir"
        )
    for path in held:
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink()


def train_role(
    role: str,
    config: dict[str, Any],
    seed: int,
    run_dir: Path,
    *,
    resume: Path | None = None,
    progress_bar: bool = True,
    opponent: Any = None,
    steps: int | None = None,
    model: Any = None,
    overwrite: bool = False,
    horizon: int | None = None,
    validation: Any = None,
    call_best: Path | None = None,
    validate_first: bool = False,
) -> tuple[Any, Run, bool]:
    """Train (or continue) one role. Returns ``(model, run, interrupted)``.

    ``opponent`` (a policy object, or a list of them and names, one per env in turn) replaces the
    configured one (self-play); ``steps`` trains that
    many more steps instead of up to ``n_timesteps``; ``model`` continues a model in memory. A
    fresh run (no ``resume``, no ``model``) refuses a directory that holds a run unless
    ``overwrite`` (which empties it); the directory is locked while training. ``horizon``: the
    step count the curriculum and the learning rate's schedule span (default: the end of this
    call; self-play passes the end of its last round, so both anneal once over all rounds).
    ``validation``: the opponent validated against (default: ``opponent``'s first, else the
    configured first; a list: the games against each, pooled into one set of scores);
    ``call_best``: where to save the best validated model of this call alone (``run.call_best``
    its scores); ``validate_first``: validate a ``model`` given before it
    trains, so that the call's best can be the model it started from.
    """
    with run_lock(run_dir):
        if resume is None and model is None:
            _start_clean(run_dir, overwrite)
        return _train_role(
            role, config, seed, run_dir, resume, progress_bar, opponent, steps, model, horizon,
            validation, call_best, validate_first,
        )  # fmt: skip


def _train_role(
    role, config, seed, run_dir, resume, progress_bar, opponent, steps, model, horizon, validation,
    call_best, validate_first,
):  # fmt: skip
    import torch

    torch.set_num_threads(1)
    run_dir.mkdir(parents=True, exist_ok=True)
    # A self-play list validates against its first entry (the other role's frozen policy).
    lead = opponent[0] if isinstance(opponent, list) else opponent
    label = getattr(lead, "name", None) or str(config["opponent"])
    run = Run(role, config, seed, run_dir, label)
    run.val_opponent = validation if validation is not None else lead
    run.call_best_path = call_best
    if resume is not None:
        model = load_ppo(resume)  # a CheckpointError here leaves the run directory untouched
        if model.observation_space.shape != (core.OBSERVATION_SIZE,):
            raise CheckpointError(f"{resume} is not a pe_env checkpoint")
    done = 0 if model is None else int(model.num_timesteps)
    if steps is not None:
        run.total = done + int(steps)
        config = dict(config, n_timesteps=run.total)
        run.config = config
    run.horizon = max(int(horizon or run.total), 1)
    env_seed = seed + done  # a resumed run does not replay the episodes it has seen
    env = build_vec_env(config, role, opponent or config["opponent"], env_seed, done / run.horizon)
    _seed_everything(env_seed)
    kick_start = model is None and config.get("pretrain") is not None
    if model is None:
        model = build_model(config, env, seed, run_dir / "tb")
    else:
        model.set_env(env)
        model.tensorboard_log = str(run_dir / "tb")
    if horizon is not None:  # the learning rate's schedule spans the horizon too
        model.lr_schedule = SpannedSchedule(model.learning_rate, run.total, run.horizon)
    # Saved with every checkpoint (an attribute of the model): which role and game it learns.
    model.pe_env = {
        "role": role,
        "env_id": ENV_IDS[role],
        "params": dataclasses.asdict(final_params(config)),
    }
    run.radius = radius_at(config, done / run.horizon)
    run.t0 = time.perf_counter()
    run.cpu0 = time.process_time()
    curve = run_dir / "curve.csv"
    if curve.exists():  # a resumed run keeps its best-so-far, its clocks and its last row
        rows = read_curve(curve)
        for scores in rows:
            if is_better(role, scores, run.best, run.capture_target):
                run.best = scores
        if rows:
            run.wall0 = rows[-1].get("wall_s", 0.0)
            run.cpu_prev = rows[-1].get("cpu_s", 0.0)
            run.last_validated = int(rows[-1].get("timesteps", -1))
    if kick_start:  # its time counts in the run's clocks; the curve starts at the fitted policy
        _pretrain(model, env, role, config, seed, run_dir)
        run.validate(model, None)
    elif validate_first and done > 0:
        run.validate(model, None)
    previous = _install_signal_handlers([run])
    remaining = run.total - done
    try:
        if remaining > 0:
            model.learn(
                total_timesteps=remaining,
                callback=_callback_class()(run),
                reset_num_timesteps=False,
                tb_log_name="PPO",
                progress_bar=progress_bar,
            )
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
    interrupted = run.stop_requested and model.num_timesteps < run.total
    run.checkpoint(model)
    if not interrupted:
        if run.last_validated != model.num_timesteps:
            run.validate(model, None)
        save_atomic(model, run_dir / "final.zip")
    run.write_metadata(model)
    return model, run, interrupted


def _pretrain(
    model: Any, env: Any, role: str, config: dict[str, Any], seed: int, run_dir: Path
) -> None:
    """Kick-start a fresh model from the configured teacher (:mod:`training.imitation`); the
    rounds' losses go to ``<run_dir>/pretrain.json``."""
    settings = check_pretrain(config["pretrain"])
    params = env.get_attr("params")[0]
    dt = float(env.get_attr("dt")[0])
    teacher = make_opponent(settings["teacher"], role, params, dt)
    start = time.perf_counter()
    history = pretrain(model, env, teacher, settings, float(config["ppo"].get("gamma", 0.99)), seed)
    took = time.perf_counter() - start
    print(f"[pretrain] {settings['rounds']} rounds in {took:.0f} s", flush=True)
    record = {"settings": settings, "rounds": history, "wall_s": took}
    (run_dir / "pretrain.json").write_text(json.dumps(record, indent=2))


def read_curve(path: Path) -> list[dict[str, float]]:
    """The rows of a run's ``curve.csv`` as floats. A row torn by an interruption (missing or
    unparsable values: it is appended in place) is dropped, and the file is rewritten without it
    (atomically), so that the next row starts on a line of its own."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        fields = reader.fieldnames or []
        rows, torn = [], False
        for row in reader:
            try:
                rows.append({k: float(row[k]) for k in fields})
            except (TypeError, ValueError, KeyError):
                torn = True
    text = path.read_text()
    if torn or (text and not text.endswith("\n")):
        tmp = path.with_name(f".{path.name}.tmp")
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields)
            writer.writeheader()
            for row in rows:
                writer.writerow({k: (int(v) if k == "timesteps" else v) for k, v in row.items()})
        tmp.replace(path)
    return rows


def resume_path(path: Path) -> Path:
    """A checkpoint file, or a run directory's latest ``ckpt_*.zip``."""
    if not path.exists():
        raise CheckpointError(f"{path} does not exist: pass a run directory or a checkpoint .zip")
    if path.is_dir():
        found = checkpoint_paths(path)
        if not found:
            raise CheckpointError(f"{path} holds no ckpt_*.zip checkpoint to resume from")
        return found[-1]
    return path


def self_play_config(
    role: str, hyperparams: str | Path, overrides: dict[str, Any] | None = None
) -> dict[str, Any]:
    """``role``'s entry for self-play: its ``self_play.overrides`` (dotted keys, as ``--set``
    takes them) applied first, then ``overrides`` (the command line's, which win)."""
    entry = load_config(role, hyperparams)
    extra = entry.get("self_play", {}).get("overrides") or {}
    if not isinstance(extra, dict):
        raise SystemExit(f"self_play.overrides must be a mapping, got {extra!r}")
    return load_config(role, hyperparams, {**extra, **(overrides or {})})


def self_play_opponents(frozen: Any, config: dict[str, Any]) -> Any:
    """The opponents of one self-play round: the other role's frozen policies in a fraction
    ``self_play.mix`` of the envs, the configured opponents in the rest (so that a role does not
    forget how to play them while it chases the other's latest policy). ``frozen``: one policy,
    or a list of them (a pool of the other role's latest rounds, ``self_play.pool``), which share
    the mix equally. ``None`` before the other role has a policy (round 0 plays the configured
    opponents only)."""
    if frozen is None:
        return None
    pool = list(frozen) if isinstance(frozen, (list, tuple)) else [frozen]
    if not pool:
        return None
    mix = float(config.get("self_play", {}).get("mix", 1.0))
    if not 0.0 < mix <= 1.0:
        raise SystemExit(f"self_play.mix must be in (0, 1], got {mix}")
    if mix == 1.0:
        return pool[0] if len(pool) == 1 else pool
    fixed = configured_opponents(config)
    copies = max(1, round(mix / (1.0 - mix) * len(fixed)))
    # each pooled policy `copies` times and each configured opponent len(pool) times: the pool
    # keeps the share of one frozen policy
    return [policy for policy in pool for _ in range(copies)] + fixed * len(pool)


def self_play_pool(config: dict[str, Any]) -> int:
    """``self_play.pool``: against how many of the other role's latest rounds a role trains
    (default 1: the latest only)."""
    pool = config.get("self_play", {}).get("pool", 1)
    if isinstance(pool, bool) or not isinstance(pool, int) or pool < 1:
        raise SystemExit(f"self_play.pool must be an integer >= 1, got {pool!r}")
    return pool


# self_play's choices, the default first
SELF_PLAY_CHOICES = {
    "keep": ("last", "best", "improved"),
    "validate": ("frozen", "configured"),
}


def self_play_option(config: dict[str, Any], key: str) -> Any:
    """``self_play.keep``: the model a round hands on, ``"last"`` (its end), ``"best"`` (its
    best validated checkpoint) or ``"improved"`` (the same, the model the round started from
    validated too: a round that validates worse hands on what it was given);
    ``self_play.validate``: a round validates against the other role's ``"frozen"`` latest
    policy, the ``"configured"`` first opponent, or a list of opponents (names, checkpoints and
    ``frozen``), the games against all of them scored as one set."""
    choices = SELF_PLAY_CHOICES[key]
    value = config.get("self_play", {}).get(key, choices[0])
    if key == "validate" and isinstance(value, (list, tuple)) and value:
        if not all(isinstance(v, str) and v != "configured" for v in value):
            raise SystemExit(
                f"self_play.validate's list holds opponents' names, checkpoints or 'frozen', "
                f"got {value!r}"
            )
        return list(value)
    if value not in choices:
        raise SystemExit(
            f"self_play.{key} must be one of {list(choices)}"
            + (" or a list of opponents" if key == "validate" else "")
            + f", got {value!r}"
        )
    return value


def self_play_validation(spec: Any, frozen: list[Any] | None, config: dict[str, Any]) -> Any:
    """A round's validation opponent(s) from ``self_play.validate`` (see
    :func:`self_play_option`): ``None`` for the frozen latest policy (``train_role``'s default),
    else the configured first opponent or the list, its ``frozen`` the other role's latest
    policy (left out before there is one)."""
    if spec == "frozen":
        return None
    if spec == "configured":
        return configured_opponents(config)[0]
    latest = [frozen[0]] if frozen else []
    resolved = [p for s in spec for p in (latest if s == "frozen" else [s])]
    return resolved or None


def _describe(opponent: Any, config: dict[str, Any]) -> str:
    if opponent is None:
        return str(config["opponent"])
    if isinstance(opponent, list):
        return "[" + ", ".join(map(policy_name, opponent)) + "]"
    return policy_name(opponent)


def self_play(args: argparse.Namespace, overrides: dict[str, Any]) -> None:
    """Alternating self-play: each round trains the pursuer against the evader's frozen latest
    policy (with ``self_play.pool``, its latest rounds), then the evader against the pursuer's.
    Round 0's opponents are the configured ones."""
    base = Path(args.run_dir)
    configs = {role: self_play_config(role, args.hyperparams, overrides) for role in ENV_IDS}
    models: dict[str, Any] = {"pursuer": None, "evader": None}
    for role, init in (("pursuer", args.init_pursuer), ("evader", args.init_evader)):
        if init:
            models[role] = load_ppo(init)
    # the curriculum (if any) anneals once over all rounds, not within each
    horizon = {
        role: (0 if model is None else int(model.num_timesteps)) + args.rounds * args.round_steps
        for role, model in models.items()
    }
    # each role's settings, checked before any training
    pools = {role: self_play_pool(configs[role]) for role in ENV_IDS}
    validate = {role: self_play_option(configs[role], "validate") for role in ENV_IDS}
    keep = {role: self_play_option(configs[role], "keep") for role in ENV_IDS}
    round_best = {
        role: None if keep[role] == "last" else base / role / "round_best.zip" for role in ENV_IDS
    }
    # each role's rounds' checkpoints (the last is the live model; the earlier ones are reloaded)
    past: dict[str, list[Path]] = {role: [] for role in ENV_IDS}
    for k in range(args.rounds):
        for role in ("pursuer", "evader"):
            name = OTHER_ROLE[role]
            other = models[name]
            frozen = None
            if other is not None:
                earlier = past[name][-pools[role] : -1]
                frozen = [  # the latest first: the round validates against it
                    PPOPolicy(other, name, name=f"ppo_{name}"),
                    *(PPOPolicy(path, name, name=f"ppo_{name}_{path.stem}") for path in earlier),
                ]
            opponent = self_play_opponents(frozen, configs[role])
            validation = self_play_validation(validate[role], frozen, configs[role])
            label = _describe(opponent, configs[role])
            print(f"self-play round {k}: {role} vs {label}", flush=True)
            models[role], run, interrupted = train_role(
                role,
                configs[role],
                args.seed + 1000 * k,
                base / role,
                progress_bar=not args.no_progress,
                opponent=opponent,
                steps=args.round_steps,
                model=models[role],
                overwrite=args.overwrite,
                horizon=horizon[role],
                validation=validation,
                call_best=round_best[role],
                validate_first=keep[role] == "improved",
            )
            if round_best[role] is not None and not interrupted and run.call_best is not None:
                trained = int(models[role].num_timesteps)
                models[role] = load_ppo(round_best[role])  # the round's best validated checkpoint
                # The curriculum and the learning rate go on with the steps trained, not with
                # the kept checkpoint's own count (which would hold them back for good).
                models[role].num_timesteps = trained
            save_atomic(models[role], base / role / f"round_{k}.zip")
            past[role].append(base / role / f"round_{k}.zip")
            if interrupted:
                return
        if args.gap_states >= 0:
            report_gap(k, models, final_params(configs["pursuer"]), args, base / "gap.csv")


GAP_FIELDS = ("round", "scenario_II", "mean", "max", "evader_gain", "pursuer_gain", "seconds")


def report_gap(
    k: int, models: dict[str, Any], params: GameParams, args: argparse.Namespace, path: Path
) -> None:
    """Round ``k``'s NashConv-style gap (:func:`training.exploitability.nashconv_gap`) of the
    pair just trained, on Scenario II's initial state and ``--gap-states`` random states,
    printed and appended to ``path`` (``gap.csv``: the gap at Scenario II, its mean and max
    over all the states, the mean of each side's gain, all over ``W``)."""
    from training.exploitability import nashconv_gap, table_states

    t0 = time.perf_counter()
    states = table_states(args.gap_states, args.seed)
    pursuer = PPOPolicy(models["pursuer"], "pursuer", name="ppo_pursuer")
    evader = PPOPolicy(models["evader"], "evader", name="ppo_evader")
    gap = nashconv_gap(pursuer, evader, states, params, max_time=args.gap_max_time)
    row = {
        "round": k,
        "scenario_II": float(gap.gap[0]),
        "mean": float(gap.gap.mean()),
        "max": float(gap.gap.max()),
        "evader_gain": float(gap.evader_gain.mean()),
        "pursuer_gain": float(gap.pursuer_gain.mean()),
        "seconds": time.perf_counter() - t0,
    }
    new = not path.exists()
    with open(path, "a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=GAP_FIELDS)
        if new:
            writer.writeheader()
        writer.writerow(row)
    print(
        f"self-play round {k}: NashConv-style gap / W on {len(states)} states: Scenario II "
        f"{row['scenario_II']:.3f}, mean {row['mean']:.3f} (evader's gain {row['evader_gain']:.3f}"
        f" + pursuer's {row['pursuer_gain']:.3f}), max {row['max']:.3f} ({row['seconds']:.0f} s)",
        flush=True,
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--role", choices=sorted(ENV_IDS), default="pursuer")
    parser.add_argument("--opponent", help="override the configured opponent (name or .zip)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--run-dir", help="default: runs/<role>_s<seed>")
    parser.add_argument("--hyperparams", default=str(HYPERPARAMS))
    parser.add_argument(
        "--set",
        nargs="+",
        action="extend",
        default=[],
        metavar="KEY=VALUE",
        help="override hyperparameters (repeatable: --set a=1 b=2 --set c=3)",
    )
    parser.add_argument(
        "--resume", help="a checkpoint .zip or a run directory (its latest checkpoint)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--overwrite", action="store_true", help="empty --run-dir if it holds a run, then train"
    )
    parser.add_argument("--self-play", action="store_true")
    parser.add_argument("--rounds", type=int, default=4, help="self-play rounds")
    parser.add_argument("--round-steps", type=int, default=200_000, help="steps per role per round")
    parser.add_argument("--init-pursuer", help="self-play: start the pursuer from this checkpoint")
    parser.add_argument("--init-evader", help="self-play: start the evader from this checkpoint")
    parser.add_argument(
        "--gap-states",
        type=int,
        default=50,
        help="self-play: random states (besides Scenario II's) of each round's NashConv-style "
        "gap, written to <run-dir>/gap.csv (-1: no gap)",
    )
    parser.add_argument(
        "--gap-max-time", type=float, default=40.0, help="self-play: time limit of the gap's games"
    )
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.round_steps < 1:
        raise SystemExit("--rounds and --round-steps must be positive")
    if args.gap_states < -1 or not args.gap_max_time > 0:
        raise SystemExit("--gap-states must be >= -1 and --gap-max-time > 0")
    overrides = parse_overrides(args.set)
    if args.opponent:
        overrides["opponent"] = args.opponent
    try:
        if args.self_play:
            args.run_dir = args.run_dir or f"runs/selfplay_s{args.seed}"
            self_play(args, overrides)
            return 0
        if args.resume:
            checkpoint = resume_path(Path(args.resume))
            run_dir = Path(args.run_dir) if args.run_dir else checkpoint.parent
            meta_path = checkpoint.parent / "run.json"
            if not meta_path.exists():
                raise CheckpointError(
                    f"{meta_path} is missing: cannot tell how {checkpoint} was trained"
                )
            try:
                meta = json.loads(meta_path.read_text())
                config = nested_update(meta["config"], overrides)
            except (json.JSONDecodeError, KeyError, TypeError) as error:
                raise CheckpointError(
                    f"{meta_path} is corrupt ({error}): cannot tell how {checkpoint} was trained"
                ) from error
            check_config(config)
            _, _, interrupted = train_role(
                meta["role"], config, int(meta["seed"]), run_dir, resume=checkpoint,
                progress_bar=not args.no_progress,
            )  # fmt: skip
        else:
            config = load_config(args.role, args.hyperparams, overrides)
            run_dir = Path(args.run_dir or f"runs/{args.role}_s{args.seed}")
            _, _, interrupted = train_role(
                args.role, config, args.seed, run_dir, progress_bar=not args.no_progress,
                overwrite=args.overwrite,
            )  # fmt: skip
    except CheckpointError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 130 if interrupted else 0


if __name__ == "__main__":
    raise SystemExit(main())
