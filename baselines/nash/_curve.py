"""The contact curve's closed forms, its 1-D functions and the exact first contact of a line.

Compiled (``numba``) scalar functions of one state in scaled units (``ā_P = v̄_P = 1``; lengths
``v̄P²/āP``, times ``v̄P/āP``). The state is ``d = xP - xE`` and ``v = vP`` (scaled), ``e =
v̄E/v̄P`` and the capture radius ``r``. Every 1-D search (Illinois, parabolic refinement, local
ascent, golden section) takes a function id (``F_*``) and a parameter vector ``p``
(:data:`P_LEN` floats: the state, then what the function needs), so one copy of each root
finder serves every function of the contact curve. See :mod:`baselines.nash` for the algorithm.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, vectorize

from baselines.numerics import quartic_roots

PI = math.pi
TWO_PI = 2.0 * math.pi
INF = math.inf
NAN = math.nan

# Coarse thrust-heading grid that locates the saturated components of Z (uniform, offset so
# that no grid heading is exactly along an axis of a symmetric state).
N_COARSE = 40
# The coarse grid of the full search's second try at a state where the first found no contact.
N_COARSE_RETRY = 1440
# Samples per saturated component (cosine-clustered towards its ends).
N_SAT = 24
# Uniform heading grid of the cheap first tier.
N_UNIFORM = 48
# Extra samples per component for the headings perpendicular to a (nearly) capped velocity, and
# the margin 1 - |v|²/v̄P² under which a pursuer counts as nearly capped.
N_KINK = 14
NEAR_CAP = 1e-2
# Samples (in τ) per interval between consecutive tangency roots, on the circular arc.
N_ARC = 24
# Offset (rad) on both sides of a fold at which the envelope is evaluated.
FOLD_EPS = 1e-9
# Relative slack of the "first contact is the top point itself" certificate.
CERT_TOL = 1e-10

_UNI_STEP = TWO_PI / N_UNIFORM
UNI_TH = -PI + _UNI_STEP * (np.arange(N_UNIFORM) + 0.5)
UNI_COS = np.cos(UNI_TH)
UNI_SIN = np.sin(UNI_TH)
UNI_PHI = UNI_TH - UNI_TH[0]
_KINK_OFFS = np.array([0.0, 1.0, -1.0, 3.0, -3.0, 10.0, -10.0])
_U_OPEN = 0.5 * (1.0 - np.cos(np.pi * np.arange(N_SAT) / (N_SAT - 1)))
_U_PER = np.arange(N_SAT) / N_SAT
_ARC_PHI = np.linspace(0.0, np.pi, N_ARC)
_ARC_PHI[0], _ARC_PHI[-1] = 2e-6, np.pi - 2e-6
_ARC_U = 0.5 * (1.0 - np.cos(_ARC_PHI))
# The refinements' "no precomputed samples" argument.
NO_SAMPLES = np.zeros(0)

# Parameter vector of the 1-D functions: the state, then what the function needs.
P_DX, P_DY, P_VX, P_VY, P_E, P_R = 0, 1, 2, 3, 4, 5
P_LO, P_HI, P_PER, P_BR, P_REF, P_UEX, P_UEY, P_KIND = 6, 7, 8, 9, 10, 11, 12, 13
P_LEN = 14
# Function ids.
F_SUPPORT = 0  # θ -> min over τ >= t_θ of the quadratic (t2t)
F_SEQ_TAU = 1  # φ -> τ of a saturated sequence's branch, -inf where invalid
F_SEQ_THE = 2  # φ -> wrap(θE - ref) on a sequence (saturated or arc), NaN where invalid
F_SEQ_MARGIN = 3  # φ -> validity margin on a sequence
F_CROSS = 4  # θ -> (O × W)/|W| of the line (u_E) against the trajectory θ
F_CHI = 5  # θ -> signed miss distance chi of the coasting trajectory θ from the evader line
F_ABS_CHI = 6  # θ -> |chi|
F_R_MARGIN = 7  # θ -> r - |chi|
F_OBJECTIVE = 8  # θ -> capture time of the coasting trajectory θ (dilated; inf where it misses)
KIND_SAT = 0.0
KIND_ARC = 1.0


# --------------------------------------------------------------------------------------------
# Closed-form pieces
# --------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def wrap(a):
    """Angle to (-π, π]."""
    return PI - (PI - a) % TWO_PI


@njit(cache=True, error_model="numpy")
def cap_spare(vx, vy):
    """``max(1 - |v|², 0)``: the per-velocity term of eq. (tptp) (scaled)."""
    return max(1.0 - (vx * vx + vy * vy), 0.0)


@njit(cache=True, error_model="numpy")
def cap_time(s, spare):
    """Eq. (tptp), scaled: ``(S, t_θ)`` from ``s = v·u`` and :func:`cap_spare`.

    ``S = sqrt(1 - (v × u)²) = sqrt(spare + s²)`` and ``t_θ = S - s``, computed as
    ``spare / (S + s)`` when ``s > 0``: no cancellation on or near the cap.
    """
    big_s = math.sqrt(spare + s * s)
    if s > 0.0:
        return big_s, spare / max(big_s + s, 1e-300)
    return big_s, big_s - s


@njit(cache=True, error_model="numpy")
def cap_terms(vx, vy, ux, uy):
    """``(w, S, t_θ)`` of eq. (tptp) for the velocity v and the thrust direction u."""
    s = vx * ux + vy * uy
    w = vx * uy - vy * ux
    big_s, tcap = cap_time(s, cap_spare(vx, vy))
    return w, big_s, tcap


@njit(cache=True, error_model="numpy")
def sat_terms(dx, dy, vx, vy, ux, uy):
    """Saturated motion along u, eq. (pq): ``(O, p, t_θ)`` with ``O = d - (t_θ²/2) u`` and
    ``p = v + t_θ u`` (``|p| = 1``); after the cap the pursuer is at ``O + p τ`` relative to xE."""
    w, big_s, tcap = cap_terms(vx, vy, ux, uy)
    half = 0.5 * tcap * tcap
    return dx - half * ux, dy - half * uy, big_s * ux + w * uy, big_s * uy - w * ux, tcap


@njit(cache=True, error_model="numpy")
def sat_quadratic(ox, oy, px, py, e, r):
    """Coefficients ``(b, c)`` of eq. (t2t) ``(1 - e²) τ² + 2 b τ + c = 0`` against E's circle
    shrunk by the capture radius: ``|O + p τ| = e τ - r``, i.e. ``b = O·p + e r``,
    ``c = |O|² - r²`` (``r = 0``: the paper's equation). Its stationary points in θ are those of
    the contact curve of the region dilated by r (module docstring of :mod:`baselines.nash`)."""
    return ox * px + oy * py + e * r, ox * ox + oy * oy - r * r


@njit(cache=True, error_model="numpy")
def sat_floor(tcap, e, r):
    """The earliest time a saturated root counts: the cap time, and with a radius the time
    ``r / e`` at which E's shrunk circle has a positive radius."""
    return max(tcap, r / e) if r > 0.0 else tcap


@njit(cache=True, error_model="numpy")
def sat_roots(ox, oy, px, py, tcap, e, r):
    """Both roots of :func:`sat_quadratic` and their validity (real, positive, not before
    :func:`sat_floor`): ``(hi, lo, ok_hi, ok_lo, disc)``."""
    a2 = 1.0 - e * e
    b, c = sat_quadratic(ox, oy, px, py, e, r)
    disc = b * b - a2 * c
    sq = math.sqrt(max(disc, 0.0))
    hi = (sq - b) / a2
    lo = c / (a2 * hi) if hi > 0.0 else -1.0
    real = disc >= 0.0 and hi > 0.0
    low = sat_floor(tcap, e, r)
    return hi, lo, real and hi >= low, real and lo >= low and lo > 0.0, disc


@njit(cache=True, error_model="numpy")
def support(dx, dy, vx, vy, e, r, theta):
    """``min over τ >= t_θ`` (:func:`sat_floor`) of :func:`sat_quadratic`: ``<= 0`` where θ has
    saturated contacts."""
    ox, oy, px, py, tcap = sat_terms(dx, dy, vx, vy, math.cos(theta), math.sin(theta))
    a2 = 1.0 - e * e
    b, c = sat_quadratic(ox, oy, px, py, e, r)
    tt = max(-b / a2, sat_floor(tcap, e, r))
    return (a2 * tt + 2.0 * b) * tt + c


@njit(cache=True, error_model="numpy")
def sat_at(dx, dy, vx, vy, e, r, theta, branch):
    """``(τ, θE, valid)`` of the saturated branch (0: larger root, 1: smaller) at θ."""
    ox, oy, px, py, tcap = sat_terms(dx, dy, vx, vy, math.cos(theta), math.sin(theta))
    hi, lo, ok_hi, ok_lo, _ = sat_roots(ox, oy, px, py, tcap, e, r)
    if branch == 0:
        tau, ok = hi, ok_hi
    else:
        tau, ok = lo, ok_lo
    return tau, math.atan2(oy + py * tau, ox + px * tau), ok


@njit(cache=True, error_model="numpy")
def sat_tau(dx, dy, vx, vy, e, r, theta, branch):
    """``(τ, valid)`` of the saturated branch at θ (:func:`sat_at` without the heading)."""
    ox, oy, px, py, tcap = sat_terms(dx, dy, vx, vy, math.cos(theta), math.sin(theta))
    hi, lo, ok_hi, ok_lo, _ = sat_roots(ox, oy, px, py, tcap, e, r)
    if branch == 0:
        return hi, ok_hi
    return lo, ok_lo


@njit(cache=True, error_model="numpy")
def sat_margin(dx, dy, vx, vy, e, r, theta, branch):
    """A continuous margin (``>= 0`` where valid) of the saturated branch: the scaled
    discriminant of eq. (t2t) and the scaled excess of the root over :func:`sat_floor`."""
    ox, oy, px, py, tcap = sat_terms(dx, dy, vx, vy, math.cos(theta), math.sin(theta))
    hi, lo, _, _, disc = sat_roots(ox, oy, px, py, tcap, e, r)
    b, c = sat_quadratic(ox, oy, px, py, e, r)
    disc_n = disc / (b * b + (1.0 - e * e) * abs(c) + 1e-300)
    tau = hi if branch == 0 else lo
    low = sat_floor(tcap, e, r)
    late = (tau - low) / (abs(tau) + low + 1e-300)
    if disc < 0.0:
        return disc_n
    return min(disc_n, late)


@njit(cache=True, error_model="numpy")
def circle_points(dx, dy, vx, vy, e, r, tau, sign):
    """A point of the circular-arc part of Z at time τ: the intersection ``sign = ±1`` of E's
    circle (centre 0, radius e τ) with eq. (cp)'s (centre ``d + v τ``, radius ``τ²/2 + r``).

    Returns ``(θE, valid, margin)``: the evader heading of the point, whether the circles meet
    and the contact direction is unsaturated at τ, and a continuous margin of that condition.
    """
    cx = dx + vx * tau
    cy = dy + vy * tau
    dist = math.hypot(cx, cy)
    rp = 0.5 * tau * tau + r
    re = e * tau
    safe = dist if dist > 0.0 else 1.0
    along = (dist * dist + re * re - rp * rp) / (2.0 * safe)
    h2 = re * re - along * along
    h = math.sqrt(max(h2, 0.0)) * sign
    ux, uy = cx / safe, cy / safe
    mx = along * ux - h * uy
    my = along * uy + h * ux
    qx, qy = mx - cx, my - cy
    qn = math.hypot(qx, qy)
    if not qn > 0.0:
        qn = 1.0
    _, _, tcap = cap_terms(vx, vy, qx / qn, qy / qn)
    valid = h2 >= 0.0 and dist > 0.0 and tcap >= tau * (1.0 - 1e-12)
    margin = min(h2 / (re * re + 1e-300), (tcap - tau) / (tcap + tau + 1e-300))
    return math.atan2(my, mx), valid, margin


@njit(cache=True, error_model="numpy")
def circle_contact(dx, dy, vx, vy, wx, wy, r, tmax, roots):
    """First contact of an evader line with the unsaturated (circular) arc dilated by ``r``.

    The roots of ``|D + w s| = s²/2 + r`` (``D = -d``, ``w = e u_E - v``: a quartic) up to
    ``tmax`` at which the contact direction from ``c(s)`` is still unsaturated. Returns
    ``(t, θP)``: the earliest such root (``inf`` if none) and the thrust heading of that contact.
    ``roots``: scratch of length 4.
    """
    quartic_roots(
        dx * dx + dy * dy - r * r,
        -2.0 * (dx * wx + dy * wy),
        wx * wx + wy * wy - r,
        0.0,
        tmax * (1.0 + 1e-9),
        roots,
    )
    best = INF
    jx = -dx
    jy = -dy
    first = True
    for k in range(4):
        s = roots[k]
        nan = math.isnan(s)
        if nan:
            s = 0.0
        relx = -dx + wx * s
        rely = -dy + wy * s
        rn = math.hypot(relx, rely)
        if not rn > 0.0:
            rn = 1.0
        _, _, tc = cap_terms(vx, vy, relx / rn, rely / rn)
        val = s if (not nan and tc >= s * (1.0 - 1e-12)) else INF
        if first or val < best:
            best = val
            jx, jy = relx, rely
            first = False
    return best, math.atan2(jy, jx)


# --------------------------------------------------------------------------------------------
# 1-D functions of the contact curve and the searches over them
# --------------------------------------------------------------------------------------------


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
    chi, s_lo, s_hi, tcap = dilated_terms(p, x)
    if fid == F_CHI:
        return chi
    if fid == F_ABS_CHI:
        return abs(chi)
    if fid == F_R_MARGIN:
        return p[P_R] - abs(chi)
    g, _, _ = contact_objective(chi, s_lo, s_hi, tcap, p[P_R])
    return g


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


@njit(cache=True, error_model="numpy")
def refine_extremum(fid, p, lo, hi, maximize, n_first, n_polish, f_first):
    """Extremum of ``fn(fid, ·, p)`` on ``[lo, hi]``: ``n_first`` equally spaced samples
    (``f_first``: their values where the caller has them, else an empty array), then parabolas
    through 3-point stencils inside the bracket (width shrinking 8-fold). Returns the best point
    seen and its value (NaN counted as the worst): a maximum at an end or a kink is found too."""
    sgn = 1.0 if maximize else -1.0
    best_x = lo
    best_f = -INF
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
        f1 = _finite_or(sgn * fn(fid, x1, p), -INF)
        f2 = _finite_or(sgn * fn(fid, x2, p), -INF)
        den = f0 - 2.0 * f1 + f2
        st = 0.5 * h * (f0 - f2) / den if den < 0.0 else 0.0
        if not math.isfinite(st):
            st = 0.0
        st = min(max(st, -h), h)
        xv = min(max(c + st, lo), hi)
        fv = _finite_or(sgn * fn(fid, xv, p), -INF)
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
def stationary(fid, p, x, dx):
    """No larger value a little to either side of ``x`` (and the value there)."""
    f0 = fn(fid, x - dx, p)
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


# --------------------------------------------------------------------------------------------
# Tangency quartics and the exact first contact of evader lines
# --------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def _tangency_root(dx, dy, vx, vy, e, r, sig, rt):
    """Validity of a root ``rt`` of Γσ and what its headings are made of: ``(ok, cx, cy,
    evader_inward, pursuer_inward)`` (the centre ``c = d + v t`` relative to xE and whether each
    heading points along ``-c`` or ``c``)."""
    t = 0.0 if math.isnan(rt) else rt
    cx = dx + vx * t
    cy = dy + vy * t
    # Internal (σ = -1): E inside P (far side of E's circle) or P inside E. External: the point
    # of E's circle towards c, reached from c inwards.
    int_in = 0.5 * t * t + r >= e * t
    if sig < 0:
        e_in = int_in
        p_in = int_in
    else:
        e_in = False
        p_in = True
    cn = math.hypot(cx, cy)
    sgn = (-1.0 if p_in else 1.0) / (cn if cn > 0.0 else 1.0)
    ux = sgn * cx if cn > 0.0 else (-1.0 if p_in else 1.0)
    uy = sgn * cy
    _, _, tcap = cap_terms(vx, vy, ux, uy)
    ok = (not math.isnan(rt)) and tcap >= t * (1.0 - 1e-12) and t > 0.0
    return ok, cx, cy, e_in, p_in


@njit(cache=True, error_model="numpy")
def _heading(cx, cy, inward):
    return math.atan2(-cy, -cx) if inward else math.atan2(cy, cx)


@njit(cache=True, error_model="numpy")
def _tangency_quartic(dx, dy, vx, vy, e, r, tmax, sig, roots):
    d2 = dx * dx + dy * dy
    dv = dx * vx + dy * vy
    v2 = vx * vx + vy * vy
    quartic_roots(
        d2 - r * r,
        2.0 * dv - 2.0 * sig * e * r,
        v2 - e * e - r,
        -sig * e,
        tmax * (1.0 + 1e-9),
        roots,
    )


@njit(cache=True, error_model="numpy")
def tangency(dx, dy, vx, vy, e, r, tmax, tan_t, tan_the, tan_thp, tan_ok, roots):
    """Roots in (0, t_max] of ``Γσ(t) = |d + v t|² - (t²/2 + σ e t + r)²`` (σ = -1: eq. (queq),
    internal; σ = +1: external) and their tangency points, into the length-8 arrays."""
    for half in range(2):
        sig = -1.0 if half == 0 else 1.0
        _tangency_quartic(dx, dy, vx, vy, e, r, tmax, sig, roots)
        for k in range(4):
            q = 4 * half + k
            ok, cx, cy, e_in, p_in = _tangency_root(dx, dy, vx, vy, e, r, sig, roots[k])
            tan_t[q] = roots[k]
            tan_the[q] = _heading(cx, cy, e_in)
            tan_thp[q] = _heading(cx, cy, p_in)
            tan_ok[q] = ok


@njit(cache=True, error_model="numpy")
def best_tangency(dx, dy, vx, vy, e, r, tmax, roots):
    """The latest valid tangency root and its headings: ``(t, θE, θP)`` (``t = -inf`` if none)."""
    best = -INF
    b_sig = 0.0
    b_rt = 0.0
    for half in range(2):
        sig = -1.0 if half == 0 else 1.0
        _tangency_quartic(dx, dy, vx, vy, e, r, tmax, sig, roots)
        for k in range(4):
            rt = roots[k]
            if math.isnan(rt) or not rt > best:
                continue
            if _tangency_root(dx, dy, vx, vy, e, r, sig, rt)[0]:
                best, b_sig, b_rt = rt, sig, rt
    if best == -INF:
        return best, 0.0, 0.0
    _, cx, cy, e_in, p_in = _tangency_root(dx, dy, vx, vy, e, r, b_sig, b_rt)
    return best, _heading(cx, cy, e_in), _heading(cx, cy, p_in)


@njit(cache=True, error_model="numpy")
def sat_contact(p, c_th, c_o, c_p, c_tcap, c_per, n_comp, n_samp, skip_thp, skip_tau, below, stop):
    """First meeting of the evader line ``(p[P_UEX], p[P_UEY])`` with a saturated trajectory.

    The relative motion ``O + (p - e u_E) s`` passes through 0 (at ``s = -O·W/|W|²``, valid
    when ``s >= t_θ``) where ``O × W`` vanishes: its sign changes over the samples of the
    components bracket the meetings, refined by Illinois. A bracket within a sample step and 1%
    in time of ``(skip_thp, skip_tau)`` is skipped (the top point's own contact; ``skip_tau <
    0``: none), and one estimated later than ``1.05 below`` is not refined. The search ends at
    the first meeting earlier than ``stop`` (a caller that only needs to know whether the line
    lasts until ``stop``). Returns ``(t, θP)`` (``inf`` if none).
    """
    e = p[P_E]
    uex, uey = p[P_UEX], p[P_UEY]
    best_t = INF
    best_th = 0.0
    on_tol = 1e-13 * (1.0 - e)
    for ci in range(n_comp):
        per = c_per[ci]
        # O × W unnormalised (its signs are those of (O × W)/|W|, and 1 - e <= |W| <= 1 + e).
        ox0, oy0 = c_o[ci, 0, 0], c_o[ci, 0, 1]
        wx0, wy0 = c_p[ci, 0, 0] - e * uex, c_p[ci, 0, 1] - e * uey
        cr0 = ox0 * wy0 - oy0 * wx0
        oxk, oyk, wxk, wyk, cr = ox0, oy0, wx0, wy0, cr0
        for k in range(n_samp):
            last = k + 1 >= n_samp
            kn = 0 if last else k + 1
            if last:
                oxn, oyn, wxn, wyn, crn = ox0, oy0, wx0, wy0, cr0
            else:
                oxn, oyn = c_o[ci, kn, 0], c_o[ci, kn, 1]
                wxn, wyn = c_p[ci, kn, 0] - e * uex, c_p[ci, kn, 1] - e * uey
                crn = oxn * wyn - oyn * wxn
            change = (cr == 0.0 or cr * crn < 0.0) and (per or not last)
            # Samples on the line itself (|O × Ŵ| at rounding level): a flat stretch of Z, e.g.
            # the forward headings of a pursuer on its cap, which all coast along one line.
            on_line = abs(cr) <= on_tol * (abs(oxk) + abs(oyk) + 1.0)
            if change or on_line:
                a = c_th[ci, k]
                b = c_th[ci, kn] + TWO_PI if last else c_th[ci, kn]
                w2a = wxk * wxk + wyk * wyk
                sv_a = -(oxk * wxk + oyk * wyk) / w2a
                w2b = wxn * wxn + wyn * wyn
                fb = crn / math.sqrt(w2b)
                sv_b = -(oxn * wxn + oyn * wyn) / w2b
                fa = 0.0 if on_line else cr / math.sqrt(w2a)
                lam = fa / (fa - fb) if fa != fb else 0.0
                if math.isnan(lam) or lam < 0.0:
                    lam = 0.0
                elif lam > 1.0:
                    lam = 1.0
                s_est = sv_a + lam * (sv_b - sv_a)
                th_est = a + lam * (b - a)
                # A meeting counts only after the cap time (s >= t_θ): brackets clearly before
                # it at both ends are dropped.
                keep = s_est > 0.0 and not (
                    sv_a < 0.9 * c_tcap[ci, k] and sv_b < 0.9 * c_tcap[ci, kn]
                )
                if keep and skip_tau >= 0.0:
                    near = (
                        abs(wrap(th_est - skip_thp)) <= (b - a) + 1e-12
                        and abs(s_est - skip_tau) <= 1e-2 * skip_tau
                    )
                    keep = not near
                keep = keep and s_est <= 1.05 * below + 1e-12
                if keep:
                    root = illinois(F_CROSS, p, a, b, fa, fb, 60, 1e-13)
                    _, s_r, tcap_r = cross_terms(p, root)
                    # Ties: the last bracket wins, as a scatter of the batched search would.
                    if s_r > 0.0 and s_r >= tcap_r * (1.0 - 1e-12) and s_r <= best_t:
                        best_t = s_r
                        best_th = wrap(root)
                        if best_t < stop:
                            return best_t, best_th
            oxk, oyk, wxk, wyk, cr = oxn, oyn, wxn, wyn, crn
    return best_t, best_th


@njit(cache=True, error_model="numpy")
def first_contact(
    p,
    tmax,
    c_th,
    c_o,
    c_p,
    c_tcap,
    c_per,
    n_comp,
    n_samp,
    skip_thp,
    skip_tau,
    below,
    roots,
    stop=-INF,
):
    """First time the evader line ``(p[P_UEX], p[P_UEY])`` is captured: ``(T, case, θP)``
    (``inf`` if none; case 1 on the circular arc, 2 on a saturated trajectory). With ``stop``:
    any time earlier than ``stop`` once one is found (the line does not last until ``stop``)."""
    e = p[P_E]
    dx, dy, vx, vy = p[P_DX], p[P_DY], p[P_VX], p[P_VY]
    wx, wy = e * p[P_UEX] - vx, e * p[P_UEY] - vy
    t_circ, thp_circ = circle_contact(dx, dy, vx, vy, wx, wy, p[P_R], tmax, roots)
    if t_circ < stop:
        return t_circ, 1, thp_circ
    t_sat, thp_sat = sat_contact(
        p, c_th, c_o, c_p, c_tcap, c_per, n_comp, n_samp, skip_thp, skip_tau, below, stop
    )
    if t_sat < t_circ:
        return t_sat, 2, thp_sat
    return t_circ, 1, thp_circ


# --------------------------------------------------------------------------------------------
# The first contact of an evader line with the region dilated by the capture radius r > 0
# --------------------------------------------------------------------------------------------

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
_EVADER_GRID = -PI + (TWO_PI / N_EVADER_GRID) * (np.arange(N_EVADER_GRID) + 0.5)
_ZOOM_OFFS = np.linspace(-1.0, 1.0, 9)
_GOLD = 0.5 * (math.sqrt(5.0) - 1.0)


@njit(cache=True, error_model="numpy")
def thrust_grid(p, grid):
    """The thrust headings the dilated first contact scans, sorted, with their cyclic
    neighbours and the saturated terms there, into ``grid`` (``(9, N_GRID)``: θ, θ_prev, θ_next,
    Ox, Oy, px, py, t_θ). Uniform headings, and extra ones round the two perpendiculars to v:
    near the cap t_θ changes fast there (on the cap it has a kink, with a plateau of identical
    coasting trajectories on the outward side), at ψ⊥ + w {0, ±1, ±3, ±10},
    ``w = sqrt(1 - |v|²)`` clipped to ``[1e-4, step/4]``."""
    dx, dy, vx, vy = p[0], p[1], p[2], p[3]
    step = TWO_PI / N_DILATED
    w = min(max(math.sqrt(cap_spare(vx, vy)), 1e-4), 0.25 * step)
    psi = math.atan2(vy, vx)
    th = grid[0]
    for k in range(N_DILATED):
        th[k] = _BASE[k]
    q = N_DILATED
    for side in range(2):
        perp = psi + (0.5 * PI if side == 0 else -0.5 * PI)
        for o in range(7):
            th[q] = wrap(perp + w * _KINK_OFFS[o])
            q += 1
    th[:] = np.sort(th)
    n = N_GRID
    for k in range(n):
        grid[1, k] = th[k - 1] - TWO_PI if k == 0 else th[k - 1]
        grid[2, k] = th[0] + TWO_PI if k == n - 1 else th[k + 1]
        ox, oy, px, py, tcap = sat_terms(dx, dy, vx, vy, math.cos(th[k]), math.sin(th[k]))
        grid[3, k] = ox
        grid[4, k] = oy
        grid[5, k] = px
        grid[6, k] = py
        grid[7, k] = tcap


@njit(cache=True, error_model="numpy")
def golden_min(fid, p, lo, hi, n_iter):
    """Golden-section minimum of ``fn(fid, ·, p)`` on ``[lo, hi]``: ``(x, f)``, the best point
    evaluated (a minimum at a kink or at an end of the bracket is found too)."""
    x1 = hi - _GOLD * (hi - lo)
    x2 = lo + _GOLD * (hi - lo)
    f1 = fn(fid, x1, p)
    f2 = fn(fid, x2, p)
    for _ in range(n_iter):
        if f1 <= f2:
            hi = x2
            xn = hi - _GOLD * (hi - lo)
            fnew = fn(fid, xn, p)
            x2, f2, x1, f1 = x1, f1, xn, fnew
        else:
            lo = x1
            xn = lo + _GOLD * (hi - lo)
            fnew = fn(fid, xn, p)
            x2, f2, x1, f1 = xn, fnew, x2, f2
    if f1 <= f2:
        return x1, f1
    return x2, f2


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
def _objective_valid(p, theta):
    chi, s_lo, s_hi, tcap = dilated_terms(p, theta)
    g, inside, late = contact_objective(chi, s_lo, s_hi, tcap, p[P_R])
    return g if (inside and late) else INF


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
    chi, g, inside = work[0], work[1], work[2]
    n = N_GRID
    best_t = INF
    best_th = th[0]
    for k in range(n):
        c, s_lo, s_hi = entry_exit(grid[3, k], grid[4, k], grid[5, k], grid[6, k], e, r, uex, uey)
        gk, ins, late = contact_objective(c, s_lo, s_hi, grid[7, k], r)
        chi[k] = c
        g[k] = gk
        inside[k] = 1.0 if ins else 0.0
        if ins and late and gk < best_t:
            best_t = gk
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
            x, _ = golden_min(F_OBJECTIVE, p, lo, hi, GOLDEN_ITER)
            f = _objective_valid(p, x)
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
            x, _ = golden_min(F_OBJECTIVE, p, lo, hi, GOLDEN_ITER)
            f = _objective_valid(p, x)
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


@vectorize(cache=True)
def time_to_cap(vx, vy, ux, uy):
    """Eq. (tptp) as a ufunc (scaled): the time to the cap under full thrust along ``u``."""
    return cap_terms(vx, vy, ux, uy)[2]
