"""The scheme's one step, shared by the solvers' tables and the policies: control directions,
the pursuer's exact motion over a step, and the step's Kruzkov values from reduced states."""

from __future__ import annotations

import math

import numpy as np

from baselines.hji.grid import FloatArray, HJIGrid, time_unit
from baselines.hji.value import interpolate
from baselines.policies import limit_norm
from pe_env.dynamics import pursuer_motion
from pe_env.params import GameParams


def directions(n: int) -> FloatArray:
    angle = 2.0 * np.pi * np.arange(n) / n
    return np.stack([np.cos(angle), np.sin(angle)], axis=1)


def pursuer_tables(velocity: FloatArray, grid_params: GameParams, n_thrust: int, h: float):
    """Displacement and final velocity (..., n_thrust, 2) of the pursuer over one step from
    ``velocity`` (..., 2) (projected onto the cap), exact closed form."""
    vmax = grid_params.pursuer_max_speed
    v = limit_norm(velocity, vmax)
    thrust = grid_params.pursuer_max_accel * directions(n_thrust)
    vb = np.broadcast_to(v[..., None, :], (*v.shape[:-1], n_thrust, 2))
    ub = np.broadcast_to(thrust, vb.shape)
    disp, vnew = pursuer_motion(np.zeros_like(vb), vb, ub, h, vmax)
    return disp, vnew


def step_matrix(grid: HJIGrid, which: str, rho, vpar, vperp) -> FloatArray:
    """``(N, n_thrust, n_evader)`` Kruzkov values of one step of the scheme from reduced states
    (grid units), with the grid's ``which`` ("upper"/"lower") value at the arrival."""
    p = grid.params
    r, h = p.capture_radius, grid.h
    disp, vnew = pursuer_tables(np.stack([vpar, vperp], axis=-1), p, grid.n_thrust, h)
    ev = p.evader_max_speed * h * directions(grid.n_evader)
    x1 = rho[:, None, None] + ev[None, None, :, 0] - disp[:, :, None, 0]
    y1 = ev[None, None, :, 1] - disp[:, :, None, 1]
    x0 = rho[:, None, None]
    dx, dy = x1 - x0, y1
    a = dx * dx + dy * dy
    b = x0 * dx
    c = x0 * x0 - r * r
    with np.errstate(all="ignore"):
        disc = b * b - a * c
        s = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    hit = (c <= 0.0) | ((a > 0.0) & (disc >= 0.0) & (s >= 0.0) & (s <= 1.0))
    s = np.where(c <= 0.0, 0.0, s)
    rho1 = np.hypot(x1, y1)
    safe = np.where(rho1 > 0.0, rho1, 1.0)
    ex, ey = x1 / safe, y1 / safe
    vx, vy = vnew[:, :, None, 0], vnew[:, :, None, 1]
    vpar1 = vx * ex + vy * ey
    vperp1 = np.abs(vy * ex - vx * ey)
    w = interpolate(grid, grid.kruzkov(which), rho1, vpar1, vperp1)
    tau = time_unit(p)
    decay = math.exp(-h / tau)
    value = (1.0 - decay) + decay * w
    return np.where(hit, -np.expm1(-np.where(hit, s, 0.0) * h / tau), value)
