"""Score pursuer/evader pairs against the game's two values: ``T / V_r`` and ``T / W``.

```bash
python -m training.evaluate                       # the shipped PPO agents vs Nash (~1 min, 2 CPUs)
python -m training.evaluate --pursuers runs/pursuer_s0/best.zip guidance --evaders paper_open_loop
python -m training.evaluate --cross-play --out docs/eval_crossplay
```

Policies are registered names (``pe_env.registered_opponents()``) or PPO checkpoints (``.zip``).
The evaluation set is ``--n-states`` initial states drawn from the role envs' default start
distribution (pursuer at the origin with speed uniform in ``[0, v̄P]``, evader at a distance
uniform in ``[1, 10]``, uniform directions) with ``numpy.random.default_rng(--seed)``, seed
``EVAL_SEED`` = 7 by default; the training runs validate on seed 20261, never on this set. Each
pair also plays the paper's two scenarios (their initial states and bounds, the evaluation's
capture radius). Every score is given against both values of :func:`baselines.truth.game_value`:
``V_r``, the straight-line value at the evaluation's capture radius (the paper's notion: Nash vs
Nash open loop scores ``T / V_r`` about 1), and ``W``, the feedback game's value (the shipped HJI
grid's midpoint in the default game; its lower bound where only bounds are known, counted in
the ``W`` column of ``results.csv``). A game not captured within ``--max-time`` is a miss: the
capture rate counts it and the ratio statistics are over the captured games (a miss has no
finite ratio; ``max T/V_r`` is then ``∞``). Of the shipped PPO agents (``training/pretrained``)
both were trained in the default game, kick-started from the experts
(:mod:`training.imitation`); ``training/pretrained/v0`` holds the radius-0.1 agents they replace.

Writes to ``--out``: ``results.md`` (the table printed), ``results.csv`` (one row per pair and
state), ``ratio_hist.png`` and ``trajectories.png`` (sample games of the first pair with the
open-loop Nash game from the same state dashed), and with ``--cross-play`` ``crossplay.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import math
import multiprocessing
import os
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from pe_env import SCENARIOS, core
from pe_env.params import GameParams
from training.common import BatchResult, make_opponent, play_batch, policy_name

EVAL_SEED = 7
# States per batch: a pair's games are played in consecutive batches of this many (the units of
# work shared by --workers). Fixed, so that results never depend on the number of workers.
CHUNK = 100
PRETRAINED = Path(__file__).parent / "pretrained"
DEFAULT_PAIRS = (
    f"{PRETRAINED / 'pursuer_ppo.zip'}:straight_line_open_loop",
    "guidance:straight_line_open_loop",
    "straight_line_open_loop:straight_line_open_loop",
    f"{PRETRAINED / 'pursuer_ppo.zip'}:paper_open_loop",
    "guidance:paper_open_loop",
    "paper_open_loop:paper_open_loop",
    f"{PRETRAINED / 'pursuer_ppo.zip'}:expert",
    f"expert:{PRETRAINED / 'evader_ppo.zip'}",
    f"paper_replanned:{PRETRAINED / 'evader_ppo.zip'}",
    "expert:expert",
    "paper_replanned:paper_open_loop",
)
# The opponents a policy given alone (``--pursuers X`` without ``--evaders``, or the converse)
# is scored against: the expert, the Nash strategies closed and open loop, one heuristic.
DEFAULT_EVADERS = ("expert", "paper_replanned", "paper_open_loop", "pure_evasion")
DEFAULT_PURSUERS = ("expert", "paper_replanned", "paper_open_loop", "guidance")
CROSS_PURSUERS = (
    str(PRETRAINED / "pursuer_ppo.zip"),
    "expert",
    "paper_replanned",
    "paper_governed",
    "paper_open_loop",
    "guidance",
    "pure_pursuit",
)
CROSS_EVADERS = (
    str(PRETRAINED / "evader_ppo.zip"),
    "expert",
    "paper_replanned",
    "paper_open_loop",
    "pure_evasion",
    "straight",
)


def evaluation_states(n: int, seed: int, params: GameParams) -> npt.NDArray[np.float64]:
    """The evaluation set: ``n`` default-distribution initial states from ``default_rng(seed)``."""
    return core.sample_initial_states(np.random.default_rng(seed), params, n)


@dataclasses.dataclass
class PairResult:
    pursuer: str
    evader: str
    radius: float
    result: BatchResult
    values: npt.NDArray[np.float64]
    max_time: float
    scenarios: dict[str, float]
    seconds: float
    feedback: npt.NDArray[np.float64] | None = None

    @property
    def ratio(self) -> npt.NDArray[np.float64]:
        """``T / V_r`` per state, ``inf`` for a miss."""
        return self.result.capture_time / self.values

    @property
    def ratio_w(self) -> npt.NDArray[np.float64]:
        """``T / W`` per state, ``inf`` for a miss (NaN without ``feedback``)."""
        if self.feedback is None:
            return np.full(len(self.values), np.nan)
        return self.result.capture_time / self.feedback

    def row(self) -> dict[str, Any]:
        captured = self.result.captured
        t = self.result.capture_time[captured]
        ratio, ratio_w = self.ratio, self.ratio_w

        def stat(fun, q):
            return float(fun(q[captured])) if captured.any() else math.inf

        return {
            "pursuer": self.pursuer,
            "evader": self.evader,
            "radius": self.radius,
            "n": len(ratio),
            "capture_rate": float(captured.mean()),
            "T_mean": float(t.mean()) if t.size else math.inf,
            "T_median": float(np.median(t)) if t.size else math.inf,
            "ratio_mean": stat(np.mean, ratio),
            "ratio_median": stat(np.median, ratio),
            "ratio_max": float(ratio.max()),
            "n_ratio_above_1": int((ratio > 1.0).sum()),
            "ratio_w_mean": stat(np.mean, ratio_w),
            "ratio_w_median": stat(np.median, ratio_w),
            "scenario_I": self.scenarios["I"],
            "scenario_II": self.scenarios["II"],
            "seconds": self.seconds,
        }


@dataclasses.dataclass(frozen=True)
class Batch:
    """One batch of a pair's games: the unit of work of :func:`main`'s worker processes."""

    pursuer: str
    evader: str
    states: npt.NDArray[np.float64]
    params: GameParams
    dt: float
    max_time: float
    record: int  # games whose states are kept
    scenarios: bool  # also play the paper's two scenarios

    def play(self) -> Part:
        """Play the batch (fresh policy objects: open-loop planners and guidance keep per-row
        state), and the scenarios if asked."""
        start = time.perf_counter()
        args = (self.pursuer, self.evader)
        result = play_batch(*args, self.states, self.params, self.dt, self.max_time, self.record)
        times = {}
        for name, sc in SCENARIOS.items() if self.scenarios else ():
            sc_params = dataclasses.replace(sc.params, capture_radius=self.params.capture_radius)
            out = play_batch(*args, sc.initial_state[None], sc_params, self.dt, self.max_time)
            times[name] = float(out.capture_time[0])
        return Part(result, times, time.perf_counter() - start)


@dataclasses.dataclass
class Part:
    """A played :class:`Batch` (the scenarios' capture times: the first batch's only)."""

    result: BatchResult
    scenarios: dict[str, float]
    seconds: float


def batches(
    pursuer: str,
    evader: str,
    states: npt.NDArray[np.float64],
    params: GameParams,
    dt: float,
    max_time: float,
    record: int = 0,
) -> list[Batch]:
    """A pair's games in consecutive batches of :data:`CHUNK` states (the last one shorter); the
    first batch records and plays the scenarios."""
    return [
        Batch(
            pursuer, evader, states[i : i + CHUNK], params, dt, max_time, record * (i == 0), i == 0
        )
        for i in range(0, len(states), CHUNK)
    ]


def merge_parts(
    pair: Sequence[Batch],
    parts: Sequence[Part],
    values: npt.NDArray[np.float64],
    feedback: npt.NDArray[np.float64] | None = None,
) -> PairResult:
    """One pair's result from its batches and what they gave, in order."""
    first = pair[0]
    result = BatchResult(
        np.concatenate([p.result.initial_states for p in parts]),
        np.concatenate([p.result.capture_time for p in parts]),
        parts[0].result.trajectories,
    )
    return PairResult(
        policy_name(first.pursuer),
        policy_name(first.evader),
        first.params.capture_radius,
        result,
        values,
        first.max_time,
        parts[0].scenarios,
        sum(p.seconds for p in parts),
        feedback,
    )


