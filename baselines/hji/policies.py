"""The HJI grid's feedback policies, NumPy only: :class:`HJIPursuer` (the scheme's arg-min of the
upper game) and :class:`HJIEvader` (its arg-max of the lower game)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from baselines.hji.grid import FloatArray, HJIGrid, Scale, reduce_states, resolve_grid
from baselines.hji.step import step_matrix
from pe_env.params import GameParams
from pe_env.policy import as_state_batch


class _HJIPolicy:
    """Shared by :class:`HJIPursuer` and :class:`HJIEvader`."""

    role: str

    def __init__(
        self, params: GameParams, dt: float | None = None, grid: HJIGrid | None = None
    ) -> None:
        self.params = params
        self.dt = dt
        self.grid = resolve_grid(params, grid)
        self._scale = Scale.between(params, self.grid)

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        """Feedback policy: nothing to plan."""

    def _choose(self, batch: FloatArray) -> tuple[FloatArray, FloatArray]:
        rho, vpar, vperp, frame = reduce_states(batch)
        sc = self._scale
        which = "upper" if self.role == "pursuer" else "lower"
        m = step_matrix(self.grid, which, rho * sc.length, vpar * sc.speed, vperp * sc.speed)
        if self.role == "pursuer":
            pick = np.argmin(m.max(axis=2), axis=1)
            n = self.grid.n_thrust
        else:
            pick = np.argmax(m.min(axis=1), axis=1)
            n = self.grid.n_evader
        phi = 2.0 * np.pi * pick / n
        angle = np.arctan2(frame[:, 1], frame[:, 0]) + frame[:, 2] * phi
        return np.stack([np.cos(angle), np.sin(angle)], axis=1), rho

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        action, _ = self._choose(batch)
        return action[0] if single else action

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params}, grid {self.grid.label()})"


class HJIPursuer(_HJIPolicy):
    """Pursuer ("hji"): full thrust along the scheme's arg-min of the upper game,
    ``argmin_a max_w`` of one step of length ``h`` from the current state (the grid's own
    controls), re-evaluated at every call. Needs a cached grid for the game's similarity key (or
    ``grid=``); NumPy only. Batched: (6,) -> (2,), (N, 6) -> (N, 2)."""

    role = "pursuer"


class HJIEvader(_HJIPolicy):
    """Evader ("hji"): full speed along the scheme's arg-max of the lower game,
    ``argmax_w min_a`` of one step from the current state. As :class:`HJIPursuer`."""

    role = "evader"
