"""The exact straight-line game of the capped double integrator (compiled).

Against an evader that keeps one velocity ``w`` (``|w| <= v̄E``), the earliest time the pursuer
(thrust ``|u| <= āP``, speed ``|v| <= v̄P``) can be within ``r`` of it, and the evader's best
line: the straight-line value ``V_sl(x) = max over w of T(w)``. The paper's solution
(:func:`baselines.nash.solve`) bounds the pursuer by "full thrust along one heading, then coast"
trajectories; that is exact until the pursuer reaches its cap, and late beyond it: a pursuer that
keeps thrusting on its cap and turns gets there sooner. ``docs/straight_line.md`` derives what
follows; in short:

* **Support function.** The positions the pursuer can reach at ``T`` form a convex set ``R(T)``;
  its support in a direction ``d`` is ``xP·d + h(d, T)``, ``h = max ∫ d·v dt``. In the frame of
  ``d`` (``v0 = (a0, b0)``, ``b0 >= 0`` by symmetry; units ``āP = v̄P = 1``) the maximiser is
  (Pontryagin with the state constraint, costate ``λ(t) = (cx - t, c)``):

  1. ``T <= t_h = sqrt(1 - b0²) - a0``: full thrust along ``d`` (the cap is not reached);
  2. a free arc on the linear tangent law ``u ∝ (cx - t, c)`` (its velocity a catenary in closed
     form) that meets the cap tangentially at ``θ1`` (angle from ``d``), a slide along the cap
     at full tangential thrust to ``θT``, the horizon; the Hamiltonian ``v_x + |λ| = cos θT``
     fixes ``|λ(0)|`` and a scalar equation in ``θ1`` fixes the arc;
  3. past the time ``t2`` at which the slide reaches ``θT = 0``: coast at ``v̄P d``, and
     ``h = T - D`` with the deficit ``D = t2 - h(t2)``.

* **Earliest capture of a line, value.** Capture at ``T`` iff ``d·(q(T) - xP) <= h(d, T) + r``
  for every ``d`` (``q = xE + w t``). For one ``d`` the gap ``φ(d, T) = h + r - d·(Δ + w T)`` is
  convex in ``T``; its last root ``τ(d)`` is where ``d`` stops separating. ``T(w) = max_d τ(d)``;
  at the maximiser the evader's best ``w`` is ``v̄E d`` (its gain ``∂φ/∂w = -T d``), so
  ``V_sl = max_d τ(d)`` with ``w = v̄E d``, and the evader runs along ``d*``. On the third
  branch ``τ(d) = (d·Δ + D(d) - r) / (v̄P - d·w)`` in closed form.

The maximum over ``d`` is a scan of :data:`_N_SCAN` directions refined by regula falsi on the
stationarity ``F = d⊥·(S(d, τ) - q(τ)) = 0`` (``S`` the support point; the envelope theorem gives
it). Where a fast pursuer meets the line in a flyby, the earliest capture is the end of the chain
of separating intervals ``(a(d), τ(d))`` from 0, which creeps from the scan's chain to the local
maximum of ``τ`` that ends it; there ``φ = F = 0``, so the plan's point is ``r`` from the evader:
the chain proves no capture sooner and the plan exhibits one then. Every kernel is scalar and
compiled (``numba``, cached); the batch runs over threads (:func:`baselines.numerics.run_rows`).

The tests hold it to an independent convex program (``tests/reference/straight_line_socp.py``)
and, where the cap is out of reach, to :func:`baselines.nash.solve`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numba import njit

from baselines.numerics import run_rows
from pe_env.params import GameParams
from pe_env.policy import as_state_batch, check_game_states

__all__ = [
    "StraightLinePlan",
    "intercept",
    "plan_thrust",
    "reachable_support",
    "straight_line_value",
]

FloatArray = npt.NDArray[np.float64]

# Directions scanned before the refinement.
_N_SCAN = 16
# Directions of the first-contact chain, evader headings and golden steps of its slow path.
_N_SLOW = 64
_N_HEADINGS = 24
_N_GOLDEN = 44
# Bisections on the fold's jump (to the golden steps' width: 2 · 0.618^44 ≈ 2^-29).
_N_BISECT = 30
# Golden steps of the least gap over directions (to 1e-5 rad: the gap is quadratic there).
_N_GAP_GOLDEN = 24
# Rounds of the chain and its check against every direction; trial steps of one round's creep.
_N_ROUNDS = 24
_N_CREEP = 200
# The stationarity residual (relative to ``1 + T``) at which a chain's end is its local maximum
# of τ; how much farther than ``r`` (relative to ``1 + T``, scaled units) the plan's point at the
# chain's end may be from the evader for the end to count as the contact.
_STATIONARY = 1e-12
# Two values of τ this close (relative to ``1 + τ``) tie: the maximum's search keeps the point of
# the smaller stationarity residual.
_TIE = 1e-15
_CONTACT = 1e-10
# Steps and tolerance of the scalar roots.
_N_ROOT = 80
_XTOL = 1e-15
# A pursuer this close (relative) to its cap is on it.
_ON_CAP = 1e-12
# Plan columns: regime (1, 2, 3), direction angle, the reflection sign of the frame, θT, θ1,
# t1, c (the costate's second component, <= 0), cx, the time of the plan.
_PLAN = 9


@njit(cache=True, error_model="numpy")
def _asinh(q, root):
    """``asinh(q)`` for ``q >= 0`` given ``root = sqrt(1 + q²)``: ``log(q + root)`` where that
    is exact to rounding (``0.5 <= q <= 1e150``; it takes half ``asinh``'s time)."""
    if 0.5 <= q <= 1e150:
        return math.log(q + root)
    return math.asinh(q)


@njit(cache=True, error_model="numpy")
def _arc(th1, cos_t, a0, b):
    """The free arc that meets the cap tangentially at angle ``th1`` with Hamiltonian ``cos_t``.

    Returns ``(g, k, cx, s1, t1, q, asinh(q))``: ``g`` the mismatch of its velocity's second
    component at the cap (zero on the optimal arc), ``k = -c``, the costate's ``cx``,
    ``s1 = cx - t1``, the arc's duration and ``q`` (``asinh(q) = asinh(cx/k) - asinh(s1/k)``)."""
    ct = math.cos(th1)
    st = math.sin(th1)
    rho1 = max(cos_t - ct, 0.0)
    k = rho1 * ct
    s1 = rho1 * st
    r0 = cos_t - a0
    cx = math.sqrt(max(r0 * r0 - k * k, 0.0))
    den = cx + s1
    t1 = (ct - a0) * (r0 + rho1) / den if den > 0.0 else 0.0
    t1 = max(t1, 0.0)
    qden = cx * rho1 + s1 * r0
    if k > 0.0 and qden > 0.0:
        q = t1 * den / qden
        ash = _asinh(q, math.sqrt(1.0 + q * q))
    else:
        q = 0.0
        ash = 0.0
    return b - k * ash - st, k, cx, s1, t1, q, ash


@njit(cache=True, error_model="numpy")
def _secant(lo, hi, f_lo, f_hi):
    """The next point of Illinois regula falsi in the bracket (its middle if the secant leaves
    it)."""
    x = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
    return x if min(lo, hi) < x < max(lo, hi) else 0.5 * (lo + hi)


@njit(cache=True, error_model="numpy")
def _narrow(lo, hi, f_lo, f_hi, side, x, fx):
    """The bracket after the value ``fx`` at ``x`` (``f_lo``, ``f_hi`` of opposite signs): the
    end of the same sign moves, and an end kept twice in a row has its value scaled by
    Anderson-Björck's ``1 - fx / f_moved`` (halved where that is not positive)."""
    if (fx > 0.0) == (f_lo > 0.0):
        if side == 1:
            m = 1.0 - fx / f_lo
            f_hi *= m if m > 0.0 else 0.5
        return x, hi, fx, f_hi, 1
    if side == -1:
        m = 1.0 - fx / f_hi
        f_lo *= m if m > 0.0 else 0.5
    return lo, x, f_lo, fx, -1


@njit(cache=True, error_model="numpy")
def _slide_root(lo, hi, f_lo, f_hi, a0, b, on_cap, offset, slope, by_time, guess):
    """The ``θT`` in the bracket where ``X(θT) + offset - slope T(θT)`` vanishes, on the paths
    of :func:`_path` (the gap ``φ``, with ``offset = r - d·Δ`` and ``slope = e``); with
    ``by_time``, where ``T(θT) + offset`` does (the path of duration ``-offset``); ``guess``:
    the first path's entry angle (NaN: none; :func:`_entry`). Returns the root with a guess of
    its path's entry angle: the last path's, moved along its tangent ``dθ1/dθT``.

    Newton on ``θT``: the support's rate in the horizon is the terminal speed along ``d``
    (``dX/dT = cos θT``), so the gap's derivative is ``(cos θT - slope) dT/dθT`` with
    ``dT/dθT`` from :func:`_duration_rate`, and its curvature about ``-sin θT dT/dθT`` (the
    step goes to the nearer root of that parabola); Illinois regula falsi where a step leaves
    the bracket or the rate is not defined. Converged as in :func:`_entry`."""
    side = 0
    x = _secant(lo, hi, f_lo, f_hi)
    step_old = math.nan
    for _ in range(_N_ROOT):
        tt, xx, _yy, th1 = _path(x, a0, b, on_cap, guess)[:4]
        fx = (tt + offset) if by_time else (xx + offset - slope * tt)
        if fx == 0.0:
            return x, th1
        lo, hi, f_lo, f_hi, side = _narrow(lo, hi, f_lo, f_hi, side, x, fx)
        if abs(hi - lo) <= _XTOL:
            return (lo if abs(f_lo) <= abs(f_hi) else hi), th1
        rate, th1_rate = _duration_rate(x, th1, a0, b, on_cap)
        if by_time:
            xn = x - fx / rate if rate != 0.0 else math.nan
        else:
            # φ is convex in T (its slope cos θT - slope rises with T) and dT/dθT varies
            # little: the parabola with the curvature -sin θT dT/dθT (dT/dθT held) through
            # the value and slope at x, its root nearest to x.
            d = (math.cos(x) - slope) * rate
            disc = d * d + 2.0 * math.sin(x) * rate * fx
            if disc >= 0.0 and d != 0.0:
                xn = x - 2.0 * fx / (d + math.copysign(math.sqrt(disc), d))
            else:
                xn = x - fx / d if d != 0.0 else math.nan
        if min(lo, hi) < xn < max(lo, hi):
            step = abs(xn - x)
            guess = th1 + th1_rate * (xn - x)  # the entry angle's tangent
            if not guess == guess:
                guess = th1
            # Converged: this step, or the next as the last two steps' (quadratic) convergence
            # predicts it, is below the tolerance.
            if step <= _XTOL * (1.0 + abs(x)) or (
                step < 1e-3 * step_old and step * step * step <= 0.1 * _XTOL * step_old * step_old
            ):
                return xn, guess
            step_old = step
            x = xn
        else:
            x = _secant(lo, hi, f_lo, f_hi)
            guess = th1
            step_old = math.nan
    return (lo if abs(f_lo) <= abs(f_hi) else hi), th1


@njit(cache=True, error_model="numpy")
def _arc_terms(th1, cos_t, a0):
    """The terms of :func:`_arc` at ``th1`` shared by its derivatives (:func:`_duration_rate`,
    :func:`_arc_slope`): ``(ok, ct, st, rho1, r0, k, s1, cx, num, qden, root, ash)`` with
    ``num = t1 (cx + s1)``, ``root = sqrt(1 + q²)`` and ``ash = asinh(q)``; ``ok`` false (the
    rest partial) where the arc degenerates (``rho1``, ``k``, ``cx``, ``t1`` or ``qden`` not
    positive)."""
    ct = math.cos(th1)
    st = math.sin(th1)
    rho1 = cos_t - ct
    r0 = cos_t - a0
    k = rho1 * ct
    s1 = rho1 * st
    cx2 = r0 * r0 - k * k
    num = (ct - a0) * (r0 + rho1)
    nan = math.nan
    if rho1 <= 0.0 or k <= 0.0 or cx2 <= 0.0 or num <= 0.0:
        return False, ct, st, rho1, r0, k, s1, nan, num, nan, nan, nan
    cx = math.sqrt(cx2)
    qden = cx * rho1 + s1 * r0
    if qden <= 0.0:
        return False, ct, st, rho1, r0, k, s1, cx, num, qden, nan, nan
    q = num / qden
    root = math.sqrt(1.0 + q * q)
    return True, ct, st, rho1, r0, k, s1, cx, num, qden, root, _asinh(q, root)


@njit(cache=True, error_model="numpy")
def _duration_rate(th_t, th1, a0, b, on_cap):
    """``(dT/dθT, dθ1/dθT)`` of the support path (:func:`_path`) whose slide ends at ``θT``,
    entering the cap at ``th1``: ``T = t1 + θ1 - θT`` with ``dθ1/dθT`` from the mismatch
    ``g(θ1, cos θT) = 0`` (implicit differentiation of :func:`_arc`); ``(-1, 0)`` where the path
    has no free arc (``θ1`` the start's angle). NaN where ``θ1`` is another end of
    :func:`_entry`'s bracket or the arc degenerates."""
    cos_t = math.cos(th_t)
    hug = math.acos(min(max(0.5 * cos_t, -1.0), 1.0))
    start = math.atan2(b, a0) if on_cap else math.acos(min(max(a0, -1.0), 1.0))
    if th1 == start and start < hug and th_t < start:
        return -1.0, 0.0  # no free arc (t1 = 0): the slide from the start, T = θ1 - θT
    if not th_t < th1 < min(hug, start):
        return math.nan, math.nan
    ok, ct, st, rho1, r0, k, s1, cx, num, qden, root, ash = _arc_terms(th1, cos_t, a0)
    den = cx + s1
    if not ok or den <= 0.0:
        return math.nan, math.nan
    # Partials in θ1 (cos θT held).
    k_a = st * (ct - rho1)
    cx_a = -k * k_a / cx
    s1_a = st * st + rho1 * ct
    num_a = -2.0 * st * rho1
    qden_a = cx_a * rho1 + cx * st + s1_a * r0
    g_a = -k_a * ash - k * (num_a * qden - num * qden_a) / (qden * qden) / root - ct
    t1_a = (num_a * den - num * (cx_a + s1_a)) / (den * den)
    # Partials in C = cos θT (θ1 held).
    cx_c = (r0 - k * ct) / cx
    num_c = 2.0 * (ct - a0)
    qden_c = cx_c * rho1 + cx + st * r0 + s1
    g_c = -ct * ash - k * (num_c * qden - num * qden_c) / (qden * qden) / root
    t1_c = (num_c * den - num * (cx_c + st)) / (den * den)
    if g_a == 0.0:
        return math.nan, math.nan
    s_t = math.sin(th_t)  # dC/dθT = -sin θT
    th1_t = g_c * s_t / g_a
    return t1_a * th1_t - t1_c * s_t + th1_t - 1.0, th1_t


@njit(cache=True, error_model="numpy")
def _arc_slope(th1, cos_t, a0, b):
    """:func:`_arc`'s mismatch ``g`` at ``th1`` and its derivative ``dg/dθ1`` (NaN where the
    arc degenerates: no free arc, ``t1 = 0`` or ``c = 0``)."""
    ok, ct, st, rho1, r0, k, _, cx, num, qden, root, ash = _arc_terms(th1, cos_t, a0)
    if not ok:
        return _arc(th1, cos_t, a0, b)[0], math.nan
    dk = st * (ct - rho1)
    dqden = -k * dk / cx * rho1 + cx * st + (st * st + rho1 * ct) * r0
    dq = (-2.0 * st * rho1 * qden - num * dqden) / (qden * qden)
    return b - k * ash - st, -dk * ash - k * dq / root - ct


@njit(cache=True, error_model="numpy")
def _entry(th_t, a0, b, on_cap, guess):
    """The entry angle ``θ1`` of the optimal path whose slide ends at ``θT`` (``th_t``):
    the root of :func:`_arc`'s mismatch in ``[θT, hi]``, ``hi`` the nearer of the tangency
    limit ``cos θ1 = cos θT / 2`` and ``t1 = 0`` (``cos θ1 = a0``); the bracket's end where the
    mismatch has no sign change. The mismatch falls from ``b - sin θT > 0`` at ``θT`` and
    flattens towards ``hi``: from ``guess`` where that is inside (NaN: none), else from the root
    of the parabola through both ends with its vertex at ``hi``, Newton steps with the analytic
    slope (:func:`_arc_slope`) and the curvature of the last two points (to the nearer root of
    that parabola), bisection where a step leaves the bracket; converged when a step, or the
    next one as the last two predict it, is below :data:`_XTOL`."""
    cos_t = math.cos(th_t)
    hug = math.acos(min(max(0.5 * cos_t, -1.0), 1.0))
    start = math.atan2(b, a0) if on_cap else math.acos(min(max(a0, -1.0), 1.0))
    hi = min(hug, start)
    lo = th_t
    if hi <= lo:
        return lo
    f_lo = b - math.sin(lo)  # the mismatch at θ1 = θT (no free arc)
    if f_lo <= 0.0:
        return lo
    f_hi = math.nan  # evaluated where the root may be the end
    if lo < guess < hi:
        x, x_old, g_old = guess, lo, f_lo
    else:
        f_hi = _arc(hi, cos_t, a0, b)[0]
        if f_hi >= 0.0:
            return hi
        # The mismatch flattens towards hi: the root of the parabola through both ends with its
        # vertex at hi.
        x, x_old, g_old = hi - (hi - lo) * math.sqrt(f_hi / (f_hi - f_lo)), hi, f_hi
    step_old = math.nan
    for _ in range(_N_ROOT):
        g, dg = _arc_slope(x, cos_t, a0, b)
        if g == 0.0:
            return x
        if g > 0.0:
            lo, f_lo = x, g
        else:
            hi, f_hi = x, g
        # The step to the root of the parabola with the value and slope at x through the last
        # point (Newton's where it has none).
        xn = math.nan
        if dg < 0.0:
            h = x_old - x
            cq = (g_old - g - dg * h) / (h * h)
            disc = dg * dg - 4.0 * cq * g
            xn = x - 2.0 * g / (dg - math.sqrt(disc)) if disc >= 0.0 else x - g / dg
        x_old, g_old = x, g
        if lo < xn < hi:
            step = abs(xn - x)
            # Converged: this step, or the next as the last two steps' (at least quadratic)
            # convergence predicts it, is below the tolerance.
            if step <= _XTOL * (1.0 + abs(x)) or (
                step < 1e-3 * step_old and step * step * step <= 0.1 * _XTOL * step_old * step_old
            ):
                return xn
            step_old = step
        else:  # the step leaves the bracket: bisect it (its end first where not evaluated)
            if np.isnan(f_hi):
                f_hi = _arc(hi, cos_t, a0, b)[0]
                if f_hi >= 0.0:
                    return hi
            xn = 0.5 * (lo + hi)
            step_old = math.nan
        if hi - lo <= _XTOL * (1.0 + hi):
            return lo if abs(f_lo) <= abs(f_hi) else hi
        x = xn
    return x


@njit(cache=True, error_model="numpy")
def _path(th_t, a0, b, on_cap, guess=math.nan):
    """The support path whose slide ends at ``θT``: ``(T, X, Y, θ1, t1, c, cx)`` with ``T`` its
    duration and ``(X, Y)`` its displacement in the frame of ``d`` (``b >= 0``); ``guess`` of
    its entry angle as in :func:`_entry`."""
    cos_t = math.cos(th_t)
    th1 = _entry(th_t, a0, b, on_cap, guess)
    _g, k, cx, s1, t1, _q, ash = _arc(th1, cos_t, a0, b)
    r0 = cos_t - a0
    rho1 = max(cos_t - math.cos(th1), 0.0)
    x = cos_t * t1 - 0.5 * (cx * r0 - s1 * rho1) - 0.5 * k * k * ash
    y = b * t1 - k * (r0 - rho1 - s1 * ash)
    x += math.sin(th1) - math.sin(th_t)
    y += cos_t - math.cos(th1)
    return t1 + th1 - th_t, x, y, th1, t1, -k, cx


@njit(cache=True, error_model="numpy")
def _tau(alpha, vx, vy, dx, dy, wx, wy, r, out):
    """The last root ``τ(d)`` of the gap ``φ(d, T)`` for ``d = (cos α, sin α)`` (scaled units),
    with the stationarity residual ``F = d⊥·(S - q)`` at it. ``out`` receives the plan
    (:data:`_PLAN` columns); its entry angle (column 4) on entry, the last plan's in the same
    buffer (a nearby direction's, mostly), is the first guess of the long path's (:func:`_entry`).
    Returns ``(τ, F)``."""
    ca = math.cos(alpha)
    sa = math.sin(alpha)
    a0 = vx * ca + vy * sa
    b0 = -vx * sa + vy * ca
    sign = 1.0 if b0 >= 0.0 else -1.0
    b = abs(b0)
    dd = dx * ca + dy * sa  # d·Δ
    dp = -dx * sa + dy * ca  # d⊥·Δ
    e = wx * ca + wy * sa  # d·w
    ep = -wx * sa + wy * ca  # d⊥·w
    speed2 = a0 * a0 + b * b
    on_cap = speed2 >= 1.0 - _ON_CAP
    out[1] = alpha
    out[2] = sign
    t_h = max(math.sqrt(max(1.0 - b * b, 0.0)) - a0, 0.0)
    phi_h = a0 * t_h + 0.5 * t_h * t_h + r - dd - e * t_h
    # φ > 0 at the cap and rising there stays positive (convex): the root is on branch 1.
    if not (phi_h > 0.0 and a0 + t_h >= e):
        # Branch 3: the long path (slide to θT = 0, then coast at v̄P d).
        t2, x2, y2, th1, t1, c, cx = _path(0.0, a0, b, on_cap, out[4])
        t3 = (dd + t2 - x2 - r) / (1.0 - e)
        if t3 >= t2:
            out[0], out[3], out[4], out[5], out[6], out[7], out[8] = 3.0, 0.0, th1, t1, c, cx, t3
            return t3, sign * y2 - dp - ep * t3
        hi = -1.0
        if t_h < t2:
            if phi_h <= 0.0:
                hi, f_hi = math.asin(min(b, 1.0)), phi_h
            elif a0 + t_h < e:
                # φ > 0 at t_h and still falling: it may dip below zero on the slide, least
                # where the terminal speed along d is e (cos θT = e).
                th_min = math.acos(e)
                t_min, x_min = _path(th_min, a0, b, on_cap)[:2]
                if x_min + r - dd - e * t_min < 0.0:
                    hi, f_hi = th_min, x_min + r - dd - e * t_min
        if hi >= 0.0:
            # Branch 2: the slide ends at θT in (0, hi]; φ rises from < 0 to > 0 along θT -> 0.
            lo = 0.0  # φ(lo) > 0 > φ(hi)
            f_lo = (1.0 - e) * (t2 - t3)
            th, guess = _slide_root(lo, hi, f_lo, f_hi, a0, b, on_cap, r - dd, e, False, th1)
            tt, _xx, yy, th1, t1, c, cx = _path(th, a0, b, on_cap, guess)
            out[0], out[3], out[4], out[5], out[6], out[7], out[8] = 2.0, th, th1, t1, c, cx, tt
            return tt, sign * yy - dp - ep * tt
    # Branch 1: full thrust along d; the larger root of T²/2 + (a0 - e) T + r - d·Δ.
    p = a0 - e
    disc = p * p - 2.0 * (r - dd)
    t = -p + math.sqrt(disc) if disc >= 0.0 else 0.0
    t = max(t, 0.0)
    out[0], out[3], out[4], out[5], out[6], out[7], out[8] = 1.0, 0.0, 0.0, t, 0.0, 0.0, t
    return t, sign * b * t - dp - ep * t


@njit(cache=True, error_model="numpy")
def _scan_exact(i, vx, vy, dx, dy, wx, wy, r, evader_speed, scan, scratch):
    """``τ`` and the stationarity residual of the scan's direction ``i``, exactly."""
    al = scan[i, 0]
    if evader_speed > 0.0:
        wx, wy = evader_speed * math.cos(al), evader_speed * math.sin(al)
    scan[i, 1], scan[i, 3] = _tau(al, vx, vy, dx, dy, wx, wy, r, scratch)


@njit(cache=True, error_model="numpy")
def _upper(alpha, vx, vy, dx, dy, wx, wy, r):
    """An upper bound of ``τ(d)`` in closed form: the last root of the gap of the bang-coast
    path along ``d`` (full thrust along ``d`` to the cap, then coasting), whose support is at
    most ``h``; ``inf`` where that path never overtakes the line."""
    a0, b, _, dd, e = _frame(alpha, vx, vy, dx, dy, wx, wy)
    c_h = math.sqrt(max(1.0 - b * b, 0.0))  # the speed along d at the cap
    t_h = max(c_h - a0, 0.0)
    c0 = r - dd
    if c_h <= e:
        return math.inf
    x_h = a0 * t_h + 0.5 * t_h * t_h
    if x_h + c0 - e * t_h >= 0.0:  # the root is on the thrust arc (the quadratic's larger)
        p = a0 - e
        disc = p * p - 2.0 * c0
        return max(-p + math.sqrt(max(disc, 0.0)), 0.0)
    return t_h - (x_h + c0 - e * t_h) / (c_h - e)


@njit(cache=True, error_model="numpy")
def _best(vx, vy, dx, dy, wx, wy, r, evader_speed, plan, scratch, scan):
    """``max_d τ(d)`` (the line ``w``, or with ``evader_speed > 0`` the evader's best line
    ``w = evader_speed · d``) and its plan. Returns ``τ``.

    The scan bounds ``τ`` in every direction in closed form (:func:`_upper`) and computes it
    exactly only where the bound beats the best so far, and next to the best.
    ``scan`` (``(_N_SCAN + 1, 4)``) receives the directions, ``τ`` (NaN where only bounded),
    the bounds and the stationarity residuals, its last row the maximiser's."""
    step = 2.0 * math.pi / _N_SCAN
    base = math.atan2(dy, dx)
    for i in range(_N_SCAN):
        al = base + i * step
        if evader_speed > 0.0:
            wx, wy = evader_speed * math.cos(al), evader_speed * math.sin(al)
        scan[i, 0], scan[i, 2] = al, _upper(al, vx, vy, dx, dy, wx, wy, r)
        scan[i, 1] = scan[i, 3] = np.nan
    best = -1.0
    i_best = 0
    while True:
        i_next, top = -1, best
        for i in range(_N_SCAN):
            if np.isnan(scan[i, 1]) and scan[i, 2] > top:
                i_next, top = i, scan[i, 2]
        if i_next < 0:
            break
        _scan_exact(i_next, vx, vy, dx, dy, wx, wy, r, evader_speed, scan, scratch)
        if scan[i_next, 1] > best:
            best, i_best = scan[i_next, 1], i_next
            plan[:] = scratch
    # dτ/dα has the sign of -F: bracket the maximum next to the best scan point, on the side
    # where τ grows (the other neighbour's bound is below the best if it is not computed).
    i = (i_best + 1) % _N_SCAN if scan[i_best, 3] < 0.0 else (i_best - 1) % _N_SCAN
    if np.isnan(scan[i, 3]):
        _scan_exact(i, vx, vy, dx, dy, wx, wy, r, evader_speed, scan, scratch)
    if scan[i_best, 3] < 0.0:
        lo, hi, f_lo = base + i_best * step, base + (i_best + 1) * step, scan[i_best, 3]
        f_hi = scan[(i_best + 1) % _N_SCAN, 3]
    else:
        lo, hi, f_hi = base + (i_best - 1) * step, base + i_best * step, scan[i_best, 3]
        f_lo = scan[(i_best - 1) % _N_SCAN, 3]
    best, al, f = _climb(lo, hi, f_lo, f_hi, best, plan[1], scan[i_best, 3], vx, vy, dx, dy, wx,
                         wy, r, evader_speed, plan, scratch, True)  # fmt: skip
    scan[_N_SCAN, 0], scan[_N_SCAN, 1], scan[_N_SCAN, 2], scan[_N_SCAN, 3] = al, best, best, f
    return best


@njit(cache=True, error_model="numpy")
def _climb(lo, hi, f_lo, f_hi, best, al_best, f_best, vx, vy, dx, dy, wx, wy, r, evader_speed,
           plan, scratch, ties=False):  # fmt: skip
    """The local maximum of ``τ`` in ``[lo, hi]`` (stationarity residuals ``f_lo < 0 < f_hi``;
    ``dτ/dα`` has the sign of ``-F``) by Illinois on ``F``, with ``w = evader_speed · d`` where
    ``evader_speed > 0``. ``best`` (at ``al_best``, residual ``f_best``, its plan in ``plan``)
    is kept unless beaten; with ``ties``, also by a point whose ``τ`` is within rounding
    (:data:`_TIE`) of it and whose residual is smaller (``τ`` is flat at its maximum: rounding
    alone would keep an earlier point). Returns ``(τ, α, F)`` of the best point."""
    if not (f_lo < 0.0 < f_hi):
        return best, al_best, f_best
    side = 0
    for _ in range(_N_ROOT):
        al = _secant(lo, hi, f_lo, f_hi)
        if evader_speed > 0.0:
            wx, wy = evader_speed * math.cos(al), evader_speed * math.sin(al)
        t, f = _tau(al, vx, vy, dx, dy, wx, wy, r, scratch)
        if t > best or (ties and abs(f) < abs(f_best) and t >= best - _TIE * (1.0 + best)):
            best, al_best, f_best = t, al, f
            plan[:] = scratch
        if f == 0.0 or abs(f_best) <= _STATIONARY * (1.0 + best):
            break  # the best point is the local maximum (as the creep's end)
        lo, hi, f_lo, f_hi, side = _narrow(lo, hi, f_lo, f_hi, side, al, f)
        if hi - lo <= 1e-13:
            break
    return best, al_best, f_best


@njit(cache=True, error_model="numpy")
def _frame(alpha, vx, vy, dx, dy, wx, wy):
    """The state in the frame of ``d = (cos α, sin α)``: ``(a0, |b0|, on_cap, d·Δ, d·w)``."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    a0 = vx * ca + vy * sa
    b = abs(-vx * sa + vy * ca)
    return a0, b, a0 * a0 + b * b >= 1.0 - _ON_CAP, dx * ca + dy * sa, wx * ca + wy * sa


@njit(cache=True, error_model="numpy")
def _support(a0, b, on_cap, T):
    """``h(d, T)``, the support of the pursuer's reachable positions in the frame of ``d``."""
    t_h = max(math.sqrt(max(1.0 - b * b, 0.0)) - a0, 0.0)
    if T <= t_h:
        return a0 * T + 0.5 * T * T
    t2, x2, _y2, th1 = _path(0.0, a0, b, on_cap)[:4]
    if T >= t2:
        return x2 + T - t2
    th, guess = _slide_root(0.0, math.asin(min(b, 1.0)), t2 - T, t_h - T, a0, b, on_cap,
                            -T, 0.0, True, th1)  # fmt: skip
    return _path(th, a0, b, on_cap, guess)[1]


@njit(cache=True, error_model="numpy")
def _first_root(a0, b, on_cap, dd, e, r):
    """The first root ``a(d)`` of the gap ``φ(d, ·)``: ``-inf`` where ``φ(d, 0) < 0``, ``inf``
    where ``φ(d, ·)`` never goes below zero (``φ`` is convex in ``T``, least where the
    pursuer's terminal speed along ``d`` equals ``e``)."""
    c0 = r - dd
    if c0 < 0.0:
        return -math.inf
    if e <= a0:
        return math.inf
    t_h = max(math.sqrt(max(1.0 - b * b, 0.0)) - a0, 0.0)
    p = a0 - e
    disc = p * p - 2.0 * c0
    small = -p - math.sqrt(max(disc, 0.0))  # the quadratic's smaller root
    if e - a0 <= t_h:  # φ least on the first branch
        return small if disc > 0.0 else math.inf
    th_min = math.acos(e)  # C = cos θT = e on the slide
    t_min, x_min, _y_min, th1 = _path(th_min, a0, b, on_cap)[:4]
    if x_min + c0 - e * t_min >= 0.0:
        return math.inf
    if disc > 0.0 and small <= t_h:
        return small
    phi_h = a0 * t_h + 0.5 * t_h * t_h + c0 - e * t_h
    th, guess = _slide_root(math.asin(min(b, 1.0)), th_min, phi_h, x_min + c0 - e * t_min,
                            a0, b, on_cap, c0, e, False, th1)  # fmt: skip
    return _path(th, a0, b, on_cap, guess)[0]


@njit(cache=True, error_model="numpy")
def _gap_at(alpha, vx, vy, dx, dy, wx, wy, r, T):
    """The gap ``φ(d, T) = h(d, T) + r - d·(Δ + w T)`` for ``d = (cos α, sin α)``."""
    a0, b, on_cap, dd, e = _frame(alpha, vx, vy, dx, dy, wx, wy)
    return _support(a0, b, on_cap, T) + r - dd - e * T


@njit(cache=True, error_model="numpy")
def _first_contact(vx, vy, dx, dy, wx, wy, r, floor, plan, scratch, scan, starts, grid, links):
    """The earliest capture ``T(w)`` of the line ``w`` and its plan.

    ``T(w) = max_d τ(d)`` wherever the maximiser separates the agents at the start
    (``d·Δ > r``): then no capture comes sooner. Elsewhere a fast pursuer can meet the line
    before ``max_d τ``, and then leave it (reachability at ``T`` does not last): the times
    ``T`` at which ``d`` still separates form the interval ``(a(d), τ(d))``, and ``T(w)`` is the
    end of the chain of these intervals that starts at 0: the scan's intervals, extended by
    :func:`_creep` to the local maximum of ``τ`` that ends the chain, where the plan's point is
    ``sqrt(r² + F²)`` from the evader (:func:`_contact`). Where the creep ends elsewhere, over
    :data:`_N_SLOW` directions, each chain's end checked against every direction (the least gap,
    refined by golden section) and a direction that still separates there starting the next.
    Below ``floor`` the bound ``max_d τ`` is returned as it is. ``links``: the first creep's
    links, kept from a nearby line and tried first (:func:`_creep`)."""
    best = _best(vx, vy, dx, dy, wx, wy, r, 0.0, plan, scratch, scan)
    if best < floor or math.cos(plan[1]) * dx + math.sin(plan[1]) * dy > r:
        return best  # below the floor it bounds the contact (no plan); above, it is the contact
    # The scan's intervals (the maximiser's included) chained from 0: up to max τ they prove
    # that no capture comes sooner; short of it the chain creeps on to the local maximum of τ
    # that ends it, where the plan's point is within sqrt(r² + F²) of the evader (the contact).
    m = _N_SCAN + 1
    starts[:m] = np.nan
    base = math.atan2(dy, dx)
    level, al_end, f_end = _creep(0.0, base, 0.0, 2.0 * math.pi / _N_SCAN, vx, vy, dx, dy, wx, wy,
                                  r, scratch, scan[:m], starts[:m], best, links)  # fmt: skip
    if level >= best:
        return best
    if _contact(f_end, r, level):
        _tau(al_end, vx, vy, dx, dy, wx, wy, r, plan)
        return level
    # Otherwise over :data:`_N_SLOW` directions, each chain's end checked against every
    # direction.
    m = len(starts)
    step = 2.0 * math.pi / m
    for j in range(m):
        grid[j, 0], grid[j, 1], grid[j, 2], grid[j, 3] = base + j * step, np.nan, np.inf, np.nan
    starts[:] = np.nan
    level, al_end, f_end = 0.0, base, 0.0
    off = np.full(1, -1.0)  # these chains are not kept
    for _ in range(_N_ROUNDS):
        level, al_end, f_end = _creep(level, al_end, f_end, step, vx, vy, dx, dy, wx, wy, r,
                                      scratch, grid, starts, math.inf, off)  # fmt: skip
        _tau(al_end, vx, vy, dx, dy, wx, wy, r, plan)
        if _contact(f_end, r, level):
            break  # the plan's point is within sqrt(r² + F²) of the evader at the level
        # Is the level in some interval between the scanned directions? The least gap over
        # all directions, from the scan refined by golden section next to its best.
        worst, j_worst = math.inf, 0
        for j in range(m):
            gap = _gap_at(base + j * step, vx, vy, dx, dy, wx, wy, r, level)
            if gap < worst:
                worst, j_worst = gap, j
        lo, hi = base + (j_worst - 1) * step, base + (j_worst + 1) * step
        g = 0.5 * (math.sqrt(5.0) - 1.0)
        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        f1 = _gap_at(x1, vx, vy, dx, dy, wx, wy, r, level)
        f2 = _gap_at(x2, vx, vy, dx, dy, wx, wy, r, level)
        al_worst = base + j_worst * step
        for _ in range(_N_GAP_GOLDEN):
            if f1 <= f2:
                hi, x2, f2 = x2, x1, f1
                x1 = hi - g * (hi - lo)
                f1 = _gap_at(x1, vx, vy, dx, dy, wx, wy, r, level)
            else:
                lo, x1, f1 = x1, x2, f2
                x2 = lo + g * (hi - lo)
                f2 = _gap_at(x2, vx, vy, dx, dy, wx, wy, r, level)
        for al, f in ((x1, f1), (x2, f2)):
            if f < worst:
                worst, al_worst = f, al
        if worst >= -1e-12 * (1.0 + level):
            break  # no direction separates the agents at the level: the first contact
        t, f = _tau(al_worst, vx, vy, dx, dy, wx, wy, r, scratch)
        if t <= level:
            break
        level, al_end, f_end = t, al_worst, f
    return level


@njit(cache=True, error_model="numpy")
def _contact(f, r, level):
    """Whether the end of a chain at ``level`` with stationarity residual ``f`` is the contact:
    there the plan's point is ``sqrt(r² + f²)`` from the evader, within :data:`_CONTACT` of
    ``r``."""
    return f * f <= _CONTACT * (1.0 + level) * (math.sqrt(r * r + f * f) + r)


@njit(cache=True, error_model="numpy")
def _chain(level, ceil, grid, starts, vx, vy, dx, dy, wx, wy, r, scratch):
    """The end of the chain of the scanned intervals that holds ``level`` (every interval that
    starts before it and ends after extends it) and the scanned direction that ends it (-1
    where none moved it); it stops at ``ceil``. ``grid`` rows: the direction, its ``τ`` and
    residual ``F`` (NaN until needed), a bound of ``τ``; ``starts`` the first roots (NaN until
    needed).

    The chain's end is the least level above ``level`` that no interval starting before it
    passes, whatever the order the intervals are taken in: the next is the one of the greatest
    ``τ`` (its bound where not computed) among those that start before the level, so that the
    level rises as fast as it can and an interval it has passed needs no ``τ``."""
    j_end = -1
    while level < ceil:
        j_next, top = -1, level
        for j in range(len(starts)):
            key = grid[j, 2] if np.isnan(grid[j, 1]) else grid[j, 1]
            if key <= top:
                continue
            if np.isnan(starts[j]):
                a0, b, on_cap, dd, e = _frame(grid[j, 0], vx, vy, dx, dy, wx, wy)
                starts[j] = _first_root(a0, b, on_cap, dd, e, r)
            if starts[j] < level:
                j_next, top = j, key
        if j_next < 0:
            break
        if np.isnan(grid[j_next, 1]):
            grid[j_next, 1], grid[j_next, 3] = _tau(grid[j_next, 0], vx, vy, dx, dy, wx, wy, r,
                                                    scratch)  # fmt: skip
        if grid[j_next, 1] > level:
            level, j_end = grid[j_next, 1], j_next
    return level, j_end


@njit(cache=True, error_model="numpy")
def _creep(level, al_end, f_end, step, vx, vy, dx, dy, wx, wy, r, scratch, grid, starts, ceil,
           links):  # fmt: skip
    """Extend the chain at ``level`` (the ``τ`` of the direction ``al_end``, residual ``f_end``)
    by the scanned intervals (:func:`_chain`), then by directions next to its end on the side
    where ``τ`` grows (``dτ/dα`` has the sign of ``-F``), each a link (it separates the agents
    from before the level to its ``τ``), the steps at most ``step`` and halved where a trial is
    none; where ``τ`` falls again the local maximum between is refined (:func:`_climb`); it
    stops at ``ceil``. Returns ``(level, α, F)`` of the chain's end, ``F = 0`` at the local
    maximum of ``τ`` that ends it.

    ``links`` (``links[0]`` their number, then the directions; ``links[0] < 0``: not used)
    holds the links of a chain of a nearby line, tried first (the last of those in a row that
    start before the level), the creep then starting with a short step; it receives this chain's."""
    level, j = _chain(level, ceil, grid, starts, vx, vy, dx, dy, wx, wy, r, scratch)
    if j >= 0:
        al_end, f_end = grid[j, 0], grid[j, 3]
    trial = np.zeros(_PLAN)
    delta = step
    n_old = int(links[0])
    fresh = np.empty(len(links) if n_old >= 0 else 0)
    n_new = 0
    i = 0
    while i < n_old and level < ceil:
        found = -1
        for m in range(i, n_old):  # the last of those in a row that start before the level
            a0, b, on_cap, dd, e = _frame(links[1 + m], vx, vy, dx, dy, wx, wy)
            if _first_root(a0, b, on_cap, dd, e, r) >= level:
                break
            found = m
        if found < 0:
            break
        t, f = _tau(links[1 + found], vx, vy, dx, dy, wx, wy, r, scratch)
        if t > level:
            level, al_end, f_end = t, links[1 + found], f
            fresh[1 + n_new] = al_end
            n_new += 1
            delta = 1e-3 * step  # the end is near the nearby chain's end
        i = found + 1
    if n_new > 0:
        level, j = _chain(level, ceil, grid, starts, vx, vy, dx, dy, wx, wy, r, scratch)
        if j >= 0:
            al_end, f_end, delta = grid[j, 0], grid[j, 3], step
    for _ in range(_N_CREEP):
        if abs(f_end) <= _STATIONARY * (1.0 + level) or delta <= 1e-13 or level >= ceil:
            break
        x = al_end + (delta if f_end < 0.0 else -delta)
        t, f = _tau(x, vx, vy, dx, dy, wx, wy, r, scratch)
        top = -1.0
        if t > level:
            top, al_top, f_top = t, x, f
        elif (f > 0.0) == (f_end < 0.0):  # τ falls again between: its local maximum
            if f_end < 0.0:
                top, al_top, f_top = _climb(al_end, x, f_end, f, level, al_end, f_end, vx, vy,
                                            dx, dy, wx, wy, r, 0.0, trial, scratch)  # fmt: skip
            else:
                top, al_top, f_top = _climb(x, al_end, f, f_end, level, al_end, f_end, vx, vy,
                                            dx, dy, wx, wy, r, 0.0, trial, scratch)  # fmt: skip
            if top <= level:
                break  # the end is the local maximum
        if top > level:
            a0, b, on_cap, dd, e = _frame(al_top, vx, vy, dx, dy, wx, wy)
            if _first_root(a0, b, on_cap, dd, e, r) < level:
                level, al_end, f_end = top, al_top, f_top
                if 1 + n_new < len(fresh):
                    fresh[1 + n_new] = al_end
                    n_new += 1
                delta = min(2.0 * delta, step)
                level, j = _chain(level, ceil, grid, starts, vx, vy, dx, dy, wx, wy, r, scratch)
                if j >= 0:
                    al_end, f_end = grid[j, 0], grid[j, 3]
                    delta = step
                continue
        delta *= 0.5
    if n_new > 0:
        links[1 : 1 + n_new] = fresh[1 : 1 + n_new]
        links[0] = n_new
    return level, al_end, f_end


@njit(cache=True, error_model="numpy")
def _value(vx, vy, dx, dy, e_speed, r, plan, scratch, scan, starts, grid, links):
    """``V_sl``: ``max_d τ(d)`` with ``w = v̄E d`` where its maximiser separates the agents at
    the start; elsewhere the best of the first contacts over :data:`_N_HEADINGS` evader
    headings, then the fold next to the best: the heading at which the line, met late (at its
    bound ``max_d τ(d)``, rising towards the bound's maximiser), is first met in a flyby, by
    :data:`_N_BISECT` bisections on that jump. Where the first contacts do not take that shape
    there (a late heading below the kept one, an early one above it), golden section next to
    the best instead. A heading whose bound is below the best so far (or the heading kept) is
    not chained."""
    best = _best(vx, vy, dx, dy, 0.0, 0.0, r, e_speed, plan, scratch, scan)
    heading = plan[1]
    if math.cos(heading) * dx + math.sin(heading) * dy > r:
        return best, heading
    # The bound max_d τ(d) is the value if its own line is met no sooner.
    trial = np.zeros(_PLAN)
    wx, wy = e_speed * math.cos(heading), e_speed * math.sin(heading)
    links[0] = -1.0  # chains of headings far apart are not kept
    value = _first_contact(vx, vy, dx, dy, wx, wy, r, -math.inf, trial, scratch, scan, starts, grid,
                           links)  # fmt: skip
    if value >= best * (1.0 - 1e-12):
        return best, heading
    plan[:] = trial
    step = 2.0 * math.pi / _N_HEADINGS
    center = heading
    bound = scan[_N_SCAN, 1]  # the line's max_d τ(d), left there by _first_contact
    for k in range(1, _N_HEADINGS):
        be = heading + k * step
        t = _first_contact(vx, vy, dx, dy, e_speed * math.cos(be), e_speed * math.sin(be), r,
                           value, trial, scratch, scan, starts, grid, links)  # fmt: skip
        if t > value:
            value, center, bound = t, be, scan[_N_SCAN, 1]
            plan[:] = trial
    # Bisection on the jump between the best heading, met late, and its neighbour towards the
    # bound's maximiser: a heading met at its bound, no sooner than the one kept, is the new
    # late end; one met sooner than its bound, and no later than the kept one, the early end.
    mid = center
    if value >= bound * (1.0 - 1e-12):
        lo = center
        towards = (heading - center + math.pi) % (2.0 * math.pi) - math.pi
        hi = center + (step if towards > 0.0 else -step)
        shaped = True
        links[0] = 0.0  # each heading's chain is tried first on the next
        for _ in range(_N_BISECT):
            be = 0.5 * (lo + hi)
            t = _first_contact(vx, vy, dx, dy, e_speed * math.cos(be), e_speed * math.sin(be), r,
                               value, trial, scratch, scan, starts, grid, links)  # fmt: skip
            if t >= scan[_N_SCAN, 1] * (1.0 - 1e-12):  # met at its bound
                if t < value:
                    shaped = False
                    break
                lo, value, center = be, t, be
                plan[:] = trial
            elif t > value:
                shaped = False
                break
            else:
                hi = be
        if shaped:
            return value, center
    # Golden section about the best heading of the scan.
    links[0] = -1.0
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    lo, hi = mid - step, mid + step
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f = np.empty(2)
    for i, be in enumerate((x1, x2)):
        # The second below the first is dropped by the first comparison: its bound will do.
        floor = f[0] if i == 1 else -math.inf
        f[i] = _first_contact(vx, vy, dx, dy, e_speed * math.cos(be), e_speed * math.sin(be), r,
                              floor, trial, scratch, scan, starts, grid, links)  # fmt: skip
        if f[i] > value:
            value, center = f[i], be
            plan[:] = trial
    for _ in range(_N_GOLDEN):
        if f[0] >= f[1]:
            hi, x2, f[1] = x2, x1, f[0]
            x1 = be = hi - g * (hi - lo)
            slot = 0
        else:
            lo, x1, f[0] = x1, x2, f[1]
            x2 = be = lo + g * (hi - lo)
            slot = 1
        wx, wy = e_speed * math.cos(be), e_speed * math.sin(be)
        # A probe below the point kept is dropped by the next comparison: its bound will do.
        f[slot] = _first_contact(
            vx, vy, dx, dy, wx, wy, r, f[1 - slot], trial, scratch, scan, starts, grid, links
        )
        if f[slot] > value:
            value, center = f[slot], be
            plan[:] = trial
    return value, center


@njit(cache=True, nogil=True, error_model="numpy")
def _best_rows(x, w, r, evader_speed, times, plans, heading, lo_row, hi_row):
    scratch = np.empty(_PLAN)
    scan = np.empty((_N_SCAN + 1, 4))
    starts = np.empty(_N_SLOW)
    grid = np.empty((_N_SLOW, 4))
    links = np.full(_N_CREEP + 1, -1.0)
    for i in range(lo_row, hi_row):
        dx, dy = x[i, 4] - x[i, 0], x[i, 5] - x[i, 1]
        if math.hypot(dx, dy) <= r:
            times[i] = 0.0
            plans[i, :] = 0.0
            plans[i, 1] = math.atan2(dy, dx)
            plans[i, 2] = 1.0
            heading[i] = plans[i, 1]
            continue
        vx, vy = x[i, 2], x[i, 3]
        scratch[:] = 0.0  # its entry angle seeds the next path's (_tau): none from another row
        if evader_speed > 0.0:
            times[i], heading[i] = _value(
                vx, vy, dx, dy, evader_speed, r, plans[i], scratch, scan, starts, grid, links
            )
        else:
            times[i] = _first_contact(vx, vy, dx, dy, w[i, 0], w[i, 1], r, -math.inf, plans[i],
                                      scratch, scan, starts, grid, links)  # fmt: skip
            heading[i] = math.atan2(w[i, 1], w[i, 0])


@njit(cache=True, nogil=True, error_model="numpy")
def _support_rows(v, alpha, t, out, lo_row, hi_row):
    for i in range(lo_row, hi_row):
        a0, b, on_cap = _frame(alpha[i], v[i, 0], v[i, 1], 0.0, 0.0, 0.0, 0.0)[:3]
        out[i] = _support(a0, b, on_cap, t[i])


@njit(cache=True, error_model="numpy")
def _thrust_at(plan, t):
    """The plan's thrust direction (unit, world frame) at scaled time ``t`` from its start."""
    regime, alpha, sign, th_t, th1, t1, c, cx = (
        plan[0], plan[1], plan[2], plan[3], plan[4], plan[5], plan[6], plan[7],
    )  # fmt: skip
    if regime == 1.0 or t >= t1 + th1 - th_t:
        ux, uy = 1.0, 0.0
    elif t < t1:
        ux, uy = cx - t, c
    else:
        th = th1 - (t - t1)
        ux, uy = math.sin(th), -math.cos(th)
    norm = math.hypot(ux, uy)
    if norm == 0.0:
        ux, uy, norm = 1.0, 0.0, 1.0
    uy *= sign
    ca, sa = math.cos(alpha), math.sin(alpha)
    return (ca * ux - sa * uy) / norm, (sa * ux + ca * uy) / norm


@njit(cache=True, error_model="numpy")
def _thrust_rows(plans, t, out):
    for i in range(len(plans)):
        out[i, 0], out[i, 1] = _thrust_at(plans[i], t[i])


@dataclass(frozen=True)
class StraightLinePlan:
    """The earliest capture of a straight line, or the straight-line value, at a batch.

    Attributes:
        capture_time: seconds (``(N,)``, or a float for one state); 0 where the agents are
            within the capture radius.
        evader_heading: the evader's heading (rad): its best line for the value (``d*``
            wherever the pursuer meets it first at the end of a tail chase), the given line's
            for an intercept.
        direction: the final line-of-sight angle ``d*`` (rad): the pursuer's thrust ends along
            it, and it coasts at ``v̄P d*`` where it reached its cap.
        regime: 1 (capture before the cap: full thrust along ``d*``, the paper's case 1),
            2 (capture while sliding along the cap) or 3 (after the slide, coasting).
        plan: ``(N, 9)`` the pursuer's open-loop plan (:func:`plan_thrust` reads it), in units
            ``āP = v̄P = 1``.
        params: the game it was computed for.
    """

    capture_time: float | FloatArray
    evader_heading: float | FloatArray
    direction: float | FloatArray
    regime: int | npt.NDArray[np.int64]
    plan: FloatArray
    params: GameParams


def _scaled(x: FloatArray, params: GameParams) -> tuple[FloatArray, float, float, float]:
    """States in units ``āP = v̄P = 1`` (lengths ``v̄P²/āP``, times ``v̄P/āP``)."""
    a, v = params.pursuer_max_accel, params.pursuer_max_speed
    length = v * v / a
    s = x / np.array([length, length, v, v, length, length])
    speed = np.hypot(s[:, 2], s[:, 3])
    over = speed > 1.0
    if over.any():
        s[over, 2:4] /= speed[over, None]  # rounding above the cap counts as on it
    return s, length, v / a, v


def _run(x: FloatArray, w: FloatArray, params: GameParams, evader_speed: float, single: bool):
    s, length, unit_time, v = _scaled(x, params)
    n = len(s)
    times = np.zeros(n)
    plans = np.zeros((n, _PLAN))
    heading = np.zeros(n)
    run_rows(
        _best_rows, n, s, np.ascontiguousarray(w / v), params.capture_radius / length,
        evader_speed / v, times, plans, heading,
    )  # fmt: skip
    if single:
        return StraightLinePlan(
            float(times[0]) * unit_time, float(heading[0]), float(plans[0, 1]),
            max(int(plans[0, 0]), 1), plans, params,
        )  # fmt: skip
    times *= unit_time
    regime = np.maximum(plans[:, 0], 1.0).astype(np.int64)
    return StraightLinePlan(times, heading, plans[:, 1].copy(), regime, plans, params)


def straight_line_value(states: npt.ArrayLike, params: GameParams) -> StraightLinePlan:
    """The straight-line value ``V_sl`` of the env's dynamics: the evader's best line, the
    earliest capture of it and the pursuer's plan (see the module docstring).

    Args:
        states: (6,) or (N, 6) raw states ``(xP, yP, vPx, vPy, xE, yE)``, finite,
            ``|vP| <= v̄P``.
        params: the game (its capture radius counts).

    Raises:
        ValueError: non-finite states or a pursuer above its speed cap.
    """
    x, single = as_state_batch(states)
    check_game_states(x, params)
    return _run(x, np.zeros((len(x), 2)), params, params.evader_max_speed, single)


def intercept(
    states: npt.ArrayLike, evader_velocity: npt.ArrayLike, params: GameParams
) -> StraightLinePlan:
    """The earliest capture of the evader that keeps ``evader_velocity`` (``(2,)`` or
    ``(N, 2)``, ``|w| <= v̄E``), with the pursuer's optimal plan for it.

    Raises:
        ValueError: bad states, a velocity of the wrong shape, non-finite or above ``v̄E``.
    """
    x, single = as_state_batch(states)
    check_game_states(x, params)
    w = np.asarray(evader_velocity, dtype=np.float64)
    if w.shape == (2,):
        w = np.broadcast_to(w, (len(x), 2))
    if w.shape != (len(x), 2):
        raise ValueError(f"evader_velocity must be (2,) or ({len(x)}, 2), got {w.shape}")
    speed = np.hypot(w[:, 0], w[:, 1])
    top = speed.max() if len(speed) else 0.0
    if not np.isfinite(top) and not np.all(np.isfinite(w)):
        raise ValueError("evader_velocity must be finite")
    if top > params.evader_max_speed * (1.0 + 1e-9):
        raise ValueError(f"evader_velocity above v̄E = {params.evader_max_speed}: max {top:.6g}")
    return _run(x, np.array(w, dtype=np.float64), params, 0.0, single)


def reachable_support(
    velocity: npt.ArrayLike, direction: npt.ArrayLike, horizon: npt.ArrayLike, params: GameParams
) -> FloatArray:
    """The support function ``h(d, T) = max ∫_0^T d·v dt`` of the positions the capped pursuer
    can reach from the origin in ``T`` seconds, starting at ``velocity`` (``(N, 2)``,
    ``|v| <= v̄P``), in the direction ``(cos α, sin α)`` (``direction`` the angles ``α``) over
    ``horizon`` (``T >= 0``), all broadcast to ``(N,)`` rows. ``xP·d + h`` bounds every position
    reachable at ``T`` along ``d`` and is attained (the module docstring gives the maximiser).
    """
    v = np.atleast_2d(np.asarray(velocity, dtype=np.float64))
    alpha = np.atleast_1d(np.asarray(direction, dtype=np.float64))
    t = np.atleast_1d(np.asarray(horizon, dtype=np.float64))
    n = max(len(v), len(alpha), len(t))
    v = np.broadcast_to(v, (n, 2)) / params.pursuer_max_speed
    alpha, t = np.broadcast_to(alpha, (n,)), np.broadcast_to(t, (n,))
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(alpha)) and np.all(np.isfinite(t))):
        raise ValueError("velocity, direction and horizon must be finite")
    if np.any(t < 0.0):
        raise ValueError("horizon must be >= 0")
    speed = np.hypot(v[:, 0], v[:, 1])
    if np.any(speed > 1.0 + 1e-9):
        raise ValueError(f"velocity above the cap v̄P = {params.pursuer_max_speed}")
    v = np.where(speed[:, None] > 1.0, v / np.maximum(speed, 1.0)[:, None], v)
    out = np.empty(n)
    a, vmax = params.pursuer_max_accel, params.pursuer_max_speed
    run_rows(
        _support_rows, n, np.ascontiguousarray(v), np.ascontiguousarray(alpha),
        np.ascontiguousarray(t * a / vmax), out,
    )  # fmt: skip
    return out * vmax * vmax / a


def plan_thrust(plan: StraightLinePlan, elapsed: npt.ArrayLike) -> FloatArray:
    """The plan's thrust (``(N, 2)``, norm ``āP``) after ``elapsed`` seconds (scalar or
    ``(N,)``): along the free arc, tangential on the slide, along ``d*`` after it."""
    plans = plan.plan
    t = np.broadcast_to(np.asarray(elapsed, dtype=np.float64), (len(plans),))
    p = plan.params
    out = np.empty((len(plans), 2))
    _thrust_rows(plans, np.ascontiguousarray(t * p.pursuer_max_accel / p.pursuer_max_speed), out)
    return out * p.pursuer_max_accel
