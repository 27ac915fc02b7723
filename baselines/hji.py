"""The feedback game's value on a grid: a symmetry-reduced HJI time-to-capture solver.

The paper's V (:func:`baselines.nash.solve`) is the value of the game in which the evader commits
to a straight line at the start (``docs/paper.md``, closed loop, item 3); this module computes the
value of the game in which *both* players use feedback, by dynamic programming on a grid,
bracketed by an upper and a lower discrete game.

Reduction. The game is invariant under translations, rotations and reflections of the plane, so
its value depends on three numbers: the distance ``rho = |xE - xP| >= r`` and the pursuer's
velocity in the frame whose x-axis is the line of sight, ``(v_par, v_perp)``, mirrored so that
``v_perp >= 0`` (``|v| <= v̄P``). It is also invariant under the scalings of length and time that
keep the bounds' ratio: with lengths in ``v̄P²/āP`` and times in ``v̄P/āP`` the game depends only on
``v̄E/v̄P`` and ``r āP/v̄P²`` (:func:`similarity_key`), so one grid serves every parameter set with
the same two numbers (exact: the dynamics, the capture set and the payoff all scale).

Scheme. Kruzkov-transformed time ``W = 1 - exp(-T)``; one semi-Lagrangian step of length ``h``
from each node, over ``n_thrust`` full-thrust directions of the pursuer and ``n_evader``
full-speed directions of the evader: the pursuer's part is the exact closed-form motion of
:func:`pe_env.dynamics.pursuer_motion` (speed cap and slide along it included), the relative
position moves along the step's chord, capture is tested on that chord (first contact at fraction
``s`` costs ``1 - exp(-s h)``), and the arrival state is reduced again and interpolated
trilinearly (``rho`` on a stretched grid ``rho = r + q (exp(u) - 1)``, ``u`` uniform). Beyond the
outermost node the time grows by the extra distance over ``v̄P - v̄E``. The **upper** game is
``min_a max_w`` (the evader sees the pursuer's control of the step), the **lower** ``max_w min_a``;
their gap is part of the discretisation error, which the refinement study measures
(``docs/hji.md``). The fixed points are computed by Gauss-Seidel sweeps (alternating directions
in ``rho``) until the largest change of ``T`` is below ``tol`` (the fixed point is that of the
contraction, whatever the order).

Public API: :func:`feedback_value` (NumPy only, from a cached grid), :class:`HJIPursuer` and
:class:`HJIEvader` (the scheme's own arg-min / arg-max, NumPy only), :func:`solve_grid` and
:func:`solve_grid_4d` (compiled with numba), :class:`HJIGrid` (save/load),
and the command ``python -m baselines.hji`` (solve, study, compare, cross-check).
"""

from __future__ import annotations

import argparse
import importlib
import math
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from baselines.intercept import first_reach
from baselines.numerics import golden_min
from baselines.policies import limit_norm
from pe_env.dynamics import pursuer_motion
from pe_env.params import SCENARIOS, GameParams, quiet_construction
from pe_env.policy import as_state_batch, check_game_states

__all__ = [
    "FeedbackValue",
    "HJIEvader",
    "HJIGrid",
    "HJIPursuer",
    "cached_grids",
    "feedback_value",
    "grid_for",
    "grid_range",
    "load_grid",
    "min_time_to_disk",
    "reduce_states",
    "similarity_key",
    "solve_grid",
    "solve_grid_4d",
]

FloatArray = npt.NDArray[np.float64]

DATA_DIR = Path(__file__).resolve().parent / "data"
"""Where the shipped grids live (``hji_*.npz``)."""

_KEY_RTOL = 1e-9
# Sweep directions cycled by the solver (bits: rho, v_par, v_perp descending).
_SWEEP_ORDERS = (0, 1, 6, 7, 2, 3, 4, 5)
_SWEEP_ORDERS_4D = (0, 15, 3, 12, 5, 10, 6, 9, 1, 14, 2, 13, 4, 11, 7, 8)


def _kernels():
    try:
        kernels = importlib.import_module("baselines._hji_kernels")
    except ImportError as error:  # pragma: no cover - exercised only without numba
        raise ImportError(
            "solving an HJI grid needs numba (a core dependency: pip install numba; "
            f"interpolating a cached grid with feedback_value does not): {error}"
        ) from error
    return kernels


