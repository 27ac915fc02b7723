"""Closed-loop studies of the Nash policies: open loop exact, re-planning measured, capture always.

Usage::

    python -m experiments.closed_loop                 # everything (a few minutes on 2 cores)
    python -m experiments.closed_loop --states 100 --seed 0 --only nash-vs-nash
    python -m experiments.closed_loop --only suite --pursuers paper_replanned paper_published
    python -m experiments.closed_loop --only side-step --capture-radius 0.1 --max-time 40
    python -m experiments.closed_loop --figure docs/figures/side_step.png
    python -m experiments.closed_loop --only lines --pursuers intercept paper_replanned guidance

* ``nash-vs-nash``: from the states of :func:`study_states` (half under Scenario I's bounds,
  half under Scenario II's), open-loop Nash vs open-loop Nash (``T - V(x0)``, should be within
  ``2 dt``) and the distribution of ``T / V(x0)`` when the evader re-plans (``paper_replanned``
  evader) against the paper's re-planned pursuer (``paper_published``) and ours
  (``paper_replanned``).
* ``suite``: capture time over V(x0) of each pursuer against every evader of
  :func:`evader_suite`, from Scenarios I and II and the random set.
* ``side-step``: each pursuer against the side-step evader from the same states, with the
  lowest margin of :func:`baselines.guarantee.evasion_margin` along the way.
* ``lines``: each pursuer against evaders committed to 16 straight lines about the line of
  sight, as a ratio to each line's exact earliest capture
  (:func:`baselines.straight_line.intercept`), and the exact open-loop pair
  (``straight_line_open_loop`` both sides) against the straight-line value.

Every experiment is one :func:`pe_env.rollout.batch_rollout` per (pursuer, evader kind), all the
states of the experiment in one batch.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from baselines.exploit import RANDOM_PARAMS, ScheduledEvader, random_states
from baselines.guarantee import evasion_margin, side_step_radius
from baselines.nash import solve
from baselines.policies import NashEvader, NashEvaderOpenLoop, SideStepEvader, heading_vector
from baselines.straight_line import intercept, straight_line_value
from pe_env.params import SCENARIOS, GameParams
from pe_env.policy import Policy, RandomPolicy, make_policy
from pe_env.rollout import BatchEpisodes, batch_rollout

__all__ = [
    "LEARNED",
    "RADIUS_AWARE_NASH",
    "SUITE",
    "evader_suite",
    "line_capture_ratios",
    "main",
    "save_side_step_figure",
    "side_step_games",
    "straight_headings",
    "study_states",
    "suite_capture_times",
]

FloatArray = npt.NDArray[np.float64]

_STRAIGHT_HEADINGS = 16
# Late turns of the Nash evader: (fraction of V(x0) at which it turns, turn angle in degrees).
_LATE_TURNS = ((0.6, 90.0), (0.6, -90.0), (0.8, 90.0), (0.8, 180.0), (0.9, 135.0))

SUITE = (
    "straight lines",
    "pure evasion",
    "Nash open loop",
    "Nash re-planned",
    "Nash then late turn",
    "random",
    "side-step",
)
"""The evader kinds of :func:`evader_suite` (and ``LEARNED`` where the shipped agent loads).
Below the side-step radius ``v̄E²/(2 āP)`` no pursuer of this project captures "side-step"
(:class:`baselines.policies.SideStepEvader`; ``docs/closed_loop.md``)."""

RADIUS_AWARE_NASH = "Nash re-planned, radius-aware"
"""The Nash evader re-planned with ``solve`` at the game's capture radius
(``NashEvader(..., radius_aware=True)``; the registered ``"paper_replanned"`` evader plans with
point capture): not in :data:`SUITE`."""

LEARNED = "learned (PPO)"
LEARNED_EVADER = (
    Path(__file__).resolve().parent.parent / "training" / "pretrained" / "v0" / "evader_ppo.zip"
)
"""The suite's learned member: the PPO evader trained in the ``-v0`` game (capture radius 0.1),
``training/pretrained/v0``, which the tables of ``docs/closed_loop.md`` were measured with."""


def _learned_evader() -> Policy:
    # the "ppo" scheme is registered by training (torch and stable-baselines3: only when asked)
    return make_policy(f"ppo:{LEARNED_EVADER}", "evader", GameParams())


class _Stack:
    """``copies`` evader policies side by side: rows ``[k n, (k+1) n)`` are played by policy
    ``k``, for a batch made of ``copies`` copies of ``n`` states."""

    role = "evader"

    def __init__(self, policies: Sequence[Policy]) -> None:
        self.policies = list(policies)

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        batch = np.asarray(states)
        n = len(batch) // len(self.policies)
        for k, policy in enumerate(self.policies):
            policy.reset(batch[k * n : (k + 1) * n])

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch = np.asarray(states)
        n = len(batch) // len(self.policies)
        return np.concatenate(
            [p.act(batch[k * n : (k + 1) * n]) for k, p in enumerate(self.policies)]
        )


def evader_suite(
    states: FloatArray, params: GameParams, dt: float, seed: int = 0
) -> dict[str, tuple[int, Callable[[], Policy]]]:
    """The evaders every pursuer must capture, for ``states`` (N, 6).

    Returns ``{kind: (copies, factory)}``: the factory builds an evader for a batch of ``copies``
    copies of ``states`` (``np.tile(states, (copies, 1))``):

    * "straight lines": full speed along 16 headings about the initial line of sight P -> E;
    * "pure evasion", "Nash open loop" (θE*(x0) held), "Nash re-planned" (the paper's evader
      re-planned every step, point capture: :class:`NashEvader` with ``capture_radius = 0``);
    * :data:`RADIUS_AWARE_NASH` (not in :data:`SUITE`): the Nash evader re-planned with
      ``solve`` honouring the game's capture radius (about 10x slower per solve);
    * "Nash then late turn": θE*(x0) until a fraction of V(x0), then a turn by an angle
      (:data:`_LATE_TURNS`: 90° either way at 0.6 V, 90° and 180° at 0.8 V, 135° at 0.9 V);
    * "random": actions uniform in the unit disk (seeded);
    * "side-step": :class:`SideStepEvader`, which holds
      :func:`baselines.guarantee.evasion_margin` (escapes every pursuer measured below the
      side-step radius ``v̄E²/(2 āP)``);
    * :data:`LEARNED` (only where ``training/pretrained/v0/evader_ppo.zip`` exists): the PPO
      evader trained at radius 0.1, deterministic.
    """
    n = len(states)
    point = params.replace(capture_radius=0.0)
    sol = solve(states, point)
    value = np.atleast_1d(sol.capture_time)
    the = np.atleast_1d(sol.evader_heading)
    k = _STRAIGHT_HEADINGS
    straight = straight_headings(states)[:, None]
    turn_t = np.concatenate([f * value for f, _ in _LATE_TURNS])[:, None]
    turn_h = np.concatenate(
        [np.stack([the, the + math.radians(deg)], axis=1) for _, deg in _LATE_TURNS]
    )
    suite = {
        "straight lines": (k, lambda: ScheduledEvader(params, dt, np.zeros((n * k, 0)), straight)),
        "pure evasion": (1, lambda: "pure_evasion"),
        "Nash open loop": (1, lambda: NashEvaderOpenLoop(params, dt)),
        "Nash re-planned": (1, lambda: NashEvader(point, dt)),
        RADIUS_AWARE_NASH: (1, lambda: NashEvader(params, dt, radius_aware=True)),
        "Nash then late turn": (
            len(_LATE_TURNS),
            lambda: ScheduledEvader(params, dt, turn_t, turn_h),
        ),
        "random": (1, lambda: RandomPolicy(params, seed=seed)),
        "side-step": (1, lambda: SideStepEvader(params, dt)),
    }
    if LEARNED_EVADER.is_file():
        suite[LEARNED] = (1, _learned_evader)
    return suite


def suite_capture_times(
    pursuer: str | Policy,
    states: npt.ArrayLike,
    params: GameParams,
    dt: float = 0.01,
    max_time: float = 30.0,
    kinds: Sequence[str] = SUITE,
) -> dict[str, FloatArray]:
    """Capture times of ``pursuer`` against each evader kind of :func:`evader_suite`:
    ``{kind: (copies, N)}`` seconds (``inf``: no capture within ``max_time``)."""
    batch = np.atleast_2d(np.asarray(states, dtype=np.float64))
    suite = evader_suite(batch, params, dt)
    out = {}
    for kind in kinds:
        copies, factory = suite[kind]
        episodes = batch_rollout(
            params, pursuer, factory(), np.tile(batch, (copies, 1)), dt=dt, max_time=max_time
        )
        out[kind] = episodes.capture_time.reshape(copies, len(batch))
    return out


def straight_headings(states: FloatArray) -> FloatArray:
    """The suite's "straight lines": :data:`_STRAIGHT_HEADINGS` headings about the line of sight
    P -> E, ``(16 N,)``, line ``j`` of state ``i`` at ``j N + i`` (``np.tile`` order)."""
    los = np.arctan2(states[:, 5] - states[:, 1], states[:, 4] - states[:, 0])
    k = _STRAIGHT_HEADINGS
    return np.concatenate([los + 2.0 * np.pi * j / k for j in range(k)])


def line_capture_ratios(
    pursuer: str | Policy,
    states: npt.ArrayLike,
    params: GameParams,
    dt: float = 0.01,
    max_time: float = 30.0,
) -> FloatArray:
    """Capture time of ``pursuer`` against the suite's "straight lines" (full speed on
    :data:`_STRAIGHT_HEADINGS` lines about the line of sight), over each line's exact earliest
    capture: ``(16, N)``."""
    batch = np.atleast_2d(np.asarray(states, dtype=np.float64))
    heading = straight_headings(batch)
    w = params.evader_max_speed * heading_vector(heading)
    tiled = np.tile(batch, (_STRAIGHT_HEADINGS, 1))
    exact = np.atleast_1d(intercept(tiled, w, params).capture_time)
    times = suite_capture_times(pursuer, batch, params, dt, max_time, ("straight lines",))
    return times["straight lines"] / exact.reshape(_STRAIGHT_HEADINGS, len(batch))


def _lines_table(
    cases: Sequence[tuple[str, GameParams, FloatArray]],
    pursuers: Sequence[str],
    dt: float,
    max_time: float,
) -> None:
    print(
        f"T / T_line against 16 committed straight lines (T_line: the exact earliest capture, "
        f"baselines.straight_line.intercept); max (median); dt {dt:g}, max_time {max_time:g} s"
    )
    print("| states | " + " | ".join(pursuers) + " | open-loop pair T / V_r |")
    print("|---|" + "---|" * (len(pursuers) + 1))
    for label, params, states in cases:
        cells = []
        for pursuer in pursuers:
            ratio = line_capture_ratios(pursuer, states, params, dt, max_time)
            cells.append(f"{_fmt(ratio.max())} ({_fmt(float(np.median(ratio)))})")
        pair = batch_rollout(
            params, "straight_line_open_loop", "straight_line_open_loop", states, dt=dt,
            max_time=max_time,
        )  # fmt: skip
        value = np.atleast_1d(straight_line_value(states, params).capture_time)
        cells.append(_fmt(float(np.max(pair.capture_time / value))))
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)


def _fmt(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.3f}"


def feedback_estimate(states: FloatArray, params: GameParams) -> FloatArray:
    """``W`` of :func:`baselines.truth.game_value` per state: its estimate where it has one,
    else its proved lower bound."""
    from baselines.truth import game_value

    gv = game_value(states, params)
    return np.atleast_1d(np.where(np.isfinite(gv.value), gv.value, gv.lower))


def study_states(n: int, seed: int = 0) -> list[tuple[str, GameParams, FloatArray]]:
    """The closed-loop study's initial states: ``n // 2`` from the default distribution
    (:func:`baselines.exploit.random_states`: P at the origin with speed uniform in [0, v̄P]
    along a uniform direction, E uniform in distance [1, 10] and bearing) under Scenario I's
    bounds (v̄P = 10: almost all case 1) and ``n - n // 2`` under Scenario II's (v̄P = 2: almost
    all case 2), from ``seed`` and ``seed + 1``. Capture radius 0 (callers set theirs)."""
    return [
        (
            "Scenario I bounds",
            SCENARIOS["I"].params,
            random_states(n // 2, seed, SCENARIOS["I"].params),
        ),
        ("Scenario II bounds", RANDOM_PARAMS, random_states(n - n // 2, seed + 1, RANDOM_PARAMS)),
    ]


def _nash_vs_nash(n: int, seed: int, capture_radius: float, dt: float, max_time: float) -> None:
    print("| bounds | pursuer | evader | captured | T/V min | 10% | median | 90% | max |")
    print("|---|---|---|---|---|---|---|---|---|")
    notes = []
    for label, params, states in study_states(n, seed):
        params = params.replace(capture_radius=capture_radius)
        sol = solve(states, params.replace(capture_radius=0.0))
        value = np.atleast_1d(sol.capture_time)
        cases = np.atleast_1d(sol.case)
        ol = batch_rollout(params, "paper_open_loop", "paper_open_loop", states, dt, max_time)
        err = ol.capture_time - value
        notes.append(
            f"{label}: {len(states)} states (case 1: {np.sum(cases == 1)}, case 2: "
            f"{np.sum(cases == 2)}), V(x0) {value.min():.2f}-{value.max():.2f} s; open loop vs "
            f"open loop T - V in [{err.min():+.4f}, {err.max():+.4f}] s (2 dt = {2 * dt:g})"
        )
        for pursuer, evader in (
            ("paper_published", "paper_replanned"),
            ("paper_replanned", "paper_replanned"),
            ("paper_open_loop", "paper_replanned"),
            ("paper_replanned", "paper_open_loop"),
        ):
            ep = batch_rollout(params, pursuer, evader, states, dt, max_time)
            ratio = ep.capture_time / value
            q = np.percentile(ratio, [0, 10, 50, 90, 100], method="nearest")
            print(
                f"| {label} | {pursuer} | {evader} | {ep.captured.sum()}/{len(states)} | "
                + " | ".join(_fmt(x) for x in q)
                + " |",
                flush=True,
            )
    print(f"dt {dt:g}, capture radius {capture_radius:g}, max_time {max_time:g} s")
    for note in notes:
        print(note)


def _suite_table(
    cases: Sequence[tuple[str, GameParams, FloatArray]],
    pursuers: Sequence[str],
    dt: float,
    max_time: float,
    radius_aware: bool = False,
) -> None:
    print(
        f"max (median) T / W against each evader kind; dt {dt:g}, max_time {max_time:g} s; W: "
        "the feedback value of baselines.truth.game_value (an HJI grid's midpoint or exact), its "
        "proved lower bound where neither is known (T / W then overstates)"
    )
    kinds = (*SUITE, LEARNED) if LEARNED_EVADER.is_file() else SUITE
    kinds = (*kinds, RADIUS_AWARE_NASH) if radius_aware else kinds
    print("| states | pursuer | " + " | ".join(kinds) + " |")
    print("|---|---|" + "---|" * len(kinds))
    for label, params, states in cases:
        value = feedback_estimate(states, params)
        for pursuer in pursuers:
            times = suite_capture_times(pursuer, states, params, dt, max_time, kinds)
            cells = []
            for kind in kinds:
                ratio = times[kind] / value
                cells.append(f"{_fmt(ratio.max())} ({_fmt(float(np.median(ratio)))})")
            print(f"| {label} | {pursuer} | " + " | ".join(cells) + " |", flush=True)


def side_step_games(
    params: GameParams, pursuer: str | Policy, states: FloatArray, dt: float, max_time: float
) -> tuple[BatchEpisodes, FloatArray]:
    """``pursuer`` against the side-step evader from ``states`` (N, 6): the episodes (states
    recorded) and the evader's margin (:func:`baselines.guarantee.evasion_margin`) at every
    step, ``(steps + 1, N)`` (a captured row keeps its capture state's margin)."""
    ep = batch_rollout(params, pursuer, "side_step", states, dt, max_time, record=True)
    assert ep.states is not None
    margin = np.asarray(evasion_margin(ep.states.reshape(-1, 6), params)[0])
    return ep, margin.reshape(-1, len(states))


def _side_step_table(
    cases: Sequence[tuple[str, GameParams, FloatArray]],
    pursuers: Sequence[str],
    dt: float,
    max_time: float,
) -> None:
    """Each pursuer against the side-step evader: captures, and the lowest margin
    (:func:`baselines.guarantee.evasion_margin`) along the way against ``min(F(0), floor)``,
    ``floor = v̄E²/(2 āP) - r`` (negative at or above the side-step radius: no protection)."""
    print(f"side-step evader; dt {dt:g}, max_time {max_time:g} s")
    print("| states | pursuer | captured | T / W (max) | lowest margin - min(F(0), floor) |")
    print("|---|---|---|---|---|")
    for label, params, states in cases:
        value = feedback_estimate(states, params)
        floor = side_step_radius(params) - params.capture_radius
        start = np.minimum(np.atleast_1d(evasion_margin(states, params)[0]), floor)
        for pursuer in pursuers:
            ep, path = side_step_games(params, pursuer, states, dt, max_time)
            slack = path.min(axis=0) - start
            ratio = ep.capture_time / value
            print(
                f"| {label} | {pursuer} | {ep.captured.sum()}/{len(states)} | "
                f"{_fmt(float(ratio.max()))} | {slack.min():+.4f} |",
                flush=True,
            )
    print(
        "floor = v̄E²/(2 āP) - r: "
        + ", ".join(
            f"{label} {side_step_radius(p) - p.capture_radius:+.4f} m" for label, p, _ in cases
        )
    )


def save_side_step_figure(
    path: str,
    pursuer: str = "paper_governed",
    radii: Sequence[float] = (0.1, 0.15),
    dt: float = 0.01,
    max_time: float = 40.0,
) -> str:
    """A PNG: ``pursuer`` against the side-step evader from Scenario II's x0 at each radius
    (top: the paths; bottom: the evader's margin and the distance minus ``r`` over time, with
    the floor ``v̄E²/(2 āP) - r`` the margin is held above when it is positive)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = SCENARIOS["II"]
    fig, axes = plt.subplots(2, len(radii), figsize=(5.2 * len(radii), 8.0), squeeze=False)
    for col, r in enumerate(radii):
        params = sc.params.replace(capture_radius=r)
        ep, margins = side_step_games(params, pursuer, sc.initial_state[None], dt, max_time)
        assert ep.states is not None
        x = ep.states[:, 0]
        steps = len(x) if not ep.captured[0] else math.ceil(ep.capture_time[0] / dt - 1e-9) + 1
        x, margin = x[:steps], margins[:steps, 0]
        t = dt * np.arange(len(x))
        ax = axes[0, col]
        ax.plot(x[:, 0], x[:, 1], lw=0.8, label=f"pursuer ({pursuer})")
        ax.plot(x[:, 4], x[:, 5], lw=0.8, label="side-step evader")
        ax.plot(*x[0, 0:2], "o", color="C0")
        ax.plot(*x[0, 4:6], "o", color="C1")
        outcome = (
            f"captured at {ep.capture_time[0]:.2f} s"
            if ep.captured[0]
            else f"not captured in {max_time:g} s"
        )
        ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=f"r = {r:g}: {outcome}")
        ax.legend(fontsize=8, loc="best")
        distance = np.hypot(x[:, 4] - x[:, 0], x[:, 5] - x[:, 1]) - r
        floor = side_step_radius(params) - r
        ax = axes[1, col]
        ax.plot(t, distance, lw=0.8, color="0.6", label="distance − r")
        ax.plot(t, margin, lw=1.0, color="C3", label="margin F (evasion_margin)")
        ax.axhline(floor, color="k", ls="--", lw=0.8, label=f"v̄E²/(2āP) − r = {floor:+.3f}")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set(xlabel="time (s)", ylabel="m (symlog scale)")
        ax.set_yscale("symlog", linthresh=0.01)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(
        "Scenario II's x0: the side-step evader below and above the side-step radius "
        f"v̄E²/(2āP) = {side_step_radius(sc.params):g} (dt {dt:g})",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m experiments.closed_loop", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--only", choices=["nash-vs-nash", "suite", "side-step", "lines"], default=None
    )
    parser.add_argument("--states", type=int, default=100, help="random states (nash-vs-nash)")
    parser.add_argument("--suite-states", type=int, default=8, help="random states (suite)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--dt", type=float, default=0.01)
    parser.add_argument("--capture-radius", type=float, default=GameParams().capture_radius)
    parser.add_argument("--max-time", type=float, default=30.0)
    parser.add_argument("--pursuers", nargs="*", default=["paper_replanned", "paper_published"])
    parser.add_argument(
        "--radius-aware-nash",
        action="store_true",
        help=f"add the {RADIUS_AWARE_NASH!r} evader to the suite table (slow)",
    )
    parser.add_argument(
        "--figure",
        metavar="PATH",
        default=None,
        help="only write the side-step figure (save_side_step_figure) to PATH",
    )
    args = parser.parse_args(argv)
    if args.figure:
        print(save_side_step_figure(args.figure, dt=args.dt))
        return 0
    r = args.capture_radius
    if args.only in (None, "nash-vs-nash"):
        _nash_vs_nash(args.states, args.seed, r, args.dt, args.max_time)
    if args.only in (None, "suite", "side-step", "lines"):
        cases = [
            (
                f"Scenario {s}",
                SCENARIOS[s].params.replace(capture_radius=r),
                SCENARIOS[s].initial_state[None],
            )
            for s in ("I", "II")
        ]
        cases.append(
            (
                f"random ({args.suite_states}, seed {args.seed})",
                RANDOM_PARAMS.replace(capture_radius=r),
                random_states(args.suite_states, args.seed),
            )
        )
        bounds_i = SCENARIOS["I"].params
        cases.append(
            (
                f"random, Scenario I bounds ({args.suite_states}, seed {args.seed})",
                bounds_i.replace(capture_radius=r),
                random_states(args.suite_states, args.seed, bounds_i),
            )
        )
        if args.only in (None, "suite"):
            _suite_table(cases, args.pursuers, args.dt, args.max_time, args.radius_aware_nash)
        if args.only in (None, "side-step"):
            _side_step_table(cases, args.pursuers, args.dt, args.max_time)
        if args.only == "lines":
            _lines_table(cases, args.pursuers, args.dt, args.max_time)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
