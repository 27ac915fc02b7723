"""Sampled branches of the contact curve Z as circular sequences (compiled, scaled units): the
saturated components and the circular arc sampled per state, with their ends and folds, for the
solver's tiers (:mod:`baselines.nash._tiers`).
"""

from __future__ import annotations

import math

from numba import njit

from baselines.nash._closed_form import (
    wrap,
)
from baselines.nash._constants import (
    CERT_TOL,
    F_SEQ_TAU,
    INF,
    NAN,
    NO_SAMPLES,
    P_BR,
    P_DX,
    P_DY,
    P_E,
    P_HI,
    P_KIND,
    P_LO,
    P_PER,
    P_R,
    P_UEX,
    P_UEY,
    P_VX,
    P_VY,
    TWO_PI,
)
from baselines.nash._searches import (
    boundary,
    fn,
    local_max,
    refine_extremum,
    seq_eval,
    seq_param,
    stationary,
    vertex_step,
)
from baselines.nash._tangency import (
    best_tangency,
    first_contact,
)

#
# A block of sequences is a tuple of arrays (rows: sequences, columns: samples):
#   phi (M, L) cosine parameter, br (M, L) branch (0/1 saturated root, ±1 circle intersection),
#   tau, the (M, L), ok (M, L) bool, and per sequence lo, hi (M,), per (M,) bool, kind (M,)
#   (KIND_SAT or KIND_ARC) and length (M,) int.  The branch parameter x of sample φ is
#   ``lo + φ`` on a periodic sequence, else ``lo + (hi - lo)(1 - cos φ)/2``: the square-root
#   behaviour of Z at the ends of a component is smooth in φ.


@njit(cache=True, error_model="numpy")
def set_sequence(p, lo, hi, per, kind):
    p[P_LO] = lo
    p[P_HI] = hi
    p[P_PER] = 1.0 if per else 0.0
    p[P_KIND] = kind


@njit(cache=True, error_model="numpy")
def nb_phi(phi, j, jn, step, per):
    """φ of the neighbour ``jn = j + step`` of sample ``j``, unwrapped across the seam of a
    periodic sequence (``± 2π``), so that the bracket between them is one sampling step."""
    seam = jn < j if step > 0 else jn > j
    if per and seam:
        return phi[jn] + step * TWO_PI
    return phi[jn]


@njit(cache=True, error_model="numpy")
def _refine_top(p, phi, br, tau, ok, n, per, j):
    """Refine the best sample ``j`` of a saturated sequence to the maximum of τ.

    Parabola through it and its neighbours, two polishing steps, a stationarity check; a best
    sample that ends its run is settled by a local parabolic ascent or searched between the
    ends of validity. Returns ``(good, τ, θE, x)``: ``good`` False where the refined point
    cannot be trusted (a run end, a plateau, a failed check)."""
    jm = (j - 1) % n
    jp = (j + 1) % n
    same_m = br[jm] == br[j]
    same_p = br[jp] == br[j]
    x0 = nb_phi(phi, j, jm, -1, per)
    x1 = phi[j]
    x2 = nb_phi(phi, j, jp, 1, per)
    f0, f1, f2 = tau[jm], tau[j], tau[jp]
    interior = same_m and same_p and ok[jm] and ok[jp] and x0 != x1 and x2 != x1
    tol = 1e-12 * (1.0 + abs(f1))
    # Two equal neighbours: a flat stretch (a pursuer on its cap coasting for a range of
    # headings). One tie (a symmetric pair around the maximum) is fine for the parabola.
    plateau = abs(f0 - f1) <= tol and abs(f2 - f1) <= tol
    ok_here = interior and not plateau
    p[P_BR] = br[j]
    # A best sample that ends its run (the next sample is invalid): the maximum can lie between
    # it and the end of validity; a lone valid sample (a component narrower than two grid
    # steps) is searched between both ends of validity.
    valid_m = same_m and ok[jm]
    valid_p = same_p and ok[jp]
    run_end = (valid_m != valid_p) or (not valid_m and not valid_p and same_m and same_p)
    if not run_end:
        num = (x1 - x0) ** 2 * (f1 - f2) - (x1 - x2) ** 2 * (f1 - f0)
        den = (x1 - x0) * (f1 - f2) - (x1 - x2) * (f1 - f0)
        xv = x1 - 0.5 * num / den if den != 0.0 else NAN
        lo, hi = min(x0, x2), max(x0, x2)
        xv = min(max(xv, lo), hi) if math.isfinite(xv) else x1
        h = 0.05 * (hi - lo)
        for _ in range(2):
            c = min(max(xv, lo + h), hi - h)
            g0 = fn(F_SEQ_TAU, c - h, p)
            g1 = fn(F_SEQ_TAU, c, p)
            g2 = fn(F_SEQ_TAU, c + h, p)
            xv = vertex_step(c, h, g0, g1, g2, lo, hi)
            h = h * 0.02
        at = seq_eval(p, xv, br[j])
        is_stat, _ = stationary(F_SEQ_TAU, p, xv, 1e-6 * (hi - lo), at[0] if at[2] else -INF)
    else:
        # Most such maxima are smooth and within a grid step of the sample (a narrow component,
        # typical of a slow evader): a local parabolic ascent settles them.
        gap = min(abs(x1 - x0), abs(x2 - x1))
        xa, ok_a = local_max(F_SEQ_TAU, p, x1, 0.25 * gap, 8, 1e-7)
        at = seq_eval(p, xa, br[j])
        stat_a, fa1 = stationary(F_SEQ_TAU, p, xa, 1e-6 * gap, at[0] if at[2] else -INF)
        if ok_a and stat_a and fa1 >= f1:
            xv = xa
            is_stat = True
            ok_here = True
        else:
            end_m = x0 if valid_m else boundary(p, x1, x0 if same_m else x1)
            end_p = x2 if valid_p else boundary(p, x1, x2 if same_p else x1)
            end = end_p if valid_m else end_m
            lo_k, hi_k = min(end_m, end_p), max(end_m, end_p)
            span = hi_k - lo_k
            xk, _ = refine_extremum(F_SEQ_TAU, p, lo_k, hi_k, True, 9, 4, NO_SAMPLES)
            at = seq_eval(p, xk, br[j])
            stat_k, _ = stationary(F_SEQ_TAU, p, xk, 1e-6 * span, at[0] if at[2] else -INF)
            if not valid_m and not valid_p:
                interior_k = xk - lo_k > 1e-6 * span and hi_k - xk > 1e-6 * span
            else:
                interior_k = abs(xk - end) > 1e-6 * span
            xv = xk
            is_stat = stat_k and interior_k
            ok_here = True
    tau_r, the_r, ok_r, x_r = at  # seq_eval at xv, made with its stationarity check
    good = ok_here and ok_r and is_stat and tau_r >= f1
    return good, tau_r, the_r, x_r


