"""Game parameters and the paper's two scenarios.

`GameParams` is the single, frozen, validated description of one game: the pursuer's thrust and
speed bounds, the evader's speed bound and the capture radius. Every layer of the project (the
closed-form dynamics, the environments, the Nash solver) takes one.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
import threading
import warnings
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

__all__ = ["ENV_DEFAULT_RADIUS", "SCENARIOS", "GameParams", "Scenario", "env_default_params"]


def _caller_level() -> int:
    """The ``stacklevel`` of the first frame outside this module, ``dataclasses`` and the
    generated ``GameParams.__init__`` (so that the warning names the line that built the game,
    through ``replace`` too)."""
    frame = sys._getframe(1)
    level = 1
    skip = (__file__, dataclasses.__file__)
    while frame is not None and (
        frame.f_code.co_filename in skip or frame.f_code is GameParams.__init__.__code__
    ):
        frame = frame.f_back
        level += 1
    return level


# The range of each bound (in any consistent units): the game is scale-free, and within it every
# length, speed and time the dynamics square stays far from float64's limits and every
# observation finite in float32.
MIN_MAGNITUDE = 1e-9
MAX_MAGNITUDE = 1e9


# The games already warned about (below their side-step radius), so each warns once; and
# whether the project itself is building games (a shipped grid's, loaded), which do not warn.
_WARNED: set[tuple[float, float, float, float]] = set()
_QUIET = threading.local()


@contextlib.contextmanager
def quiet_construction():
    """Build games without the side-step warning (the project's own: a shipped grid's game)."""
    depth = getattr(_QUIET, "depth", 0)
    _QUIET.depth = depth + 1
    try:
        yield
    finally:
        _QUIET.depth = depth


@dataclass(frozen=True)
class GameParams:
    """Bounds of the pursuit-evasion game (SI units are implied but not required).

    Attributes:
        pursuer_max_accel: bound on the norm of the pursuer's thrust, ``ā_P > 0``.
        pursuer_max_speed: hard cap on the pursuer's speed, ``v̄_P > v̄_E``.
        evader_max_speed: bound on the norm of the evader's velocity, ``v̄_E > 0``.
        capture_radius: capture happens when the distance between the agents is at most this;
            ``0`` is the paper's point capture (only observable in continuous time).

    Each bound must lie in ``[1e-9, 1e9]`` (the radius: 0 or at most 1e9); a ``ValueError`` says
    which otherwise.

    The defaults are Scenario II's bounds (``ā_P = 1``, ``v̄_P = 2``, ``v̄_E = 0.5``) with a capture
    radius of 0.2, above the side-step radius ``v̄E²/(2 āP) = 0.125`` (:attr:`side_step_radius`):
    below it an evader that side-steps at the last moment avoids capture for ever, so the
    feedback game has no finite value there. A game with ``0 < capture_radius <
    side_step_radius`` warns once (``UserWarning``); it is not an error, since the paper's
    point-capture reproductions use small radii on purpose.
    """

    pursuer_max_accel: float = 1.0
    pursuer_max_speed: float = 2.0
    evader_max_speed: float = 0.5
    capture_radius: float = 0.2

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
            if not MIN_MAGNITUDE <= getattr(self, name) <= MAX_MAGNITUDE:
                raise ValueError(
                    f"{name} ({getattr(self, name):g}) must lie in [{MIN_MAGNITUDE:g}, "
                    f"{MAX_MAGNITUDE:g}]: the closed-form dynamics keep their float64 accuracy and "
                    f"the observations stay finite in float32 there; rescale the units"
                )
        if self.capture_radius < 0.0:
            raise ValueError(
                f"capture_radius must be >= 0 (0 is point capture), got {self.capture_radius}"
            )
        if self.capture_radius > MAX_MAGNITUDE:
            raise ValueError(
                f"capture_radius ({self.capture_radius:g}) must be at most {MAX_MAGNITUDE:g}"
            )
        if self.pursuer_max_speed <= self.evader_max_speed:
            raise ValueError(
                f"pursuer_max_speed ({self.pursuer_max_speed}) must exceed evader_max_speed "
                f"({self.evader_max_speed}): otherwise capture is not guaranteed"
            )
        if 0.0 < self.capture_radius < self.side_step_radius and not getattr(_QUIET, "depth", 0):
            key = (
                self.pursuer_max_accel,
                self.pursuer_max_speed,
                self.evader_max_speed,
                self.capture_radius,
            )
            if key not in _WARNED:
                _WARNED.add(key)
                warnings.warn(
                    f"capture_radius {self.capture_radius:g} is below the side-step radius "
                    f"v̄E²/(2 āP) = {self.side_step_radius:g} of these bounds: an evader that "
                    f"side-steps at the last moment avoids capture for ever, so the feedback "
                    f"game has no finite value (capture times against learned or adversarial "
                    f"evaders can be unbounded). A radius of at least {self.side_step_radius:g} "
                    f"avoids this.",
                    UserWarning,
                    stacklevel=_caller_level(),
                )

    @property
    def side_step_radius(self) -> float:
        """``v̄E²/(2 āP)``: below this capture radius the evader can avoid capture for ever.

        Within ``τ <= v̄E/āP`` of the closest approach a full-thrust correction by the pursuer
        moves it at most ``āP τ²/2`` while a side-step moves the evader ``v̄E τ``; their difference
        peaks at ``v̄E²/(2 āP)`` (``baselines.guarantee``, ``docs/closed_loop.md``).
        """
        return self.evader_max_speed**2 / (2.0 * self.pursuer_max_accel)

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


# The environments' default capture radius by version: the versions move with the default game,
# as Gymnasium's do. v1: 0.2, above the default bounds' side-step radius 0.125 (the game has a
# finite feedback value); v0: 0.1 (below it), kept for one release.
ENV_DEFAULT_RADIUS: dict[str, float] = {"v1": 0.2, "v0": 0.1}


def env_default_params(version: str = "v1") -> GameParams:
    """The default game of an environment version (``"v1"``: :class:`GameParams` ``()``)."""
    if version not in ENV_DEFAULT_RADIUS:
        raise ValueError(f"version must be one of {sorted(ENV_DEFAULT_RADIUS)}, got {version!r}")
    return GameParams(capture_radius=ENV_DEFAULT_RADIUS[version])