def _pool(workers: int) -> ProcessPoolExecutor:
    """Worker processes for the pairs: forked where the platform allows (a spawned worker
    re-imports torch and the solver, seconds each), spawned elsewhere; one torch thread each."""
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    return ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_one_thread)


def _one_thread() -> None:
    import torch

    torch.set_num_threads(1)


def _fmt(x: float, digits: int = 3) -> str:
    if isinstance(x, float) and math.isinf(x):
        return "no capture"
    return f"{x:.{digits}f}"


def _ratio(x: float, digits: int = 4) -> str:
    return "∞" if math.isinf(x) else ("--" if math.isnan(x) else f"{x:.{digits}f}")


def markdown_table(pairs: Sequence[PairResult]) -> str:
    """Capture rate, capture times and both ratios (over the captured games) per pair."""
    header = (
        "| pursuer | evader | radius | capture | mean T | median T | mean T/V_r | median T/V_r "
        "| mean T/W | median T/W | max T/V_r | T/V_r > 1 | Scen. I T | Scen. II T |"
    )
    lines = [header, "|" + "---|" * 14]
    for p in pairs:
        r = p.row()
        lines.append(
            f"| {r['pursuer']} | {r['evader']} | {r['radius']:g} | "
            f"{100 * r['capture_rate']:.1f}% | "
            f"{_fmt(r['T_mean'])} | {_fmt(r['T_median'])} | {_ratio(r['ratio_mean'])} | "
            f"{_ratio(r['ratio_median'])} | {_ratio(r['ratio_w_mean'])} | "
            f"{_ratio(r['ratio_w_median'])} | {_ratio(r['ratio_max'], 3)} | "
            f"{r['n_ratio_above_1']} | {_fmt(r['scenario_I'])} | {_fmt(r['scenario_II'])} |"
        )
    return "\n".join(lines)


