"""The first contact of an evader line with the reachable region dilated by the capture radius
``r > 0`` (compiled, scaled units).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from baselines.nash._closed_form import (
    cap_spare,
    circle_contact,
    sat_terms,
    wrap,
)
from baselines.nash._constants import (
    F_ABS_CHI,
    F_CHI,
    F_OBJECTIVE,
    F_R_MARGIN,
    INF,
    KINK_OFFS,
    NO_SAMPLES,
    P_E,
    P_R,
    P_UEX,
    P_UEY,
    PI,
    TWO_PI,
)
from baselines.nash._searches import (
    contact_objective,
    entry_exit,
    fn,
    illinois,
    objective,
    refine_extremum,
)

# Thrust headings sampled per evader line for the dilated first contact (plus 14 round the
# perpendiculars to v), evader headings of the first grid, the grid's local maxima zoomed into
# (besides the point-capture heading) and the fraction of the best sample they must reach, zoom
# levels, steps and headings per step of the search onto a jump, golden-section steps.
N_DILATED = 64
N_EVADER_GRID = 64
N_ZOOM_SEEDS = 3
SEED_FLOOR = 0.8
ZOOM_LEVELS = 14
BISECT_STEPS = 9
BISECT_POINTS = 7
GOLDEN_ITER = 26
# Saturated contacts whose best sample is later than this times the best known are not refined.
LATE = 1.25
N_GRID = N_DILATED + 14
_BASE = -PI + (TWO_PI / N_DILATED) * (np.arange(N_DILATED) + 0.5)
# Their cosines and sines, by the libm calls the kernels' math.cos and math.sin make (so the
# grid's saturated terms are those of computing them per state).
_BASE_COS = np.array([math.cos(t) for t in _BASE])
_BASE_SIN = np.array([math.sin(t) for t in _BASE])
EVADER_GRID = -PI + (TWO_PI / N_EVADER_GRID) * (np.arange(N_EVADER_GRID) + 0.5)
ZOOM_OFFS = np.linspace(-1.0, 1.0, 9)
_GOLD = 0.5 * (math.sqrt(5.0) - 1.0)


@njit(cache=True, error_model="numpy")
def thrust_grid(p, grid):
    """The thrust headings the dilated first contact scans, sorted, with their cyclic
    neighbours and the saturated terms there, into ``grid`` (``(9, N_GRID)``: θ, θ_prev, θ_next,
    Ox, Oy, px, py, t_θ, and a scratch row). Uniform headings, and extra ones round the two
    perpendiculars to v: near the cap t_θ changes fast there (on the cap it has a kink, with a
    plateau of identical coasting trajectories on the outward side), at ψ⊥ + w {0, ±1, ±3, ±10},
    ``w = sqrt(1 - |v|²)`` clipped to ``[1e-4, step/4]``. The extra headings are sorted and
    merged into the uniform ones (whose cosines and sines are tabulated)."""
    dx, dy, vx, vy = p[0], p[1], p[2], p[3]
    step = TWO_PI / N_DILATED
    w = min(max(math.sqrt(cap_spare(vx, vy)), 1e-4), 0.25 * step)
    psi = math.atan2(vy, vx)
    th = grid[0]
    extra = grid[8]
    n_extra = N_GRID - N_DILATED
    q = 0
    for side in range(2):
        perp = psi + (0.5 * PI if side == 0 else -0.5 * PI)
        for o in range(7):
            x = wrap(perp + w * KINK_OFFS[o])
            j = q
            while j > 0 and extra[j - 1] > x:
                extra[j] = extra[j - 1]
                j -= 1
            extra[j] = x
            q += 1
    n = N_GRID
    i_base = 0
    i_extra = 0
    for k in range(n):
        if i_extra < n_extra and (i_base >= N_DILATED or extra[i_extra] < _BASE[i_base]):
            t = extra[i_extra]
            c = math.cos(t)
            s = math.sin(t)
            i_extra += 1
        else:
            t = _BASE[i_base]
            c = _BASE_COS[i_base]
            s = _BASE_SIN[i_base]
            i_base += 1
        th[k] = t
        grid[1, k] = c  # rows 1 and 2 hold the cosines and sines until the terms are made
        grid[2, k] = s
    for k in range(n):  # straight-line arithmetic (SIMD)
        ox, oy, px, py, tcap = sat_terms(dx, dy, vx, vy, grid[1, k], grid[2, k])
        grid[3, k] = ox
        grid[4, k] = oy
        grid[5, k] = px
        grid[6, k] = py
        grid[7, k] = tcap
    for k in range(n):
        grid[1, k] = th[k - 1] - TWO_PI if k == 0 else th[k - 1]
        grid[2, k] = th[0] + TWO_PI if k == n - 1 else th[k + 1]


@njit(cache=True, error_model="numpy")
def golden_min(p, lo, hi, n_iter):
    """Golden-section minimum of the objective (:func:`baselines.nash._searches.objective`'s G)
    on ``[lo, hi]``: ``(x, G_valid)`` of the best point evaluated (a minimum at a kink or at an
    end of the bracket is found too)."""
    x1 = hi - _GOLD * (hi - lo)
    x2 = lo + _GOLD * (hi - lo)
    f1, v1 = objective(p, x1)
    f2, v2 = objective(p, x2)
    for _ in range(n_iter):
        if f1 <= f2:
            hi = x2
            xn = hi - _GOLD * (hi - lo)
            fnew, vnew = objective(p, xn)
            x2, f2, v2, x1, f1, v1 = x1, f1, v1, xn, fnew, vnew
        else:
            lo = x1
            xn = lo + _GOLD * (hi - lo)
            fnew, vnew = objective(p, xn)
            x2, f2, v2, x1, f1, v1 = xn, fnew, vnew, x2, f2, v2
    if f1 <= f2:
        return x1, v1
    return x2, v2


@njit(cache=True, error_model="numpy")
def _interval_end(p, inner, outer):
    """The end of the interval ``r - |chi| >= 0`` between ``inner`` (inside) and ``outer``.

    Only a bracket for the minimisation (the objective falls steeply from the ends inwards, so
    its minimum is never there): a loose tolerance, kept on the inside."""
    fa = fn(F_R_MARGIN, inner, p)
    fb = fn(F_R_MARGIN, outer, p)
    if fb >= 0.0:
        return outer
    if not (fa >= 0.0 and fb < 0.0):
        return inner
    root = illinois(F_R_MARGIN, p, inner, outer, fa, fb, 16, 1e-9)
    if fn(F_R_MARGIN, root, p) >= 0.0:
        return root
    return inner + (root - inner) * (1.0 - 1e-6)


@njit(cache=True, error_model="numpy")
def sat_contact_dilated(p, grid, below, work):
    """``min over θ`` of the valid objective: the first time a coasting trajectory comes within
    r of the evader line in ``p``, and its heading (``inf`` where none does).

    The headings at which the relative line passes within r (``|chi| <= r``) form intervals,
    found on the grid: runs of samples inside, a sign change of chi between two samples outside
    (a narrow interval round a zero of chi), and a local minimum of ``|chi|`` between samples
    (refined: a narrow interval with no zero). The objective is minimised by golden sections
    round each discrete local minimum and across each narrow interval; only minima whose sample
    is below :data:`LATE` times the best contact known (``below``, or a valid sample) are
    refined. ``work``: scratch ``(4, N_GRID)``."""
    e, r = p[P_E], p[P_R]
    uex, uey = p[P_UEX], p[P_UEY]
    th, th_prev, th_next = grid[0], grid[1], grid[2]
    chi, g, inside, valid = work[0], work[1], work[2], work[3]
    n = N_GRID
    # Straight-line arithmetic over the samples (SIMD), then the earliest valid one.
    for k in range(n):
        c, s_lo, s_hi = entry_exit(grid[3, k], grid[4, k], grid[5, k], grid[6, k], e, r, uex, uey)
        gk, ins, late = contact_objective(c, s_lo, s_hi, grid[7, k], r)
        chi[k] = c
        g[k] = gk
        inside[k] = 1.0 if ins else 0.0
        valid[k] = gk if ins and late else INF
    best_t = INF
    best_th = th[0]
    for k in range(n):
        if valid[k] < best_t:
            best_t = valid[k]
            best_th = th[k]
    cut = LATE * min(best_t, below)
    b_min = INF
    b_x = 0.0
    # Discrete local minima of the objective among the samples inside.
    for k in range(n):
        km = k - 1 if k > 0 else n - 1
        kp = k + 1 if k < n - 1 else 0
        if inside[k] and g[k] <= g[km] and g[k] <= g[kp] and g[k] <= cut:
            lo = th_prev[k] if inside[km] else _interval_end(p, th[k], th_prev[k])
            hi = th_next[k] if inside[kp] else _interval_end(p, th[k], th_next[k])
            x, f = golden_min(p, lo, hi, GOLDEN_ITER)
            if f <= b_min:
                b_min, b_x = f, x
    # Narrow intervals between two samples outside: round a zero of chi, then round a local
    # minimum of |chi| that dips below r.
    for kind in range(2):
        for k in range(n):
            km = k - 1 if k > 0 else n - 1
            kp = k + 1 if k < n - 1 else 0
            if inside[k]:
                continue
            if kind == 0:
                if inside[kp] or not chi[k] * chi[kp] < 0.0:
                    continue
                a, b = th[k], th_next[k]
                z = illinois(F_CHI, p, a, b, chi[k], chi[kp], 30, 1e-15)
            else:
                ach = abs(chi[k])
                if not (ach <= abs(chi[km]) and ach <= abs(chi[kp])):
                    continue
                if not (chi[k] * chi[km] > 0.0 and chi[k] * chi[kp] > 0.0):
                    continue
                a, b = th_prev[k], th_next[k]
                z, low = refine_extremum(F_ABS_CHI, p, a, b, False, 5, 6, NO_SAMPLES)
                if not low <= r:
                    continue
            if not (fn(F_R_MARGIN, z, p) >= 0.0 and fn(F_OBJECTIVE, z, p) <= cut):
                continue
            lo = _interval_end(p, z, a)
            hi = _interval_end(p, z, b)
            x, f = golden_min(p, lo, hi, GOLDEN_ITER)
            if f <= b_min:
                b_min, b_x = f, x
    if b_min < best_t:
        best_t, best_th = b_min, b_x
    return best_t, wrap(best_th)


@njit(cache=True, error_model="numpy")
def line_contact(p, tmax, grid, work, roots):
    """``(T, case, θP)`` of the evader line in ``p``: the first time the evader is within r of
    the pursuer's region (``inf`` if none is found), 1 if on the unsaturated arc, else 2, and the
    thrust heading of the trajectory that gets there. ``grid``: :func:`thrust_grid` of the
    state."""
    e = p[P_E]
    dx, dy, vx, vy = p[0], p[1], p[2], p[3]
    wx, wy = e * p[P_UEX] - vx, e * p[P_UEY] - vy
    t_circ, thp_circ = circle_contact(dx, dy, vx, vy, wx, wy, p[P_R], tmax, roots)
    t_sat, thp_sat = sat_contact_dilated(p, grid, t_circ, work)
    if t_sat < t_circ:
        return t_sat, 2, thp_sat
    return t_circ, 1, thp_circ
