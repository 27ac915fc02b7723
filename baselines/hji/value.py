"""The feedback game's value from a solved grid, NumPy only: trilinear interpolation in the
Kruzkov-transformed time (:func:`interpolate`) and :func:`feedback_value`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from baselines.hji.grid import FloatArray, HJIGrid, Scale, reduce_states, resolve_grid, time_unit
from pe_env.params import GameParams
from pe_env.policy import as_state_batch, check_game_states


def interpolate(grid: HJIGrid, w: FloatArray, rho, vpar, vperp) -> FloatArray:
    """NumPy twin of ``_kernels._interp`` (trilinear in ``W``, same outer extrapolation)."""
    r = grid.params.capture_radius
    nu, n1, n2 = w.shape
    du, dv, vg = grid.du, grid.dv, grid.params.pursuer_max_speed
    slope = 1.0 / (grid.params.pursuer_max_speed - grid.params.evader_max_speed)
    slope /= time_unit(grid.params)
    x = np.log1p(np.maximum(rho - r, 0.0) / grid.stretch) / du
    extra = np.where(x >= nu - 1, (rho - grid.rho_nodes[-1]) * slope, 0.0)
    x = np.clip(x, 0.0, nu - 1.0)
    y = np.clip((vpar + vg) / dv, 0.0, n1 - 1.0)
    z = np.clip(vperp / dv, 0.0, n2 - 1.0)
    i = np.minimum(x.astype(np.intp), nu - 2)
    j = np.minimum(y.astype(np.intp), n1 - 2)
    k = np.minimum(z.astype(np.intp), n2 - 2)
    fx, fy, fz = x - i, y - j, z - k
    c00 = w[i, j, k] * (1 - fx) + w[i + 1, j, k] * fx
    c01 = w[i, j, k + 1] * (1 - fx) + w[i + 1, j, k + 1] * fx
    c10 = w[i, j + 1, k] * (1 - fx) + w[i + 1, j + 1, k] * fx
    c11 = w[i, j + 1, k + 1] * (1 - fx) + w[i + 1, j + 1, k + 1] * fx
    value = (c00 * (1 - fy) + c10 * fy) * (1 - fz) + (c01 * (1 - fy) + c11 * fy) * fz
    return np.where(extra > 0.0, 1.0 - (1.0 - value) * np.exp(-extra), value)


@dataclass(frozen=True)
class FeedbackValue:
    """The grid's bracket of the feedback game's capture time: ``lower`` and ``upper`` (seconds),
    shape () for one state or (N,), and the grid that gave them."""

    lower: FloatArray
    upper: FloatArray
    grid: HJIGrid = field(repr=False)


def _checked(states: npt.ArrayLike, params: GameParams) -> tuple[FloatArray, bool]:
    batch, single = as_state_batch(states)
    check_game_states(batch, params)
    return batch, single


def feedback_value(
    states: npt.ArrayLike, params: GameParams, grid: HJIGrid | None = None
) -> FeedbackValue:
    """The feedback game's capture time at raw states, bracketed by the grid's two games.

    Args:
        states: (6,) or (N, 6) raw states ``(xP, yP, vPx, vPy, xE, yE)``, ``|vP| <= v̄P``.
        params: the game; a cached grid (``baselines/data/hji_*.npz``) with the same
            :func:`similarity_key` serves it, rescaled exactly (or pass ``grid``).
        grid: a grid to use instead of the cache (e.g. one from :func:`solve_grid`).

    Returns:
        :class:`FeedbackValue` with ``lower`` and ``upper`` in seconds (0 within the capture
        radius), interpolated trilinearly in ``W = 1 - exp(-T)`` as the scheme does.

    Raises:
        ValueError: non-finite states, a pursuer above its cap, a distance beyond the grid's
            ``rho_max`` (rescaled), or no grid for these parameters.
    """
    batch, single = _checked(states, params)
    g = resolve_grid(params, grid)
    scale = Scale.between(params, g)
    rho, vpar, vperp, _ = reduce_states(batch)
    rho_g = rho * scale.length
    far = rho_g > g.rho_max * (1.0 + 1e-12)
    if np.any(far):
        raise ValueError(
            f"distance {rho[far].max():g} is beyond the grid's range {g.rho_max / scale.length:g} "
            f"for these parameters ({int(far.sum())} state(s)); solve a larger grid (--rho-max)"
        )
    out = []
    for which in ("lower", "upper"):
        w = interpolate(g, g.kruzkov(which), rho_g, vpar * scale.speed, vperp * scale.speed)
        t = -np.log1p(-np.minimum(w, 1.0)) * time_unit(g.params) * scale.time
        t = np.where(rho <= params.capture_radius, 0.0, t)
        out.append(t[0] if single else t)
    return FeedbackValue(lower=out[0], upper=out[1], grid=g)
