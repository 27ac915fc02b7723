"""Reproduce the paper's Table I (capture times) and Figs. 2-4 in the environment.

Usage::

    python -m experiments.table1                       # prints the table (both scenarios)
    python -m experiments.table1 --markdown            # the same, as a markdown table
    python -m experiments.table1 --figures docs/figures  # saves fig2/fig3/fig4 PNGs

For each scenario the table gives the paper's value ``V(x0)`` (point capture) from
:func:`baselines.nash.solve`, the exact straight-line value of the environment's dynamics beside
it (:func:`baselines.straight_line.straight_line_value`: lower wherever the pursuer reaches its cap
first, since it may keep thrusting on the cap and turn, where the paper's pursuer coasts) and the
closed-loop capture times measured in the parallel environment (``dt`` 0.01 and 0.001, a small
capture radius, since point capture is unobservable in discrete time) of three pairings: Nash vs
Nash, Nash pursuer vs pure evasion, pure pursuit vs Nash evader. The Nash side is run both as the
paper's figures were made (planned once at reset, then followed: ``paper_open_loop``), re-planned
at every step as the paper wrote it (``paper_published``) and, for the pursuer, this project's
re-planning pursuer (``paper_replanned``; its evader is the paper's re-planned one). The paper's
Table I stands beside each number.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from baselines.nash import solve
from baselines.straight_line import straight_line_value
from pe_env.params import SCENARIOS, GameParams, Scenario
from pe_env.rollout import Episode, rollout

__all__ = ["PAIRINGS", "Row", "main", "table_rows"]

# (key in Scenario.paper_capture_times, pursuer name, evader name); "{nash}" is filled in with
# "paper_open_loop" or "paper_replanned".
PAIRINGS: tuple[tuple[str, str, str], ...] = (
    ("nash_vs_nash", "{nash}", "{nash}"),
    ("nash_vs_pure_evasion", "{nash}", "pure_evasion"),
    ("pure_pursuit_vs_nash", "pure_pursuit", "{nash}"),
)
NASH_MODES = ("paper_open_loop", "paper_published", "paper_replanned")
_MODE_LABELS = {
    "paper_open_loop": "planned at reset",
    "paper_published": "re-planned (paper)",
    "paper_replanned": "re-planned (ours: P intercepts)",
}


@dataclass(frozen=True)
class Row:
    """One line of the reproduced table."""

    scenario: str
    pairing: str
    nash_mode: str
    dt: float
    capture_time: float
    paper: float
    value: float
    exact: float
    episode: Episode


def _params(scenario: Scenario, capture_radius: float) -> GameParams:
    return scenario.params.replace(capture_radius=capture_radius)


def table_rows(
    scenarios: Sequence[str] = ("I", "II"),
    dts: Sequence[float] = (0.01, 0.001),
    capture_radius: float = 0.01,
    max_time: float = 12.0,
) -> list[Row]:
    """Run every pairing of Table I in the environment and return the measured rows."""
    rows = []
    for name in scenarios:
        scenario = SCENARIOS[name]
        params = _params(scenario, capture_radius)
        # V(x0) at point capture, as in the paper (the scenario's own parameters have r = 0);
        # the policies, built on `params`, plan with the radius-aware value.
        value = float(solve(scenario.initial_state, scenario.params).capture_time)
        exact = float(straight_line_value(scenario.initial_state, scenario.params).capture_time)
        for key, pursuer, evader in PAIRINGS:
            for mode in NASH_MODES:
                for dt in dts:
                    episode = rollout(
                        params,
                        pursuer.format(nash=mode),
                        evader.format(nash=mode),
                        scenario.initial_state,
                        dt=dt,
                        max_time=max_time,
                    )
                    rows.append(
                        Row(
                            scenario=name,
                            pairing=key,
                            nash_mode=mode,
                            dt=dt,
                            capture_time=episode.capture_time,
                            paper=scenario.paper_capture_times[key],
                            value=value,
                            exact=exact,
                            episode=episode,
                        )
                    )
    return rows


def _fmt(t: float) -> str:
    return "+inf" if math.isinf(t) else f"{t:.3f}"


def _note(row: Row, max_time: float) -> str:
    """A short, rule-based reading of one row (the README explains the reasons at length)."""
    if math.isinf(row.paper) and math.isinf(row.capture_time):
        return f"agrees: no capture within {max_time:g} s"
    if math.isinf(row.paper):
        return "paper: no capture (point capture); the capture radius catches a near miss"
    diff = row.capture_time - row.paper
    if abs(diff) <= max(2 * row.dt, 2e-3):
        return "agrees within the step size"
    if math.isinf(row.capture_time) and row.nash_mode == "paper_open_loop":
        return "the plan made at reset for the Nash evader misses an evader that goes elsewhere"
    if math.isinf(row.capture_time):
        return (
            "no capture: the re-planning pursuer settles behind the evader "
            "(docs/paper.md, closed loop, item 2)"
        )
    if row.pairing == "nash_vs_nash" and row.nash_mode != "paper_open_loop":
        return (
            "re-planning is not time-consistent: the evader gains on a new line "
            "(docs/paper.md, closed loop, items 1 and 3)"
        )
    return f"differs by {diff:+.3f} s"


def format_table(rows: Sequence[Row], max_time: float, markdown: bool = False) -> str:
    """Render the rows as a plain or markdown table."""
    header = [
        "scenario", "pairing", "Nash side", "dt", "V(x0)", "exact V_r(x0)", "ours", "paper", "note",
    ]  # fmt: skip
    lines = []
    for row in rows:
        lines.append(
            [
                row.scenario,
                row.pairing.replace("_", " "),
                _MODE_LABELS[row.nash_mode],
                f"{row.dt:g}",
                f"{row.value:.4f}",
                f"{row.exact:.4f}",
                _fmt(row.capture_time),
                _fmt(row.paper),
                _note(row, max_time),
            ]
        )
    if markdown:
        out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        out += ["| " + " | ".join(line) + " |" for line in lines]
        return "\n".join(out)
    widths = [max(len(h), *(len(line[i]) for line in lines)) for i, h in enumerate(header)]
    out = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))]
    out.append("  ".join("-" * w for w in widths))
    out += ["  ".join(c.ljust(w) for c, w in zip(line, widths, strict=True)) for line in lines]
    return "\n".join(out)


def save_figures(outdir: Path, rows: Sequence[Row]) -> list[Path]:
    """Figs. 2-4 of the paper as PNGs in ``outdir``: reachable regions and trajectories."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from baselines.nash import pursuer_reachable_boundary

    outdir.mkdir(parents=True, exist_ok=True)
    paths = []

    # Fig. 2: x = (0, 0, 0, 4), v̄P = 4, āP = 2; reachable region at t = 4..8.
    params = GameParams(pursuer_max_accel=2.0, pursuer_max_speed=4.0, evader_max_speed=0.5)
    state = np.array([0.0, 0.0, 0.0, 4.0, 0.0, 0.0])
    headings = np.linspace(-np.pi, np.pi, 721)
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    for t in (4.0, 5.0, 6.0, 7.0, 8.0):
        boundary = np.asarray(pursuer_reachable_boundary(state, params, t, headings))
        ax.plot(boundary[:, 0], boundary[:, 1], label=f"t = {t:g} s")
    ax.plot(0, 0, "k^", label="pursuer at t = 0")
    ax.set_aspect("equal")
    ax.set_title(
        "Fig. 2: pursuer's reachable region\n$x_P=(0,0)$, $v_P=(0,4)$, $\\bar v_P=4$, $\\bar a_P=2$"
    )
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(alpha=0.3)
    path = outdir / "fig2_reachable_region.png"
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    paths.append(path)

    # Figs. 3 and 4: trajectories of the three pairings, Nash side planned at reset, finest dt.
    titles = {
        "nash_vs_nash": "(a) Nash P vs Nash E",
        "pure_pursuit_vs_nash": "(b) pure-pursuit P vs Nash E",
        "nash_vs_pure_evasion": "(c) Nash P vs pure-evasion E",
    }
    for fig_no, name in ((3, "I"), (4, "II")):
        chosen = [r for r in rows if r.scenario == name and r.nash_mode == "paper_open_loop"]
        if not chosen:
            continue
        finest = min(r.dt for r in chosen)
        fig, axes = plt.subplots(1, 3, figsize=(15, 5))
        for ax, key in zip(axes, titles, strict=True):
            row = next(r for r in chosen if r.pairing == key and r.dt == finest)
            states = row.episode.states
            ax.plot(states[:, 0], states[:, 1], "r-", label="pursuer")
            ax.plot(states[:, 4], states[:, 5], "b-", label="evader")
            ax.plot(states[0, 0], states[0, 1], "r^")
            ax.plot(states[0, 4], states[0, 5], "bo")
            if row.episode.captured:
                ax.plot(states[-1, 4], states[-1, 5], "kx", markersize=10, label="capture")
            ax.set_title(f"{titles[key]}\nT = {_fmt(row.capture_time)} s (paper {_fmt(row.paper)})")
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        scenario = SCENARIOS[name]
        fig.suptitle(
            f"Fig. {fig_no}: Scenario {name}, x0 = {tuple(scenario.initial_state.tolist())}, "
            f"$\\bar v_P$={scenario.params.pursuer_max_speed:g}, "
            f"$\\bar a_P$={scenario.params.pursuer_max_accel:g}, "
            f"$\\bar v_E$={scenario.params.evader_max_speed:g}, dt = {finest:g}",
            y=1.04,
        )
        path = outdir / f"fig{fig_no}_scenario_{name}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        paths.append(path)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenarios", nargs="+", default=["I", "II"], choices=sorted(SCENARIOS))
    parser.add_argument("--dt", nargs="+", type=float, default=[0.01, 0.001])
    parser.add_argument("--capture-radius", type=float, default=0.01)
    parser.add_argument("--max-time", type=float, default=12.0)
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    parser.add_argument("--figures", type=Path, default=None, help="save Figs. 2-4 here (PNG)")
    args = parser.parse_args(argv)
    if not all(dt > 0 and math.isfinite(dt) for dt in args.dt):
        raise SystemExit(f"--dt must be positive numbers, got {args.dt}")
    if not (args.capture_radius >= 0 and args.max_time > 0):
        raise SystemExit("--capture-radius must be >= 0 and --max-time positive")
    rows = table_rows(args.scenarios, args.dt, args.capture_radius, args.max_time)
    print(
        f"Table I in the environment (capture radius {args.capture_radius:g}; "
        f"V(x0) from baselines.nash.solve, exact V_r(x0) from "
        f"baselines.straight_line.straight_line_value, both point capture)"
    )
    print(format_table(rows, args.max_time, markdown=args.markdown))
    if args.figures is not None:
        for path in save_figures(args.figures, rows):
            print(f"saved {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
