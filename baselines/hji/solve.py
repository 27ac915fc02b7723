"""The reduced game's solver (:func:`solve_grid`, compiled with numba): Gauss-Seidel sweeps of the
upper and the lower game to their fixed points; the sweep loop and the kernel loader are shared
with the 4-D solver."""

from __future__ import annotations

import importlib
import math
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import numpy.typing as npt

from baselines.hji.grid import FloatArray, HJIGrid, Scale, same_key, time_unit
from baselines.hji.step import directions, pursuer_tables
from baselines.hji.value import interpolate
from pe_env.params import GameParams

# Sweep directions cycled by the solver (bits: rho, v_par, v_perp descending).
_SWEEP_ORDERS = (0, 1, 6, 7, 2, 3, 4, 5)


def load_kernels():
    try:
        kernels = importlib.import_module("baselines.hji._kernels")
    except ImportError as error:  # pragma: no cover - exercised only without numba
        raise ImportError(
            "solving an HJI grid needs numba (a core dependency: pip install numba; "
            f"interpolating a cached grid with feedback_value does not): {error}"
        ) from error
    return kernels


def iterate(sweep, tau, tol, max_sweeps, time_limit, verbose, label):
    """Gauss-Seidel sweeps ``sweep(k)`` (its largest change of ``W``-time, in units of ``tau``)
    until a sweep changes no node by more than ``tol`` seconds, ``max_sweeps`` or ``time_limit``
    wall seconds: ``(sweeps, residual in seconds, wall seconds)``."""
    start = time.perf_counter()
    residual = math.inf
    sweeps = 0
    while sweeps < max_sweeps and residual > tol:
        residual = tau * sweep(sweeps)
        sweeps += 1
        if verbose and (sweeps % 10 == 0 or residual <= tol):
            print(f"  {label}sweep {sweeps}: max dT {residual:.3g} s", flush=True)
        if time.perf_counter() - start > time_limit:
            break
    return sweeps, float(residual), time.perf_counter() - start


def capture_times(w: FloatArray, tau: float) -> FloatArray:
    """Capture times ``T = -tau log(1 - W)`` of Kruzkov values (``inf`` at ``W = 1``)."""
    with np.errstate(divide="ignore"):
        return -tau * np.log1p(-w)


