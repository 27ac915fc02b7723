"""Benchmark of the exact straight-line game (``baselines.straight_line``).

Usage::

    python benchmarks/bench_straight_line.py                 # sizes 1, 1000, 100000; r = 0, 0.2
    python benchmarks/bench_straight_line.py --sizes 1 5000 --repeats 3 --radius 0.2

For each capture radius and size it times ``straight_line_value`` (the value and the evader's best
line) and ``intercept`` (the earliest capture of given lines) on a fixed batch (``--repeats`` runs
after a warm-up) and prints the median (min, max), the throughput and the time per state, with
``baselines.nash.solve`` (the paper's solution) on the same batch for scale. The single-state
figure is the median over ``--singles`` states each timed as a (6,) input. States: the
environment's initial distribution (``pe_env.core.sample_initial_states``, default game bounds)
with the pursuer's velocity redrawn uniformly in its speed disk (30% on the cap); lines: uniform
headings at full evader speed. The share of states whose best line is not a tail chase (a fold:
the value's search over headings, the slow path) is printed too, with the share of the batch's
time those states take on their own (where they are 64 or more, threaded as the batch is).
"""

from __future__ import annotations

import argparse
import functools
import statistics
import time
import warnings

import numpy as np

from baselines import nash
from baselines.straight_line import intercept, straight_line_value
from pe_env import core
from pe_env.params import GameParams


def states_for(n: int, params: GameParams, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = core.sample_initial_states(rng, params, n)
    speed = params.pursuer_max_speed * np.where(rng.random(n) < 0.3, 1.0, np.sqrt(rng.random(n)))
    angle = rng.uniform(-np.pi, np.pi, (n, 2))
    x[:, 2:4] = speed[:, None] * np.stack([np.cos(angle[:, 0]), np.sin(angle[:, 0])], 1)
    w = params.evader_max_speed * np.stack([np.cos(angle[:, 1]), np.sin(angle[:, 1])], 1)
    return x, w


def _time(fn, repeats: int) -> list[float]:
    fn()
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t0)
    return runs


def _line(label: str, size: int, runs: list[float]) -> str:
    med = statistics.median(runs)
    return (
        f"{label:<26s} N={size:>7d}: median {med:8.3f} s (min {min(runs):.3f}, max "
        f"{max(runs):.3f})  {size / med:10.0f} states/s  {med / size * 1e6:8.1f} us/state"
    )


def _singles(params: GameParams, args: argparse.Namespace) -> None:
    x, w = states_for(args.singles, params, args.seed)
    calls = (
        ("straight_line_value", lambda s, wi: straight_line_value(s, params)),
        ("intercept", lambda s, wi: intercept(s, wi, params)),
        ("nash.solve (paper)", lambda s, wi: nash.solve(s, params)),
    )
    for label, fn in calls:
        times = sorted(
            statistics.median(_time(functools.partial(fn, s, wi), args.repeats))
            for s, wi in zip(x, w, strict=True)
        )
        print(
            f"{label:<26s} single state: median {statistics.median(times) * 1e6:9.1f} us "
            f"(min {times[0] * 1e6:.1f}, max {times[-1] * 1e6:.1f}; {len(times)} states)"
        )


def _batch(params: GameParams, size: int, args: argparse.Namespace) -> None:
    x, w = states_for(size, params, args.seed)
    sol = straight_line_value(x, params)
    turn = np.angle(np.exp(1j * (sol.evader_heading - sol.direction)))
    slow = np.abs(turn) > 1e-9
    runs = _time(functools.partial(straight_line_value, x, params), args.repeats)
    share = ""
    if slow.sum() >= 64:  # threaded as the batch is
        alone = _time(functools.partial(straight_line_value, x[slow], params), args.repeats)
        share = f", {statistics.median(alone) / statistics.median(runs):.0%} of the time"
    print(
        _line("straight_line_value", size, runs)
        + f"  (not a tail chase: {np.mean(slow):.2%}{share})"
    )
    print(_line("intercept", size, _time(functools.partial(intercept, x, w, params), args.repeats)))
    runs = _time(functools.partial(nash.solve, x, params), args.repeats)
    print(_line("nash.solve (paper)", size, runs))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 1000, 100000])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--singles", type=int, default=50)
    ap.add_argument("--radius", type=float, nargs="+", default=[0.0, 0.2])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    for radius in args.radius:
        with warnings.catch_warnings():  # point capture: below the side-step radius on purpose
            warnings.simplefilter("ignore", UserWarning)
            params = GameParams(capture_radius=radius)
        print(f"params: {params}")
        for size in args.sizes:
            if size == 1:
                _singles(params, args)
            else:
                _batch(params, size, args)


if __name__ == "__main__":
    main()
