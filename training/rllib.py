"""Multi-agent PPO on Ray RLlib (new API stack): the pursuer and the evader learning at once, or
one role against a registered opponent. Needs the ``rllib`` extra (README, "RLlib").

```bash
python -m training.rllib --run-dir runs/rllib_both                 # both roles, one policy each
python -m training.rllib --role evader --opponent expert --run-dir runs/rllib_evader
python -m training.rllib --resume runs/rllib_both                  # its latest checkpoint
python -m training.rllib --address auto --num-env-runners 32 --num-learners 2   # a Ray cluster
```

Hyperparameters come from ``training/hyperparams/rllib_ppo.yml`` (one entry per role set:
``both``, ``pursuer``, ``evader``); ``--set key=value`` overrides any of them (dotted keys, YAML
values), as for :mod:`training.train`. The run directory receives ``run.json`` (the resolved
configuration, the seed, versions), ``tb/`` (RLlib's results as it reports them, every
numeric entry: TensorBoard events and ``result.json``, one line per iteration),
``checkpoints/iter_<n>/`` (RLlib checkpoints, ``algo.save_to_path``, the last
``checkpoint.keep``; each with ``pe_env.json``, the game its modules were trained in) and
``final/``. Ctrl-C or SIGTERM stops after the running iteration and
saves a checkpoint; ``--resume`` restores the latest (``algo.restore_from_path``) and carries on
to ``n_timesteps``: a run killed outright loses at most the iterations since its last
checkpoint.

A checkpoint's modules play as :mod:`pe_env` policies (:class:`training.rllib_policy.RLlibPolicy`),
so ``python -m training.evaluate --pairs rllib:runs/rllib_both/final:paper_replanned`` scores them.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import platform
import shutil
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pe_env import core
from pe_env.policy import registered_opponents
from pe_env.role_env import OTHER_ROLE
from training.common import CheckpointError, nested_update, parse_overrides

HYPERPARAMS = Path(__file__).parent / "hyperparams" / "rllib_ppo.yml"
ENTRIES = ("both", "pursuer", "evader")
METADATA = "pe_env.json"
CHECKPOINT_PREFIX = "iter_"
TABLE_POTENTIALS = {
    "line_table": "training.common:table_state_potential",
    "nash_table": "training.common:paper_table_state_potential",
    "hji_table": "training.common:feedback_state_potential",
}
"""The adapter's ``shaping`` (a potential factory) for each setting ``env.shaping``: the exact
straight-line value tabulated (``line_table``), the paper's (``nash_table``) or the feedback
game's value from the HJI grid (``hji_table``)."""
KNOWN_KEYS = {
    "opponent", "n_timesteps", "env", "model", "ppo", "env_runners", "learners", "checkpoint",
}  # fmt: skip


def policy_mapping_fn(agent_id: str, episode: Any = None, **kwargs: Any) -> str:
    """Each agent plays its own policy: ``"pursuer"`` -> ``"pursuer"``, ``"evader"`` ->
    ``"evader"``."""
    return agent_id


# ---- configuration ----------------------------------------------------------------------------