def crossplay_table(pairs: Sequence[PairResult]) -> str:
    pursuers = list(dict.fromkeys(p.pursuer for p in pairs))
    evaders = list(dict.fromkeys(p.evader for p in pairs))
    cell = {(p.pursuer, p.evader): p.row() for p in pairs}
    lines = [
        "mean T/V_r / mean T/W over the captured games (capture rate); rows: pursuers, "
        "columns: evaders",
        "",
        "| pursuer \\ evader | " + " | ".join(evaders) + " |",
        "|---|" + "---|" * len(evaders),
    ]
    for pu in pursuers:
        cells = []
        for ev in evaders:
            r = cell.get((pu, ev))
            cells.append(
                ""
                if r is None
                else f"{_ratio(r['ratio_mean'], 3)} / {_ratio(r['ratio_w_mean'], 3)} "
                f"({100 * r['capture_rate']:.0f}%)"
            )
        lines.append(f"| {pu} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_csv(path: Path, pairs: Sequence[PairResult]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(
            [
                "pursuer",
                "evader",
                "radius",
                "state",
                "xP",
                "yP",
                "vPx",
                "vPy",
                "xE",
                "yE",
                "V_r",
                "W",
                "T",
                "ratio",
                "ratio_W",
            ]
        )
        for p in pairs:
            w = p.feedback if p.feedback is not None else np.full(len(p.values), np.nan)
            rows = zip(
                p.result.initial_states, p.values, w, p.result.capture_time, p.ratio, p.ratio_w,
                strict=True,
            )  # fmt: skip
            for i, (x0, v, wi, t, q, qw) in enumerate(rows):
                writer.writerow([p.pursuer, p.evader, p.radius, i, *x0.tolist(), v, wi, t, q, qw])


