"""Constants and helpers shared by the test modules (imported at collection time, e.g. in
``parametrize``; the fixtures are in ``conftest.py``)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from pe_env.params import SCENARIOS, GameParams

ROOT = Path(__file__).resolve().parents[1]
"""The repository's root."""
README = ROOT / "README.md"

DEFAULT_GAME = GameParams()
"""The default game: Scenario II's bounds, capture radius 0.2."""
SCENARIO_II_POINT = SCENARIOS["II"].params
"""Scenario II's bounds with the paper's point capture (capture_radius 0)."""
SCENARIO_II_RADIUS_02 = SCENARIOS["II"].params.replace(capture_radius=0.2)
"""Scenario II's bounds, capture radius 0.2 (above the side-step radius 0.125)."""
RADIUS_005_GAME = GameParams(capture_radius=0.05)
"""The default bounds with capture radius 0.05 (the API checkers and the role envs)."""
X0_II = SCENARIOS["II"].initial_state
"""Scenario II's initial state."""
DT = 0.01
"""The time step of the closed-loop tests."""


def strict_warnings() -> None:
    """Warnings are errors, except PettingZoo's advice to name agents ``<descriptor>_<number>``
    (the agents are "pursuer" and "evader" by design). Call inside ``warnings.catch_warnings()``."""
    warnings.simplefilter("error")
    warnings.filterwarnings("ignore", message="We recommend agents to be named")


class Recorder:
    """A policy object that stands still and records what it is given."""

    def __init__(self):
        self.resets, self.states = [], []

    def reset(self, states, mask=None):
        self.resets.append(np.array(states))

    def act(self, states):
        self.states.append(np.array(states))
        return np.zeros(2)
