"""Policies of the exact straight-line game (:mod:`baselines.straight_line`).

=============================  ==================================================================
name                           pursuer / evader
=============================  ==================================================================
``"intercept"``                :class:`LineInterceptPursuer` / :class:`StraightLineEvader`
``"straight_line_open_loop"``  :class:`StraightLinePursuerOpenLoop` /
                               :class:`StraightLineEvaderOpenLoop`
=============================  ==================================================================

The open-loop pair is the straight-line game's solution from the initial state: the evader runs
its best line, the pursuer flies the plan that meets it first (a free arc on the linear tangent
law, a slide along its cap, a coast), both fixed at reset. The re-planned pair recomputes from
the current state at every step: the evader its best line (the exact successor of the paper's
evader, :class:`baselines.policies.NashEvader`), the pursuer the fastest interception of the line
the evader is observed on (the exact successor of :class:`baselines.policies.NashPursuer`, whose
tracking, end-game guarantee and governor it keeps).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import numpy.typing as npt

from baselines.policies import NashPursuer, heading_vector, unbatched
from baselines.straight_line import StraightLinePlan, intercept, plan_thrust, straight_line_value
from pe_env.params import GameParams
from pe_env.policy import as_state_batch, require_dt

__all__ = [
    "LineInterceptPursuer",
    "StraightLineEvader",
    "StraightLineEvaderOpenLoop",
    "StraightLinePursuerOpenLoop",
]

FloatArray = npt.NDArray[np.float64]


class LineInterceptPursuer(NashPursuer):
    """The re-planning pursuer ("intercept"): at the first step of an episode the plan against
    the evader's best line (:func:`baselines.straight_line.straight_line_value`), then at every
    step the exact fastest interception of the evader's observed line
    (:func:`baselines.straight_line.intercept`), flown by its first thrust.

    Everything else is :class:`baselines.policies.NashPursuer`'s (the arguments too): the
    velocity estimate from :class:`pe_env.policy.EvaderTracker`, the proved end game where
    :func:`baselines.guarantee.guaranteed_capture_time` is finite, the optional governor; but the
    end game is flown only once the evader has turned (``guarantee="after_turn"``, the default
    here: the zero-effort-miss law is slower than the interception against a line, by up to 7%
    at Scenario II's bounds). Against an evader that keeps one line it captures at that line's
    exact intercept time (up to the control period); bang-coast (``"paper_replanned"``) is later
    wherever the pursuer reaches its cap.
    """

    def __init__(self, params: GameParams, dt: float | None = None, **kwargs: Any) -> None:
        kwargs.setdefault("guarantee", "after_turn")
        super().__init__(params, dt, **kwargs)

    def _line_thrust(
        self, batch: FloatArray, known: npt.NDArray[np.bool_], course: FloatArray
    ) -> FloatArray:
        thrust = np.zeros((len(batch), 2))
        a = self.params.pursuer_max_accel
        if np.any(~known):
            thrust[~known] = plan_thrust(straight_line_value(batch[~known], self.params), 0.0)
        if np.any(known):
            thrust[known] = plan_thrust(intercept(batch[known], course, self.params), 0.0)
        return thrust / a


class StraightLineEvader:
    """The evader's best line of the exact straight-line game (at the game's capture radius),
    re-planned every step."""

    role = "evader"

    def __init__(self, params: GameParams, dt: float | None = None) -> None:
        self.params = params
        self.dt = dt

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        pass

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        heading = np.atleast_1d(straight_line_value(batch, self.params).evader_heading)
        return unbatched(heading_vector(heading), single)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params})"


def _rows_replaced(old: FloatArray, rows: npt.NDArray[np.bool_], new: FloatArray) -> FloatArray:
    out = np.array(old, copy=True)
    out[rows] = new
    return out


class _PlannedAtReset:
    """The straight-line game's solution computed at ``reset`` (per row with ``mask``) and
    followed; ``act`` before ``reset`` plans from the first states it sees."""

    role = "pursuer"

    def __init__(self, params: GameParams, dt: float | None = None) -> None:
        self.params = params
        self.dt = require_dt(dt, type(self).__name__)
        self._plan: StraightLinePlan | None = None
        self._steps: npt.NDArray[np.int64] | None = None

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        batch, _ = as_state_batch(states)
        if mask is None or self._plan is None or len(self._plan.plan) != len(batch):
            self._plan = straight_line_value(batch, self.params)
            self._steps = np.zeros(len(batch), dtype=np.int64)
            return
        assert self._steps is not None
        rows = np.asarray(mask, dtype=bool).reshape(-1)
        if not rows.any():
            return
        new = straight_line_value(batch[rows], self.params)  # only the rows that start again
        old = self._plan
        self._plan = dataclasses.replace(
            old,
            plan=_rows_replaced(old.plan, rows, new.plan),
            evader_heading=_rows_replaced(old.evader_heading, rows, new.evader_heading),
        )
        self._steps[rows] = 0

    def _planned(self, batch: FloatArray) -> tuple[StraightLinePlan, npt.NDArray[np.int64]]:
        if self._plan is None or len(self._plan.plan) != len(batch):
            self.reset(batch)
        assert self._plan is not None and self._steps is not None
        return self._plan, self._steps

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params}, dt={self.dt})"


class StraightLinePursuerOpenLoop(_PlannedAtReset):
    """The exact straight-line plan made at reset, flown open loop: the thrust of
    :func:`baselines.straight_line.plan_thrust` at the step's start time (``dt`` required)."""

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        plan, steps = self._planned(batch)
        thrust = plan_thrust(plan, steps * self.dt) / self.params.pursuer_max_accel
        steps += 1
        return unbatched(thrust, single)


class StraightLineEvaderOpenLoop(_PlannedAtReset):
    """Full speed along the evader's best line of the exact straight-line game, planned at
    reset."""

    role = "evader"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        plan, _ = self._planned(batch)
        return unbatched(heading_vector(np.atleast_1d(plan.evader_heading)), single)
