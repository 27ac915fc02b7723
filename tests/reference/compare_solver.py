"""The compiled solver against the NumPy reference solver (``tests/reference/nash_numpy.py``).

Usage::

    python -m tests.reference.compare_solver                     # 1M point-capture states
    python -m tests.reference.compare_solver --states 200000 --radius 0.2 --radius-states 20000
    python -m tests.reference.compare_solver --settle 5          # the worst 5 by brute force

The states come from every family the tests know (``tests/baselines/test_nash.py``'s ``make_states``
families under its five parameter sets, the benchmark's mixed batch, the same batch advanced by
one re-planning step, and the environment's default start states), in equal shares. For each
family it prints the largest relative difference of the values and how many states differ by
more than ``--tol`` (1e-12); ``--settle K`` computes the brute force of ``tests/bruteforce.py``
at the K worst states of each family, so that a difference beyond the tolerance is decided by
the definition. The reference at ``r > 0`` is a search ~1000 times slower than the compiled
certified tiers: ``--radius-states`` sets how many states it sees.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from baselines import nash
from pe_env import core
from pe_env.params import GameParams
from tests.baselines.test_nash import P_FAST, P_I, P_II, P_SLOW, P_WIDE, make_states
from tests.reference import nash_numpy

KINDS = ("broad", "close", "cap", "behind", "end", "nearcap", "far")
PARAMS = {"II": P_II, "I": P_I, "fast": P_FAST, "slow": P_SLOW, "wide": P_WIDE}


def families(n_per: int, seed: int, radius: float):
    """``(name, states, params)`` of every family, ``n_per`` states each."""
    for pname, params in PARAMS.items():
        p = params.replace(capture_radius=radius)
        for k, kind in enumerate(KINDS):
            yield f"{kind}/{pname}", make_states(kind, n_per, seed + 31 * k, p), p
    mixed = GameParams(1.0, 4.0, 0.3, radius)
    from benchmarks.bench_solver import mixed_states, replan_states

    yield "bench-mixed", mixed_states(n_per, mixed, seed), mixed
    yield "bench-replan", replan_states(n_per, mixed, seed, 0.01), mixed
    env = GameParams(capture_radius=radius)
    rng = np.random.default_rng(seed)
    yield "env-default", core.sample_initial_states(rng, env, n_per), env


def compare(total: int, radius: float, tol: float, settle: int, seed: int) -> bool:
    fams = list(families(1, seed, radius))
    n_per = max(1, total // len(fams))
    print(f"capture radius {radius}: {len(fams)} families x {n_per} states, tolerance {tol:g}")
    ok = True
    worst_all = 0.0
    n_all = 0
    t_ref = t_new = 0.0
    for name, x, params in families(n_per, seed, radius):
        t0 = time.perf_counter()
        new = nash.solve(x, params).capture_time
        t1 = time.perf_counter()
        with np.errstate(all="ignore"):
            ref = nash_numpy.solve(x, params).capture_time
        t2 = time.perf_counter()
        t_new += t1 - t0
        t_ref += t2 - t1
        rel = np.abs(new - ref) / np.maximum(np.abs(ref), 1e-300)
        rel[(new == ref)] = 0.0
        worst = float(rel.max())
        over = np.flatnonzero(rel > tol)
        worst_all = max(worst_all, worst)
        n_all += len(x)
        line = f"  {name:<16s} max rel {worst:9.2e}  > tol: {len(over)}"
        if len(over) and settle:
            from tests.bruteforce import brute_force_value

            pick = over[np.argsort(-rel[over])][:settle]
            bf = [b.value for b in brute_force_value(x[pick], params)]
            for i, b in zip(pick, bf, strict=True):
                closer = "new" if abs(new[i] - b) <= abs(ref[i] - b) else "reference"
                line += (
                    f"\n      state {i}: new {new[i]:.12g}, reference {ref[i]:.12g}, brute "
                    f"force {b:.12g} ({closer} closer)"
                )
        ok &= len(over) == 0
        print(line, flush=True)
    print(
        f"all: {n_all} states, max rel {worst_all:.2e}; compiled {t_new:.1f} s, reference "
        f"{t_ref:.1f} s"
    )
    return ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--states", type=int, default=1_000_000, help="point-capture states in all")
    ap.add_argument("--radius", type=float, nargs="*", default=[], help="capture radii (> 0)")
    ap.add_argument("--radius-states", type=int, default=20000, help="states per radius")
    ap.add_argument("--tol", type=float, default=1e-12)
    ap.add_argument("--settle", type=int, default=0, metavar="K")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    ok = True
    if args.states:
        ok &= compare(args.states, 0.0, args.tol, args.settle, args.seed)
    for radius in args.radius:
        ok &= compare(args.radius_states, radius, args.tol, args.settle, args.seed)
    raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
