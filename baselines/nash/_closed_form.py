"""Closed-form pieces of the contact curve Z of one state (compiled, scaled units): eq. (tptp),
the saturated components' quadratics and roots, the support function, the circular arc.
"""

from __future__ import annotations

import math

from numba import njit, vectorize

from baselines.nash._constants import (
    INF,
    PI,
    TWO_PI,
)
from baselines.numerics import quartic_roots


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


@vectorize(cache=True)
def time_to_cap(vx, vy, ux, uy):
    """Eq. (tptp) as a ufunc (scaled): the time to the cap under full thrust along ``u``."""
    return cap_terms(vx, vy, ux, uy)[2]
