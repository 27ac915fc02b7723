"""The capture-radius solver over one state (compiled, scaled units, ``r > 0``): the certified
tiers on the curve against E's circle shrunk by r, and the search over evader headings that
settles the rest (folds, ends of validity, capture before ``r / e``).

See :mod:`baselines.nash`, "Capture radius".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from baselines.nash import _sequences as sequences
from baselines.nash import _tiers as tiers
from baselines.nash._closed_form import (
    wrap,
)
from baselines.nash._constants import (
    CERT_TOL,
    INF,
    N_COARSE,
    P_E,
    P_LEN,
    P_R,
    P_UEX,
    P_UEY,
    TWO_PI,
)
from baselines.nash._dilated import (
    BISECT_POINTS,
    BISECT_STEPS,
    EVADER_GRID,
    N_EVADER_GRID,
    N_GRID,
    N_ZOOM_SEEDS,
    SEED_FLOOR,
    ZOOM_LEVELS,
    ZOOM_OFFS,
    line_contact,
    thrust_grid,
)
from baselines.nash._searches import (
    set_state,
)


@njit(cache=True, error_model="numpy")
def _line(p, theta, tmax, grid, work, roots):
    p[P_UEX] = math.cos(theta)
    p[P_UEY] = math.sin(theta)
    t, case, thp = line_contact(p, tmax, grid, work, roots)
    return (t if math.isfinite(t) else -INF), case, thp


@njit(cache=True, error_model="numpy")
def search_one(p, seed_the, grid, work, roots):
    """V with capture radius r > 0 by search: ``max over θE`` of :func:`line_contact`.

    A uniform grid of :data:`N_EVADER_GRID` evader headings, then nested zooms (9 headings over
    ``± h``, h divided by 4 each level; a parabola through the best three where they are
    concave) round the best :data:`N_ZOOM_SEEDS` local maxima of the grid (those within
    :data:`SEED_FLOOR` of the best sample) and round ``seed_the`` (the point-capture heading). A
    zoom stops on a smooth maximum once a level gains less than 1e-10 of the value, or after
    :data:`ZOOM_LEVELS` levels. From the third level on, a best sample with one neighbour far
    below it (a jump of T: at a fold the supremum is the one-sided limit) is handed to a search
    onto the jump from the high side (:data:`BISECT_POINTS` headings a step, the leading run
    over which T rises kept, :data:`BISECT_STEPS` steps). The centre of a level is the best
    heading so far, whose contact is known from the level before (or the grid): it is not
    computed again. Returns ``(V, θE, θP, case)``.
    """
    tmax = 1.0 + min(math.hypot(p[2], p[3]), 1.0)
    thrust_grid(p, grid)
    m = N_EVADER_GRID
    t = np.empty(m)
    tc = np.empty(m, dtype=np.int64)
    tp = np.empty(m)
    jbest = 0
    for k in range(m):
        t[k], tc[k], tp[k] = _line(p, EVADER_GRID[k], tmax, grid, work, roots)
        if t[k] > t[jbest]:
            jbest = k
    best = t[jbest]
    best_the = EVADER_GRID[jbest]
    best_thp = tp[jbest]
    best_case = tc[jbest]
    # Seeds: the largest local maxima of the grid, and the point-capture heading.
    n_seed = 0
    s_the = np.empty(N_ZOOM_SEEDS + 1)
    s_val = np.empty(N_ZOOM_SEEDS + 1)
    cand = np.full(m, -INF)
    for k in range(m):
        if (
            t[k] >= t[k - 1]
            and t[k] >= t[(k + 1) % m]
            and math.isfinite(t[k])
            and t[k] >= SEED_FLOOR * best
        ):
            cand[k] = t[k]
    order = np.argsort(-cand, kind="mergesort")
    # The contact of each seed's own heading, where known (a grid sample): the centre of its
    # first zoom level, and of every level after one that kept it.
    k_t = np.empty(N_ZOOM_SEEDS + 1)
    k_c = np.ones(N_ZOOM_SEEDS + 1, dtype=np.int64)
    k_p = np.zeros(N_ZOOM_SEEDS + 1)
    known = np.zeros(N_ZOOM_SEEDS + 1, dtype=np.bool_)
    for q in range(N_ZOOM_SEEDS):
        k = order[q]
        if cand[k] > -INF:
            s_the[n_seed] = EVADER_GRID[k]
            s_val[n_seed] = t[k]
            k_t[n_seed], k_c[n_seed], k_p[n_seed] = t[k], tc[k], tp[k]
            known[n_seed] = True
            n_seed += 1
    s_the[n_seed] = seed_the
    s_val[n_seed] = -INF
    n_seed += 1
    s_thp = np.zeros(n_seed)
    s_case = np.ones(n_seed, dtype=np.int64)
    tz = np.empty(9)
    cz = np.empty(9, dtype=np.int64)
    pz = np.empty(9)
    for s in range(n_seed):
        h = TWO_PI / m
        jump = False
        far = 0.0
        for level in range(ZOOM_LEVELS):
            c0 = s_the[s]
            jb = 0
            for q in range(9):
                # The centre (offset 0: the heading c0 itself) is known, from the grid or the
                # level before.
                if q == 4 and known[s] and c0 != 0.0:
                    tz[q], cz[q], pz[q] = k_t[s], k_c[s], k_p[s]
                else:
                    tz[q], cz[q], pz[q] = _line(p, c0 + h * ZOOM_OFFS[q], tmax, grid, work, roots)
                if tz[q] > tz[jb]:
                    jb = q
            xj = c0 + h * ZOOM_OFFS[jb]
            # A parabola through the best point and its neighbours, where they are concave.
            jc = min(max(jb, 1), 7)
            f0, f1, f2 = tz[jc - 1], tz[jc], tz[jc + 1]
            den = f0 - 2.0 * f1 + f2
            xc = c0 + h * ZOOM_OFFS[jc]
            vert = xc + 0.5 * (h / 4.0) * (f0 - f2) / den if den != 0.0 else math.nan
            cand_t, cand_the, cand_c, cand_p = tz[jb], xj, cz[jb], pz[jb]
            if math.isfinite(vert) and den < 0.0 and abs(vert - xc) < h / 4.0:
                tv, cv, pv = _line(p, vert, tmax, grid, work, roots)
                if tv > cand_t:
                    cand_t, cand_the, cand_c, cand_p = tv, vert, cv, pv
            gain = cand_t - s_val[s]
            if cand_t > s_val[s]:
                s_val[s], s_the[s], s_case[s], s_thp[s] = cand_t, cand_the, cand_c, cand_p
                k_t[s], k_c[s], k_p[s] = cand_t, cand_c, cand_p
            else:
                k_t[s], k_c[s], k_p[s] = tz[4], cz[4], pz[4]
            known[s] = True
            h = h / 4.0
            # Converged on a smooth maximum: no gain, and the best sample's neighbours lie close
            # below it (next to a jump one of them is far below, and the zoom goes on).
            drop = tz[jb] - min(tz[max(jb - 1, 0)], tz[min(jb + 1, 8)])
            smooth = jb > 0 and jb < 8 and drop <= 1e-3 * abs(tz[jb])
            if smooth and gain <= 1e-10 * abs(s_val[s]) and level >= 1:
                break
            if level >= 2:
                # Next to a jump (one neighbour far below, the other not): the supremum is the
                # limit at the jump from the high side, found by bisection.
                big = 1e-3 * abs(tz[jb])
                low_m = jb > 0 and tz[jb] - tz[max(jb - 1, 0)] > big
                low_p = jb < 8 and tz[jb] - tz[min(jb + 1, 8)] > big
                if low_m != low_p and s_the[s] == xj:
                    jump = True
                    far = c0 + h * 4.0 * ZOOM_OFFS[jb - 1 if low_m else jb + 1]
                    break
        if jump:
            near = s_the[s]
            for _ in range(BISECT_STEPS):
                # Headings from the high side towards the jump: keep the leading run over which
                # T keeps rising; the jump lies between its last point and the next.
                prev = s_val[s]
                count = 0
                new_far = far
                last_the = near
                last = (s_val[s], s_case[s], s_thp[s])
                for q in range(BISECT_POINTS):
                    x = near + (far - near) * ((q + 1) / (BISECT_POINTS + 1.0))
                    tq, cq, pq = _line(p, x, tmax, grid, work, roots)
                    if not tq >= prev:
                        new_far = x
                        break
                    prev = tq
                    count += 1
                    last_the = x
                    last = (tq, cq, pq)
                if count > 0:
                    s_val[s], s_case[s], s_thp[s] = last
                    s_the[s] = last_the
                    near = last_the
                far = new_far
    # The seeds that beat the grid; among equal ones the last.
    grid_best = best
    for s in range(n_seed):
        if s_val[s] > grid_best and s_val[s] >= best:
            best, best_the, best_thp, best_case = s_val[s], s_the[s], s_thp[s], s_case[s]
    return best, best_the, wrap(best_thp), best_case


@njit(cache=True, error_model="numpy")
def make_radius_workspace():
    return np.empty((9, N_GRID)), np.empty((4, N_GRID)), np.empty(4), np.empty(P_LEN)


@njit(cache=True, nogil=True, error_model="numpy")
def intercept_rows(d, v, e, r, the, out_t, lo, hi):
    """:func:`line_contact` of the evader lines ``the`` (one per state) over the rows."""
    grid, work, roots, p = make_radius_workspace()
    for i in range(lo, hi):
        set_state(p, d[i, 0], d[i, 1], v[i, 0], v[i, 1], e, r)
        thrust_grid(p, grid)
        p[P_UEX] = math.cos(the[i])
        p[P_UEY] = math.sin(the[i])
        tmax = 1.0 + min(math.hypot(v[i, 0], v[i, 1]), 1.0)
        out_t[i] = line_contact(p, tmax, grid, work, roots)[0]


@njit(cache=True, nogil=True, error_model="numpy")
def search_rows(d, v, e, r, seed_the, out_v, out_the, out_thp, out_case, lo, hi):
    """:func:`search_one` over the rows (``seed_the``: point-capture headings)."""
    grid, work, roots, p = make_radius_workspace()
    for i in range(lo, hi):
        set_state(p, d[i, 0], d[i, 1], v[i, 0], v[i, 1], e, r)
        out_v[i], out_the[i], out_thp[i], out_case[i] = search_one(
            p, seed_the[i], grid, work, roots
        )


@njit(cache=True, error_model="numpy")
def _radius_certificate(p, top, grid, work, roots):
    """``(V, θE, θP, case, certified)`` from the top of the dilated contact curve ``top =
    (τ, θE, θP, case, exact)``: V is the top if the exact first contact of its evader line is
    the top itself. Only tops at ``τ >= r / e`` count: E's shrunk circle has a positive radius
    there, and every saturated stationary point left out lies earlier."""
    top_val, top_the, top_thp, top_case, exact = top
    fail = (-INF, top_the, top_thp, top_case, False)
    if not (exact and math.isfinite(top_val) and top_val * p[P_E] >= p[P_R]):
        return fail
    tmax = 1.0 + min(math.hypot(p[2], p[3]), 1.0)
    thrust_grid(p, grid)
    p[P_UEX] = math.cos(top_the)
    p[P_UEY] = math.sin(top_the)
    t_c, case_c, thp_c = line_contact(p, tmax, grid, work, roots)
    if not abs(t_c - top_val) <= CERT_TOL * top_val + 1e-14:
        return fail
    return top_val, top_the, thp_c, case_c, True


@njit(cache=True, error_model="numpy")
def solve_radius_one(dx, dy, vx, vy, e, r, ws, rws):
    """``(V, θE, θP, case, tier)`` of one state with capture radius r > 0 (scaled).

    Tiers 1 and 2 as for point capture, on the contact curve against E's circle shrunk by r
    (:func:`baselines.nash._closed_form.sat_quadratic`), each with :func:`_radius_certificate`; the
    states neither settles (folds, ends of validity, a pursuer near its cap, capture before
    ``r / e``) are searched (:func:`search_one`, tier 3) from the point-capture heading. A state
    where the search finds no line that meets the region (a numerical miss; none is known) keeps
    its point-capture solution, an upper bound of V.
    """
    grid, work, roots, p = rws
    _, sq, tan, roots_w, p_w, _ = ws
    tmax = 1.0 + min(math.hypot(vx, vy), 1.0)
    if tiers.uniform_grid(dx, dy, vx, vy, e, r, ws):
        top = sequences.top_fast(p_w, sq, 2, False, tmax, tan, roots_w)
        set_state(p, dx, dy, vx, vy, e, r)
        v_, the, thp, case, cert = _radius_certificate(p, top, grid, work, roots)
        if cert:
            return v_, the, thp, case, 1
    set_state(p_w, dx, dy, vx, vy, e, r)
    m, lo, hi, per, samples = tiers.sat_components(p_w, N_COARSE)
    n_seq, sqb = tiers.sat_sequences(m, lo, hi, per, samples, 0)
    top = sequences.top_fast(p_w, sqb, n_seq, True, tmax, tan, roots_w)
    set_state(p, dx, dy, vx, vy, e, r)
    v_, the, thp, case, cert = _radius_certificate(p, top, grid, work, roots)
    if cert:
        return v_, the, thp, case, 2
    v0, the0, thp0, case0, _ = tiers.solve_point_one(dx, dy, vx, vy, e, ws)
    set_state(p, dx, dy, vx, vy, e, r)
    v_, the, thp, case = search_one(p, the0, grid, work, roots)
    if not math.isfinite(v_):
        return v0, the0, thp0, case0, 3
    return v_, the, thp, case, 3


@njit(cache=True, nogil=True, error_model="numpy")
def solve_radius_rows(d, v, e, r, out_v, out_the, out_thp, out_case, out_tier, lo, hi):
    """:func:`solve_radius_one` over the rows of ``d``, ``v`` (``(n, 2)`` scaled)."""
    ws = tiers.make_workspace()
    rws = make_radius_workspace()
    for i in range(lo, hi):
        out_v[i], out_the[i], out_thp[i], out_case[i], out_tier[i] = solve_radius_one(
            d[i, 0], d[i, 1], v[i, 0], v[i, 1], e, r, ws, rws
        )


@njit(cache=True, error_model="numpy")
def solve_state(xp, yp, vpx, vpy, xe, ye, accel, vmax, vevader, radius, min_radius, coincident):
    """One raw state, physical units in and out: ``(V, θP, θE, case)`` (the batch path of
    :func:`baselines.nash.solve` for a (6,) state, without its array overhead)."""
    length = vmax * vmax / accel
    dx = (xp - xe) / length
    dy = (yp - ye) / length
    vx = vpx / vmax
    vy = vpy / vmax
    e = vevader / vmax
    r = radius / length
    dist = math.hypot(dx, dy)
    if dist > 0.0 and dist < coincident:
        dx *= coincident / dist
        dy *= coincident / dist
        dist = math.hypot(dx, dy)
    if dist <= r:
        away = math.atan2(-dy, -dx)
        return 0.0, wrap(away), wrap(away), 1
    ws = tiers.make_workspace()
    if r > min_radius:
        v_, the, thp, case, _ = solve_radius_one(dx, dy, vx, vy, e, r, ws, make_radius_workspace())
    else:
        v_, the, thp, case, _ = tiers.solve_point_one(dx, dy, vx, vy, e, ws)
    return v_ * (vmax / accel), wrap(thp), wrap(the), case
