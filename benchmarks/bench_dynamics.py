"""Time `pe_env.dynamics.step` on realistic mixed batches.

Usage: ``python benchmarks/bench_dynamics.py [--sizes 1 1024 65536] [--repeats 30] [--dt 0.1]``

Rows are drawn as a batched env sees them: pursuer speeds mostly on the cap (saturated, sliding
under the drawn thrust), some below it and crossing it within the step, some at rest; thrusts of
random direction and magnitude up to ``ā_P`` (some zero); evader velocities up to ``v̄_E``; the
evader a few capture radii to tens of units away, with a fraction of rows within one step of
contact (those exercise the capture search). Prints the median, min and max wall time per call of
``step`` and the resulting throughput.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pe_env.dynamics import step
from pe_env.params import GameParams


def make_batch(
    n: int, params: GameParams, dt: float, near_fraction: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A mixed batch of ``n`` rows: ``(state (n, 6), thrust (n, 2), evader_velocity (n, 2))``."""
    vmax = params.pursuer_max_speed
    kind = rng.random(n)
    speed = np.where(kind < 0.6, vmax, np.where(kind < 0.9, rng.uniform(0.8, 1.0, n) * vmax, 0.0))
    heading = rng.uniform(-np.pi, np.pi, n)
    velocity = speed[:, None] * np.stack((np.cos(heading), np.sin(heading)), axis=1)
    thrust_dir = rng.uniform(-np.pi, np.pi, n)
    thrust_mag = params.pursuer_max_accel * np.where(rng.random(n) < 0.1, 0.0, rng.random(n))
    thrust = thrust_mag[:, None] * np.stack((np.cos(thrust_dir), np.sin(thrust_dir)), axis=1)
    evader_dir = rng.uniform(-np.pi, np.pi, n)
    evader_velocity = params.evader_max_speed * np.stack(
        (np.cos(evader_dir), np.sin(evader_dir)), axis=1
    )
    pursuer = rng.uniform(-10.0, 10.0, (n, 2))
    offset_dir = rng.uniform(-np.pi, np.pi, n)
    near = rng.random(n) < near_fraction
    reach = (vmax + params.evader_max_speed) * dt
    distance = np.where(
        near,
        params.capture_radius + rng.uniform(0.0, 1.5, n) * reach,
        rng.uniform(1.0, 20.0, n),
    )
    evader = pursuer + distance[:, None] * np.stack((np.cos(offset_dir), np.sin(offset_dir)), 1)
    state = np.concatenate((pursuer, velocity, evader), axis=1)
    return state, thrust, evader_velocity


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 1024, 65536])
    parser.add_argument("--repeats", type=int, default=30, help="timed calls per size")
    parser.add_argument("--dt", type=float, default=0.1, help="step length")
    parser.add_argument(
        "--near-fraction", type=float, default=0.01, help="fraction of rows near capture"
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    params = GameParams()
    rng = np.random.default_rng(args.seed)
    print(
        f"step(): dt={args.dt}, near-capture fraction={args.near_fraction}, "
        f"{args.repeats} timed calls per size"
    )
    header = f"{'N':>8} {'median ms':>10} {'min ms':>9} {'max ms':>9} {'Msteps/s':>9} {'capt.':>6}"
    print(header)
    print("-" * len(header))
    for n in args.sizes:
        state, thrust, evader_velocity = make_batch(n, params, args.dt, args.near_fraction, rng)
        result = step(state, thrust, evader_velocity, args.dt, params)  # warm-up
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            step(state, thrust, evader_velocity, args.dt, params)
            times.append(time.perf_counter() - start)
        median = float(np.median(times))
        print(
            f"{n:>8} {median * 1e3:>10.3f} {min(times) * 1e3:>9.3f} {max(times) * 1e3:>9.3f} "
            f"{n / median / 1e6:>9.2f} {int(result.captured.sum()):>6}"
        )


if __name__ == "__main__":
    main()
