"""Throughput of pe-env's environments beside the environments people would pick instead.

Usage::

    python benchmarks/bench_envs.py            # the full table (a few minutes)
    python benchmarks/bench_envs.py --quick    # fewer and shorter runs (about a minute)
    python benchmarks/bench_envs.py --only vector vmas   # rows whose name contains a word
    python benchmarks/bench_envs.py --profile  # CPU time per part of a vector env step, N = 65536

Each row is timed ``--repeats`` times after one warm-up run; the table gives the median rate and
the min and max over the repeats. Rates count env-steps (one step of one game; a batched step of
``N`` games is ``N`` env-steps), or states for the solver and samples for the PPO update. Rows:

* pe-env: the PettingZoo ``ParallelEnv`` and the Gymnasium role env (one game each), the
  Gymnasium vector env and the stable-baselines3 ``VecEnv`` (``N`` games in one batched step)
  against the "straight" opponent and against the Nash evader re-planned every step (``solve``
  each step), and the evader's vector env against the re-planning ``"paper_replanned"`` pursuer (the
  solver at an episode's first step, then :func:`baselines.policies.first_reach`);
* PettingZoo MPE2 ``simple_tag`` with one pursuer and one evader (parallel API, continuous
  actions, no obstacles) and VMAS ``simple_tag`` 1v1 batched on the CPU: the peers, skipped with
  a message if not installed (``pip install -e ".[bench]"`` and then
  ``pip install --no-deps mpe2 vmas``, next to torch 2.13; see the README);
* a bare NumPy double-integrator kernel (float32, in place: project the actions, integrate,
  clamp the speed, move the evader, write the observations; no exact saturation, no capture
  test): the ceiling of any NumPy env of this game;
* the Nash solver (:func:`baselines.nash.solve`) on a mixed batch of states, and one PPO update of
  stable-baselines3 (its default ``n_steps=2048``, ``batch_size=64``, ``n_epochs=10``, an
  ``MlpPolicy`` on 8 envs) for comparison.

Batched envs are timed in their steady state (after a warm-up that brings the pursuers to their
speed cap, where the motion is costlier); the single-game envs' warm-up run does the same.
Timings share the machine with whatever else runs on it: compare rows of one run. On a shared
machine ``--clock cpu`` times by the process's CPU time (all its threads, so torch's too)
instead of the wall clock, which removes most of the time-slicing noise (not the cache and memory
contention). The last line gives the vector env at N = 65536 as a fraction of the ceiling.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import pe_env
from pe_env import GameParams, core

BENCH_INSTALL = 'pip install -e ".[bench]" && pip install --no-deps mpe2==1.1.1 vmas==1.5.2'


@dataclass(frozen=True)
class Case:
    """One row: ``setup(n)`` returns ``run()``, which does a fixed amount of work and returns how
    many units (env-steps, states, samples) it did."""

    name: str
    sizes: tuple[int, ...]
    unit: str
    setup: Callable[[int, bool], Callable[[], int]]
    note: str = ""


class Skip(Exception):
    """A row that cannot run here (a peer not installed); the message says how to install it."""


# ---- pe-env ------------------------------------------------------------------------------------


def _actions(rng: np.random.Generator, shape: tuple[int, ...], k: int = 8) -> list[np.ndarray]:
    """``k`` arrays of random actions, some outside the unit disk (the envs project them)."""
    return [rng.uniform(-1.2, 1.2, shape).astype(np.float32) for _ in range(k)]


def parallel_env_case(n: int, quick: bool) -> Callable[[], int]:
    penv = pe_env.parallel_env()
    penv.reset(seed=0)
    actions = [
        {"pursuer": p, "evader": e}
        for p, e in zip(*(_actions(np.random.default_rng(i), (2,)) for i in range(2)), strict=True)
    ]
    steps = 3_000 if quick else 20_000

    def run() -> int:
        for k in range(steps):
            if not penv.agents:
                penv.reset()
            penv.step(actions[k % 8])
        return steps

    return run


def role_env_case(n: int, quick: bool) -> Callable[[], int]:
    env = pe_env.PursuerEnv(opponent="straight")
    env.reset(seed=0)
    actions = _actions(np.random.default_rng(0), (2,))
    steps = 3_000 if quick else 20_000

    def run() -> int:
        for k in range(steps):
            _, _, terminated, truncated, _ = env.step(actions[k % 8])
            if terminated or truncated:
                env.reset()
        return steps

    return run


def _warm_up(step: Callable[[int], object], quick: bool) -> None:
    """Play until the steady state: the cycled random actions drift every pursuer up to its speed
    cap within ~6 s of game time, where every step slides along the cap (the costlier motion)."""
    for k in range(200 if quick else 600):
        step(k)


def _batched_steps(n: int, quick: bool) -> int:
    """Steps per run of a batched env of ``n`` games: about 0.1-0.5 s of work."""
    steps = max(5, min(2_000, 2_000_000 // n))
    return max(3, steps // 5) if quick else steps


def vector_env_case(
    opponent: str, role: str = "pursuer"
) -> Callable[[int, bool], Callable[[], int]]:
    def setup(n: int, quick: bool) -> Callable[[], int]:
        if opponent.startswith("paper_replanned"):
            _require_nash()
        env = pe_env.PursuitEvasionVectorEnv(n, role, opponent)
        env.reset(seed=0)
        actions = _actions(np.random.default_rng(0), (n, 2), 4)
        steps = _batched_steps(n, quick)
        if opponent.startswith("paper_replanned"):  # the opponent dominates: a few steps
            steps = max(1 if quick else 2, steps // 20)
            if role == "evader":  # the pursuer plans with `solve` at an episode's first step
                for k in range(2):  # only, then intercepts (`first_reach`): time the latter
                    env.step(actions[k % 4])
        else:
            _warm_up(lambda k: env.step(actions[k % 4]), quick)

        def run() -> int:
            for k in range(steps):
                env.step(actions[k % 4])
            return steps * n

        return run

    return setup


def sb3_vec_env_case(n: int, quick: bool) -> Callable[[], int]:
    env = pe_env.make_sb3_vec_env(n, "pursuer", "straight")
    env.seed(0)
    env.reset()
    actions = _actions(np.random.default_rng(0), (n, 2), 4)
    steps = _batched_steps(n, quick)
    _warm_up(lambda k: env.step(actions[k % 4]), quick)

    def run() -> int:
        for k in range(steps):
            env.step(actions[k % 4])
        return steps * n

    return run


def _require_nash() -> None:
    try:
        import baselines.nash  # noqa: F401
    except ImportError as error:
        raise Skip(f"baselines.nash is not available ({error})") from error


# ---- peers -------------------------------------------------------------------------------------


def mpe2_case(n: int, quick: bool) -> Callable[[], int]:
    try:
        import mpe2
    except ImportError as error:
        raise Skip(f"MPE2 is not installed: {BENCH_INSTALL}") from error
    import importlib

    for version in ("simple_tag_v3", "simple_tag_v4"):
        try:
            simple_tag = importlib.import_module(f"mpe2.{version}")
            break
        except ImportError:
            continue
    else:
        raise Skip(f"mpe2 {mpe2.__version__} has no simple_tag module")
    env = simple_tag.parallel_env(
        num_good=1, num_adversaries=1, num_obstacles=0, continuous_actions=True
    )
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = [
        {
            agent: rng.uniform(0.0, 1.0, env.action_space(agent).shape).astype(np.float32)
            for agent in env.possible_agents
        }
        for _ in range(8)
    ]
    steps = 500 if quick else 3_000

    def run() -> int:
        for k in range(steps):
            if not env.agents:
                env.reset()
            env.step(actions[k % 8])
        return steps

    return run


def vmas_case(n: int, quick: bool) -> Callable[[], int]:
    try:
        import torch
        import vmas
    except ImportError as error:
        raise Skip(f"VMAS is not installed: {BENCH_INSTALL} ({error})") from error
    env = vmas.make_env(
        "simple_tag",
        num_envs=n,
        device="cpu",
        continuous_actions=True,
        num_good_agents=1,
        num_adversaries=1,
        num_landmarks=0,
        seed=0,
    )
    env.reset()
    generator = torch.Generator().manual_seed(0)
    actions = [
        [2.0 * torch.rand((n, 2), generator=generator) - 1.0 for _ in env.agents] for _ in range(4)
    ]
    steps = _batched_steps(n, quick) // 4

    def run() -> int:
        with torch.no_grad():
            for k in range(steps):
                env.step(actions[k % 4])
        return steps * n

    return run


# ---- the ceiling, the solver, a PPO update -----------------------------------------------------


def kernel_case(n: int, quick: bool) -> Callable[[], int]:
    """A bare NumPy double integrator: the least work a NumPy env of this game does per step."""
    f32 = np.float32
    params = GameParams()
    dt = f32(0.01)
    accel_dt = f32(params.pursuer_max_accel) * dt
    speed_dt = f32(params.evader_max_speed) * dt
    max_speed = f32(params.pursuer_max_speed)
    rng = np.random.default_rng(0)
    state = rng.standard_normal((6, n)).astype(f32)  # component-major: px, py, vx, vy, ex, ey
    thrusts, velocities = (_actions(rng, (n, 2), 2) for _ in range(2))
    actions = [(a.T.copy(), b.T.copy()) for a, b in zip(thrusts, velocities, strict=True)]
    obs = np.empty((n, 4), dtype=f32)
    t1, t2 = np.empty(n, dtype=f32), np.empty(n, dtype=f32)
    one = f32(1.0)

    def inverse_norm(x: np.ndarray, y: np.ndarray, bound: np.float32, scale: np.float32) -> None:
        """t1 = scale / max(|(x, y)|, bound)."""
        np.multiply(x, x, out=t1)
        np.multiply(y, y, out=t2)
        np.add(t1, t2, out=t1)
        np.sqrt(t1, out=t1)
        np.maximum(t1, bound, out=t1)
        np.divide(scale, t1, out=t1)

    def kernel(thrust: np.ndarray, velocity: np.ndarray) -> None:
        px, py, vx, vy, ex, ey = state  # views: updated in place
        inverse_norm(thrust[0], thrust[1], one, accel_dt)  # thrust projected on the disk
        vx += np.multiply(thrust[0], t1, out=t2)
        vy += np.multiply(thrust[1], t1, out=t2)
        inverse_norm(vx, vy, max_speed, max_speed)  # speed clamped to the cap
        vx *= t1
        vy *= t1
        px += np.multiply(vx, dt, out=t2)
        py += np.multiply(vy, dt, out=t2)
        inverse_norm(velocity[0], velocity[1], one, speed_dt)
        ex += np.multiply(velocity[0], t1, out=t2)
        ey += np.multiply(velocity[1], t1, out=t2)
        np.subtract(ex, px, out=obs[:, 0])
        np.subtract(ey, py, out=obs[:, 1])
        obs[:, 2] = vx
        obs[:, 3] = vy

    steps = _batched_steps(n, quick)

    def run() -> int:
        for k in range(steps):
            kernel(*actions[k % 2])
        return steps * n

    return run


def mixed_states(n: int, params: GameParams, rng: np.random.Generator) -> np.ndarray:
    """A batch as a vector env meets it: default starts, pursuers at their cap, far evaders."""
    states = core.sample_initial_states(rng, params, n)
    kind = rng.random(n)
    heading = rng.uniform(-np.pi, np.pi, n)
    capped = kind < 0.4
    states[capped, 2] = params.pursuer_max_speed * np.cos(heading[capped])
    states[capped, 3] = params.pursuer_max_speed * np.sin(heading[capped])
    far = kind > 0.8
    states[far, 4:6] *= rng.uniform(2.0, 5.0, (int(far.sum()), 1))
    return states


def solver_case(n: int, quick: bool) -> Callable[[], int]:
    _require_nash()
    from baselines.nash import solve

    # point capture, as the Nash policies and the shaping table plan (the radius-aware solver is
    # about 5x slower; benchmarks/bench_solver.py --radius times it)
    params = GameParams(capture_radius=0.0)
    states = mixed_states(n, params, np.random.default_rng(0))
    calls = 1

    def run() -> int:
        for _ in range(calls):
            solve(states, params)
        return calls * n

    return run


def ppo_update_case(n: int, quick: bool) -> Callable[[], int]:
    try:
        from stable_baselines3 import PPO
    except ImportError as error:
        raise Skip("stable-baselines3 is not installed: pip install -e '.[train]'") from error
    env = pe_env.make_sb3_vec_env(n, "pursuer", "straight")
    model = PPO("MlpPolicy", env, seed=0, device="cpu")
    model.learn(model.n_steps * n)  # fills the rollout buffer (and runs one update)
    samples = model.n_steps * n * model.n_epochs

    def run() -> int:
        model.train()
        return samples

    return run


CASES = (
    Case("pe_env ParallelEnv", (1,), "env-steps/s", parallel_env_case, "PettingZoo parallel API"),
    Case("pe_env RoleEnv", (1,), "env-steps/s", role_env_case, "Gymnasium, straight opponent"),
    Case(
        "pe_env VectorEnv",
        (1, 1024, 65536),
        "env-steps/s",
        vector_env_case("straight"),
        "Gymnasium make_vec, straight opponent",
    ),
    Case(
        "pe_env SB3 VecEnv",
        (1024, 65536),
        "env-steps/s",
        sb3_vec_env_case,
        "straight opponent, list of info dicts",
    ),
    Case(
        "pe_env VectorEnv P/paper",
        (1024, 65536),
        "env-steps/s",
        vector_env_case("paper_replanned"),
        "Nash evader re-planned every step",
    ),
    Case(
        "pe_env VectorEnv E/paper",
        (1024, 65536),
        "env-steps/s",
        vector_env_case("paper_replanned", "evader"),
        "evader env, re-planning Nash pursuer",
    ),
    Case("MPE2 simple_tag 1v1", (1,), "env-steps/s", mpe2_case, "parallel API, continuous"),
    Case("VMAS simple_tag 1v1", (1024, 16384), "env-steps/s", vmas_case, "CPU, torch"),
    Case("NumPy kernel (ceiling)", (65536,), "env-steps/s", kernel_case, "float32, in place"),
    Case("Nash solver", (65536,), "states/s", solver_case, "baselines.nash.solve, mixed, r = 0"),
    Case("SB3 PPO update", (8,), "samples/s", ppo_update_case, "2048 x 8 samples x 10 epochs"),
)


CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


def measure(
    run: Callable[[], int], repeats: int, clock: Callable[[], float] = time.perf_counter
) -> tuple[float, float, float]:
    """(median, min, max) rate of ``run`` over ``repeats`` timed calls after one warm-up."""
    run()
    rates = []
    for _ in range(repeats):
        start = clock()
        units = run()
        rates.append(units / (clock() - start))
    return float(np.median(rates)), min(rates), max(rates)


# (label, function) rows of the --profile breakdown: cProfile's cumulative CPU time of each.
PROFILE_ROWS = (
    ("env.step", "vector_env.py", "step"),
    ("  GameBatch.play", "vector_env.py", "play"),
    ("    action checks (both)", "core.py", "checked_actions"),
    ("    core.transition", "core.py", "transition"),
    ("      motion, compiled pass", "_kernels.py", "step_rows"),
    ("      slides' expm1/atan/log1p", "dynamics.py", "_finish_slides"),
    ("      capture search", "dynamics.py", "_capture"),
    ("      state at capture", "dynamics.py", "propagate"),
    ("    rewards", "core.py", "pursuer_reward"),
    ("    opponent act", "policy.py", "act"),
    ("  observations", "core.py", "observe_clipped"),
    ("  auto-resets", "vector_env.py", "reset_rows"),
    ("  infos", "vector_env.py", "_infos"),
)


def profile(quick: bool) -> None:
    """CPU time per component of one vector env step (straight opponent, N = 65536, steady
    state), from cProfile (its own overhead included, a few per cent), and the ceiling kernel
    timed in the same process."""
    import cProfile
    import pstats

    n = 65536
    env = pe_env.PursuitEvasionVectorEnv(n, "pursuer", "straight")
    env.reset(seed=0)
    actions = _actions(np.random.default_rng(0), (n, 2), 4)
    _warm_up(lambda k: env.step(actions[k % 4]), quick)
    steps = 30 if quick else 100
    profiler = cProfile.Profile(time.process_time)
    profiler.enable()
    for k in range(steps):
        env.step(actions[k % 4])
    profiler.disable()
    stats = pstats.Stats(profiler).stats  # type: ignore[attr-defined]
    kernel = kernel_case(n, quick)
    kernel()
    start = time.process_time()
    units = kernel()
    ceiling = units / (time.process_time() - start)
    total = None
    print(f"{'component (CPU time per step)':<34} {'ms':>7} {'ns/env-step':>12} {'share':>6}")
    for label, filename, function in PROFILE_ROWS:
        cumulative = [
            row[3]
            for (path, _, name), row in stats.items()
            if name == function and path.endswith(filename)
        ]
        seconds = sum(cumulative) / steps
        total = total or seconds
        print(
            f"{label:<34} {seconds * 1e3:7.3f} {seconds / n * 1e9:12.1f} "
            f"{100 * seconds / total:5.0f}%"
        )
    rate = n / total
    print(
        f"ceiling kernel, same process: {1e9 / ceiling:.1f} ns/env-step; env.step "
        f"{_rate(rate)} env-steps/s = {100 * rate / ceiling:.1f}% of the ceiling ({_rate(ceiling)})"
    )


def _rate(value: float) -> str:
    for scale, suffix in ((1e6, "M"), (1e3, "k")):
        if value >= scale:
            return f"{value / scale:.3g}{suffix}"
    return f"{value:.3g}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer and shorter runs")
    parser.add_argument("--repeats", type=int, default=None, help="timed runs per row (5; 3)")
    parser.add_argument("--only", nargs="+", default=None, help="rows whose name has a word")
    parser.add_argument(
        "--clock", choices=sorted(CLOCKS), default="wall", help="wall clock or CPU time (wall)"
    )
    parser.add_argument(
        "--profile", action="store_true", help="CPU time per component of a vector env step"
    )
    args = parser.parse_args(argv)
    if args.profile:
        profile(args.quick)
        return
    repeats = args.repeats or (3 if args.quick else 5)
    clock = CLOCKS[args.clock]
    medians: dict[tuple[str, int], float] = {}

    threads = ""
    try:
        import torch

        threads = f", torch {torch.__version__} ({torch.get_num_threads()} threads)"
    except ImportError:
        pass
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"numpy {np.__version__}{threads}; median of {repeats} runs (min, max), "
        f"{args.clock} clock"
    )
    header = f"{'benchmark':<24} {'N':>6} {'median':>9} {'min':>9} {'max':>9}  {'unit':<12} note"
    print(header)
    print("-" * len(header))
    for case in CASES:
        if args.only and not any(word.lower() in case.name.lower() for word in args.only):
            continue
        for n in case.sizes:
            try:
                run = case.setup(n, args.quick)
            except Skip as skip:
                print(f"{case.name:<24} {n:>6} {'skipped':>9}  {skip}")
                break
            median, low, high = measure(run, 1 if case.unit == "samples/s" else repeats, clock)
            medians[case.name, n] = median
            print(
                f"{case.name:<24} {n:>6} {_rate(median):>9} {_rate(low):>9} {_rate(high):>9}  "
                f"{case.unit:<12} {case.note}",
                flush=True,
            )
    vector = medians.get(("pe_env VectorEnv", 65536))
    ceiling = medians.get(("NumPy kernel (ceiling)", 65536))
    if vector and ceiling:
        print(f"VectorEnv (straight) at N = 65536: {100 * vector / ceiling:.1f}% of the ceiling")


if __name__ == "__main__":
    main()