def _time_unit(params: GameParams) -> float:
    """``v̄P / āP``: the Kruzkov transform ``W = 1 - exp(-T / τ)`` is taken in this unit, so that
    the discrete scheme itself (not only the game) is invariant under the similarity scalings."""
    return params.pursuer_max_speed / params.pursuer_max_accel


def similarity_key(params: GameParams) -> tuple[float, float]:
    """``(v̄E / v̄P, r āP / v̄P²)``: the two numbers the game's value depends on once lengths are
    measured in ``v̄P²/āP`` and times in ``v̄P/āP``."""
    return (
        params.evader_max_speed / params.pursuer_max_speed,
        params.capture_radius * params.pursuer_max_accel / params.pursuer_max_speed**2,
    )


def _same_key(a: GameParams, b: GameParams) -> bool:
    ka, kb = similarity_key(a), similarity_key(b)
    return all(
        abs(x - y) <= _KEY_RTOL * max(abs(x), abs(y), 1e-300) for x, y in zip(ka, kb, strict=True)
    )


def reduce_states(states: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Raw states ``(N, 6)`` -> ``(rho, v_par, v_perp, frame)``.

    ``rho`` is the distance, ``(v_par, v_perp)`` the pursuer's velocity along and across the line
    of sight, mirrored so ``v_perp >= 0``; ``frame`` (N, 3) holds ``(cos, sin)`` of the line of
    sight and the mirror sign ``s`` (+1 or -1): a direction at angle ``phi`` in the reduced frame
    is at ``los + s phi`` in the world. Coincident agents get the +x line of sight.
    """
    batch = np.asarray(states, dtype=np.float64).reshape(-1, 6)
    d = batch[:, 4:6] - batch[:, 0:2]
    rho = np.hypot(d[:, 0], d[:, 1])
    safe = np.where(rho > 0.0, rho, 1.0)
    c = np.where(rho > 0.0, d[:, 0] / safe, 1.0)
    s = np.where(rho > 0.0, d[:, 1] / safe, 0.0)
    vx, vy = batch[:, 2], batch[:, 3]
    vpar = vx * c + vy * s
    vcross = -vx * s + vy * c
    sign = np.where(vcross < 0.0, -1.0, 1.0)
    return rho, vpar, np.abs(vcross), np.stack([c, s, sign], axis=1)


@dataclass(frozen=True)
class HJIGrid:
    """A solved grid of the reduced game (upper and lower values), in the units of ``params``.

    Attributes:
        params: the game solved (its similarity key decides which games the grid serves).
        n_rho, n_speed: ``rho`` nodes, and velocity nodes per ``v̄P`` (``v_par`` has
            ``2 n_speed + 1`` nodes over ``[-v̄P, v̄P]``, ``v_perp`` ``n_speed + 1`` over
            ``[0, v̄P]``).
        rho_max, stretch: outermost node, and ``q`` of ``rho = r + q (exp(u) - 1)``.
        h: the time step; n_thrust, n_evader: control directions.
        upper, lower: (n_rho, 2 n_speed + 1, n_speed + 1) float64 times ``T`` (seconds).
        sweeps, residual, seconds: sweeps made, last sweep's largest change of ``T``, wall time.
    """

    params: GameParams
    n_rho: int
    n_speed: int
    rho_max: float
    stretch: float
    h: float
    n_thrust: int
    n_evader: int
    upper: FloatArray = field(repr=False)
    lower: FloatArray = field(repr=False)
    sweeps: int = 0
    residual: float = math.nan
    seconds: float = math.nan

    @property
    def du(self) -> float:
        r = self.params.capture_radius
        return math.log1p((self.rho_max - r) / self.stretch) / (self.n_rho - 1)

    @property
    def rho_nodes(self) -> FloatArray:
        r = self.params.capture_radius
        return r + self.stretch * np.expm1(self.du * np.arange(self.n_rho))

    @property
    def dv(self) -> float:
        return self.params.pursuer_max_speed / self.n_speed

    def label(self) -> str:
        return (
            f"{self.n_rho}x{2 * self.n_speed + 1}x{self.n_speed + 1} h={self.h:g} "
            f"controls {self.n_thrust}x{self.n_evader}"
        )

    def save(self, path: str | Path) -> Path:
        """Write the grid as a compressed ``.npz`` (times as float32)."""
        p = self.params
        path = Path(path)
        np.savez_compressed(
            path,
            params=np.array(
                [p.pursuer_max_accel, p.pursuer_max_speed, p.evader_max_speed, p.capture_radius]
            ),
            shape=np.array([self.n_rho, self.n_speed, self.n_thrust, self.n_evader]),
            geometry=np.array([self.rho_max, self.stretch, self.h]),
            stats=np.array([self.sweeps, self.residual, self.seconds]),
            upper=self.upper.astype(np.float32),
            lower=self.lower.astype(np.float32),
        )
        return path

    def kruzkov(self, which: str) -> FloatArray:
        """``W = 1 - exp(-T / τ)`` of the ``which`` ("upper"/"lower") game, ``τ = v̄P/āP``."""
        times = self.upper if which == "upper" else self.lower
        return -np.expm1(-times / _time_unit(self.params))


def load_grid(path: str | Path) -> HJIGrid:
    """Read a grid written by :meth:`HJIGrid.save`."""
    with np.load(path) as data:
        a, vmax, ve, r = (float(x) for x in data["params"])
        n_rho, n_speed, n_thrust, n_evader = (int(x) for x in data["shape"])
        rho_max, stretch, h = (float(x) for x in data["geometry"])
        sweeps, residual, seconds = data["stats"]
        with quiet_construction():  # a shipped grid's game (radius 0.1 among them): no warning
            grid_params = GameParams(a, vmax, ve, r)
        return HJIGrid(
            params=grid_params,
            n_rho=n_rho,
            n_speed=n_speed,
            rho_max=rho_max,
            stretch=stretch,
            h=h,
            n_thrust=n_thrust,
            n_evader=n_evader,
            upper=data["upper"].astype(np.float64),
            lower=data["lower"].astype(np.float64),
            sweeps=int(sweeps),
            residual=float(residual),
            seconds=float(seconds),
        )


_CACHE: dict[Path, HJIGrid] = {}


def cached_grids() -> list[HJIGrid]:
    """The grids shipped in ``baselines/data/hji_*.npz`` (loaded once)."""
    out = []
    for path in sorted(DATA_DIR.glob("hji_*.npz")):
        if path not in _CACHE:
            _CACHE[path] = load_grid(path)
        out.append(_CACHE[path])
    return out


def grid_for(params: GameParams) -> HJIGrid | None:
    """The shipped grid that serves ``params`` (same :func:`similarity_key`, the largest if
    several), or None."""
    grids = [g for g in cached_grids() if _same_key(g.params, params)]
    return max(grids, key=lambda g: g.upper.size) if grids else None


def grid_range(grid: HJIGrid, params: GameParams) -> float:
    """The largest distance (in ``params``' units) at which ``grid`` serves ``params``."""
    return grid.rho_max / _Scale.between(params, grid).length


def _grid_for(params: GameParams, grid: HJIGrid | None) -> HJIGrid:
    if grid is not None:
        if not _same_key(grid.params, params):
            raise ValueError(
                f"the grid was solved for {grid.params}, similarity key "
                f"{similarity_key(grid.params)}, which does not serve {params} (key "
                f"{similarity_key(params)}): v̄E/v̄P and r āP/v̄P² must match"
            )
        return grid
    found = grid_for(params)
    if found is None:
        have = ", ".join(
            f"(v̄E/v̄P={k[0]:g}, r āP/v̄P²={k[1]:g})"
            for k in (similarity_key(g.params) for g in cached_grids())
        )
        raise ValueError(
            f"no cached HJI grid serves {params} (v̄E/v̄P = {similarity_key(params)[0]:g}, "
            f"r āP/v̄P² = {similarity_key(params)[1]:g}); cached: {have or 'none'}. Solve one with "
            f"python -m baselines.hji solve --accel {params.pursuer_max_accel:g} --speed "
            f"{params.pursuer_max_speed:g} --evader-speed {params.evader_max_speed:g} --radius "
            f"{params.capture_radius:g} --out baselines/data/hji_<name>.npz, or pass grid=..."
        )
    return found


@dataclass(frozen=True)
class _Scale:
    """Maps a game onto a grid's game with the same similarity key."""

    length: float  # grid lengths per game length
    speed: float  # grid speeds per game speed
    time: float  # game seconds per grid second

    @staticmethod
    def between(params: GameParams, grid: HJIGrid) -> _Scale:
        g = grid.params
        length_unit = params.pursuer_max_speed**2 / params.pursuer_max_accel
        grid_length = g.pursuer_max_speed**2 / g.pursuer_max_accel
        time_unit = params.pursuer_max_speed / params.pursuer_max_accel
        grid_time = g.pursuer_max_speed / g.pursuer_max_accel
        return _Scale(
            length=grid_length / length_unit,
            speed=g.pursuer_max_speed / params.pursuer_max_speed,
            time=time_unit / grid_time,
        )


def _interp(grid: HJIGrid, w: FloatArray, rho, vpar, vperp) -> FloatArray:
    """NumPy twin of ``_hji_kernels._interp`` (trilinear in ``W``, same outer extrapolation)."""
    r = grid.params.capture_radius
    nu, n1, n2 = w.shape
    du, dv, vg = grid.du, grid.dv, grid.params.pursuer_max_speed
    slope = 1.0 / (grid.params.pursuer_max_speed - grid.params.evader_max_speed)
    slope /= _time_unit(grid.params)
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
    g = _grid_for(params, grid)
    scale = _Scale.between(params, g)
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
        w = _interp(g, g.kruzkov(which), rho_g, vpar * scale.speed, vperp * scale.speed)
        t = -np.log1p(-np.minimum(w, 1.0)) * _time_unit(g.params) * scale.time
        t = np.where(rho <= params.capture_radius, 0.0, t)
        out.append(t[0] if single else t)
    return FeedbackValue(lower=out[0], upper=out[1], grid=g)


# ------------------------------------------------------------------------------------------------
# The scheme's one step, shared by the solver's tables and the policies
# ------------------------------------------------------------------------------------------------


def _directions(n: int) -> FloatArray:
    angle = 2.0 * np.pi * np.arange(n) / n
    return np.stack([np.cos(angle), np.sin(angle)], axis=1)


def _pursuer_tables(velocity: FloatArray, grid_params: GameParams, n_thrust: int, h: float):
    """Displacement and final velocity (..., n_thrust, 2) of the pursuer over one step from
    ``velocity`` (..., 2) (projected onto the cap), exact closed form."""
    vmax = grid_params.pursuer_max_speed
    v = limit_norm(velocity, vmax)
    thrust = grid_params.pursuer_max_accel * _directions(n_thrust)
    vb = np.broadcast_to(v[..., None, :], (*v.shape[:-1], n_thrust, 2))
    ub = np.broadcast_to(thrust, vb.shape)
    disp, vnew = pursuer_motion(np.zeros_like(vb), vb, ub, h, vmax)
    return disp, vnew


def _step_matrix(grid: HJIGrid, which: str, rho, vpar, vperp) -> FloatArray:
    """``(N, n_thrust, n_evader)`` Kruzkov values of one step of the scheme from reduced states
    (grid units), with the grid's ``which`` ("upper"/"lower") value at the arrival."""
    p = grid.params
    r, h = p.capture_radius, grid.h
    disp, vnew = _pursuer_tables(np.stack([vpar, vperp], axis=-1), p, grid.n_thrust, h)
    ev = p.evader_max_speed * h * _directions(grid.n_evader)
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
    w = _interp(grid, grid.kruzkov(which), rho1, vpar1, vperp1)
    tau = _time_unit(p)
    decay = math.exp(-h / tau)
    value = (1.0 - decay) + decay * w
    return np.where(hit, -np.expm1(-np.where(hit, s, 0.0) * h / tau), value)


class _HJIPolicy:
    """Shared by :class:`HJIPursuer` and :class:`HJIEvader`."""

    role: str

    def __init__(
        self, params: GameParams, dt: float | None = None, grid: HJIGrid | None = None
    ) -> None:
        self.params = params
        self.dt = dt
        self.grid = _grid_for(params, grid)
        self._scale = _Scale.between(params, self.grid)

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        """Feedback policy: nothing to plan."""

    def _choose(self, batch: FloatArray) -> tuple[FloatArray, FloatArray]:
        rho, vpar, vperp, frame = reduce_states(batch)
        sc = self._scale
        which = "upper" if self.role == "pursuer" else "lower"
        m = _step_matrix(self.grid, which, rho * sc.length, vpar * sc.speed, vperp * sc.speed)
        if self.role == "pursuer":
            pick = np.argmin(m.max(axis=2), axis=1)
            n = self.grid.n_thrust
        else:
            pick = np.argmax(m.min(axis=1), axis=1)
            n = self.grid.n_evader
        phi = 2.0 * np.pi * pick / n
        angle = np.arctan2(frame[:, 1], frame[:, 0]) + frame[:, 2] * phi
        return np.stack([np.cos(angle), np.sin(angle)], axis=1), rho

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        action, _ = self._choose(batch)
        return action[0] if single else action

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params}, grid {self.grid.label()})"


