"""The least exploitable policy we have for each role: the ``"expert"`` opponents.

Where a shipped HJI grid serves the game (:func:`baselines.truth.serving_grid`: the default game,
Scenario II's bounds at radius 0.2, and any game with the same similarity key), the experts are
the grid's own feedback controls, :class:`baselines.hji.HJIPursuer` and
:class:`baselines.hji.HJIEvader`: against them the exploitability searches found nothing beyond
the grid's bracket (``python -m training.exploitability``). Elsewhere the pursuer falls back to
:class:`baselines.policies.NashPursuer` (the Nash plan, then the fastest interception of the
evader's observed course, with the capture guarantee where it starts) and the evader to
:class:`baselines.policies.NashEvader` (the paper's strategy re-planned every step); both are
measured in the same table. ``policy`` holds the policy played; ``source`` says which.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from baselines import hji
from baselines.policies import NashEvader, NashPursuer
from baselines.truth import serving_grid
from pe_env.params import GameParams

__all__ = ["ExpertEvader", "ExpertPursuer"]

FloatArray = npt.NDArray[np.float64]


class _Expert:
    role: str

    def __init__(self, params: GameParams, dt: float | None = None) -> None:
        self.params = params
        self.dt = dt
        grid = serving_grid(params)
        if grid is not None:
            cls = hji.HJIPursuer if self.role == "pursuer" else hji.HJIEvader
            self.policy = cls(params, dt=dt, grid=grid)
            self.source = f"hji ({grid.label()})"
        elif self.role == "pursuer":
            self.policy = NashPursuer(params, dt=dt)
            self.source = "paper_replanned (no HJI grid serves this game)"
        else:
            self.policy = NashEvader(params, dt=dt)
            self.source = "paper_replanned (no HJI grid serves this game)"

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        self.policy.reset(states, mask)

    def act(self, states: npt.ArrayLike) -> FloatArray:
        return self.policy.act(states)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params}: {self.source})"


class ExpertPursuer(_Expert):
    """The ``"expert"`` pursuer (see the module docstring)."""

    role = "pursuer"


class ExpertEvader(_Expert):
    """The ``"expert"`` evader (see the module docstring)."""

    role = "evader"