def load_config(
    entry: str, hyperparams: str | Path = HYPERPARAMS, overrides: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The YAML entry ``entry`` (``both``, ``pursuer`` or ``evader``) with ``overrides``."""
    if entry not in ENTRIES:
        raise SystemExit(f"--role must be one of {ENTRIES}, got {entry!r}")
    with open(hyperparams) as f:
        table = yaml.safe_load(f)
    if not isinstance(table, dict) or entry not in table:
        raise SystemExit(f"{hyperparams} has no entry {entry!r}")
    config = nested_update(json.loads(json.dumps(table[entry])), overrides or {})
    config["roles"] = list(core.AGENTS) if entry == "both" else [entry]
    check_config(config)
    return config


def check_config(config: dict[str, Any]) -> None:
    """``SystemExit`` with one line naming the setting, for a value that would crash later."""
    unknown = set(config) - KNOWN_KEYS - {"roles"}
    if unknown:
        raise SystemExit(f"unknown setting(s) {sorted(unknown)}; known: {sorted(KNOWN_KEYS)}")
    n = config.get("n_timesteps")
    if not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
        raise SystemExit(f"setting n_timesteps must be a positive integer, got {n!r}")
    ck = config.get("checkpoint") or {}
    for key in ("freq", "keep"):
        value = ck.get(key)
        if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
            raise SystemExit(f"setting checkpoint.{key} must be a positive integer, got {value!r}")
    roles = config["roles"]
    if len(roles) == 1:
        opponent = config.get("opponent")
        if opponent not in registered_opponents():
            raise SystemExit(
                f"setting opponent must be a registered opponent for the {OTHER_ROLE[roles[0]]} "
                f"({', '.join(registered_opponents())}), got {opponent!r}"
            )
    shaping = (config.get("env") or {}).get("shaping", "none")
    if shaping not in ("none", None, *TABLE_POTENTIALS):
        raise SystemExit(
            f"setting env.shaping must be 'none' or one of {tuple(TABLE_POTENTIALS)}, got "
            f"{shaping!r}"
        )
    try:
        make_env(nested_update(json.loads(json.dumps(config)), {"env.shaping": "none"})).close()
    except (TypeError, ValueError) as error:
        raise SystemExit(f"setting env is not a game: {error}") from error


def env_config(config: dict[str, Any]) -> dict[str, Any]:
    """The :class:`pe_env.rllib_env.PursuitEvasionMultiAgentEnv` config of a run."""
    env = dict(config.get("env") or {})
    env["params"] = dict(env.get("params") or {})
    if env.get("shaping", "none") != "none":
        env["shaping_gamma"] = float(config["ppo"].get("gamma", 0.99))
    if env.get("shaping") in TABLE_POTENTIALS:
        env["shaping"] = TABLE_POTENTIALS[env["shaping"]]
    if len(config["roles"]) == 1:
        env["opponents"] = {OTHER_ROLE[config["roles"][0]]: config["opponent"]}
    return env


def make_env(config: dict[str, Any]):
    from pe_env.rllib_env import PursuitEvasionMultiAgentEnv

    return PursuitEvasionMultiAgentEnv(env_config(config))


def build_algo_config(
    config: dict[str, Any],
    seed: int,
    num_env_runners: int | None = None,
    num_learners: int | None = None,
):
    """The ``PPOConfig`` of a run: the env, one policy (and RLModule) per learning role, the
    runners and learners."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    from pe_env.rllib_env import PursuitEvasionMultiAgentEnv

    roles = list(config["roles"])
    runners = dict(config.get("env_runners") or {})
    if num_env_runners is not None:
        runners["num_env_runners"] = int(num_env_runners)
    learners = dict(config.get("learners") or {})
    if num_learners is not None:
        learners["num_learners"] = int(num_learners)
    return (
        PPOConfig()
        .environment(PursuitEvasionMultiAgentEnv, env_config=env_config(config))
        .multi_agent(
            policies=set(roles),
            policy_mapping_fn=policy_mapping_fn,
            policies_to_train=roles,
        )
        .rl_module(model_config=DefaultModelConfig(**(config.get("model") or {})))
        .env_runners(**runners)
        .learners(**learners)
        .training(**(config.get("ppo") or {}))
        .debugging(seed=seed)
    )


# ---- checkpoints ------------------------------------------------------------------------------


def checkpoint_dirs(run_dir: str | os.PathLike[str]) -> list[Path]:
    """The run's checkpoints ``checkpoints/iter_<n>`` (complete ones: with ``pe_env.json``),
    oldest first."""
    root = Path(run_dir) / "checkpoints"
    if not root.is_dir():
        return []
    found = []
    for path in root.iterdir():
        name = path.name
        if name.startswith(CHECKPOINT_PREFIX) and name[len(CHECKPOINT_PREFIX) :].isdigit():
            if (path / METADATA).is_file():
                found.append((int(name[len(CHECKPOINT_PREFIX) :]), path))
    return [p for _, p in sorted(found)]


def checkpoint_metadata(config: dict[str, Any], timesteps: int, iteration: int) -> dict[str, Any]:
    """What a checkpoint's modules need to play as policies: the roles, the env's config and
    observation bounds (raw observations are clipped to them, as the env does)."""
    env = make_env(nested_update(json.loads(json.dumps(config)), {"env.shaping": "none"}))
    try:
        raw = env.game.observation_space("pursuer")
        params = dataclasses.asdict(env.game.params)
        dt = env.game.dt
    finally:
        env.close()
    return {
        "format": "pe_env.rllib/1",
        "roles": list(config["roles"]),
        "opponent": config.get("opponent") if len(config["roles"]) == 1 else None,
        "observation": (config.get("env") or {}).get("observation", "raw"),
        "obs_low": raw.low.tolist(),
        "obs_high": raw.high.tolist(),
        "params": params,
        "dt": dt,
        "timesteps": int(timesteps),
        "iteration": int(iteration),
    }


def save_checkpoint(algo: Any, run_dir: Path, config: dict[str, Any], name: str | None = None):
    """``algo.save_to_path`` into a temporary directory, then renamed into place: a checkpoint
    directory with ``pe_env.json`` is complete. Keeps the last ``checkpoint.keep``."""
    steps = lifetime_steps(algo)
    final = name is not None
    name = name or f"{CHECKPOINT_PREFIX}{algo.iteration:06d}"
    root = run_dir if final else run_dir / "checkpoints"
    root.mkdir(parents=True, exist_ok=True)
    target = root / name
    tmp = root / f".{name}.{os.getpid()}.tmp"
    if tmp.exists():
        shutil.rmtree(tmp)
    algo.save_to_path(str(tmp.resolve()))
    meta = checkpoint_metadata(config, steps, algo.iteration)
    (tmp / METADATA).write_text(json.dumps(meta, indent=2))
    if target.exists():
        shutil.rmtree(target)
    os.replace(tmp, target)
    if not final:
        keep = int(config["checkpoint"]["keep"])
        for old in checkpoint_dirs(run_dir)[:-keep]:
            shutil.rmtree(old, ignore_errors=True)
    return target


def lifetime_steps(algo: Any) -> int:
    """Environment steps sampled so far (all runners), as RLlib counts them."""
    from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME

    nested = (ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME)
    for key in (NUM_ENV_STEPS_SAMPLED_LIFETIME, nested):
        with contextlib.suppress(Exception):
            value = algo.metrics.peek(key, default=None)
            if value is not None:
                return int(value)
    return 0


def check_checkpoint(path: Path) -> dict[str, Any]:
    """The ``pe_env.json`` of an RLlib checkpoint directory, or ``CheckpointError``."""
    meta_path = path / METADATA
    if not path.is_dir():
        raise CheckpointError(f"{path} is not an RLlib checkpoint directory")
    if not meta_path.is_file():
        raise CheckpointError(f"{path} has no {METADATA}: not a checkpoint of training.rllib")
    try:
        meta = json.loads(meta_path.read_text())
        if meta.get("format") != "pe_env.rllib/1":
            raise ValueError(f"format {meta.get('format')!r}")
        missing = {"roles", "obs_low", "obs_high"} - set(meta)
        if missing:
            raise KeyError(f"no {sorted(missing)}")
    except (json.JSONDecodeError, ValueError, KeyError, TypeError) as error:
        raise CheckpointError(f"{meta_path} is corrupt ({error})") from error
    return meta


# ---- the run ----------------------------------------------------------------------------------


def require_ray() -> Any:
    """The ``ray`` module, or ``SystemExit`` saying how to install the ``rllib`` extra."""
    try:
        import ray
        import ray.rllib
    except ImportError as error:
        raise SystemExit(
            f"Ray RLlib is not installed here ({error}): it is the rllib extra, installed in its "
            f"own environment (README, 'RLlib')"
        ) from error
    return ray


def init_ray(address: str | None, num_cpus: int | None) -> None:
    """Join the cluster at ``address`` (``"auto"``: the one ``ray start`` set up here), or start a
    local Ray with ``num_cpus``."""
    ray = require_ray()

    if ray.is_initialized():
        return
    if address:
        ray.init(address=address)
    else:
        ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)


