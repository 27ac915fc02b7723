"""The 1-D functions of the contact curve and the searches over them (compiled, scaled units):
one dispatcher ``fn(fid, x, p)`` and one copy of each root finder (Illinois, parabolic
refinement, local ascent, stationary points, boundaries) for every function.
"""

from __future__ import annotations

import math

from numba import njit

from baselines.nash._closed_form import (
    circle_points,
    sat_at,
    sat_margin,
    sat_tau,
    sat_terms,
    support,
    wrap,
)
from baselines.nash._constants import (
    F_ABS_CHI,
    F_CHI,
    F_CROSS,
    F_R_MARGIN,
    F_SEQ_MARGIN,
    F_SEQ_TAU,
    F_SEQ_THE,
    F_SUPPORT,
    INF,
    KIND_SAT,
    NAN,
    P_BR,
    P_DX,
    P_DY,
    P_E,
    P_HI,
    P_KIND,
    P_LO,
    P_PER,
    P_R,
    P_REF,
    P_UEX,
    P_UEY,
    P_VX,
    P_VY,
)


@njit(cache=True, error_model="numpy")
def set_state(p, dx, dy, vx, vy, e, r):
    """Write the state into the head of a parameter vector."""
    p[P_DX] = dx
    p[P_DY] = dy
    p[P_VX] = vx
    p[P_VY] = vy
    p[P_E] = e
    p[P_R] = r


@njit(cache=True, error_model="numpy")
def seq_param(p, phi):
    """Branch parameter (θP on the saturated part, τ on the arc) of cosine parameter φ."""
    lo = p[P_LO]
    if p[P_PER] != 0.0:
        return lo + phi
    return lo + (p[P_HI] - lo) * 0.5 * (1.0 - math.cos(phi))


@njit(cache=True, error_model="numpy")
def seq_eval(p, phi, br):
    """``(τ, θE, valid, x)`` of a sequence at cosine parameter φ, branch ``br``."""
    x = seq_param(p, phi)
    if p[P_KIND] == KIND_SAT:
        tau, the, ok = sat_at(p[P_DX], p[P_DY], p[P_VX], p[P_VY], p[P_E], p[P_R], x, int(br))
        return tau, the, ok, x
    the, ok, _ = circle_points(p[P_DX], p[P_DY], p[P_VX], p[P_VY], p[P_E], p[P_R], x, br)
    return x, the, ok, x


@njit(cache=True, error_model="numpy")
def fn(fid, x, p):
    """The 1-D function ``fid`` at ``x`` with parameters ``p`` (see the F_* ids)."""
    if fid == F_SUPPORT:
        return support(p[P_DX], p[P_DY], p[P_VX], p[P_VY], p[P_E], p[P_R], x)
    if fid == F_SEQ_TAU:  # saturated sequences only
        tau, ok = sat_tau(
            p[P_DX], p[P_DY], p[P_VX], p[P_VY], p[P_E], p[P_R], seq_param(p, x), int(p[P_BR])
        )
        return tau if ok else -INF
    if fid == F_SEQ_THE:
        _, the, ok, _ = seq_eval(p, x, p[P_BR])
        return wrap(the - p[P_REF]) if ok else NAN
    if fid == F_SEQ_MARGIN:
        xx = seq_param(p, x)
        if p[P_KIND] == KIND_SAT:
            return sat_margin(p[P_DX], p[P_DY], p[P_VX], p[P_VY], p[P_E], p[P_R], xx, int(p[P_BR]))
        return circle_points(p[P_DX], p[P_DY], p[P_VX], p[P_VY], p[P_E], p[P_R], xx, p[P_BR])[2]
    if fid == F_CROSS:
        chi, _, _ = cross_terms(p, x)
        return chi
    if fid == F_CHI or fid == F_ABS_CHI or fid == F_R_MARGIN:
        chi, _, _, _ = dilated_terms(p, x)
        if fid == F_CHI:
            return chi
        if fid == F_ABS_CHI:
            return abs(chi)
        return p[P_R] - abs(chi)
    return objective(p, x)[0]


@njit(cache=True, error_model="numpy")
def entry_exit(ox, oy, px, py, e, r, uex, uey):
    """The coasting trajectory (``O + W s``, ``W = p - e u_E``, eq. (op')) against the evader
    line: ``(chi, s_lo, s_hi)``, its signed miss distance ``(O × W)/|W|`` and the times at which
    it enters and leaves the disk of radius r about the evader (meaningful where ``|chi| <= r``)."""
    wx = px - e * uex
    wy = py - e * uey
    w2 = wx * wx + wy * wy
    wn = math.sqrt(w2)
    chi = (ox * wy - oy * wx) / wn
    mid = -(ox * wx + oy * wy) / w2
    half = math.sqrt(max(r * r - chi * chi, 0.0)) / wn
    return chi, mid - half, mid + half


