"""The command ``python -m baselines.hji``: solve, study (refinement), compare, cross4d."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import baselines.hji
from baselines.hji.grid import FloatArray, load_grid, same_key
from baselines.hji.policies import HJIPursuer
from baselines.hji.solve import solve_grid
from baselines.hji.solve4d import solve_grid_4d
from baselines.hji.value import feedback_value
from pe_env.params import SCENARIOS, GameParams

# The refinement sequence: (n_rho, n_speed, h); each level starts from the previous one.
STUDY_LEVELS: tuple[tuple[int, int, float], ...] = (
    (60, 10, 0.1),
    (100, 16, 0.05),
    (150, 24, 0.0333),
    (200, 32, 0.025),
)


def _scenario_params(name: str, radius: float) -> tuple[GameParams, FloatArray]:
    sc = SCENARIOS[name]
    return sc.params.replace(capture_radius=radius), sc.initial_state


def _cmd_solve(args: argparse.Namespace) -> int:
    params = GameParams(args.accel, args.speed, args.evader_speed, args.radius)
    init = load_grid(args.init) if args.init else None
    grid = solve_grid(
        params, n_rho=args.n_rho, n_speed=args.n_speed, h=args.h, rho_max=args.rho_max,
        stretch=args.stretch, n_thrust=args.n_thrust, n_evader=args.n_evader, tol=args.tol,
        init=init, time_limit=args.time_limit, verbose=True,
    )  # fmt: skip
    path = grid.save(args.out)
    print(
        f"{grid.label()}: {grid.sweeps} sweeps, last max dT {grid.residual:.2g} s, "
        f"{grid.seconds:.0f} s; wrote {path} ({path.stat().st_size / 1e6:.2f} MB)"
    )
    for name, sc in SCENARIOS.items():
        game = sc.params.replace(capture_radius=params.capture_radius)
        if same_key(game, params):
            fv = feedback_value(sc.initial_state, game, grid=grid)
            print(f"Scenario {name}: lower {fv.lower:.4f} s, upper {fv.upper:.4f} s")
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    from baselines.guarantee import feedback_value_bounds

    params, x0 = _scenario_params(args.scenario, args.radius)
    cap = ""
    if args.pursuer_speed is not None:
        params = params.replace(pursuer_max_speed=args.pursuer_speed)
        cap = f", the pursuer's cap lowered to {args.pursuer_speed:g}"
    levels = STUDY_LEVELS[: args.levels]
    if args.grids:
        levels = tuple((int(a), int(b), float(c)) for a, b, c in (g.split(":") for g in args.grids))
    print(
        f"Scenario {args.scenario}, radius {args.radius:g}{cap}, rho_max {args.rho_max:g}, stretch "
        f"{args.stretch:g}, controls {args.n_thrust}x{args.n_evader}, tol {args.tol:g} s"
    )
    lower, upper = feedback_value_bounds(x0, params)
    known = math.isfinite(upper) and upper - lower <= 1e-9 * upper
    exact = " (equal: the exact feedback value)" if known else ""
    print(
        f"proved, no grid (baselines.guarantee.feedback_value_bounds): {lower:.4f} <= value <= "
        f"{upper:.4f}{exact}"
    )
    if cap:
        speed = float(np.hypot(x0[2], x0[3]))
        print(
            f"a lower cap only restricts the pursuer, so this game's value is >= the scenario's, "
            f"and equal to it at the state where |v0| + aP * value <= {args.pursuer_speed:g} "
            f"(value <= {(args.pursuer_speed - speed) / params.pursuer_max_accel:g} s)"
        )
    print("| grid | h | sweeps | wall s | lower | upper |")
    print("|---|---|---|---|---|---|")
    prev = load_grid(args.init) if args.init else None
    rows = []
    for n_rho, n_speed, h in levels:
        grid = solve_grid(
            params, n_rho=n_rho, n_speed=n_speed, h=h, rho_max=args.rho_max,
            stretch=args.stretch, n_thrust=args.n_thrust, n_evader=args.n_evader, tol=args.tol,
            init=prev, time_limit=args.time_limit,
        )  # fmt: skip
        fv = feedback_value(x0, params, grid=grid)
        rows.append((h, float(fv.lower), float(fv.upper)))
        print(
            f"| {n_rho}x{2 * n_speed + 1}x{n_speed + 1} | {h:g} | {grid.sweeps} | "
            f"{grid.seconds:.0f} | {fv.lower:.4f} | {fv.upper:.4f} |",
            flush=True,
        )
        if args.save_dir:
            grid.save(Path(args.save_dir) / f"hji_{args.scenario}_r{args.radius:g}_{n_rho}.npz")
        prev = grid
    if len(rows) >= 3:
        (_, l1, u1), (h2, l2, u2), (h3, l3, u3) = rows[-3:]
        for label, (a, b, c) in (("lower", (l1, l2, l3)), ("upper", (u1, u2, u3))):
            # Observed order from three levels (h ratios need not be equal: solve for p).
            ratio = (b - a) / (c - b) if c != b else math.inf
            print(f"{label}: successive differences {b - a:+.4f}, {c - b:+.4f} (ratio {ratio:.2f})")
            # Richardson with first order in h (the scheme's formal order).
            extrap = c + (c - b) * h3 / (h2 - h3)
            print(f"{label}: first-order Richardson from the last two levels: {extrap:.4f} s")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    """Feedback bracket vs the paper's V vs the exploitability found against each pursuer."""
    from baselines.exploit import QUICK_GRID, exploit_pursuer, random_states
    from baselines.nash import solve

    grids = [load_grid(p) for p in args.grid] if args.grid else []
    cases = [
        (f"Scenario {s}", SCENARIOS[s].params.replace(capture_radius=args.radius), x[None])
        for s, x in ((s, SCENARIOS[s].initial_state) for s in args.scenarios)
    ]
    if args.random:
        rand = SCENARIOS["II"].params.replace(capture_radius=args.radius)
        cases.append(
            (
                f"random {args.random} (seed {args.seed})",
                rand,
                random_states(args.random, args.seed),
            )
        )
    quick = {**QUICK_GRID, "refine_rounds": args.refine}
    print(
        f"radius {args.radius:g}, dt {args.dt:g}, max_time {args.max_time:g} s; exploit: 8 "
        f"headings, switches at 0.3/0.6/0.9 V, {args.refine} refine rounds (lower bounds)"
    )
    print("| states | row | feedback lower-upper | paper V | " + " | ".join(args.pursuers) + " |")
    print("|---|---|---|---|" + "---|" * len(args.pursuers))
    for label, params, states in cases:
        grid = next((g for g in grids if same_key(g.params, params)), None)
        try:
            fv = feedback_value(states, params, grid=grid)
        except ValueError as error:  # no grid serves this game: say so and go on
            print(f"| {label} | - | {error} |", flush=True)
            continue
        value = np.atleast_1d(solve(states, params.replace(capture_radius=0.0)).capture_time)
        found = {}
        for name in args.pursuers:
            pursuer = name
            if name == "hji":
                pursuer = HJIPursuer(params, dt=args.dt, grid=fv.grid)
            devs = exploit_pursuer(
                pursuer, states, params, dt=args.dt, max_time=args.max_time, **quick
            )
            found[name] = np.array([d.capture_time for d in devs])
        for i in range(len(states)):
            cells = " | ".join(f"{found[n][i]:.3f}" for n in args.pursuers)
            lo, up = np.atleast_1d(fv.lower)[i], np.atleast_1d(fv.upper)[i]
            print(
                f"| {label} | {i} | {lo:.3f}-{up:.3f} | {value[i]:.3f} | {cells} |",
                flush=True,
            )
    return 0


