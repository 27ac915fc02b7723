"""Sampling throughput of RLlib's env runners on the game, against stable-baselines3's rollouts.

Usage (the ``rllib`` extra; README, "RLlib")::

    python benchmarks/bench_rllib.py                 # the README's table (a few minutes)
    python benchmarks/bench_rllib.py --repeats 3 --steps 2000

Rows (env-steps per second: one step of one game, both agents acting; median of ``--repeats``
timed runs after one warm-up, min and max beside it):

* RLlib PPO (new API stack), ``training/hyperparams/rllib_ppo.yml``'s model and observation
  (no shaping), ``--envs`` games per runner: both roles learning (the multi-agent env, two
  modules), and the pursuer alone against the ``"straight"`` evader; with 0 env runners (the
  local one samples), 1 and 2 (remote actors sampling in parallel; the driver only gathers).
  Timed: ``synchronous_parallel_sample`` of ``--steps`` env steps, as ``PPO.training_step``
  calls it, with exploration (the module's forward pass, the connectors, the episode records).
* stable-baselines3 PPO, the same MLP on the same features (``GameFeatures``): ``collect_rollouts``
  of ``--steps`` steps for the pursuer against ``"straight"``, on ``--envs`` role envs in a
  ``DummyVecEnv`` and on pe-env's batched SB3 ``VecEnv`` (``make_sb3_vec_env``) of ``--envs``
  and of 64 games.
* The game alone: the RLlib adapter stepped with fixed actions (no policy), the share of the
  sampling time that a batched game could save at most.

Learning is not timed. The machine is shared: compare rows of one run.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np

from pe_env.rllib_env import PursuitEvasionMultiAgentEnv
from training import rllib as trainer

ENV = {"dt": 0.05, "max_time": 20.0, "observation": "features", "shaping": "none"}


def timed(run: Callable[[], int], repeats: int) -> tuple[float, float, float]:
    """``(median, min, max)`` steps per second over ``repeats`` runs, after one warm-up."""
    run()
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        steps = run()
        rates.append(steps / (time.perf_counter() - t0))
    return statistics.median(rates), min(rates), max(rates)


def rllib_row(role: str, runners: int, envs: int, steps: int, repeats: int):
    from ray.rllib.execution.rollout_ops import synchronous_parallel_sample

    overrides = {
        "env.dt": ENV["dt"],
        "env.max_time": ENV["max_time"],
        "env.shaping": "none",
        "env_runners.num_envs_per_env_runner": envs,
    }
    if role != "both":
        overrides["opponent"] = "straight"
    config = trainer.load_config(role, overrides=overrides)
    algo = trainer.build_algo_config(config, 0, num_env_runners=runners).build_algo()
    group = algo.env_runner_group

    def run() -> int:
        episodes = synchronous_parallel_sample(
            worker_set=group, max_env_steps=steps, concat=True, _uses_new_env_runners=True
        )
        return sum(e.env_steps() for e in episodes)

    try:
        return timed(run, repeats)
    finally:
        algo.stop()


def sb3_row(kind: str, envs: int, steps: int, repeats: int):
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    import pe_env
    from training.common import GameFeatures

    torch.set_num_threads(1)
    kwargs = {"dt": ENV["dt"], "max_time": ENV["max_time"], "opponent": "straight"}
    if kind == "dummy":
        env = VecMonitor(
            DummyVecEnv([lambda: gym.make("pe_env/Pursuer-v1", **kwargs) for _ in range(envs)])
        )
    else:
        env = pe_env.make_sb3_vec_env(envs, "pursuer", **kwargs)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=max(1, steps // envs),
        batch_size=64,
        policy_kwargs={
            "features_extractor_class": GameFeatures,
            "net_arch": {"pi": [128, 128], "vf": [128, 128]},
        },
        device="cpu",
        seed=0,
    )
    _, callback = model._setup_learn(10**9, None)
    callback.on_training_start(locals(), globals())

    def run() -> int:
        model.collect_rollouts(model.env, callback, model.rollout_buffer, model.n_steps)
        return model.n_steps * envs

    return timed(run, repeats)


def game_row(steps: int, repeats: int):
    env = PursuitEvasionMultiAgentEnv(ENV)
    action = {"pursuer": np.array([0.6, 0.8], np.float32), "evader": np.array([1, 0], np.float32)}

    def run() -> int:
        env.reset(seed=0)
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(action)
            if term["__all__"] or trunc["__all__"]:
                env.reset()
        return steps

    return timed(run, repeats)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--steps", type=int, default=4000, help="env steps per timed run")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--envs", type=int, default=8, help="games per RLlib runner / SB3 VecEnv")
    ap.add_argument("--runners", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--no-sb3", action="store_true")
    args = ap.parse_args()
    import ray
    import torch

    torch.set_num_threads(1)  # as Ray's actors and the SB3 trainer run

    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    rows = []
    try:
        for role in ("both", "pursuer"):
            for runners in args.runners:
                label = "both roles learning" if role == "both" else "pursuer vs straight"
                rate = rllib_row(role, runners, args.envs, args.steps, args.repeats)
                rows.append((f"RLlib, {label}, {runners} env runners x {args.envs} envs", rate))
                print(rows[-1], flush=True)
    finally:
        ray.shutdown()
    if not args.no_sb3:
        for kind, envs in (("dummy", args.envs), ("batched", args.envs), ("batched", 64)):
            what = "DummyVecEnv of role envs" if kind == "dummy" else "pe-env batched VecEnv"
            rate = sb3_row(kind, envs, args.steps, args.repeats)
            rows.append((f"SB3, pursuer vs straight, {what} x {envs}", rate))
            print(rows[-1], flush=True)
    rows.append(("the RLlib adapter alone, fixed actions (no policy)", game_row(20_000, 3)))
    print(
        f"\n{platform.machine()}, {os.cpu_count()} CPUs; {args.steps} env steps per run, median "
        f"of {args.repeats} (min-max)\n"
    )
    print("| what | env-steps/s |\n|---|---|")
    for label, (median, low, high) in rows:
        print(f"| {label} | {median:,.0f} ({low:,.0f}-{high:,.0f}) |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