class HJIPursuer(_HJIPolicy):
    """Pursuer ("hji"): full thrust along the scheme's arg-min of the upper game,
    ``argmin_a max_w`` of one step of length ``h`` from the current state (the grid's own
    controls), re-evaluated at every call. Needs a cached grid for the game's similarity key (or
    ``grid=``); NumPy only. Batched: (6,) -> (2,), (N, 6) -> (N, 2)."""

    role = "pursuer"


class HJIEvader(_HJIPolicy):
    """Evader ("hji"): full speed along the scheme's arg-max of the lower game,
    ``argmax_w min_a`` of one step from the current state. As :class:`HJIPursuer`."""

    role = "evader"


# ------------------------------------------------------------------------------------------------
# Solvers
# ------------------------------------------------------------------------------------------------


def _iterate(sweep, tau, tol, max_sweeps, time_limit, verbose, label):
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


def _times(w: FloatArray, tau: float) -> FloatArray:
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
    kernels = _kernels()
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
    disp, vnew = _pursuer_tables(nodes, params, n_thrust, h)
    evader_step = params.evader_max_speed * h * _directions(n_evader)
    shape = (n_rho, 2 * n_speed + 1, n_speed + 1)
    empty = HJIGrid(
        params, n_rho, n_speed, rho_max, stretch, h, n_thrust, n_evader, np.zeros(shape),
        np.zeros(shape),
    )  # fmt: skip
    rho = empty.rho_nodes
    tau = _time_unit(params)
    if init is not None:
        if not _same_key(init.params, params):
            raise ValueError("init must be a grid of the same game")
        sc = _Scale.between(params, init)
        rr = np.broadcast_to(rho[:, None, None], shape)
        vp = np.broadcast_to(vpar[None, :, None], shape)
        vq = np.broadcast_to(vperp[None, None, :], shape)
        w_up = _interp(init, init.kruzkov("upper"), rr * sc.length, vp * sc.speed, vq * sc.speed)
        w_lo = _interp(init, init.kruzkov("lower"), rr * sc.length, vp * sc.speed, vq * sc.speed)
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

    def game(w: npt.NDArray[np.float64], k: int, upper: bool) -> float:
        return kernels.sweep3(
            w, disp, vnew, evader_step, rho, r, stretch, empty.du, vg, dv, h / tau, slope,
            _SWEEP_ORDERS[k % len(_SWEEP_ORDERS)], upper,
        )  # fmt: skip

    # The upper and the lower game never read each other's values: one thread each (the kernel
    # releases the GIL), the same floats as one after the other.
    with ThreadPoolExecutor(2) as pool:

        def sweep(k: int) -> float:
            lower = pool.submit(game, w_lo, k, False)
            return max(game(w_up, k, True), lower.result())

        sweeps, residual, seconds = _iterate(sweep, tau, tol, max_sweeps, time_limit, verbose, "")
    upper, lower = _times(w_up, tau), _times(w_lo, tau)
    return HJIGrid(
        params, n_rho, n_speed, rho_max, stretch, h, n_thrust, n_evader, upper, lower, sweeps,
        float(residual), seconds,
    )  # fmt: skip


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
        tau = _time_unit(self.params)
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
            out.append(_times(total, tau))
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
    kernels = _kernels()
    r = params.capture_radius
    vmax = params.pursuer_max_speed
    vel = np.linspace(-vmax, vmax, n_vel)
    nodes = np.stack(np.meshgrid(vel, vel, indexing="ij"), axis=-1)
    disp, vnew = _pursuer_tables(nodes, params, n_thrust, h)
    evader_step = params.evader_max_speed * h * _directions(n_evader)
    dx = 2.0 * half_width / (n_pos - 1)
    pos = -half_width + dx * np.arange(n_pos)
    dist = np.hypot(pos[:, None], pos[None, :])
    tau = _time_unit(params)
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

    sweeps, residual, seconds = _iterate(sweep, tau, tol, max_sweeps, time_limit, verbose, "4-D ")
    return Grid4D(
        params, half_width, n_pos, n_vel, h, _times(w_up, tau), _times(w_lo, tau), sweeps,
        residual, seconds,
    )  # fmt: skip