def _cmd_cross4d(args: argparse.Namespace) -> int:
    """The 4-D solver at a scenario's state, beside the 3-D grid of the same game."""
    params, x0 = _scenario_params(args.scenario, args.radius)
    g4 = solve_grid_4d(
        params, args.half_width, n_pos=args.n_pos, n_vel=args.n_vel, h=args.h,
        time_limit=args.time_limit, verbose=True,
    )  # fmt: skip
    lo, up = g4.value(x0)
    print(
        f"4-D {args.n_pos}^2 x {args.n_vel}^2, box ±{args.half_width:g}, h {args.h:g}: "
        f"{g4.sweeps} sweeps, {g4.seconds:.0f} s, lower {lo[0]:.4f} s, upper {up[0]:.4f} s"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.hji", description=baselines.hji.__doc__.split("\n")[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)
    s = sub.add_parser("solve", help="solve one grid and save it")
    s.add_argument("--accel", type=float, default=1.0)
    s.add_argument("--speed", type=float, default=2.0)
    s.add_argument("--evader-speed", type=float, default=0.5)
    s.add_argument("--radius", type=float, default=GameParams().capture_radius)
    s.add_argument("--n-rho", type=int, default=100)
    s.add_argument("--n-speed", type=int, default=16)
    s.add_argument("--h", type=float, default=0.05)
    s.add_argument("--rho-max", type=float, default=None)
    s.add_argument("--stretch", type=float, default=None)
    s.add_argument("--n-thrust", type=int, default=24)
    s.add_argument("--n-evader", type=int, default=16)
    s.add_argument("--tol", type=float, default=1e-5)
    s.add_argument("--time-limit", type=float, default=900.0)
    s.add_argument("--init", default=None, help="a saved grid of the same game to start from")
    s.add_argument("--out", required=True)
    s.set_defaults(func=_cmd_solve)
    st = sub.add_parser("study", help="refinement study at a scenario's initial state")
    st.add_argument("--scenario", choices=sorted(SCENARIOS), default="II")
    st.add_argument("--radius", type=float, default=GameParams().capture_radius)
    st.add_argument(
        "--pursuer-speed",
        type=float,
        default=None,
        help="lower the pursuer's cap (finer velocity cells; the value can only rise, and is the "
        "scenario's own wherever the lower cap is never reached)",
    )
    st.add_argument("--levels", type=int, default=len(STUDY_LEVELS))
    st.add_argument(
        "--grids", nargs="*", default=None, help="levels as n_rho:n_speed:h (overrides --levels)"
    )
    st.add_argument("--init", default=None, help="a saved grid of the same game to start from")
    st.add_argument("--rho-max", type=float, default=20.0)
    st.add_argument("--stretch", type=float, default=1.0)
    st.add_argument("--n-thrust", type=int, default=24)
    st.add_argument("--n-evader", type=int, default=16)
    st.add_argument("--tol", type=float, default=1e-4)
    st.add_argument("--time-limit", type=float, default=900.0)
    st.add_argument("--save-dir", default=None)
    st.set_defaults(func=_cmd_study)
    c = sub.add_parser("compare", help="feedback value vs paper's V vs exploitability")
    c.add_argument("--grid", nargs="*", default=None, help="saved grids (default: the cache)")
    c.add_argument("--scenarios", nargs="*", default=["II"], choices=sorted(SCENARIOS))
    c.add_argument("--random", type=int, default=3)
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--radius", type=float, default=GameParams().capture_radius)
    c.add_argument("--dt", type=float, default=0.02)
    c.add_argument("--max-time", type=float, default=30.0)
    c.add_argument("--refine", type=int, default=1)
    c.add_argument("--pursuers", nargs="*", default=["paper_published", "paper_replanned", "hji"])
    c.set_defaults(func=_cmd_compare)
    x = sub.add_parser("cross4d", help="the unreduced 4-D solver at a scenario's state")
    x.add_argument("--scenario", choices=sorted(SCENARIOS), default="II")
    x.add_argument("--radius", type=float, default=1.0)
    x.add_argument("--n-pos", type=int, default=21)
    x.add_argument("--n-vel", type=int, default=13)
    x.add_argument("--h", type=float, default=0.1)
    x.add_argument("--half-width", type=float, default=8.0)
    x.add_argument("--time-limit", type=float, default=900.0)
    x.set_defaults(func=_cmd_cross4d)
    args = parser.parse_args(argv)
    return args.func(args)
