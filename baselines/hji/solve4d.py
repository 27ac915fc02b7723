"""The same scheme on the unreduced 4-D state (:func:`solve_grid_4d`, :class:`Grid4D`): no symmetry
is used, so it cross-checks the reduction. Needs numba."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from baselines.hji.grid import FloatArray, time_unit
from baselines.hji.solve import capture_times, iterate, load_kernels
from baselines.hji.step import directions, pursuer_tables
from pe_env.params import GameParams
from pe_env.policy import as_state_batch

_SWEEP_ORDERS_4D = (0, 15, 3, 12, 5, 10, 6, 9, 1, 14, 2, 13, 4, 11, 7, 8)


@dataclass(frozen=True)
class Grid4D:
    """A solved 4-D grid on (relative x, y, pursuer vx, vy) (the cross-check solver).

    ``upper``/``lower`` (n, n, m, m) times; positions ``lo + i dx``, velocities ``-v̄P + k dv``."""

    params: GameParams
    half_width: float
    n_pos: int
    n_vel: int
    h: float
    upper: FloatArray = field(repr=False)
    lower: FloatArray = field(repr=False)
    sweeps: int = 0
    residual: float = math.nan
    seconds: float = math.nan

    def value(self, states: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(lower, upper) at raw states, quadrilinear in ``W`` (states inside the box)."""
        batch, _ = as_state_batch(states)
        d = batch[:, 4:6] - batch[:, 0:2]
        dx = 2.0 * self.half_width / (self.n_pos - 1)
        vmax = self.params.pursuer_max_speed
        dvv = 2.0 * vmax / (self.n_vel - 1)
        coords = [
            (d[:, 0] + self.half_width) / dx,
            (d[:, 1] + self.half_width) / dx,
            (batch[:, 2] + vmax) / dvv,
            (batch[:, 3] + vmax) / dvv,
        ]
        sizes = [self.n_pos, self.n_pos, self.n_vel, self.n_vel]
        out = []
        tau = time_unit(self.params)
        for times in (self.lower, self.upper):
            w = -np.expm1(-times / tau)
            idx, frac = [], []
            for c, n in zip(coords, sizes, strict=True):
                c = np.clip(c, 0.0, n - 1.0)
                i = np.minimum(c.astype(np.intp), n - 2)
                idx.append(i)
                frac.append(c - i)
            total = np.zeros(len(batch))
            for corner in range(16):
                bits = [(corner >> b) & 1 for b in range(4)]
                weight = np.ones(len(batch))
                for b, f in zip(bits, frac, strict=True):
                    weight = weight * (f if b else 1.0 - f)
                total += weight * w[tuple(i + b for i, b in zip(idx, bits, strict=True))]
            out.append(capture_times(total, tau))
        return out[0], out[1]


def solve_grid_4d(
    params: GameParams,
    half_width: float,
    n_pos: int = 31,
    n_vel: int = 21,
    h: float = 0.1,
    n_thrust: int = 16,
    n_evader: int = 12,
    tol: float = 1e-5,
    max_sweeps: int = 1000,
    time_limit: float = math.inf,
    verbose: bool = False,
) -> Grid4D:
    """The same scheme on the unreduced 4-D state (relative position in ``[-half_width,
    half_width]²``, pursuer velocity in ``[-v̄P, v̄P]²``, projected onto the cap): no symmetry is
    used, so it checks the reduction. Needs numba."""
    kernels = load_kernels()
    r = params.capture_radius
    vmax = params.pursuer_max_speed
    vel = np.linspace(-vmax, vmax, n_vel)
    nodes = np.stack(np.meshgrid(vel, vel, indexing="ij"), axis=-1)
    disp, vnew = pursuer_tables(nodes, params, n_thrust, h)
    evader_step = params.evader_max_speed * h * directions(n_evader)
    dx = 2.0 * half_width / (n_pos - 1)
    pos = -half_width + dx * np.arange(n_pos)
    dist = np.hypot(pos[:, None], pos[None, :])
    tau = time_unit(params)
    t0 = np.maximum(dist - r, 0.0) / (vmax - params.evader_max_speed)
    shape = (n_pos, n_pos, n_vel, n_vel)
    w_up = np.ascontiguousarray(np.broadcast_to(-np.expm1(-t0 / tau)[:, :, None, None], shape))
    w_lo = w_up.copy()
    slope = 1.0 / ((vmax - params.evader_max_speed) * tau)

    def sweep(k: int) -> float:
        return kernels.sweep4(
            w_up, w_lo, disp, vnew, evader_step, -half_width, dx, -vmax, vel[1] - vel[0], r,
            h / tau, slope, _SWEEP_ORDERS_4D[k % len(_SWEEP_ORDERS_4D)],
        )  # fmt: skip

    sweeps, residual, seconds = iterate(sweep, tau, tol, max_sweeps, time_limit, verbose, "4-D ")
    return Grid4D(
        params, half_width, n_pos, n_vel, h, capture_times(w_up, tau),
        capture_times(w_lo, tau), sweeps, residual, seconds,
    )  # fmt: skip
