"""Earliest interception of an evader that keeps its velocity (compiled).

The pursuer's bang-coast region at time ``t`` is star-shaped about ``c(t) = xP + vP t``, its
boundary in the direction θ at distance ``ā_P (m t - m²/2)``, ``m = min(t, t_θ)`` (eqs. (pt),
(op'), (tptp); the region :func:`baselines.nash.solve` uses). The evader's point
``q(t) = xE + w t`` is reachable at ``t`` iff the gap ``ā_P (m t - m²/2) - |q - c|`` along
``θ = angle(q - c)`` is ``>= 0``. :func:`first_reach` finds the first such ``t``: a grid of
times (fractions of a bound on the answer, uniform and geometric so that a short window of
contact is found both far ahead and just before the end) scanned from a rigorous lower bound on
the contact time, then safeguarded Newton in the first bracket (the derivative in closed form),
finished by equal splits where Newton stalls. The trajectory that meets it is "full thrust
along θ until the cap, then coast".
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from baselines.numerics import run_rows
from pe_env.params import GameParams

__all__ = ["first_reach"]

FloatArray = npt.NDArray[np.float64]

_N_TIME = 160
_N_GEOM = 64
# Rounds of the lower bound, and its relative margin when the grid point before it is found.
_N_LOWER = 3
_LOWER_MARGIN = 1e-9
_XTOL = 1e-15
# Newton steps before the equal splits take over; splits per round and rounds (2**40-fold).
_N_NEWTON = 6
_N_SPLIT = 16
_N_REFINE = 10
# Agents within the radius to this relative tolerance count as caught (a rollout freezes a
# captured game at distance r to ~1e-13 relative).
_CAUGHT_RTOL = 1e-9
_TIME_GRID = np.union1d(np.linspace(0.0, 1.0, _N_TIME + 1)[1:], np.geomspace(1e-3, 1.0, _N_GEOM))


@njit(cache=True, error_model="numpy")
def _gap(t, d0x, d0y, rx, ry, vsx, vsy, spare, a, unit_time, slope):
    """``āP (m t - m²/2) - |q|`` at time t and, with ``slope``, its derivative in t."""
    qx = d0x + rx * t
    qy = d0y + ry * t
    norm = math.sqrt(qx * qx + qy * qy)
    s = (vsx * qx + vsy * qy) / max(norm, 1e-300)
    big_s = math.sqrt(spare + s * s)
    t_cap = (spare / max(big_s + s, 1e-300) if s > 0.0 else big_s - s) * unit_time
    m = min(t, t_cap)
    g = a * (m * t - 0.5 * m * m) - norm
    if not slope:
        return g, 0.0
    # d|q|/dt = q·rel / |q|; on the cap branch t_θ moves with the direction of q:
    # ds/dt = (v·rel - s q·rel/|q|) / |q|, dt_θ/dt = (s/S - 1) ds/dt (eq. (tptp)).
    inv = 1.0 / max(norm, 1e-300)
    along = (qx * rx + qy * ry) * inv
    ds = (vsx * rx + vsy * ry - s * along) * inv
    dcap = unit_time * (s / max(big_s, 1e-300) - 1.0) * ds
    if t_cap < t:
        dg = a * m + a * (t - m) * dcap
    else:
        dg = a * t
    return g, dg - along


@njit(cache=True, error_model="numpy")
def _reach_one(d0x, d0y, wx, wy, vpx, vpy, a, vmax, grid):
    """The first contact time (see the module docstring) of one row."""
    dist = math.hypot(d0x, d0y)
    rx, ry = wx - vpx, wy - vpy
    speed = min(math.hypot(wx, wy), vmax)
    # Reaching the cap takes at most 2 v̄P / āP (from -v̄P); after that the pursuer closes on any
    # straight line at v̄P - |w| at least, having lost at most that time's travel.
    horizon = 2.0 * vmax / a + (dist + 2.0 * (vmax + speed) * vmax / a) / (vmax - speed)
    vsx, vsy = vpx / vmax, vpy / vmax
    spare = max(1.0 - (vsx * vsx + vsy * vsy), 0.0)
    unit_time = vmax / a
    # A rigorous lower bound: the region's radius is at most āP (M t - M²/2), M = min(t, t_max),
    # t_max = (v̄P + |vP|) / āP the longest time to the cap; the evader's distance from c(t)
    # falls at most at |rel|: no contact before the root of R(t) + |rel| (t - t_k) = |q(t_k)|.
    closing = math.hypot(rx, ry)
    t_max = (vmax + math.hypot(vpx, vpy)) / a
    t_lo = 0.0
    miss = dist
    for _ in range(_N_LOWER):
        reach = miss + closing * t_lo
        early = 2.0 * reach / (closing + math.sqrt(closing * closing + 2.0 * a * reach))
        late = (reach + 0.5 * a * t_max * t_max) / (a * t_max + closing)
        t_lo = max(t_lo, early if early <= t_max else late)
        qx, qy = d0x + rx * t_lo, d0y + ry * t_lo
        miss = math.sqrt(qx * qx + qy * qy)
    start = max(np.searchsorted(grid, t_lo * (1.0 - _LOWER_MARGIN) / horizon) - 1, 0)
    lo, hi = 0.0, horizon
    g_lo, g_hi = math.nan, 0.0
    for k in range(start, len(grid)):
        t = horizon * grid[k]
        g, _ = _gap(t, d0x, d0y, rx, ry, vsx, vsy, spare, a, unit_time, False)
        if g >= 0.0:
            hi, g_hi = t, g
            lo = horizon * grid[k - 1] if k > 0 else 0.0
            break
    if g_hi > 0.0:
        if math.isnan(g_lo):
            g_lo, _ = _gap(lo, d0x, d0y, rx, ry, vsx, vsy, spare, a, unit_time, False)
        hi = _newton(lo, hi, g_lo, g_hi, d0x, d0y, rx, ry, vsx, vsy, spare, a, unit_time)
    return hi


@njit(cache=True, error_model="numpy")
def _newton(lo, hi, f_lo, f_hi, d0x, d0y, rx, ry, vsx, vsy, spare, a, unit_time):
    """The root of the gap in ``(lo, hi]`` (``f_lo < 0 <= f_hi``) to ``_XTOL (1 + t)``: Newton
    from the secant point; a step that leaves the bracket, or is not half the one before, is
    replaced by the Illinois secant; a step onto an end moves half a tolerance inside it. The
    gap is steep where the evader's line passes close to ``c(t)`` and has a near-kink for a
    pursuer just under its cap: a row still open after :data:`_N_NEWTON` steps finishes by equal
    :data:`_N_SPLIT`-way splits (the first part whose right end is inside, each time)."""
    x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
    last = hi - lo
    side = 0.0
    for _ in range(_N_NEWTON):
        g, dg = _gap(x, d0x, d0y, rx, ry, vsx, vsy, spare, a, unit_time, True)
        reached = g >= 0.0
        # Illinois: an end kept twice in a row has its value halved for the secant.
        if reached:
            f_lo = 0.5 * f_lo if side > 0 else f_lo
            f_hi = g
            hi = x
            side = 1.0
        else:
            f_hi = 0.5 * f_hi if side < 0 else f_hi
            f_lo = g
            lo = x
            side = -1.0
        tol = _XTOL * (1.0 + abs(x))
        step = x - g / dg if dg != 0.0 else math.nan
        if step >= hi and step < hi + 0.5 * tol:
            step = hi - 0.5 * tol
        if step <= lo and step > lo - 0.5 * tol:
            step = lo + 0.5 * tol
        newton = step > lo and step < hi and abs(step - x) < 0.5 * last
        if not newton:
            step = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            if not (step > lo and step < hi):
                step = 0.5 * (lo + hi)
        last = abs(step - x)
        if g == 0.0:
            return x
        if last <= tol or hi - lo <= tol:
            return min(max(step, lo), hi)
        x = step
    for _ in range(_N_REFINE):
        width = (hi - lo) / _N_SPLIT
        part = _N_SPLIT - 1
        for k in range(1, _N_SPLIT):
            g, _ = _gap(lo + width * k, d0x, d0y, rx, ry, vsx, vsy, spare, a, unit_time, False)
            if g >= 0.0:
                part = k - 1
                break
        lo = lo + width * part
        if part < _N_SPLIT - 1:
            hi = lo + width
    return hi


@njit(cache=True, nogil=True, error_model="numpy")
def _reach_rows(states, w, a, vmax, radius, grid, out_t, out_h, lo, hi):
    for i in range(lo, hi):
        d0x = states[i, 4] - states[i, 0]
        d0y = states[i, 5] - states[i, 1]
        if math.hypot(d0x, d0y) <= radius * (1.0 + _CAUGHT_RTOL):
            out_t[i] = 0.0
            out_h[i] = math.atan2(d0y, d0x)
            continue
        t = _reach_one(d0x, d0y, w[i, 0], w[i, 1], states[i, 2], states[i, 3], a, vmax, grid)
        rx, ry = w[i, 0] - states[i, 2], w[i, 1] - states[i, 3]
        out_t[i] = t
        out_h[i] = math.atan2(d0y + ry * t, d0x + rx * t)


def first_reach(
    states: FloatArray, evader_velocity: FloatArray, params: GameParams
) -> tuple[FloatArray, FloatArray]:
    """Earliest interception of an evader that keeps a given velocity, and the thrust heading.

    Args:
        states: (N, 6) raw states.
        evader_velocity: (N, 2) evader velocities, ``|w| < v̄_P``.
        params: the game's bounds.

    Returns:
        ``(time, heading)``, each (N,): seconds and the thrust heading (rad) of the bang-coast
        trajectory that meets the evader; where the agents are within the capture radius
        already (to ``1e-9`` relative), 0 and the line of sight.
    """
    x = np.ascontiguousarray(states, dtype=np.float64)
    w = np.ascontiguousarray(evader_velocity, dtype=np.float64)
    n = len(x)
    out_t, out_h = np.empty(n), np.empty(n)
    a, vmax, r = params.pursuer_max_accel, params.pursuer_max_speed, params.capture_radius
    run_rows(_reach_rows, n, x, w, a, vmax, r, _TIME_GRID, out_t, out_h)
    return out_t, out_h