class ResultLog:
    """RLlib's results as it reports them (``algo.train()``'s dict): every numeric entry,
    flattened (``env_runners/agent_episode_returns_mean/pursuer``), as TensorBoard scalars at the
    lifetime step count in ``tb/``, and one JSON line per iteration in ``tb/result.json``."""

    def __init__(self, tb_dir: Path) -> None:
        from tensorboardX import SummaryWriter

        tb_dir.mkdir(parents=True, exist_ok=True)
        self.writer = SummaryWriter(str(tb_dir), flush_secs=30)
        self.json = open(tb_dir / "result.json", "a")

    def log(self, result: dict[str, Any], steps: int) -> None:
        flat = {
            key: float(value)
            for key, value in _flatten(result).items()
            if isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, bool)
        }
        for key, value in flat.items():
            if np.isfinite(value):
                self.writer.add_scalar(f"ray/{key}", value, global_step=steps)
        self.writer.flush()
        self.json.write(json.dumps(flat) + "\n")
        self.json.flush()

    def close(self) -> None:
        self.writer.close()
        self.json.close()


def _flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, f"{name}/"))
        else:
            out[name] = value
    return out


def write_metadata(run_dir: Path, config: dict[str, Any], seed: int, extra: dict[str, Any]):
    import ray
    import torch

    meta = {
        "roles": config["roles"],
        "seed": seed,
        "config": config,
        "versions": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "torch": torch.__version__,
            "ray": ray.__version__,
        },
        "command": sys.argv,
        **extra,
    }
    tmp = run_dir / ".run.json.tmp"
    tmp.write_text(json.dumps(meta, indent=2, default=str))
    tmp.replace(run_dir / "run.json")


