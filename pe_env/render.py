"""Drawing the game with pygame, imported only when a frame is first drawn.

One :class:`Renderer` serves every environment: it keeps the trails of the episode (fed by
:meth:`Renderer.reset` and :meth:`Renderer.record`) and draws a frame of the current state, either
into an RGB array (``"rgb_array"``) or into a window (``"human"``, which also works headless with
``SDL_VIDEODRIVER=dummy``).

The view is a square fixed for the episode, so that a video of it does not zoom: at reset it is
centred between the agents and wide enough for the chase the bounds allow (the distance, the
evader's run at ``v̄E`` while the pursuer closes at ``v̄P - v̄E``, the pursuer's braking
distance); only if an agent leaves it does it grow, once, by half. A grid at round spacings.
The pursuer is a red dot inside its capture circle (drawn over the dot, which shrinks to stay
inside it) with its velocity as an arrow showing where it would be in one second; the evader is
blue. The text gives the episode time and, once captured, the capture time.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
import numpy.typing as npt

from pe_env.params import GameParams

__all__ = ["Renderer"]

_BACKGROUND = (255, 255, 255)
_GRID = (225, 225, 225)
_PURSUER = (200, 40, 40)
_PURSUER_TRAIL = (235, 150, 150)
_EVADER = (40, 80, 200)
_EVADER_TRAIL = (150, 170, 235)
_CAPTURE = (110, 0, 0)
_TEXT = (20, 20, 20)
# Seconds of travel the pursuer's velocity arrow shows.
_ARROW_TIME = 1.0


def _import_pygame() -> Any:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as error:
        from gymnasium.error import DependencyNotInstalled

        raise DependencyNotInstalled(
            'rendering needs pygame: pip install "pe-env[render]"'
        ) from error
    return pygame


def _grid_spacing(span: float) -> float:
    """A round spacing (1, 2 or 5 times a power of ten) giving about 4 to 10 lines over span."""
    raw = span / 6.0
    power = 10.0 ** math.floor(math.log10(raw))
    for factor in (1.0, 2.0, 5.0, 10.0):
        if raw <= factor * power:
            return factor * power
    return 10.0 * power


class Renderer:
    """Trails and frames of one environment's episodes.

    Args:
        render_mode: ``"rgb_array"`` or ``"human"``.
        render_fps: frames per second of the human window (``clock.tick``).
        size: the frame's side in pixels (frames are ``size x size``).
    """

    def __init__(self, render_mode: str, render_fps: int, size: int = 512) -> None:
        if render_mode not in ("rgb_array", "human"):
            raise ValueError(f"render_mode must be 'rgb_array' or 'human', got {render_mode!r}")
        self.render_mode = render_mode
        self.render_fps = render_fps
        self.size = size
        self._pursuer_trail: list[tuple[float, float]] = []
        self._evader_trail: list[tuple[float, float]] = []
        self._view: tuple[np.ndarray, float] | None = None  # (lower-left corner, side)
        self._first: np.ndarray | None = None  # the episode's first state
        self._pygame: Any = None
        self._window: Any = None
        self._clock: Any = None
        self._font: Any = None

    def reset(self, state: npt.NDArray[np.float64]) -> None:
        """Start new trails at ``state`` (6,); the next frame fixes the episode's view."""
        self._pursuer_trail = []
        self._evader_trail = []
        self._view = None
        self._first = np.array(state, dtype=np.float64)
        self.record(state)

    @property
    def view(self) -> tuple[npt.NDArray[np.float64], float] | None:
        """The current frame's view, ``(lower-left corner, side)`` in metres (None before the
        episode's first frame)."""
        return self._view

    @staticmethod
    def initial_view(
        state: npt.NDArray[np.float64], params: GameParams
    ) -> tuple[npt.NDArray[np.float64], float]:
        """The episode's view from its first state: ``(lower-left corner, side)`` in metres."""
        pursuer, evader = np.asarray(state[0:2], float), np.asarray(state[4:6], float)
        distance = float(np.hypot(*(evader - pursuer)))
        closing = params.pursuer_max_speed - params.evader_max_speed
        speed = float(np.hypot(*state[2:4]))
        braking = speed**2 / (2.0 * params.pursuer_max_accel)
        chase = params.evader_max_speed * (
            distance / closing + params.pursuer_max_speed / params.pursuer_max_accel
        )
        half = max(0.5 * distance + chase + braking, 2.0 * params.capture_radius, 0.5) * 1.15
        center = (pursuer + evader) / 2.0
        return center - half, 2.0 * half

    def record(self, state: npt.NDArray[np.float64]) -> None:
        """Extend the trails to ``state`` (6,)."""
        self._pursuer_trail.append((float(state[0]), float(state[1])))
        self._evader_trail.append((float(state[4]), float(state[5])))

    def render(
        self,
        state: npt.NDArray[np.float64],
        params: GameParams,
        time: float,
        capture_time: float | None,
    ) -> npt.NDArray[np.uint8] | None:
        """Draw ``state``; an (size, size, 3) uint8 array in ``"rgb_array"`` mode, else None."""
        pygame = self._init()
        surface = pygame.Surface((self.size, self.size))
        self._draw(surface, state, params, time, capture_time)
        if self.render_mode == "rgb_array":
            return np.transpose(pygame.surfarray.array3d(surface), (1, 0, 2)).copy()
        if self._window is None:
            pygame.display.init()
            pygame.display.set_caption("pursuit_evasion_v1")
            self._window = pygame.display.set_mode((self.size, self.size))
            self._clock = pygame.time.Clock()
        pygame.event.pump()
        self._window.blit(surface, (0, 0))
        pygame.display.flip()
        self._clock.tick(self.render_fps)
        return None

    def close(self) -> None:
        """Close the window, if one was opened."""
        if self._window is not None:
            self._pygame.display.quit()
            self._window = None

    def _init(self) -> Any:
        if self._pygame is None:
            pygame = _import_pygame()
            pygame.font.init()
            self._font = pygame.font.Font(None, 22)
            self._pygame = pygame
        return self._pygame

    def _draw(
        self,
        surface: Any,
        state: npt.NDArray[np.float64],
        params: GameParams,
        time: float,
        capture_time: float | None,
    ) -> None:
        pygame = self._pygame
        tip = state[0:2] + _ARROW_TIME * state[2:4]
        if self._view is None:
            first = self._first if self._first is not None else state
            self._view = self.initial_view(first, params)
        origin, span = self._view
        agents = np.array([state[0:2], state[4:6]])
        if np.any(agents < origin) or np.any(agents > origin + span):  # grow, by half
            lo, hi = np.minimum(agents.min(0), origin), np.maximum(agents.max(0), origin + span)
            span = 1.5 * float(np.max(hi - lo))
            origin = (lo + hi) / 2.0 - span / 2.0
            self._view = (origin, span)
        scale = self.size / span

        def to_screen(xy: Any) -> tuple[int, int]:
            x = (float(xy[0]) - origin[0]) * scale
            y = (float(xy[1]) - origin[1]) * scale
            return round(x), round(self.size - y)

        surface.fill(_BACKGROUND)
        spacing = _grid_spacing(span)
        for axis in (0, 1):
            start = math.ceil(origin[axis] / spacing) * spacing
            for value in np.arange(start, origin[axis] + span, spacing):
                a, b = [origin[0], origin[1]], [origin[0] + span, origin[1] + span]
                a[axis] = b[axis] = value
                pygame.draw.line(surface, _GRID, to_screen(a), to_screen(b))

        for trail, colour in (
            (self._pursuer_trail, _PURSUER_TRAIL),
            (self._evader_trail, _EVADER_TRAIL),
        ):
            if len(trail) >= 2:
                pygame.draw.lines(surface, colour, False, [to_screen(p) for p in trail], 2)

        pursuer, evader = state[0:2], state[4:6]
        radius_px = max(1, round(params.capture_radius * scale))
        self._arrow(surface, to_screen(pursuer), to_screen(tip))
        pygame.draw.circle(surface, _EVADER, to_screen(evader), 5)
        # The dot stays inside the capture circle, which is drawn over it.
        centre = to_screen(pursuer)
        pygame.draw.circle(surface, _PURSUER, centre, max(1, min(6, radius_px - 3)))
        pygame.draw.circle(surface, _CAPTURE, centre, radius_px, 2 if radius_px > 3 else 1)

        lines = [
            (f"t = {time:.2f} s", _TEXT),
            (f"distance = {np.hypot(*(evader - pursuer)):.3f}   grid = {spacing:g}", _TEXT),
            ("pursuer (arrow: velocity x 1 s)", _PURSUER),
            ("evader", _EVADER),
        ]
        if capture_time is not None:
            lines.insert(1, (f"captured at t = {capture_time:.4f} s", _PURSUER))
        for i, (text, colour) in enumerate(lines):
            surface.blit(self._font.render(text, True, colour), (8, 8 + 20 * i))

    def _arrow(self, surface: Any, start: tuple[int, int], end: tuple[int, int]) -> None:
        pygame = self._pygame
        dx, dy = end[0] - start[0], end[1] - start[1]
        length = math.hypot(dx, dy)
        if length < 1.0:
            return
        pygame.draw.line(surface, _PURSUER, start, end, 2)
        ux, uy = dx / length, dy / length
        head = min(10.0, 0.4 * length)
        left = (end[0] - head * (ux - 0.5 * uy), end[1] - head * (uy + 0.5 * ux))
        right = (end[0] - head * (ux + 0.5 * uy), end[1] - head * (uy - 0.5 * ux))
        pygame.draw.polygon(surface, _PURSUER, [end, left, right])
