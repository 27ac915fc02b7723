"""Tangency quartics and the exact first contact of an evader line with the pursuer's reachable
region at point capture (compiled, scaled units).
"""

from __future__ import annotations

import math

from numba import njit

from baselines.nash._closed_form import (
    cap_terms,
    circle_contact,
    wrap,
)
from baselines.nash._constants import (
    F_CROSS,
    INF,
    P_DX,
    P_DY,
    P_E,
    P_R,
    P_UEX,
    P_UEY,
    P_VX,
    P_VY,
    TWO_PI,
)
from baselines.nash._searches import (
    cross_terms,
    illinois,
)
from baselines.numerics import quartic_roots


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