def train(
    config: dict[str, Any],
    seed: int,
    run_dir: Path,
    *,
    resume: Path | None = None,
    address: str | None = None,
    num_cpus: int | None = 2,
    num_env_runners: int | None = None,
    num_learners: int | None = None,
    max_iterations: int | None = None,
    verbose: bool = True,
) -> tuple[Path, bool]:
    """Train (or continue from ``resume``) up to ``n_timesteps``; returns the last checkpoint
    written and whether a signal stopped the run. ``max_iterations`` caps this call's
    iterations (tests)."""
    import torch
    from ray.rllib.algorithms.ppo import PPO

    torch.set_num_threads(1)  # the local runner and learner, as Ray's actors run
    init_ray(address, num_cpus)
    run_dir.mkdir(parents=True, exist_ok=True)
    # A resumed run seeds its envs with seed + the steps done, so as not to replay its episodes
    # (the weights and optimiser states come from the checkpoint).
    done = 0 if resume is None else int(check_checkpoint(resume)["timesteps"])
    algo_config = build_algo_config(config, seed + done, num_env_runners, num_learners)
    algo = PPO(config=algo_config)
    if resume is not None:
        try:
            algo.restore_from_path(str(resume.resolve()))
        except Exception as error:  # whatever pickle, torch or RLlib raise for a bad file
            algo.stop()
            raise CheckpointError(
                f"checkpoint {resume} cannot be restored ({type(error).__name__}: {error}). "
                f"Nothing was changed: pass an earlier checkpoint to --resume"
            ) from error
    for root in (run_dir, run_dir / "checkpoints"):  # left by a run killed while saving
        for torn in root.glob(".*.tmp") if root.is_dir() else ():
            shutil.rmtree(torn, ignore_errors=True)
    log = ResultLog(run_dir / "tb")
    stop = {"requested": False}

    def handler(signum: int, frame: Any) -> None:
        print(f"\nsignal {signum}: stopping after this iteration and saving a checkpoint")
        stop["requested"] = True

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    last = None
    try:
        runners = algo_config.num_env_runners
        write_metadata(
            run_dir,
            config,
            seed,
            {
                "num_env_runners": runners,
                "num_learners": algo_config.num_learners,
                "address": address,
                "resumed_from": None if resume is None else str(resume),
            },
        )
        total = int(config["n_timesteps"])
        freq = int(config["checkpoint"]["freq"])
        done_iterations = 0
        t0 = time.perf_counter()
        while lifetime_steps(algo) < total and not stop["requested"]:
            if max_iterations is not None and done_iterations >= max_iterations:
                break
            result = algo.train()
            done_iterations += 1
            log.log(result, lifetime_steps(algo))
            if verbose:
                print(progress_line(result, lifetime_steps(algo), total, time.perf_counter() - t0))
            if algo.iteration % freq == 0:
                last = save_checkpoint(algo, run_dir, config)
        interrupted = lifetime_steps(algo) < total
        if last is None or last.name != f"{CHECKPOINT_PREFIX}{algo.iteration:06d}":
            last = save_checkpoint(algo, run_dir, config)
        if not interrupted:
            last = save_checkpoint(algo, run_dir, config, name="final")
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        algo.stop()
        log.close()
    return last, interrupted and stop["requested"]