def solve_grid(
    params: GameParams,
    n_rho: int = 80,
    n_speed: int = 16,
    h: float = 0.05,
    rho_max: float | None = None,
    stretch: float | None = None,
    n_thrust: int = 24,
    n_evader: int = 16,
    tol: float = 1e-6,
    max_sweeps: int = 2000,
    init: HJIGrid | None = None,
    time_limit: float = math.inf,
    verbose: bool = False,
) -> HJIGrid:
    """Solve the reduced game's upper and lower values (needs numba).

    Args:
        params: the game; capture_radius must be > 0 (the grid starts at ``rho = r``).
        n_rho: distance nodes from ``r`` to ``rho_max`` (stretched by ``stretch``: cells grow
            geometrically beyond about ``stretch`` from the capture circle).
        n_speed: velocity nodes per ``v̄P`` (the velocity step is ``v̄P / n_speed``).
        h: the time step (seconds).
        rho_max: outermost distance (default ``max(10 v̄P²/āP, 20 r)``).
        stretch: ``q`` of the map (default ``rho_max / 10``).
        n_thrust, n_evader: control directions (full thrust, full speed).
        tol: stop when a sweep changes no node's time by more than this (seconds).
        max_sweeps, time_limit: stop earlier (wall seconds); ``residual`` records the last change.
        init: a solved grid of the same game to start from (interpolated), else ``T`` starts at
            the distance over ``v̄P - v̄E``.

    Returns:
        :class:`HJIGrid`.
    """
    kernels = load_kernels()
    r = params.capture_radius
    if r <= 0.0:
        raise ValueError("the grid needs capture_radius > 0 (point capture has no grid)")
    if n_rho < 4 or n_speed < 2 or n_thrust < 4 or n_evader < 2 or not h > 0.0:
        raise ValueError("need n_rho >= 4, n_speed >= 2, n_thrust >= 4, n_evader >= 2, h > 0")
    length = params.pursuer_max_speed**2 / params.pursuer_max_accel
    rho_max = float(rho_max if rho_max is not None else max(10.0 * length, 20.0 * r))
    stretch = float(stretch if stretch is not None else rho_max / 10.0)
    if not rho_max > 2.0 * r:
        raise ValueError(f"rho_max ({rho_max}) must exceed twice the capture radius ({r})")
    vg = params.pursuer_max_speed
    dv = vg / n_speed
    vpar = -vg + dv * np.arange(2 * n_speed + 1)
    vperp = dv * np.arange(n_speed + 1)
    nodes = np.stack(np.meshgrid(vpar, vperp, indexing="ij"), axis=-1)
    disp, vnew = pursuer_tables(nodes, params, n_thrust, h)
    evader_step = params.evader_max_speed * h * directions(n_evader)
    shape = (n_rho, 2 * n_speed + 1, n_speed + 1)
    empty = HJIGrid(
        params, n_rho, n_speed, rho_max, stretch, h, n_thrust, n_evader, np.zeros(shape),
        np.zeros(shape),
    )  # fmt: skip
    rho = empty.rho_nodes
    tau = time_unit(params)
    if init is not None:
        if not same_key(init.params, params):
            raise ValueError("init must be a grid of the same game")
        sc = Scale.between(params, init)
        rr = np.broadcast_to(rho[:, None, None], shape)
        vp = np.broadcast_to(vpar[None, :, None], shape)
        vq = np.broadcast_to(vperp[None, None, :], shape)
        w_up = interpolate(
            init, init.kruzkov("upper"), rr * sc.length, vp * sc.speed, vq * sc.speed
        )
        w_lo = interpolate(
            init, init.kruzkov("lower"), rr * sc.length, vp * sc.speed, vq * sc.speed
        )
    else:
        t0 = (rho - r) / (params.pursuer_max_speed - params.evader_max_speed)
        w_up = np.broadcast_to(-np.expm1(-t0 / tau)[:, None, None], shape).copy()
        w_lo = w_up.copy()
    w_up = np.ascontiguousarray(w_up, dtype=np.float64)
    w_lo = np.ascontiguousarray(w_lo, dtype=np.float64)
    w_up[0] = 0.0
    w_lo[0] = 0.0
    # The kernel measures time in units of tau (the Kruzkov transform's unit).
    slope = 1.0 / ((params.pursuer_max_speed - params.evader_max_speed) * tau)

    # Each node's last chosen control pair, per game: where its next min-max starts scanning.
    choices = {upper: np.full((*shape, 2), -1, np.int32) for upper in (True, False)}

    def game(w: npt.NDArray[np.float64], k: int, upper: bool) -> float:
        return kernels.sweep3(
            w, disp, vnew, evader_step, rho, r, stretch, empty.du, vg, dv, h / tau, slope,
            _SWEEP_ORDERS[k % len(_SWEEP_ORDERS)], upper, choices[upper],
        )  # fmt: skip

    # The upper and the lower game never read each other's values: one thread each (the kernel
    # releases the GIL), the same floats as one after the other.
    with ThreadPoolExecutor(2) as pool:

        def sweep(k: int) -> float:
            lower = pool.submit(game, w_lo, k, False)
            return max(game(w_up, k, True), lower.result())

        sweeps, residual, seconds = iterate(sweep, tau, tol, max_sweeps, time_limit, verbose, "")
    upper, lower = capture_times(w_up, tau), capture_times(w_lo, tau)
    return HJIGrid(
        params, n_rho, n_speed, rho_max, stretch, h, n_thrust, n_evader, upper, lower, sweeps,
        float(residual), seconds,
    )  # fmt: skip
