"""Game parameters and the paper's two scenarios.

`GameParams` is the single, frozen, validated description of one game: the pursuer's thrust and
speed bounds, the evader's speed bound and the capture radius. Every layer of the project (the
closed-form dynamics, the environments, the Nash solver) takes one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

__all__ = ["SCENARIOS", "GameParams", "Scenario"]


@dataclass(frozen=True)
class GameParams:
    """Bounds of the pursuit-evasion game (SI units are implied but not required).

    Attributes:
        pursuer_max_accel: bound on the norm of the pursuer's thrust, ``ā_P > 0``.
        pursuer_max_speed: hard cap on the pursuer's speed, ``v̄_P > v̄_E``.
        evader_max_speed: bound on the norm of the evader's velocity, ``v̄_E > 0``.
        capture_radius: capture happens when the distance between the agents is at most this;
            ``0`` is the paper's point capture (only observable in continuous time).

    The defaults are Scenario II's bounds (``ā_P = 1``, ``v̄_P = 2``, ``v̄_E = 0.5``) with a capture
    radius of 0.1, the benchmark default (see the README for why).
    """

    pursuer_max_accel: float = 1.0
    pursuer_max_speed: float = 2.0
    evader_max_speed: float = 0.5
    capture_radius: float = 0.1

    def __post_init__(self) -> None:
        for name in (
            "pursuer_max_accel",
            "pursuer_max_speed",
            "evader_max_speed",
            "capture_radius",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(
                value, (int, float, np.floating, np.integer)
            ):
                raise ValueError(f"{name} must be a real number, got {value!r}")
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
            object.__setattr__(self, name, value)
        for name in ("pursuer_max_accel", "pursuer_max_speed", "evader_max_speed"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.capture_radius < 0.0:
            raise ValueError(
                f"capture_radius must be >= 0 (0 is point capture), got {self.capture_radius}"
            )
        if self.pursuer_max_speed <= self.evader_max_speed:
            raise ValueError(
                f"pursuer_max_speed ({self.pursuer_max_speed}) must exceed evader_max_speed "
                f"({self.evader_max_speed}): otherwise capture is not guaranteed"
            )

    def replace(self, **changes: float) -> GameParams:
        """A copy with some fields changed (validated again)."""
        from dataclasses import replace

        return replace(self, **changes)


@dataclass(frozen=True)
class Scenario:
    """One of the paper's simulation scenarios (Section V, Table I).

    Attributes:
        name: "I" or "II".
        initial_state: ``(xP, yP, vPx, vPy, xE, yE)``, float64, shape (6,).
        params: the game bounds (point capture, as in the paper).
        paper_capture_times: Table I, keyed by ``"nash_vs_nash"``, ``"nash_vs_pure_evasion"``
            and ``"pure_pursuit_vs_nash"`` (``math.inf`` where the paper reports no capture).
        paper_case: 1 if capture comes before the pursuer reaches its top speed, else 2.
    """

    name: str
    initial_state: npt.NDArray[np.float64]
    params: GameParams
    paper_capture_times: dict[str, float] = field(default_factory=dict)
    paper_case: int = 1

    def __post_init__(self) -> None:
        state = np.array(self.initial_state, dtype=np.float64).reshape(6)
        state.setflags(write=False)
        object.__setattr__(self, "initial_state", state)


SCENARIOS: dict[str, Scenario] = {
    "I": Scenario(
        name="I",
        initial_state=np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0]),
        params=GameParams(
            pursuer_max_accel=1.0, pursuer_max_speed=10.0, evader_max_speed=0.5, capture_radius=0.0
        ),
        paper_capture_times={
            "nash_vs_nash": 2.437,
            "nash_vs_pure_evasion": 2.155,
            "pure_pursuit_vs_nash": math.inf,
        },
        paper_case=1,
    ),
    "II": Scenario(
        name="II",
        initial_state=np.array([0.0, 0.0, 0.0, 1.0, 5.0, 5.0]),
        params=GameParams(
            pursuer_max_accel=1.0, pursuer_max_speed=2.0, evader_max_speed=0.5, capture_radius=0.0
        ),
        paper_capture_times={
            "nash_vs_nash": 5.407,
            "nash_vs_pure_evasion": 5.397,
            "pure_pursuit_vs_nash": math.inf,
        },
        paper_case=2,
    ),
}
