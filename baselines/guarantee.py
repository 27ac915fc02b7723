"""A capture guarantee against every evader, and the capture radius it needs.

The paper's value V is the value of the game in which the evader commits to one straight line.
Against an evader that may turn at any time (feedback), this module gives an *upper* bound on the
capture time, with the pursuer strategy that achieves it, from the states where the bound holds.

**The bound.** Let ``d = xP - xE``, ``v = vP`` and, for a time-to-go ``τ``, the zero-effort miss
``ξ(τ) = d + τ v`` (where the pursuer would be after coasting for ``τ``, relative to where the
evader is now) and the radius ``R(τ) = r - v̄E τ + āP τ²/2``. Fix ``T`` and let the pursuer thrust
at full power along ``-ξ(T - t)`` (``t``: time elapsed). Along the motion ``dξ/dt = τ aP - vE``
(with ``τ = T - t``), so ``d|ξ|/dt <= -āP τ + v̄E = dR/dt`` whatever the evader does, and
``|ξ| - R`` never increases while ``ξ != 0``; where ``ξ = 0`` it equals ``-R``. Hence, if

1. ``|ξ(T)| <= R(T)`` now,
2. ``R(τ) >= 0`` for every ``τ`` in ``[0, T]``, and
3. the pursuer stays below its speed cap until ``T`` (sufficient: ``|vP| + āP T <= v̄P``),

then ``|ξ(τ)| <= R(τ)`` holds to the end, and at ``τ = 0`` it reads ``|xP - xE| <= r``: capture
by ``T`` against *every* evader (continuous time; in the environment, which holds each action
for ``dt``, never later than ``T(x0)`` in ``tests/baselines/test_guarantee.py``).
:func:`guaranteed_capture_time` returns the smallest such ``T`` (``inf`` where none exists), and
:func:`guaranteed_thrust` the thrust. Re-planned every step, the smallest ``T``
falls by at least the time elapsed (the old ``T`` minus ``dt`` stays admissible), so the
re-planned law keeps the first guarantee.

**The radius it needs.** ``R`` dips to ``r - v̄E²/(2 āP)`` at ``τ = v̄E/āP``: condition 2 holds for
every ``T`` iff ``r >=`` :func:`side_step_radius` ``= v̄E²/(2 āP)``. That is the end-game
side-step: an evader that steps aside at time-to-go ``τ`` opens a miss ``v̄E τ`` that full thrust
closes by ``āP τ²/2``; the largest uncorrectable part is ``v̄E²/(2 āP)``, at ``τ = v̄E/āP``. Below
that radius condition 2 limits ``T`` to the first zero of ``R``, ``(v̄E - sqrt(v̄E² - 2 āP r))/āP``
(0.28 s at the default bounds and radius 0.1), so the guarantee only covers the last moments of
an approach; with point capture (``r = 0``, the paper's game) it covers nothing. The default
``GameParams()`` (``āP = 1``, ``v̄E = 0.5``, ``r = 0.2``) lies above its side-step radius ``0.125``,
where that limit does not apply. Below it the evader has a reply: :func:`evasion_margin` and
:func:`side_step_direction` (the side-step evader) keep a positive margin against every pursuer, by
an argument with one gap (ties), so that the guarantee's set is then, as far as measured, the whole
capture set.

**How it relates to V.** Conditions 1-3 are the case-1 equation of the paper with the radius,
``|xE - xP - vP t| + v̄E t = āP t²/2 + r``, plus condition 2, so ``guaranteed_capture_time >=``
the straight-line value ``V_r`` (:func:`baselines.straight_line.straight_line_value`): a
straight-line evader is one of the evaders the bound covers. Where both exist they are mostly
equal (to 1e-13 on 99% of 300 random states of Scenario II's bounds at radius 0.2, up to 31%
apart elsewhere): there the feedback value is known exactly, ``V_r``, with no grid
(``docs/closed_loop.md``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from baselines.numerics import quartic_roots_batch
from baselines.straight_line import straight_line_value
from pe_env.params import GameParams
from pe_env.policy import as_state_batch

__all__ = [
    "evasion_margin",
    "feedback_value_bounds",
    "guaranteed_capture_time",
    "guaranteed_thrust",
    "side_step_direction",
    "side_step_radius",
    "straight_line_lower_bound",
]

FloatArray = npt.NDArray[np.float64]


def side_step_radius(params: GameParams) -> float:
    """``v̄E² / (2 āP)``: the smallest capture radius at which :func:`guaranteed_capture_time` can
    be finite for every time-to-go (the miss an end-game side-step opens that full thrust cannot
    close); :attr:`pe_env.GameParams.side_step_radius`."""
    return params.side_step_radius


def _batch(states: npt.ArrayLike) -> tuple[FloatArray, bool]:
    x, single = as_state_batch(states)
    if not np.all(np.isfinite(x)):
        raise ValueError("states must be finite")
    return x, single


def _horizon(speed: FloatArray, params: GameParams) -> FloatArray:
    """The largest admissible ``T`` per row: conditions 2 and 3 of the module docstring."""
    a, e, r = params.pursuer_max_accel, params.evader_max_speed, params.capture_radius
    hi = np.maximum((params.pursuer_max_speed - speed) / a, 0.0)
    disc = e * e - 2.0 * a * r
    if disc > 0.0:  # r below the side-step radius: R(τ) >= 0 only up to its first zero
        hi = np.minimum(hi, (e - math.sqrt(disc)) / a)
    return hi


def guaranteed_capture_time(states: npt.ArrayLike, params: GameParams) -> float | FloatArray:
    """The smallest ``T`` of the module docstring: capture by ``T`` against every evader.

    Args:
        states: (6,) or (N, 6) raw states ``(xP, yP, vPx, vPy, xE, yE)``, finite.
        params: the game (its capture radius matters: see :func:`side_step_radius`).

    Returns:
        Seconds, a float for a (6,) state or an (N,) array: ``0`` where the evader is already
        within the radius, ``inf`` where no ``T`` satisfies the three conditions (the evader too
        far, the pursuer too fast, or ``T`` beyond the first zero of ``R``). It is the first root
        in ``(0, T_max]`` of ``|d + T v|² - R(T)²`` (a quartic; ``R >= 0`` there), by the
        solver's robust quartic routine.
    """
    x, single = _batch(states)
    a, e, r = params.pursuer_max_accel, params.evader_max_speed, params.capture_radius
    d = x[:, 0:2] - x[:, 4:6]
    v = x[:, 2:4]
    dd = np.einsum("ij,ij->i", d, d)
    dv = np.einsum("ij,ij->i", d, v)
    vv = np.einsum("ij,ij->i", v, v)
    speed = np.sqrt(vv)
    hi = _horizon(speed, params)
    out = np.full(len(x), np.inf)
    # Rows that cannot meet condition 1 on [0, hi]: |ξ(T)| >= |d| - |v| T and R is convex, so
    # R(T) <= max(R(0), R(hi)) there (the quartic is skipped for them; most rows of a batch).
    reach = np.maximum(r, r - e * hi + 0.5 * a * hi * hi)
    rows = np.flatnonzero((hi > 0.0) & (np.sqrt(dd) - speed * hi <= reach * (1.0 + 1e-9)))
    if len(rows):
        # |d + T v|² - (r - e T + a T²/2)², divided by a²: -T⁴/4 + c3 T³ + c2 T² + c1 T + c0
        c3 = np.full(len(rows), e / a)
        c2 = (vv[rows] - e * e - a * r) / (a * a)
        c1 = 2.0 * (dv[rows] + r * e) / (a * a)
        c0 = (dd[rows] - r * r) / (a * a)
        first = quartic_roots_batch(c0, c1, c2, c3, hi[rows])[:, 0]
        out[rows] = np.where(np.isfinite(first), first, np.inf)
    out[dd <= r * r] = 0.0
    return float(out[0]) if single else out


def guaranteed_thrust(
    states: npt.ArrayLike, params: GameParams, times: npt.ArrayLike | None = None
) -> FloatArray:
    """Full thrust along ``-ξ(T)`` (unit-disk action), ``T`` = :func:`guaranteed_capture_time`
    unless given; toward the evader where ``ξ(T) = 0`` or ``T`` is 0 or ``inf`` (no guarantee:
    the action is then only a default); zero where the agents coincide."""
    x, single = _batch(states)
    t = np.atleast_1d(
        guaranteed_capture_time(x, params) if times is None else np.asarray(times, np.float64)
    )
    t = np.where(np.isfinite(t), t, 0.0)
    los = x[:, 4:6] - x[:, 0:2]
    aim = -(x[:, 0:2] + t[:, None] * x[:, 2:4] - x[:, 4:6])
    norm = np.hypot(aim[:, 0], aim[:, 1])
    los_norm = np.hypot(los[:, 0], los[:, 1])
    tiny = norm <= 1e-12 * (1.0 + los_norm)
    aim[tiny] = los[tiny]
    norm[tiny] = los_norm[tiny]
    thrust = np.divide(aim, norm[:, None], out=np.zeros_like(aim), where=norm[:, None] > 0.0)
    return thrust[0] if single else thrust


def _support_travel(w, s_cap, t, a, vmax):
    """``∫_0^t min(w + a s, vmax) ds``: the most the pursuer can travel along a direction in which
    its velocity component starts at ``w`` (reaching the cap ``vmax`` at ``s_cap``)."""
    m = np.minimum(t, s_cap)
    return w * m + 0.5 * a * m * m + vmax * (t - m)


def straight_line_lower_bound(
    states: npt.ArrayLike,
    params: GameParams,
    n_evader: int = 96,
    n_support: int = 256,
    min_step: float = 1e-6,
) -> float | FloatArray:
    """A proved lower bound on the capture time against the best of ``n_evader`` straight lines,
    for a pursuer that may do anything its bounds allow, turning along its cap included.

    Why not ``V_r``: :func:`baselines.nash.solve` bounds the pursuer's region by bang-coast
    trajectories (full thrust on one heading to the cap, then coasting), but the pursuer of the
    environment keeps turning on its cap (thrust across the velocity rotates it;
    :func:`pe_env.dynamics.pursuer_motion`), and reaches points outside that region: a thrust
    direction held for ever catches the paper's Scenario II Nash line 0.8% before its ``V``
    (``tests/baselines/test_guarantee.py``). So ``V_r`` bounds the value from below only where
    the cap cannot bind before it (:func:`feedback_value_bounds`).

    The bound: along any direction ``n``, ``d/dt (n·vP) <= āP`` and ``n·vP <= |vP| <= v̄P``, so the
    pursuer's displacement satisfies ``n·(xP(t) - xP) <= h(n, t) = ∫_0^t min(n·vP + āP s, v̄P) ds``
    (closed form), a convex outer bound of its reachable positions; ``n_support`` directions
    relax it further (a larger set). For each evader heading, ``g(t) = max_n n·(xE(t) - xP) -
    h(n, t) - r > 0`` means no capture yet; ``g`` falls at most at ``v̄P + v̄E``, so stepping by
    ``g / (v̄P + v̄E)`` never passes a contact (sphere tracing), and the scan stops where a step
    would be below ``min_step`` seconds. The best heading's stopping time is the bound.

    Args:
        states: (6,) or (N, 6) raw states, finite.
        params: the game.
        n_evader: evader headings tried (any set gives a valid bound; more, a higher one).
        n_support: support directions (any set is valid).
        min_step: the scan's resolution, seconds.

    Returns:
        Seconds, a float for a (6,) state or an (N,) array; 0 where already within the radius.
    """
    x, single = _batch(states)
    a, vmax, e = params.pursuer_max_accel, params.pursuer_max_speed, params.evader_max_speed
    r = params.capture_radius
    n = len(x)
    phi = 2.0 * np.pi * np.arange(n_support) / n_support
    dirs = np.stack([np.cos(phi), np.sin(phi)], axis=1)  # (S, 2)
    the = 2.0 * np.pi * np.arange(n_evader) / n_evader
    ue = e * np.stack([np.cos(the), np.sin(the)], axis=1)  # (H, 2)
    rel = x[:, 4:6] - x[:, 0:2]  # (N, 2)
    w = x[:, 2:4] @ dirs.T  # n·vP, (N, S)
    s_cap = (vmax - w) / a  # when n·vP would reach the cap
    start = rel @ dirs.T  # (N, S)
    drift = ue @ dirs.T  # (H, S)
    lip = vmax + e
    t = np.zeros((n, n_evader))
    active = np.ones((n, n_evader), dtype=bool)
    for _ in range(100_000):
        rows, cols = np.nonzero(active)
        if not len(rows):
            break
        tt = t[rows, cols][:, None]
        h = _support_travel(w[rows], s_cap[rows], tt, a, vmax)
        g = np.max(start[rows] + tt * drift[cols] - h, axis=1) - r
        step = g / lip
        done = step < min_step
        t[rows[~done], cols[~done]] += step[~done]
        active[rows[done], cols[done]] = False
    out = t.max(axis=1)
    out[np.einsum("ij,ij->i", rel, rel) <= r * r] = 0.0
    return float(out[0]) if single else out


def feedback_value_bounds(
    states: npt.ArrayLike, params: GameParams, straight_line: npt.ArrayLike | None = None
) -> tuple[float | FloatArray, float | FloatArray]:
    """Bounds on the value of the game with feedback on both sides, proved, with no grid.

    * **Lower:** the straight-line value ``V_r``
      (:func:`baselines.straight_line.straight_line_value` at ``params``' radius): the evader
      holding its best line is not captured before ``V_r`` by any pursuer, whatever it observes
      (as accurate as the solver, which the tests hold to an independent convex program within
      its convergence, ~1e-5 relative, and to :func:`straight_line_lower_bound`, a coarser
      bound proved without it).
    * **Upper:** :func:`guaranteed_capture_time`: its pursuer captures every evader by then
      (it never reaches its cap).

    Where the two are equal (to ~1e-12 on most states where the upper bound is finite, above the
    side-step radius) the feedback value is known exactly, e.g. Scenario I's initial state at
    radius 0.15 or 0.2 (2.2951 s, 2.2443 s). Both bounds hold for the upper and the lower
    game alike (which player sees the other's control), so they bound any grid's bracket too
    (:mod:`baselines.hji`).

    Args:
        states: (6,) or (N, 6) raw states, finite.
        params: the game.
        straight_line: ``V_r`` of the states where the caller has it already
            (``straight_line_value(states, params).capture_time``).

    Returns:
        ``(lower, upper)`` in seconds, floats for a (6,) state or (N,) arrays; ``upper`` is
        ``inf`` where the guarantee does not start (everywhere but the last 0.28 s of an approach
        below the side-step radius; wherever the pursuer would need to pass its cap).
    """
    x, single = _batch(states)
    if straight_line is None:
        straight_line = straight_line_value(x, params).capture_time
    lower = np.array(np.atleast_1d(straight_line), dtype=np.float64)
    upper = np.atleast_1d(guaranteed_capture_time(x, params))
    if single:
        return float(lower[0]), float(upper[0])
    return lower, upper


# Below this pursuer speed (m/s) the margin's minimum is taken at the window's ends only.
_STILL = 1e-10


def evasion_margin(
    states: npt.ArrayLike, params: GameParams
) -> tuple[float | FloatArray, float | FloatArray]:
    """The evader's margin ``F = min over τ in [0, v̄E/āP] of |ξ(τ)| - R(τ)``, and its horizon.

    ``F <= 0`` exactly where some time-to-go ``τ <= v̄E/āP`` meets conditions 1-2 of the module
    docstring (for ``r`` below :func:`side_step_radius`: where
    :func:`guaranteed_capture_time` is finite, the speed cap aside), and ``F`` is at most the
    distance minus ``r`` (``τ = 0``), so ``F > 0`` means no capture yet.

    **Below the side-step radius the evader can keep** ``F >= min(F(0), v̄E²/(2 āP) - r) > 0``
    (an argument, not yet a proof). At the window's end ``τ = v̄E/āP``, ``R = r - v̄E²/(2 āP)``,
    so there ``|ξ| - R >= v̄E²/(2 āP) - r`` whatever the pursuer does: ``F`` can fall below that
    only through a minimising horizon ``τ* < v̄E/āP``. At fixed ``τ``,
    ``dξ/dt = vP - vE + τ aP``; with the evader running along ``-ξ(τ*)``
    (:func:`side_step_direction`), ``d/dt (|ξ(τ*)| - R(τ*)) = ξ̂·vP + v̄E + τ* ξ̂·aP >= ξ̂·vP +
    v̄E - āP τ*``, which is 0 at an interior minimum (there ``ξ̂·vP = R'(τ*) = āP τ* - v̄E``) and
    >= 0 at ``τ* = 0`` (there ``ξ̂·vP >= -v̄E``), so by Danskin's theorem ``F`` does not fall.
    The gap: where the minimum is attained at two horizons with different directions of ``ξ``
    the evader can hold only one of them, and a pursuer that kept such a tie could lower ``F``
    at up to ``v̄E (1 - cos(θ/2))`` (``θ`` the angle between them); whether one can is open.
    Measured in the environment: ``docs/closed_loop.md``, "Below the side-step radius". The
    speed cap only restricts the pursuer, so it plays no part.

    Args:
        states: (6,) or (N, 6) raw states, finite.
        params: the game.

    Returns:
        ``(F, τ*)``, each a float for a (6,) state or an (N,) array (metres, seconds). The
        minimum is taken over the window's ends and the critical points of ``|ξ(τ)| - R(τ)``:
        squared, ``(d·v + τ|v|²)² = (āP τ - v̄E)² |d + τ v|²`` is a quartic in ``τ``, solved by
        the solver's robust quartic routine (its spurious roots only add candidates). Where
        ``|vP| <= 1e-10`` the ends alone (``|ξ|`` then moves by at most ``1e-10 τ``).
    """
    x, single = _batch(states)
    best, where = _margin(x, params)
    if single:
        return float(best[0]), float(where[0])
    return best, where


def _margin(x: FloatArray, params: GameParams) -> tuple[FloatArray, FloatArray]:
    """:func:`evasion_margin` of a checked (N, 6) batch."""
    a, e, r = params.pursuer_max_accel, params.evader_max_speed, params.capture_radius
    d = x[:, 0:2] - x[:, 4:6]
    v = x[:, 2:4]
    top = e / a
    n = len(x)
    candidates = np.zeros((n, 6))
    candidates[:, 1] = top
    vv = np.einsum("ij,ij->i", v, v)
    rows = np.flatnonzero(vv > _STILL * _STILL)
    if len(rows):
        dd = np.einsum("ij,ij->i", d[rows], d[rows])
        dv = np.einsum("ij,ij->i", d[rows], v[rows])
        w = vv[rows]
        # (dv + τ w)² - (a τ - e)² (dd + 2 τ dv + τ² w), divided by 4 a² w.
        scale = 4.0 * a * a * w
        c3 = 2.0 * a * (e * w - a * dv) / scale
        c2 = (w * w - a * a * dd + 4.0 * a * e * dv - e * e * w) / scale
        c1 = 2.0 * (dv * w + a * e * dd - e * e * dv) / scale
        c0 = (dv * dv - e * e * dd) / scale
        roots = quartic_roots_batch(c0, c1, c2, c3, np.full(len(rows), top))
        candidates[rows, 2:] = np.where(np.isnan(roots), 0.0, roots)
    qx = d[:, 0, None] + candidates * v[:, 0, None]
    qy = d[:, 1, None] + candidates * v[:, 1, None]
    values = np.sqrt(qx * qx + qy * qy) - (r - e * candidates + 0.5 * a * candidates * candidates)
    k = np.argmin(values, axis=1)
    index = np.arange(n)
    return values[index, k], candidates[index, k]


def side_step_direction(states: npt.ArrayLike, params: GameParams) -> FloatArray:
    """The side-step evader's velocity direction (unit-disk action): away from the pursuer's
    coasting position at the horizon of :func:`evasion_margin`, ``-ξ(τ*)/|ξ(τ*)|``; straight
    away from the pursuer where ``ξ(τ*) = 0``, along +x where the agents coincide too."""
    x, single = _batch(states)
    _, tau = _margin(x, params)
    away = x[:, 4:6] - x[:, 0:2] - tau[:, None] * x[:, 2:4]  # -ξ(τ*)
    norm = np.hypot(away[:, 0], away[:, 1])
    los = x[:, 4:6] - x[:, 0:2]
    los_norm = np.hypot(los[:, 0], los[:, 1])
    tiny = norm <= 1e-12 * (1.0 + los_norm)
    away[tiny], norm[tiny] = los[tiny], los_norm[tiny]
    none = norm <= 0.0
    away[none], norm[none] = (1.0, 0.0), 1.0
    out = away / norm[:, None]
    return out[0] if single else out