@njit(cache=True, error_model="numpy")
def dilated_terms(p, theta):
    """:func:`entry_exit` of the line in ``p`` against the trajectory θ, and t_θ."""
    ox, oy, px, py, tcap = sat_terms(
        p[P_DX], p[P_DY], p[P_VX], p[P_VY], math.cos(theta), math.sin(theta)
    )
    chi, s_lo, s_hi = entry_exit(ox, oy, px, py, p[P_E], p[P_R], p[P_UEX], p[P_UEY])
    return chi, s_lo, s_hi, tcap


@njit(cache=True, error_model="numpy")
def contact_objective(chi, s_lo, s_hi, tcap, r):
    """``(G, inside, late)``: ``G = max(s_lo, t_θ)`` where the line enters the r-disk while or
    after the pursuer coasts (``late``: ``s_hi >= t_θ``), ``2 t_θ - s_hi`` before that (not a
    capture; it keeps the minimisation going towards one), ``inf`` where it misses the disk
    (``inside``: ``|chi| <= r``)."""
    inside = abs(chi) <= r
    late = s_hi >= tcap
    g = max(s_lo, tcap) if late else 2.0 * tcap - s_hi
    return (g if inside else INF), inside, late


@njit(cache=True, error_model="numpy")
def objective(p, theta):
    """``(G, G_valid)`` of the coasting trajectory θ against the evader line in ``p``: the
    :func:`contact_objective` G, and G where it is a capture (inside the r-disk and ``late``),
    ``inf`` elsewhere."""
    chi, s_lo, s_hi, tcap = dilated_terms(p, theta)
    g, inside, late = contact_objective(chi, s_lo, s_hi, tcap, p[P_R])
    return g, (g if (inside and late) else INF)


@njit(cache=True, error_model="numpy")
def cross_terms(p, theta):
    """``(O × W)/|W|``, ``-O·W/|W|²`` and t_θ at thrust heading θ (``W = p - e u_E``)."""
    ox, oy, px, py, tcap = sat_terms(
        p[P_DX], p[P_DY], p[P_VX], p[P_VY], math.cos(theta), math.sin(theta)
    )
    e = p[P_E]
    wx, wy = px - e * p[P_UEX], py - e * p[P_UEY]
    w2 = wx * wx + wy * wy
    return (ox * wy - oy * wx) / math.sqrt(w2), -(ox * wx + oy * wy) / w2, tcap


@njit(cache=True, error_model="numpy")
def illinois(fid, p, a, b, fa, fb, n_iter, xtol):
    """Illinois (safeguarded regula falsi) root of ``fn(fid, ·, p)`` in ``[a, b]`` (``fa``,
    ``fb`` of opposite signs or one of them zero). Stops when the step falls below
    ``xtol (1 + |x|)`` or the bracket closes; the first five steps are always taken."""
    if fa == 0.0 or fb == 0.0:
        return b if fb == 0.0 else a
    x = a
    side = 0.0
    for it in range(n_iter):
        m = b - fb * (b - a) / (fb - fa)
        lo_, hi_ = min(a, b), max(a, b)
        tol_m = xtol * (1.0 + abs(m))
        inside = m > lo_ and m < hi_
        if not inside:
            # A secant point on an end (to within the tolerance) steps half a tolerance
            # inside it, so that a root at that end closes the bracket at once.
            if abs(m - lo_) <= tol_m and hi_ - lo_ > tol_m:
                m = lo_ + 0.5 * tol_m
            elif abs(m - hi_) <= tol_m and hi_ - lo_ > tol_m:
                m = hi_ - 0.5 * tol_m
            else:
                m = 0.5 * (a + b)
        fm = fn(fid, m, p)
        left = (math.copysign(1.0, fm) < 0.0) == (math.copysign(1.0, fa) < 0.0)
        if left:
            a2, fa2, b2 = m, fm, b
            fb2 = 0.5 * fb if side > 0 else fb
        else:
            a2, b2, fb2 = a, m, fm
            fa2 = 0.5 * fa if side < 0 else fa
        tol = xtol * (1.0 + abs(m))
        done = fm == 0.0 or abs(b2 - a2) <= tol or abs(m - x) <= tol
        x, a, b, fa, fb = m, a2, b2, fa2, fb2
        side = 1.0 if left else -1.0
        if done and it >= 4:
            break
    return x


@njit(cache=True, error_model="numpy")
def _finite_or(v, alt):
    return v if not math.isnan(v) else alt


