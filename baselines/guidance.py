"""A classical guidance-law pursuer: fly at full speed toward the straight-line intercept point.

The evader's velocity is not part of the game state, so the pursuer estimates it from two
consecutive states (``dt`` apart; the environments hold each action for ``dt``) with
:class:`pe_env.policy.EvaderTracker`. Before it has two (at :meth:`InterceptGuidance.reset`, and
after a jump: a new episode without ``reset``) it assumes the evader flees along the line of
sight at ``evader_max_speed``. With the evader at ``e`` moving at ``w`` and the pursuer at ``p``:

* far out, the intercept time ``t`` is the positive root of ``|e + w t - p| = v̄P t`` and the
  pursuer steers its velocity toward ``v̄P`` times the unit vector to the intercept point
  ``e + w t``: thrust ``(v_desired - v) / (āP dt)``, projected onto the unit disk;
* in the end game, when full thrust would meet the evader (``āP t²/2 = |e + w t - p - v t|``)
  within ``end_game_time`` (default ``v̄P / (2 āP)``) and no sooner than the full-speed line, it
  thrusts along the zero-effort miss ``e + w t - p - v t``, scaled by ``āP t²/2`` and projected
  onto the unit disk. Without it the pursuer overshoots a close evader at Scenario I's speeds.

Measured (``python -m training.evaluate``, 200 states, radius 0.1): mean T/V 1.016, median 0.988
against the open-loop Nash evader, but up to 2.5 on a few states where the velocity loop overshoots.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pe_env.params import GameParams
from pe_env.policy import EvaderTracker, as_state_batch, require_dt

__all__ = ["InterceptGuidance", "intercept_point"]

FloatArray = npt.NDArray[np.float64]


def intercept_point(
    pursuer: FloatArray, evader: FloatArray, evader_velocity: FloatArray, pursuer_speed: float
) -> tuple[FloatArray, FloatArray]:
    """Where and when a pursuer flying straight at ``pursuer_speed`` meets a straight-line evader.

    Args:
        pursuer, evader: (N, 2) positions.
        evader_velocity: (N, 2) velocities, each of norm below ``pursuer_speed``.
        pursuer_speed: the pursuer's speed.

    Returns:
        ``(points, times)``: (N, 2) intercept points and (N,) times, the positive root of
        ``|d + w t| = v t`` with ``d = evader - pursuer``.
    """
    d = evader - pursuer
    w = evader_velocity
    a = pursuer_speed**2 - np.einsum("ij,ij->i", w, w)  # > 0
    b = np.einsum("ij,ij->i", d, w)
    c = np.einsum("ij,ij->i", d, d)
    times = (b + np.sqrt(b * b + a * c)) / a  # the positive root of a t^2 - 2 b t - c = 0
    return evader + w * times[:, None], times


def _thrust_intercept_time(d: FloatArray, w: FloatArray, params: GameParams) -> FloatArray:
    """The root of ``āP t²/2 = |d + w t|`` (full thrust toward a straight-line evader, relative
    displacement ``d`` and relative velocity ``w``), by 60 bisections of the bracket
    ``[0, (|w| + sqrt(|w|² + 2 āP |d|)) / āP]``."""
    a = params.pursuer_max_accel
    wn = np.linalg.norm(w, axis=1)
    lo = np.zeros(len(d))
    hi = (wn + np.sqrt(wn**2 + 2.0 * a * np.linalg.norm(d, axis=1))) / a
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        gap = 0.5 * a * mid**2 - np.linalg.norm(d + w * mid[:, None], axis=1)
        lo = np.where(gap < 0.0, mid, lo)
        hi = np.where(gap < 0.0, hi, mid)
    return hi


class InterceptGuidance:
    """Pursuer: steer the velocity to full speed toward the straight-line intercept point.

    Args:
        params: the game's bounds.
        dt: the env's control period, used to estimate the evader's velocity from successive
            states and as the velocity loop's time constant (required).

    ``reset(states, mask)`` forgets the rows that restart (and a row whose evader jumps starts
    over); the evader's velocity comes from :class:`pe_env.policy.EvaderTracker`, the same on
    raw and canonical states. It needs ``dt`` (a ``TypeError`` without it).
    """

    role = "pursuer"

    def __init__(
        self, params: GameParams, dt: float | None = None, end_game_time: float | None = None
    ) -> None:
        self.params = params
        self.dt = require_dt(dt, type(self).__name__)
        if end_game_time is None:
            end_game_time = 0.5 * params.pursuer_max_speed / params.pursuer_max_accel
        self.end_game_time = float(end_game_time)
        self._tracker = EvaderTracker(params, self.dt)

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        batch, _ = as_state_batch(states)
        self._tracker.forget(len(batch), mask)

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        p = self.params
        pursuer, velocity, evader = batch[:, 0:2], batch[:, 2:4], batch[:, 4:6]
        los = evader - pursuer
        distance = np.linalg.norm(los, axis=1, keepdims=True)
        los = np.divide(los, distance, out=np.zeros_like(los), where=distance > 0.0)
        fleeing = p.evader_max_speed * los
        estimate = self._tracker.observe(batch)
        unknown = ~np.isfinite(estimate).all(axis=1)
        estimate[unknown] = fleeing[unknown]
        speed = np.linalg.norm(estimate, axis=1, keepdims=True)  # clip rounding above v̄E
        estimate *= np.minimum(1.0, p.evader_max_speed / np.maximum(speed, 1e-300))
        point, t_line = intercept_point(pursuer, evader, estimate, p.pursuer_max_speed)
        # far out: steer the velocity to full speed toward the intercept point
        aim = point - pursuer
        norm = np.linalg.norm(aim, axis=1, keepdims=True)
        aim = np.divide(aim, norm, out=los.copy(), where=norm > 0.0)
        gain = p.pursuer_max_accel * self.dt
        steer = (p.pursuer_max_speed * aim - velocity) / gain
        # end game (full thrust meets the evader no later than flying at full speed would):
        # thrust along the zero-effort miss, the evader's position at the thrust intercept time
        # minus where the pursuer would coast to by then
        t_go = _thrust_intercept_time(evader - pursuer, estimate - velocity, p)
        miss = (evader + estimate * t_go[:, None]) - (pursuer + velocity * t_go[:, None])
        zem = miss / (0.5 * p.pursuer_max_accel * np.maximum(t_go, 1e-9) ** 2)[:, None]
        end_game = (t_go >= t_line) & (t_go <= self.end_game_time)
        thrust = np.where(end_game[:, None], zem, steer)
        thrust_norm = np.linalg.norm(thrust, axis=1, keepdims=True)
        thrust = np.where(thrust_norm > 1.0, thrust / np.maximum(thrust_norm, 1e-300), thrust)
        self._tracker.commanded(thrust)
        return thrust[0] if single else thrust

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params}, dt={self.dt})"
