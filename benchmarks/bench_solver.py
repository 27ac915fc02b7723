"""Benchmark of ``baselines.nash.solve``: a single state and batches of mixed-case states.

Usage::

    python benchmarks/bench_solver.py                  # sizes 1, 1000, 100000
    python benchmarks/bench_solver.py --sizes 1 5000 --repeats 7 --params II

For each size the script times ``solve`` on a fixed batch (``--repeats`` runs, after one warm-up)
and prints the median with the min and max, the throughput in states/s and the time per state.
The single-state figure is the median over ``--singles`` different states, each timed as a
(6,) input. Batches: the evader uniform in the disk of radius half a natural length (v̄P²/āP)
around the pursuer, the pursuer's velocity uniform in its speed disk. With the default parameters
(āP = 1, v̄P = 4, v̄E = 0.3, those of PAPER_NOTES items 3 and 5) half the states are case 1 and
half case 2.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from baselines.nash import solve
from pe_env.params import SCENARIOS, GameParams

PARAMS = {
    "mixed": GameParams(1.0, 4.0, 0.3, 0.0),
    "I": SCENARIOS["I"].params,
    "II": SCENARIOS["II"].params,
}


def mixed_states(n: int, params: GameParams, seed: int) -> np.ndarray:
    """``(n, 6)`` states: evader within half a natural length, any pursuer velocity."""
    rng = np.random.default_rng(seed)
    scale = params.pursuer_max_speed**2 / params.pursuer_max_accel
    x = np.zeros((n, 6))
    speed = params.pursuer_max_speed * np.sqrt(rng.uniform(0.0, 1.0, n))
    angle = rng.uniform(-np.pi, np.pi, n)
    x[:, 2] = speed * np.cos(angle)
    x[:, 3] = speed * np.sin(angle)
    radius = 0.5 * scale * np.sqrt(rng.uniform(0.0, 1.0, n))
    bearing = rng.uniform(-np.pi, np.pi, n)
    x[:, 4] = radius * np.cos(bearing)
    x[:, 5] = radius * np.sin(bearing)
    return x


def _time(fn, repeats: int) -> list[float]:
    fn()  # warm-up
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 1000, 100000])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per batch size")
    ap.add_argument("--singles", type=int, default=50, help="states timed one by one")
    ap.add_argument("--params", choices=sorted(PARAMS), default="mixed")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    params = PARAMS[args.params]
    print(f"params: {params}")
    for size in args.sizes:
        if size == 1:
            states = mixed_states(args.singles, params, args.seed)
            per = []
            for x in states:
                per.append(statistics.median(_time(lambda x=x: solve(x, params), args.repeats)))
            per.sort()
            med = statistics.median(per)
            print(
                f"single state: median {med * 1e6:9.1f} us  (min {per[0] * 1e6:.1f}, "
                f"max {per[-1] * 1e6:.1f}; {len(per)} states, median of {args.repeats} runs each)"
            )
            continue
        states = mixed_states(size, params, args.seed)
        cases = np.bincount(solve(states, params).case, minlength=3)[1:]
        runs = _time(lambda states=states: solve(states, params), args.repeats)
        med = statistics.median(runs)
        print(
            f"batch {size:>7d}: median {med:8.3f} s  (min {min(runs):.3f}, max {max(runs):.3f})  "
            f"{size / med:9.0f} states/s  {med / size * 1e6:7.2f} us/state  "
            f"cases 1/2: {cases[0]}/{cases[1]}"
        )


if __name__ == "__main__":
    main()
