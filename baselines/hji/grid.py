"""The reduced game's grid: the similarity key, the reduction of raw states, :class:`HJIGrid`
(save/load), the shipped grids and which one serves a game, and the map between a game and a
grid's game (:class:`Scale`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from pe_env.params import GameParams, quiet_construction

FloatArray = npt.NDArray[np.float64]

DATA_DIR = Path(__file__).resolve().parents[1] / "data"
"""Where the shipped grids live (``hji_*.npz``)."""

_KEY_RTOL = 1e-9


def time_unit(params: GameParams) -> float:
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


def same_key(a: GameParams, b: GameParams) -> bool:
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
        return -np.expm1(-times / time_unit(self.params))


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
    grids = [g for g in cached_grids() if same_key(g.params, params)]
    return max(grids, key=lambda g: g.upper.size) if grids else None


def grid_range(grid: HJIGrid, params: GameParams) -> float:
    """The largest distance (in ``params``' units) at which ``grid`` serves ``params``."""
    return grid.rho_max / Scale.between(params, grid).length


def resolve_grid(params: GameParams, grid: HJIGrid | None) -> HJIGrid:
    if grid is not None:
        if not same_key(grid.params, params):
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
class Scale:
    """Maps a game onto a grid's game with the same similarity key."""

    length: float  # grid lengths per game length
    speed: float  # grid speeds per game speed
    time: float  # game seconds per grid second

    @staticmethod
    def between(params: GameParams, grid: HJIGrid) -> Scale:
        g = grid.params
        length_unit = params.pursuer_max_speed**2 / params.pursuer_max_accel
        grid_length = g.pursuer_max_speed**2 / g.pursuer_max_accel
        game_time = params.pursuer_max_speed / params.pursuer_max_accel
        grid_time = g.pursuer_max_speed / g.pursuer_max_accel
        return Scale(
            length=grid_length / length_unit,
            speed=g.pursuer_max_speed / params.pursuer_max_speed,
            time=game_time / grid_time,
        )
