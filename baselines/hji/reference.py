"""Exact reference: the pursuer's minimum time to the capture disk of a motionless evader
(:func:`min_time_to_disk`), against which the grid's values are checked."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from baselines.hji.grid import FloatArray
from baselines.intercept import first_reach
from baselines.numerics import golden_min
from pe_env.params import GameParams
from pe_env.policy import as_state_batch


def min_time_to_disk(states: npt.ArrayLike, params: GameParams, n_angles: int = 721) -> FloatArray:
    """The pursuer's minimum time to reach the capture disk about a motionless evader, over
    "full thrust along one heading, then coast" trajectories: the minimum over points of the
    disk's boundary of :func:`baselines.policies.first_reach` with zero evader velocity (sampled
    in ``n_angles`` boundary angles, then refined by golden-section search). Constant thrust is
    the exact optimum of reaching a point with free final velocity before the cap binds (the
    velocity costate is ``λ_p (T - t)``); the callers check that the cap is not reached."""
    batch, _ = as_state_batch(states)
    r = params.capture_radius
    point = params.replace(capture_radius=0.0)
    n = len(batch)
    zero = np.zeros((n, 2))

    def times(phi: FloatArray) -> FloatArray:
        moved = batch.copy()
        moved[:, 4] += r * np.cos(phi)
        moved[:, 5] += r * np.sin(phi)
        return first_reach(moved, zero, point)[0]

    angles = 2.0 * np.pi * np.arange(n_angles) / n_angles
    table = np.stack([times(np.full(n, a)) for a in angles], axis=1)
    best = np.argmin(table, axis=1)
    step = 2.0 * np.pi / n_angles
    _, refined = golden_min(times, angles[best] - step, angles[best] + step, n_iter=40)
    out = np.minimum(table.min(axis=1), refined)
    inside = np.hypot(batch[:, 4] - batch[:, 0], batch[:, 5] - batch[:, 1]) <= r
    return np.where(inside, 0.0, out)