@njit(cache=True, error_model="numpy", inline="always")
def vertex_step(c, h, f0, f1, f2, lo, hi):
    """The vertex of the parabola through ``(c - h, f0), (c, f1), (c + h, f2)`` where it is
    concave (else ``c``), the step at most ``h``, clamped to ``[lo, hi]``."""
    den = f0 - 2.0 * f1 + f2
    st = 0.5 * h * (f0 - f2) / den if den < 0.0 else 0.0
    if not math.isfinite(st):
        st = 0.0
    st = min(max(st, -h), h)
    return min(max(c + st, lo), hi)


@njit(cache=True, error_model="numpy")
def refine_extremum(fid, p, lo, hi, maximize, n_first, n_polish, f_first):
    """Extremum of ``fn(fid, ·, p)`` on ``[lo, hi]``: ``n_first`` equally spaced samples
    (``f_first``: their values where the caller has them, else an empty array), then parabolas
    through 3-point stencils inside the bracket (width shrinking 8-fold). Returns the best point
    seen and its value (NaN counted as the worst): a maximum at an end or a kink is found too."""
    sgn = 1.0 if maximize else -1.0
    best_x = lo
    best_f = -INF
    # Whether best_f is this call's own evaluation at best_x (not a caller's sample): the
    # centre of the next stencil, when it is best_x, is then not evaluated again.
    known = len(f_first) == 0
    step = 1.0 / (n_first - 1)
    for k in range(n_first):
        u = 1.0 if k == n_first - 1 else k * step
        x = lo + (hi - lo) * u
        f = sgn * (f_first[k] if len(f_first) else fn(fid, x, p))
        if math.isnan(f):
            f = -INF
        if k == 0 or f > best_f:
            best_x, best_f = x, f
    h = 0.5 * (hi - lo) / (n_first - 1)
    for _ in range(n_polish):
        c = min(max(best_x, lo + h), hi - h)
        x0, x1, x2 = c - h, c, c + h
        f0 = _finite_or(sgn * fn(fid, x0, p), -INF)
        f1 = best_f if (known and x1 == best_x) else _finite_or(sgn * fn(fid, x1, p), -INF)
        f2 = _finite_or(sgn * fn(fid, x2, p), -INF)
        xv = vertex_step(c, h, f0, f1, f2, lo, hi)
        fv = best_f if (known and xv == best_x) else _finite_or(sgn * fn(fid, xv, p), -INF)
        # The first of the best among (x0, x1, x2, xv, best).
        bx, bf = x0, f0
        if f1 > bf:
            bx, bf = x1, f1
        if f2 > bf:
            bx, bf = x2, f2
        if fv > bf:
            bx, bf = xv, fv
        if best_f > bf:
            bx, bf = best_x, best_f
        else:
            known = True
        best_x, best_f = bx, bf
        h = h / 8.0
    return best_x, sgn * best_f


@njit(cache=True, error_model="numpy")
def local_max(fid, p, x, h, n_iter, h_min):
    """Local maximum near ``x`` by parabolas through 3-point stencils, each centred on the
    previous vertex with a half-width equal to the last step (at most the previous half-width,
    at least ``h_min``). Returns ``(x, ok)``; ``ok`` False where a stencil left the valid set
    or was not concave."""
    ok = True
    for _ in range(n_iter):
        f0 = fn(fid, x - h, p)
        f1 = fn(fid, x, p)
        f2 = fn(fid, x + h, p)
        den = f0 - 2.0 * f1 + f2
        good = math.isfinite(den) and den < 0.0
        ok = ok and good
        st = 0.5 * h * (f0 - f2) / den if good else 0.0
        st = min(max(st, -2.0 * h), 2.0 * h)
        x = x + st
        h = min(max(abs(st), h_min), h)
        if not (ok and abs(st) > h_min):
            break
    return x, ok


@njit(cache=True, error_model="numpy")
def stationary(fid, p, x, dx, f1=NAN):
    """No larger value a little to either side of ``x`` (and the value there; ``f1``: that
    value where the caller knows it)."""
    f0 = fn(fid, x - dx, p)
    if math.isnan(f1):
        f1 = fn(fid, x, p)
    f2 = fn(fid, x + dx, p)
    tol = 1e-13 * abs(f1)
    return (f1 >= f0 - tol) and (f1 >= f2 - tol), f1


@njit(cache=True, error_model="numpy")
def boundary(p, a, b):
    """End of validity of a sequence between ``a`` (valid) and ``b`` (invalid), by Illinois on
    the margin; on the valid side (``a`` where there is no sign change)."""
    fa = fn(F_SEQ_MARGIN, a, p)
    fb = fn(F_SEQ_MARGIN, b, p)
    if not (fa >= 0.0 and fb < 0.0):
        return a
    root = illinois(F_SEQ_MARGIN, p, a, b, fa, fb, 40, 1e-13)
    if fn(F_SEQ_MARGIN, root, p) >= 0.0:
        return root
    return a + (root - a) * (1.0 - 1e-9)