# ------------------------------------------------------------------------------------------------
# Exact reference: minimum time to the capture disk of a motionless evader
# ------------------------------------------------------------------------------------------------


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


# ------------------------------------------------------------------------------------------------
# Command line: solve, refinement study, comparison
# ------------------------------------------------------------------------------------------------

# The refinement sequence: (n_rho, n_speed, h); each level starts from the previous one.
STUDY_LEVELS: tuple[tuple[int, int, float], ...] = (
    (60, 10, 0.1),
    (100, 16, 0.05),
    (150, 24, 0.0333),
    (200, 32, 0.025),
)


def _scenario_params(name: str, radius: float) -> tuple[GameParams, FloatArray]:
    sc = SCENARIOS[name]
    return sc.params.replace(capture_radius=radius), sc.initial_state


def _cmd_solve(args: argparse.Namespace) -> int:
    params = GameParams(args.accel, args.speed, args.evader_speed, args.radius)
    init = load_grid(args.init) if args.init else None
    grid = solve_grid(
        params, n_rho=args.n_rho, n_speed=args.n_speed, h=args.h, rho_max=args.rho_max,
        stretch=args.stretch, n_thrust=args.n_thrust, n_evader=args.n_evader, tol=args.tol,
        init=init, time_limit=args.time_limit, verbose=True,
    )  # fmt: skip
    path = grid.save(args.out)
    print(
        f"{grid.label()}: {grid.sweeps} sweeps, last max dT {grid.residual:.2g} s, "
        f"{grid.seconds:.0f} s; wrote {path} ({path.stat().st_size / 1e6:.2f} MB)"
    )
    for name, sc in SCENARIOS.items():
        game = sc.params.replace(capture_radius=params.capture_radius)
        if _same_key(game, params):
            fv = feedback_value(sc.initial_state, game, grid=grid)
            print(f"Scenario {name}: lower {fv.lower:.4f} s, upper {fv.upper:.4f} s")
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    from baselines.guarantee import feedback_value_bounds

    params, x0 = _scenario_params(args.scenario, args.radius)
    cap = ""
    if args.pursuer_speed is not None:
        params = params.replace(pursuer_max_speed=args.pursuer_speed)
        cap = f", the pursuer's cap lowered to {args.pursuer_speed:g}"
    levels = STUDY_LEVELS[: args.levels]
    if args.grids:
        levels = tuple((int(a), int(b), float(c)) for a, b, c in (g.split(":") for g in args.grids))
    print(
        f"Scenario {args.scenario}, radius {args.radius:g}{cap}, rho_max {args.rho_max:g}, stretch "
        f"{args.stretch:g}, controls {args.n_thrust}x{args.n_evader}, tol {args.tol:g} s"
    )
    lower, upper = feedback_value_bounds(x0, params)
    known = math.isfinite(upper) and upper - lower <= 1e-9 * upper
    exact = " (equal: the exact feedback value)" if known else ""
    print(
        f"proved, no grid (baselines.guarantee.feedback_value_bounds): {lower:.4f} <= value <= "
        f"{upper:.4f}{exact}"
    )
    if cap:
        speed = float(np.hypot(x0[2], x0[3]))
        print(
            f"a lower cap only restricts the pursuer, so this game's value is >= the scenario's, "
            f"and equal to it at the state where |v0| + aP * value <= {args.pursuer_speed:g} "
            f"(value <= {(args.pursuer_speed - speed) / params.pursuer_max_accel:g} s)"
        )
    print("| grid | h | sweeps | wall s | lower | upper |")
    print("|---|---|---|---|---|---|")
    prev = load_grid(args.init) if args.init else None
    rows = []
    for n_rho, n_speed, h in levels:
        grid = solve_grid(
            params, n_rho=n_rho, n_speed=n_speed, h=h, rho_max=args.rho_max,
            stretch=args.stretch, n_thrust=args.n_thrust, n_evader=args.n_evader, tol=args.tol,
            init=prev, time_limit=args.time_limit,
        )  # fmt: skip
        fv = feedback_value(x0, params, grid=grid)
        rows.append((h, float(fv.lower), float(fv.upper)))
        print(
            f"| {n_rho}x{2 * n_speed + 1}x{n_speed + 1} | {h:g} | {grid.sweeps} | "
            f"{grid.seconds:.0f} | {fv.lower:.4f} | {fv.upper:.4f} |",
            flush=True,
        )
        if args.save_dir:
            grid.save(Path(args.save_dir) / f"hji_{args.scenario}_r{args.radius:g}_{n_rho}.npz")
        prev = grid
    if len(rows) >= 3:
        (_, l1, u1), (h2, l2, u2), (h3, l3, u3) = rows[-3:]
        for label, (a, b, c) in (("lower", (l1, l2, l3)), ("upper", (u1, u2, u3))):
            # Observed order from three levels (h ratios need not be equal: solve for p).
            ratio = (b - a) / (c - b) if c != b else math.inf
            print(f"{label}: successive differences {b - a:+.4f}, {c - b:+.4f} (ratio {ratio:.2f})")
            # Richardson with first order in h (the scheme's formal order).
            extrap = c + (c - b) * h3 / (h2 - h3)
            print(f"{label}: first-order Richardson from the last two levels: {extrap:.4f} s")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    """Feedback bracket vs the paper's V vs the exploitability found against each pursuer."""
    from baselines.exploit import QUICK_GRID, exploit_pursuer, random_states
    from baselines.nash import solve

    grids = [load_grid(p) for p in args.grid] if args.grid else []
    cases = [
        (f"Scenario {s}", SCENARIOS[s].params.replace(capture_radius=args.radius), x[None])
        for s, x in ((s, SCENARIOS[s].initial_state) for s in args.scenarios)
    ]
    if args.random:
        rand = SCENARIOS["II"].params.replace(capture_radius=args.radius)
        cases.append(
            (
                f"random {args.random} (seed {args.seed})",
                rand,
                random_states(args.random, args.seed),
            )
        )
    quick = {**QUICK_GRID, "refine_rounds": args.refine}
    print(
        f"radius {args.radius:g}, dt {args.dt:g}, max_time {args.max_time:g} s; exploit: 8 "
        f"headings, switches at 0.3/0.6/0.9 V, {args.refine} refine rounds (lower bounds)"
    )
    print("| states | row | feedback lower-upper | paper V | " + " | ".join(args.pursuers) + " |")
    print("|---|---|---|---|" + "---|" * len(args.pursuers))
    for label, params, states in cases:
        grid = next((g for g in grids if _same_key(g.params, params)), None)
        try:
            fv = feedback_value(states, params, grid=grid)
        except ValueError as error:  # no grid serves this game: say so and go on
            print(f"| {label} | - | {error} |", flush=True)
            continue
        value = np.atleast_1d(solve(states, params.replace(capture_radius=0.0)).capture_time)
        found = {}
        for name in args.pursuers:
            pursuer = name
            if name == "hji":
                pursuer = HJIPursuer(params, dt=args.dt, grid=fv.grid)
            devs = exploit_pursuer(
                pursuer, states, params, dt=args.dt, max_time=args.max_time, **quick
            )
            found[name] = np.array([d.capture_time for d in devs])
        for i in range(len(states)):
            cells = " | ".join(f"{found[n][i]:.3f}" for n in args.pursuers)
            lo, up = np.atleast_1d(fv.lower)[i], np.atleast_1d(fv.upper)[i]
            print(
                f"| {label} | {i} | {lo:.3f}-{up:.3f} | {value[i]:.3f} | {cells} |",
                flush=True,
            )
    return 0


