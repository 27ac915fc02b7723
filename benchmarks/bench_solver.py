"""Benchmark of ``baselines.nash.solve``: a single state, batches of mixed-case states, re-planning.

Usage::

    python benchmarks/bench_solver.py                  # sizes 1, 1000, 100000 and re-planning
    python benchmarks/bench_solver.py --sizes 1 5000 --repeats 7 --params II
    python benchmarks/bench_solver.py --compare tests/reference/nash_numpy.py  # the NumPy solver
    python benchmarks/bench_solver.py --radius 0 0.2 --sizes 1 1000 --replan 0  # capture radius
    python benchmarks/bench_solver.py --compile-time   # first-call compile and cache load
    python benchmarks/bench_solver.py --radius-effect 1000   # V(r)/V(0) at the env defaults

For each size the script times ``solve`` on a fixed batch (``--repeats`` runs, after one warm-up)
and prints the median with the min and max, the throughput in states/s and the time per state.
The single-state figure is the median over ``--singles`` different states, each timed as a
(6,) input. Batches: the evader uniform in the disk of radius half a natural length (v̄P²/āP)
around the pursuer, the pursuer's velocity uniform in its speed disk. With the default parameters
(āP = 1, v̄P = 4, v̄E = 0.3, those of the counterexamples in docs/paper.md) half the states are
case 1 and half case 2.

Re-planning (``--replan N``): the states a policy that re-plans every step sees, i.e. a mixed batch
advanced by one env step (``--dt``, default 0.01 s) under its own Nash controls (full thrust along
θP*, with the speed cap; the evader along θE*), solved again. ``solve`` has no warm start (see
docs/solver.md), so this is a cold solve of the advanced batch.

``--radius R [R ...]`` runs everything once per capture radius (default: the parameter set's own,
0). With ``r > 0`` ``solve`` dilates the pursuer's region (~5 times slower; docs/solver.md).

``--radius-effect N`` prints instead how much the capture radius changes V: ``V(r)/V(0)`` and
``V(0) - V(r)`` on N initial states of the environment's default distribution
(``pe_env.core.sample_initial_states`` with ``GameParams()``, r = 0.2 unless ``--radius``), and on
N closer ones (distance 0.2 to 1).

``--compare PATH`` loads a second solver module from PATH (``tests/reference/nash_numpy.py`` is the
pure-NumPy solver the compiled one replaced, kept as the tests' oracle) and times it on the same
inputs, alternating the two run by run, so both see the same machine load; it also prints the
largest relative difference of their values and the speed ratio.

``--compile-time`` runs two fresh processes on an empty ``NUMBA_CACHE_DIR``: the first compiles
the kernels on its first call, the second must load them from the cache (no recompilation).
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import time

import numpy as np

from baselines import nash
from pe_env.dynamics import propagate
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


def replan_states(n: int, params: GameParams, seed: int, dt: float) -> np.ndarray:
    """A mixed batch advanced by one step of ``dt`` under its Nash controls."""
    x = mixed_states(n, params, seed)
    sol = nash.solve(x, params)
    thrust = params.pursuer_max_accel * np.stack(
        [np.cos(sol.pursuer_heading), np.sin(sol.pursuer_heading)], axis=1
    )
    run = params.evader_max_speed * np.stack(
        [np.cos(sol.evader_heading), np.sin(sol.evader_heading)], axis=1
    )
    return np.ascontiguousarray(propagate(x, thrust, run, dt, params))


def _load(path: str):
    spec = importlib.util.spec_from_file_location("nash_compare", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"cannot load a solver module from {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules["nash_compare"] = module  # dataclasses need the module registered
    spec.loader.exec_module(module)
    return module


def _time(fns, repeats: int) -> list[list[float]]:
    """Times of each function, alternating them run by run (one warm-up each)."""
    for fn in fns:
        fn()
    out = [[] for _ in fns]
    for _ in range(repeats):
        for k, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn()
            out[k].append(time.perf_counter() - t0)
    return out


def _line(label: str, size: int, runs: list[float], extra: str = "") -> str:
    med = statistics.median(runs)
    return (
        f"{label:<16s} {size:>7d}: median {med:8.4f} s  (min {min(runs):.4f}, max {max(runs):.4f})"
        f"  {size / med:9.0f} states/s  {med / size * 1e6:8.2f} us/state{extra}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 1000, 100000])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per batch size")
    ap.add_argument("--singles", type=int, default=50, help="states timed one by one")
    ap.add_argument("--replan", type=int, default=65536, help="re-planning batch (0: skip)")
    ap.add_argument("--dt", type=float, default=0.01, help="env step of the re-planning batch")
    ap.add_argument("--params", choices=sorted(PARAMS), default="mixed")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--compare", metavar="PATH", help="a second nash.py to time alongside")
    ap.add_argument("--radius", type=float, nargs="+", help="capture radii (default: the set's)")
    ap.add_argument("--radius-effect", type=int, default=0, metavar="N", help="V(r)/V(0) only")
    ap.add_argument("--compile-time", action="store_true", help="compile and cache-load times")
    args = ap.parse_args()
    if args.compile_time:
        compile_time()
        return
    if args.radius_effect:
        for radius in args.radius or [GameParams().capture_radius]:
            radius_effect(args.radius_effect, GameParams(capture_radius=radius), args.seed)
        return
    impls = [("solve", nash)]
    if args.compare:
        impls.append(("compare", _load(args.compare)))
    base = PARAMS[args.params]
    for radius in args.radius or [base.capture_radius]:
        _run(args, impls, base.replace(capture_radius=radius))


def _run(args, impls, params: GameParams) -> None:
    print(f"params: {params}")
    for size in args.sizes:
        if size == 1:
            states = mixed_states(args.singles, params, args.seed)
            per = [[] for _ in impls]
            for x in states:
                fns = [lambda x=x, m=m: m.solve(x, params) for _, m in impls]
                for k, runs in enumerate(_time(fns, args.repeats)):
                    per[k].append(statistics.median(runs))
            for (label, _), times in zip(impls, per, strict=True):
                times.sort()
                if label != "solve":
                    ratio = statistics.median(times) / statistics.median(per[0])
                    label = f"{label} ({ratio:.0f}x)"
                print(
                    f"{label:<16s} single state: median {statistics.median(times) * 1e6:9.1f} us"
                    f"  (min {times[0] * 1e6:.1f}, max {times[-1] * 1e6:.1f}; {len(times)} "
                    f"states, median of {args.repeats} runs each)"
                )
            continue
        _batch("batch", mixed_states(size, params, args.seed), impls, params, args.repeats)
    if args.replan:
        states = replan_states(args.replan, params, args.seed, args.dt)
        _batch("re-plan", states, impls, params, args.repeats)


_FIRST_CALL = """
import time
t0 = time.perf_counter()
import numpy as np
from baselines import nash
from baselines.nash import _radius, _tiers
from pe_env.params import GameParams
t1 = time.perf_counter()
x = np.array([[0.0, 0.0, 0.0, 1.0, 5.0, 5.0]] * 4)
nash.solve(x, GameParams(capture_radius=0.0))
t2 = time.perf_counter()
nash.solve(x, GameParams(capture_radius=0.2))
t3 = time.perf_counter()
kernels = (_tiers.solve_point_rows, _radius.solve_radius_rows)
misses = sum(len(k.stats.cache_misses) for k in kernels)
print(f"{t1 - t0:.2f} {t2 - t1:.2f} {t3 - t2:.2f} {misses}")
"""


def compile_time() -> None:
    """Time the first call of ``solve`` in a fresh process, twice on one empty cache."""
    import os
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("first process (empty cache)", "second process (cache filled)"):
            out = subprocess.run(
                [sys.executable, "-c", _FIRST_CALL], env=env, capture_output=True, text=True,
                check=True,
            ).stdout.split()  # fmt: skip
            imp, point, radius, misses = float(out[0]), float(out[1]), float(out[2]), int(out[3])
            print(
                f"{label}: import {imp:.2f} s, first solve r = 0: {point:.2f} s, first solve "
                f"r > 0: {radius:.2f} s, kernels compiled in this process: {misses}"
            )


def radius_effect(n: int, params: GameParams, seed: int) -> None:
    """Print V(r)/V(0) and V(0) - V(r) over ``n`` env-default initial states (and closer ones)."""
    from pe_env import core

    closing = params.pursuer_max_speed - params.evader_max_speed
    print(f"params: {params}; r / (v̄P - v̄E) = {params.capture_radius / closing:.4f} s")
    for distance in (core.DEFAULT_INITIAL_DISTANCE, (0.2, 1.0)):
        x = core.sample_initial_states(np.random.default_rng(seed), params, n, distance)
        v_r = nash.solve(x, params).capture_time
        v_0 = nash.solve(x, params.replace(capture_radius=0.0)).capture_time
        q, dv = v_r / v_0, v_0 - v_r
        print(
            f"initial distance {distance[0]:g}-{distance[1]:g}, {n} states: V(r)/V(0) median "
            f"{np.median(q):.4f} (5% {np.percentile(q, 5):.4f}, min {q.min():.4f}, max "
            f"{q.max():.4f}; {np.sum(q < 0.9)} below 0.9); V(0) - V(r) median "
            f"{np.median(dv):.4f} s (min {dv.min():.4f}, max {dv.max():.4f})"
        )


def _batch(label, states, impls, params, repeats) -> None:
    size = len(states)
    values = [m.solve(states, params) for _, m in impls]
    cases = np.bincount(values[0].case, minlength=3)[1:]
    fns = [lambda m=m: m.solve(states, params) for _, m in impls]
    timed = _time(fns, repeats)
    for (name, _), runs in zip(impls, timed, strict=True):
        print(_line(f"{name} {label}", size, runs, f"  cases 1/2: {cases[0]}/{cases[1]}"))
    if len(values) > 1:
        ratio = statistics.median(timed[1]) / statistics.median(timed[0])
        print(f"{'':<16s} solve is {ratio:.1f}x faster than compare (medians)")
        a, b = values[0].capture_time, values[1].capture_time
        rel = np.abs(a - b) / np.maximum(np.abs(b), 1e-300)
        rel[a == b] = 0.0
        print(f"{'':<16s} largest relative difference of the values: {rel.max():.2e}")


if __name__ == "__main__":
    main()
