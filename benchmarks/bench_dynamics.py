"""Time `pe_env.dynamics.step` on realistic mixed batches.

Usage: ``python benchmarks/bench_dynamics.py [--sizes 1 1024 65536] [--repeats 50] [--dt 0.1]
[--scenario mixed|sliding]``

Rows are drawn as a batched env sees them: pursuer speeds mostly on the cap (saturated, sliding
under the drawn thrust), some below it and crossing it within the step, some at rest; thrusts of
random direction and magnitude up to ``ā_P`` (some zero); evader velocities up to ``v̄_E``; the
evader a few capture radii to tens of units away, with a fraction of rows within one step of
contact (those exercise the capture search). Prints the median, min and max wall time per call of
``step`` (and the median process CPU time, less sensitive to other load on the box) and the
resulting throughput.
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


def make_sliding_batch(
    n: int, params: GameParams, dt: float, near_fraction: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every pursuer on the cap with full thrust within 70° of its velocity (the slide everywhere,
    the most expensive steady state), otherwise as `make_batch`."""
    state, _, evader_velocity = make_batch(n, params, dt, near_fraction, rng)
    heading = rng.uniform(-np.pi, np.pi, n)
    state[:, 2:4] = params.pursuer_max_speed * np.stack((np.cos(heading), np.sin(heading)), 1)
    thrust_dir = heading + rng.uniform(-1.2, 1.2, n)
    thrust = params.pursuer_max_accel * np.stack((np.cos(thrust_dir), np.sin(thrust_dir)), 1)
    return state, thrust, evader_velocity


def _time(fn, repeats: int) -> tuple[list[float], list[float]]:
    """Wall-clock and process CPU times of ``repeats`` calls (after one warm-up call)."""
    fn()
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 1024, 65536])
    parser.add_argument("--repeats", type=int, default=50, help="timed calls per size and layout")
    parser.add_argument("--dt", type=float, default=0.1, help="step length")
    parser.add_argument(
        "--near-fraction", type=float, default=0.01, help="fraction of rows near capture"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--scenario",
        choices=("mixed", "sliding"),
        default="mixed",
        help="mixed rows (default), or every pursuer sliding on the cap",
    )
    args = parser.parse_args()
    make = make_batch if args.scenario == "mixed" else make_sliding_batch

    params = GameParams()
    rng = np.random.default_rng(args.seed)
    print(
        f"step(): {args.scenario} rows, dt={args.dt}, near-capture fraction={args.near_fraction}, "
        f"{args.repeats} timed calls per row of the table (wall clock)"
    )
    print(
        "layout 'stepped': the state as returned by the previous step (column-major, speeds on "
        "the cap as stored); 'C': the same state as a C-ordered copy"
    )
    header = (
        f"{'N':>8} {'layout':>8} {'median ms':>10} {'min ms':>9} {'max ms':>9} "
        f"{'cpu med ms':>10} {'Msteps/s':>9} {'capt.':>6}"
    )
    print(header)
    print("-" * len(header))
    for n in args.sizes:
        raw, thrust, evader_velocity = make(n, params, args.dt, args.near_fraction, rng)
        # One step first, as in an env loop (rows captured there are simply stepped again).
        stepped = step(raw, thrust, evader_velocity, args.dt, params).state
        for layout, state in (("stepped", stepped), ("C", np.ascontiguousarray(stepped))):
            result = step(state, thrust, evader_velocity, args.dt, params)
            wall, cpu = _time(
                lambda s=state, u=thrust, w=evader_velocity: step(s, u, w, args.dt, params),
                args.repeats,
            )
            median = float(np.median(wall))
            print(
                f"{n:>8} {layout:>8} {median * 1e3:>10.3f} {min(wall) * 1e3:>9.3f} "
                f"{max(wall) * 1e3:>9.3f} {float(np.median(cpu)) * 1e3:>10.3f} "
                f"{n / median / 1e6:>9.2f} {int(result.captured.sum()):>6}"
            )


if __name__ == "__main__":
    main()