def _cmd_cross4d(args: argparse.Namespace) -> int:
    """The 4-D solver at a scenario's state, beside the 3-D grid of the same game."""
    params, x0 = _scenario_params(args.scenario, args.radius)
    g4 = solve_grid_4d(
        params, args.half_width, n_pos=args.n_pos, n_vel=args.n_vel, h=args.h,
        time_limit=args.time_limit, verbose=True,
    )  # fmt: skip
    lo, up = g4.value(x0)
    print(
        f"4-D {args.n_pos}^2 x {args.n_vel}^2, box ±{args.half_width:g}, h {args.h:g}: "
        f"{g4.sweeps} sweeps, {g4.seconds:.0f} s, lower {lo[0]:.4f} s, upper {up[0]:.4f} s"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.hji", description=__doc__.split("\n")[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)
    s = sub.add_parser("solve", help="solve one grid and save it")
    s.add_argument("--accel", type=float, default=1.0)
    s.add_argument("--speed", type=float, default=2.0)
    s.add_argument("--evader-speed", type=float, default=0.5)
    s.add_argument("--radius", type=float, default=GameParams().capture_radius)
    s.add_argument("--n-rho", type=int, default=100)
    s.add_argument("--n-speed", type=int, default=16)
    s.add_argument("--h", type=float, default=0.05)
    s.add_argument("--rho-max", type=float, default=None)
    s.add_argument("--stretch", type=float, default=None)
    s.add_argument("--n-thrust", type=int, default=24)
    s.add_argument("--n-evader", type=int, default=16)
    s.add_argument("--tol", type=float, default=1e-5)
    s.add_argument("--time-limit", type=float, default=900.0)
    s.add_argument("--init", default=None, help="a saved grid of the same game to start from")
    s.add_argument("--out", required=True)
    s.set_defaults(func=_cmd_solve)
    st = sub.add_parser("study", help="refinement study at a scenario's initial state")
    st.add_argument("--scenario", choices=sorted(SCENARIOS), default="II")
    st.add_argument("--radius", type=float, default=GameParams().capture_radius)
    st.add_argument(
        "--pursuer-speed",
        type=float,
        default=None,
        help="lower the pursuer's cap (finer velocity cells; the value can only rise, and is the "
        "scenario's own wherever the lower cap is never reached)",
    )
    st.add_argument("--levels", type=int, default=len(STUDY_LEVELS))
    st.add_argument(
        "--grids", nargs="*", default=None, help="levels as n_rho:n_speed:h (overrides --levels)"
    )
    st.add_argument("--init", default=None, help="a saved grid of the same game to start from")
    st.add_argument("--rho-max", type=float, default=20.0)
    st.add_argument("--stretch", type=float, default=1.0)
    st.add_argument("--n-thrust", type=int, default=24)
    st.add_argument("--n-evader", type=int, default=16)
    st.add_argument("--tol", type=float, default=1e-4)
    st.add_argument("--time-limit", type=float, default=900.0)
    st.add_argument("--save-dir", default=None)
    st.set_defaults(func=_cmd_study)
    c = sub.add_parser("compare", help="feedback value vs paper's V vs exploitability")
    c.add_argument("--grid", nargs="*", default=None, help="saved grids (default: the cache)")
    c.add_argument("--scenarios", nargs="*", default=["II"], choices=sorted(SCENARIOS))
    c.add_argument("--random", type=int, default=3)
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--radius", type=float, default=GameParams().capture_radius)
    c.add_argument("--dt", type=float, default=0.02)
    c.add_argument("--max-time", type=float, default=30.0)
    c.add_argument("--refine", type=int, default=1)
    c.add_argument("--pursuers", nargs="*", default=["paper_published", "paper_replanned", "hji"])
    c.set_defaults(func=_cmd_compare)
    x = sub.add_parser("cross4d", help="the unreduced 4-D solver at a scenario's state")
    x.add_argument("--scenario", choices=sorted(SCENARIOS), default="II")
    x.add_argument("--radius", type=float, default=1.0)
    x.add_argument("--n-pos", type=int, default=21)
    x.add_argument("--n-vel", type=int, default=13)
    x.add_argument("--h", type=float, default=0.1)
    x.add_argument("--half-width", type=float, default=8.0)
    x.add_argument("--time-limit", type=float, default=900.0)
    x.set_defaults(func=_cmd_cross4d)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