def plot_ratio_hist(path: Path, pairs: Sequence[PairResult]) -> None:
    """Histograms of ``T / V_r`` and ``T / W`` per pair (misses and ratios above 3 at 3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=True)
    for ax, which, label in (
        (axes[0], "ratio", "T / V_r  (straight-line value)"),
        (axes[1], "ratio_w", "T / W  (feedback value)"),
    ):
        ratios = [np.clip(np.nan_to_num(getattr(p, which), nan=3.0), 0, 3) for p in pairs]
        bins = np.linspace(min(r.min() for r in ratios), max(r.max() for r in ratios) + 1e-9, 60)
        for p, r in zip(pairs, ratios, strict=True):
            ax.hist(
                r, bins=bins, histtype="step", lw=1.5,
                label=f"{p.pursuer} vs {p.evader} (r={p.radius:g})",
            )  # fmt: skip
        ax.axvline(1.0, color="k", lw=0.8, ls=":")
        ax.set_xlabel(f"capture time / value   {label}   (misses and > 3 at 3)")
    axes[0].set_ylabel("states")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_trajectories(
    path: Path, pair: PairResult, nash: BatchResult, params: GameParams, k: int = 4
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    traj = pair.result.trajectories
    assert traj is not None and nash.trajectories is not None
    k = min(k, traj.shape[1])
    fig, axes = plt.subplots(1, k, figsize=(4 * k, 4))
    for i, ax in enumerate(np.atleast_1d(axes)):
        for frames, style, who in ((traj, "-", pair.pursuer), (nash.trajectories, "--", "Nash")):
            s = frames[:, i]
            ax.plot(s[:, 0], s[:, 1], style, color="tab:red", lw=1.2, label=f"P {who}")
            ax.plot(s[:, 4], s[:, 5], style, color="tab:blue", lw=1.2, label=f"E {who}")
        x0 = traj[0, i]
        ax.plot(x0[0], x0[1], "o", color="tab:red")
        ax.plot(x0[4], x0[5], "o", color="tab:blue")
        ax.set_title(
            f"T = {_fmt(float(pair.result.capture_time[i]), 2)}, V = {pair.values[i]:.2f}",
            fontsize=9,
        )
        ax.set_aspect("equal", adjustable="datalim")
        if i == 0:
            ax.legend(fontsize=7)
    fig.suptitle(f"{pair.pursuer} vs {pair.evader}; dashed: Nash vs Nash (open loop)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def parse_pairs(specs: Sequence[str]) -> list[tuple[str, str]]:
    pairs = []
    for spec in specs:
        pursuer, sep, evader = spec.rpartition(":")
        if not sep or not pursuer or not evader:
            raise SystemExit(f"--pairs expects PURSUER:EVADER, got {spec!r}")
        pairs.append((pursuer, evader))
    return pairs


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--pairs", nargs="*", help="PURSUER:EVADER pairs (default: shipped agents vs Nash)"
    )
    parser.add_argument(
        "--pursuers",
        nargs="*",
        help="every pursuer vs every evader of --evaders (alone: vs "
        + ", ".join(DEFAULT_EVADERS)
        + ")",
    )
    parser.add_argument(
        "--evaders",
        nargs="*",
        help="alone: vs the pursuers " + ", ".join(DEFAULT_PURSUERS),
    )
    parser.add_argument("--cross-play", action="store_true", help="all available policies")
    parser.add_argument("--n-states", type=int, default=200)
    parser.add_argument("--seed", type=int, default=EVAL_SEED)
    parser.add_argument(
        "--capture-radius", type=float, nargs="*", default=[GameParams().capture_radius]
    )
    parser.add_argument("--dt", type=float, default=0.01)
    parser.add_argument("--max-time", type=float, default=60.0)
    parser.add_argument("--out", default="runs/eval", help="output directory")
    parser.add_argument("--no-plots", action="store_true")
    parser.add_argument(
        "--workers",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="processes that play the pairs' batches of states (CHUNK = 100 games each, the same "
        "batches for any number of workers, so the results do not depend on it; default: 2, or "
        "1 on a 1-CPU machine)",
    )
    args = parser.parse_args(argv)
    if args.workers < 1:
        raise SystemExit(f"--workers must be >= 1, got {args.workers}")
    if args.n_states < 1:
        raise SystemExit(f"--n-states must be >= 1, got {args.n_states}")
    for name in ("dt", "max_time"):
        if not (getattr(args, name) > 0 and math.isfinite(getattr(args, name))):
            raise SystemExit(f"--{name.replace('_', '-')} must be a positive number")
    if not args.capture_radius:
        raise SystemExit("--capture-radius needs at least one radius")
    import torch

    torch.set_num_threads(1)
    if args.cross_play:
        pursuers = [p for p in CROSS_PURSUERS if not p.endswith(".zip") or Path(p).exists()]
        evaders = [e for e in CROSS_EVADERS if not e.endswith(".zip") or Path(e).exists()]
        pairs = [(p, e) for p in pursuers for e in evaders]
    elif args.pursuers or args.evaders:
        pursuers = args.pursuers or list(DEFAULT_PURSUERS)
        evaders = args.evaders or list(DEFAULT_EVADERS)
        pairs = [(p, e) for p in pursuers for e in evaders]
    else:
        pairs = parse_pairs(args.pairs or DEFAULT_PAIRS)
    for pursuer, evader in pairs:  # fail early on a bad name or checkpoint
        for spec, role in ((pursuer, "pursuer"), (evader, "evader")):
            make_opponent(spec, role, GameParams(), args.dt)
    from baselines.truth import game_value

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    # Every pair's states in batches of CHUNK: the units of work that the workers share, the
    # same whatever their number, so the results do not depend on it.
    pair_batches = []
    radius_states = {}
    for radius in args.capture_radius:
        params = GameParams(capture_radius=radius)
        states = radius_states[params] = evaluation_states(args.n_states, args.seed, params)
        for j, (pursuer, evader) in enumerate(pairs):
            record = 4 if (j == 0 and not args.no_plots) else 0
            pair_batches.append(
                batches(pursuer, evader, states, params, args.dt, args.max_time, record)
            )
    tasks = [batch for pair in pair_batches for batch in pair]
    workers = min(args.workers, len(tasks))
    results: list[PairResult] = []
    with contextlib.ExitStack() as stack:
        # With workers the batches play in other processes while V(x0) is computed here; `map`
        # is lazy, and either way the results come back in order.
        mapper = stack.enter_context(_pool(workers)).map if workers > 1 else map
        played = iter(mapper(Batch.play, tasks))
        truth = {params: game_value(x0, params) for params, x0 in radius_states.items()}
        for pair in pair_batches:
            gv = truth[pair[0].params]
            w = np.where(np.isfinite(gv.value), gv.value, gv.lower)
            res = merge_parts(pair, [next(played) for _ in pair], np.asarray(gv.straight_line), w)
            results.append(res)
            print(
                f"  {res.pursuer} vs {res.evader} (r={res.radius:g}): {res.seconds:.1f} s",
                flush=True,
            )
    table = markdown_table(results)
    sources = {
        radius: dict(zip(*np.unique(truth[p].source, return_counts=True), strict=True))
        for p, radius in ((p, p.capture_radius) for p in truth)
    }
    intro = (
        f"{args.n_states} states, seed {args.seed}, dt {args.dt}, max_time {args.max_time} s; "
        "V_r: the straight-line value at the evaluation's capture radius; W: the feedback "
        f"value (baselines.truth.game_value; sources per radius: {sources}); ratios over the "
        "captured games."
    )
    (out / "results.md").write_text(f"{intro}\n\n{table}\n")
    write_csv(out / "results.csv", results)
    print(f"\n{intro}\n\n{table}")
    if args.cross_play:
        cross = crossplay_table([r for r in results if r.radius == args.capture_radius[0]])
        (out / "crossplay.md").write_text(cross + "\n")
        print("\n" + cross)
    if not args.no_plots:
        plot_ratio_hist(out / "ratio_hist.png", results)
        first = results[0]
        params = GameParams(capture_radius=first.radius)
        nash = play_batch(
            "paper_open_loop", "paper_open_loop", first.result.initial_states[:4], params, args.dt,
            args.max_time, record=4,
        )  # fmt: skip
        plot_trajectories(out / "trajectories.png", first, nash, params)
    print(
        f"\nwrote {out}/results.md, results.csv"
        + ("" if args.no_plots else ", ratio_hist.png, trajectories.png")
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