def progress_line(result: dict[str, Any], steps: int, total: int, seconds: float) -> str:
    runners = result.get("env_runners", {})
    returns = runners.get("agent_episode_returns_mean") or {}
    parts = [f"iter {result.get('training_iteration')}", f"steps {steps}/{total}"]
    length = runners.get("episode_len_mean")
    if length is not None:
        parts.append(f"episode length {length:.1f}")
    for agent, value in sorted(returns.items()):
        parts.append(f"{agent} return {value:.3f}")
    parts.append(f"{seconds:.0f} s")
    return ", ".join(parts)


def resume_path(path: Path) -> Path:
    """A checkpoint directory, or a run directory's latest checkpoint."""
    if not path.exists():
        raise CheckpointError(f"{path} does not exist: pass a run directory or a checkpoint")
    if (path / METADATA).is_file():
        check_checkpoint(path)
        return path
    found = checkpoint_dirs(path)
    if not found:
        raise CheckpointError(f"{path} holds no checkpoints/iter_* checkpoint to resume from")
    check_checkpoint(found[-1])
    return found[-1]


def _run_dir_of(checkpoint: Path) -> Path:
    parent = checkpoint.parent
    return parent.parent if parent.name == "checkpoints" else parent


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--role",
        choices=ENTRIES,
        default="both",
        help="both (default: pursuer and evader learn at once), or one role vs --opponent",
    )
    parser.add_argument("--opponent", help="one role: the other's registered opponent")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--run-dir", help="default: runs/rllib_<role>_s<seed>")
    parser.add_argument("--hyperparams", default=str(HYPERPARAMS))
    parser.add_argument(
        "--set", nargs="+", action="extend", default=[], metavar="KEY=VALUE",
        help="override hyperparameters (repeatable)",
    )  # fmt: skip
    parser.add_argument("--resume", help="a run directory (its latest checkpoint) or a checkpoint")
    parser.add_argument("--overwrite", action="store_true", help="empty --run-dir first")
    parser.add_argument(
        "--address", help="join this Ray cluster ('auto': the one started here by `ray start`)"
    )
    parser.add_argument(
        "--num-cpus", type=int, default=2, help="CPUs of the local Ray (without --address)"
    )
    parser.add_argument("--num-env-runners", type=int, help="remote sampling actors (0: local)")
    parser.add_argument("--num-learners", type=int, help="remote learner actors (0: local)")
    parser.add_argument("--max-iterations", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    require_ray()
    for name in ("num_env_runners", "num_learners"):
        value = getattr(args, name)
        if value is not None and value < 0:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 0, got {value}")
    overrides = parse_overrides(args.set)
    try:
        if args.resume:
            checkpoint = resume_path(Path(args.resume))
            run_dir = Path(args.run_dir) if args.run_dir else _run_dir_of(checkpoint)
            meta_path = _run_dir_of(checkpoint) / "run.json"
            try:
                meta = json.loads(meta_path.read_text())
                config = nested_update(meta["config"], overrides)
                seed = int(meta["seed"])
            except (OSError, json.JSONDecodeError, KeyError, TypeError) as error:
                raise CheckpointError(
                    f"{meta_path} is missing or corrupt ({error}): cannot tell how {checkpoint} "
                    f"was trained"
                ) from error
            check_config(config)
        else:
            if args.opponent:
                if args.role == "both":
                    raise SystemExit("--opponent needs --role pursuer or --role evader")
                overrides["opponent"] = args.opponent
            config = load_config(args.role, args.hyperparams, overrides)
            seed = args.seed
            run_dir = Path(args.run_dir or f"runs/rllib_{args.role}_s{seed}")
            held = [p for p in run_dir.iterdir()] if run_dir.exists() else []
            if held and not args.overwrite:
                raise CheckpointError(
                    f"{run_dir} already holds a run: pass --resume {run_dir} to continue it, "
                    f"--overwrite to start again, or another --run-dir"
                )
            for path in held:
                shutil.rmtree(path) if path.is_dir() else path.unlink()
            checkpoint = None
        last, interrupted = train(
            config, seed, run_dir, resume=checkpoint, address=args.address,
            num_cpus=None if args.address else args.num_cpus,
            num_env_runners=args.num_env_runners, num_learners=args.num_learners,
            max_iterations=args.max_iterations,
        )  # fmt: skip
    except CheckpointError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"checkpoint: {last}")
    return 130 if interrupted else 0


if __name__ == "__main__":
    raise SystemExit(main())
