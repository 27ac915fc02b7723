"""Ground truth at any state, from every source the project has, behind one call.

``game_value(states, params)`` answers "what is the capture time from here?" at two levels:

* **straight line** (the paper's notion, for the environment's dynamics): ``V_r``, the value
  against an evader committed to one straight line at the game's capture radius
  (:func:`baselines.straight_line.straight_line_value`: the pursuer may keep thrusting on its
  cap and turn). The paper's own solution (:func:`baselines.nash.solve`, bang-coast pursuers)
  is ``paper``: equal where the pursuer cannot reach its cap first, later elsewhere (by 1.3% at
  Scenario II, ``docs/straight_line.md``).
* **feedback** (the game both players actually play): ``W``, as a bracket ``[lower, upper]`` and
  a best estimate ``value``:

  - ``"exact"``: the proved bounds of :func:`baselines.guarantee.feedback_value_bounds` meet
    (the capture guarantee's time equals ``V_r``, e.g. Scenario I's initial state at r = 0.2:
    2.2443 s);
  - ``"grid"``: a shipped HJI grid serves the game (:func:`baselines.hji.feedback_value`); its
    bracket, clipped to the proved bounds, and its midpoint as the value. A grid's reading is
    not a proof: it is first-order high within ~0.3 s of capture (``docs/hji.md``);
  - ``"bounds"``: the proved bounds alone (``upper = inf`` where the guarantee does not start),
    ``value`` NaN. This is the fallback wherever no grid serves the parameters, or the state is
    beyond the grid's range; it never raises for that.

Below the side-step radius ``v̄E²/(2 āP)`` an evader can avoid capture for ever, so the feedback
value is infinite outside the guarantee's set; a grid there reads a discretisation artifact, and
:func:`game_value` reports the proved bounds only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from baselines import guarantee, hji
from baselines.nash import solve
from baselines.straight_line import straight_line_value
from pe_env.params import GameParams
from pe_env.policy import as_state_batch, check_game_states

__all__ = ["GameValue", "game_value", "serving_grid"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

# Proved bounds this close (relative) are equal: the value is exact.
_EXACT_RTOL = 1e-9


@dataclass(frozen=True)
class GameValue:
    """Ground truth at a state or a batch (scalars for a (6,) state, else ``(N,)`` arrays).

    Attributes:
        straight_line: ``V_r`` (seconds): the exact straight-line value at the game's capture
            radius.
        paper: the paper's straight-line value (bang-coast pursuers) at the game's radius,
            ``>= straight_line``.
        lower, upper: the feedback value's bracket (seconds; ``upper`` may be ``inf``).
        value: the feedback value's best estimate: exact where proved, the grid's midpoint where
            a grid serves, NaN where only the bounds are known.
        source: ``"exact"``, ``"grid"`` or ``"bounds"`` (see the module docstring).
        proved: whether ``[lower, upper]`` is proved (``"exact"`` and ``"bounds"``) rather than
            a grid's reading.
    """

    straight_line: float | FloatArray
    paper: float | FloatArray
    lower: float | FloatArray
    upper: float | FloatArray
    value: float | FloatArray
    source: str | npt.NDArray[np.str_]
    proved: bool | BoolArray


def serving_grid(params: GameParams) -> hji.HJIGrid | None:
    """The shipped HJI grid that serves ``params`` (same similarity key), or None; never one
    below the side-step radius (the feedback value is infinite there)."""
    if params.capture_radius < params.side_step_radius:
        return None
    return hji.grid_for(params)


def game_value(states: npt.ArrayLike, params: GameParams) -> GameValue:
    """Every ground truth the project has at ``states`` (see the module docstring).

    Args:
        states: (6,) or (N, 6) raw states ``(xP, yP, vPx, vPy, xE, yE)``, finite, ``|vP| <= v̄P``.
        params: the game.

    Raises:
        ValueError: non-finite states or a pursuer above its speed cap.
    """
    x, single = as_state_batch(states)
    check_game_states(x, params)
    v_r = np.atleast_1d(np.asarray(straight_line_value(x, params).capture_time, dtype=np.float64))
    paper = np.atleast_1d(np.asarray(solve(x, params).capture_time, dtype=np.float64))
    lo, up = guarantee.feedback_value_bounds(x, params, v_r)
    lo, up = np.atleast_1d(lo).astype(np.float64), np.atleast_1d(up).astype(np.float64)
    n = len(x)
    lower, upper = lo.copy(), up.copy()
    value = np.full(n, np.nan)
    source = np.full(n, "bounds", dtype="<U6")
    exact = np.isfinite(up) & (up - lo <= _EXACT_RTOL * up)
    value[exact] = up[exact]
    lower[exact] = upper[exact] = up[exact]
    source[exact] = "exact"
    grid = serving_grid(params)
    if grid is not None:
        rows = np.flatnonzero(~exact)
        d = np.hypot(x[rows, 4] - x[rows, 0], x[rows, 5] - x[rows, 1])
        rows = rows[d <= hji.grid_range(grid, params)]
        if len(rows):
            fv = hji.feedback_value(x[rows], params, grid)
            g_lo = np.clip(np.atleast_1d(fv.lower), lo[rows], up[rows])
            g_up = np.clip(np.atleast_1d(fv.upper), lo[rows], up[rows])
            lower[rows], upper[rows] = g_lo, g_up
            value[rows] = 0.5 * (g_lo + g_up)
            source[rows] = "grid"
    proved = source != "grid"
    if single:
        return GameValue(
            float(v_r[0]), float(paper[0]), float(lower[0]), float(upper[0]), float(value[0]),
            str(source[0]), bool(proved[0]),
        )  # fmt: skip
    return GameValue(v_r, paper, lower, upper, value, source, proved)