@njit(cache=True, error_model="numpy")
def top_fast(p, sq, n_seq, have_the, tmax, tan, roots):
    """Highest point of Z: ``(τ, θE, θP, case, exact)`` (``τ = -inf`` where Z is empty).

    The best saturated sample is refined (:func:`_refine_top`); ``exact`` is False where that
    cannot be trusted, and the caller then falls back on the full search. Valid tangency roots
    (needed only where the saturated maximum is below t_max) compete exactly.
    """
    phi, br, tau, the, ok, lo, hi, per, kind, length = sq
    top_val = -INF
    top_the = 0.0
    top_thp = 0.0
    top_case = 2
    exact = True
    # Best sample of each sequence, then of the state.
    best = -INF
    for s in range(n_seq):
        jb = 0
        vb = -INF
        for j in range(length[s]):
            v = tau[s, j] if ok[s, j] else -INF
            if v > vb:
                vb, jb = v, j
        if vb > best:
            best = vb
    for s in range(n_seq):
        n = length[s]
        jb = 0
        vb = -INF
        for j in range(n):
            v = tau[s, j] if ok[s, j] else -INF
            if v > vb:
                vb, jb = v, j
        if not (math.isfinite(vb) and vb == best and vb > top_val):
            continue
        set_sequence(p, lo[s], hi[s], per[s], kind[s])
        good, tau_r, the_r, x_r = _refine_top(p, phi[s], br[s], tau[s], ok[s], n, per[s], jb)
        val = tau_r if good else tau[s, jb]
        if val > top_val:
            top_val = val
            if good:
                top_the = the_r
                top_thp = x_r
            else:
                top_the = the[s, jb] if have_the else seq_eval(p, phi[s, jb], br[s, jb])[1]
                top_thp = seq_param(p, phi[s, jb])
            exact = good
    if not (top_val > tmax * (1.0 + 1e-9)):
        tv, t_the, t_thp = best_tangency(
            p[P_DX], p[P_DY], p[P_VX], p[P_VY], p[P_E], p[P_R], tmax, roots
        )
        if tv >= top_val:
            top_val = tv
            top_the = t_the
            top_thp = t_thp
            top_case = 1
            exact = True
    return top_val, top_the, wrap(top_thp), top_case, exact


@njit(cache=True, error_model="numpy")
def certify(p, tmax, sq, n_seq, have_the, comps, n_comp, n_samp, tan, roots):
    """Top of Z and its certificate: V <= max τ over Z, so if the top point's evader line meets
    nothing earlier, V is that maximum. Its own contact is skipped (saturated tops) or found
    exactly (tangencies). Returns ``(V, θE, θP, case, certified)``."""
    top_val, top_the, top_thp, top_case, exact = top_fast(p, sq, n_seq, have_the, tmax, tan, roots)
    c_th, c_o, c_p, c_tcap, c_per = comps
    p[P_UEX] = math.cos(top_the)
    p[P_UEY] = math.sin(top_the)
    skip_tau = top_val if top_case == 2 else -1.0
    t_c, case_c, thp_c = first_contact(
        p,
        tmax,
        c_th,
        c_o,
        c_p,
        c_tcap,
        c_per,
        n_comp,
        n_samp,
        top_thp,
        skip_tau,
        top_val,
        roots,
    )
    if top_case == 2:
        t_c = min(t_c, top_val)
    cert = exact and math.isfinite(top_val) and abs(t_c - top_val) <= CERT_TOL * top_val + 1e-14
    value = top_val if cert else -INF
    if top_case == 2:
        return value, top_the, top_thp, 2, cert
    return value, top_the, thp_c, case_c, cert
