"""Exact, closed-form, batched dynamics of the game and in-step capture detection.

This module is the single implementation of the motion shared by every layer of the project (the
PettingZoo env, the Gymnasium role envs, the batched vector env and the Nash solver's rollouts). It
is pure NumPy, float64, batched over a leading axis ``N`` and free of any Gymnasium import.

State ``x = (xP, yP, vPx, vPy, xE, yE)`` as in the paper (Section II). Controls are held constant
over a step and given in *physical units*: the pursuer's thrust ``u`` with ``|u| <= ā_P`` and the
evader's velocity ``w`` with ``|w| <= v̄_E``. They are validated by the env layer, not here.

Pursuer (double integrator with a hard speed cap ``|v| <= v̄_P``). The motion is the projected
dynamics ``v' = u`` off the cap, ``v' = u - (u·v̂)v̂`` on the cap while ``u·v > 0``:

* Free phase (``|v| < v̄_P``, or on the cap with ``u·v <= 0``): ``v(t) = v0 + u t`` (eq. (vpt)),
  ``p(t) = p0 + v0 t + u t²/2`` (eq. (pt)). The speed reaches the cap at the positive root of the
  convex quadratic ``|v0 + u t|² = v̄_P²`` (eq. (tptp) for ``|u| = ā_P``), which is unique because
  the quadratic is ``<= 0`` at ``t = 0``, and has a negative slope there if it is ``0``.
* Sliding phase (on the cap with ``u·v > 0``): ``|v| = v̄_P`` and the velocity turns toward the
  thrust. With ``A = |u|``, ``c = A / v̄_P`` and ``ψ`` the angle from ``v`` to ``u``,
  ``dψ/dt = -c sin ψ``, hence ``tan(ψ/2) = k e^{-ct}`` with ``k = tan(ψ0/2)``, ``|ψ0| <= π/2``.
  ``ψ`` relaxes monotonically to 0, so under constant thrust the pursuer never leaves the cap and a
  step holds at most one free -> sliding transition. With ``û = u/A`` and ``û⊥`` its left normal,
  ``v = v̄_P (cos ψ û - sin ψ û⊥)`` and the position integrals are
  ``∫ sin ψ = (ψ0 - ψ)/c`` and ``∫ cos ψ = (1/c) ln(sin ψ0 / sin ψ)
  = t + (1/c) log1p(k² expm1(-2ct) / (1 + k²))``, written in forms that stay accurate for
  ``ct -> 0`` and ``ψ0 -> 0``. With zero thrust once the cap is reached the pursuer coasts straight,
  which is eq. (op').

Evader (single integrator): ``p_E(t) = p_E0 + w t`` (eq. (et)).

Capture (:func:`step`): the first ``t`` in ``[0, dt]`` with ``|p_E(t) - p_P(t)| <= r``. The relative
position ``d(t) = p_E(t) - p_P(t)`` is C¹ with ``|d''| <= A`` (the pursuer's acceleration is ``u``
off the cap and its tangential part on it), so on any interval ``[a, b]`` of width ``h`` the chord
``L`` between ``d(a)`` and ``d(b)`` satisfies ``|d(t) - L(t)| <= A (t-a)(b-t)/2 <= A h²/8``, and
``dist(0, chord) - A h²/8`` is a rigorous lower bound of ``|d|`` on ``[a, b]``. Moreover
``f = |d|² - r²`` has ``f'' = 2|d'|² + 2 d·d'' >= 2(|d'|² - A|d|)``, so ``f`` is convex on intervals
where the relative speed is large enough, and there Newton's method started at the left end is a
conservative advancement (the tangent is below ``f``) that converges to the first contact. See
:func:`step` for how both are combined.

Arrays returned by :func:`propagate` and :func:`step` are column-major (Fortran-ordered) ``(N, 6)``
arrays: each state component is contiguous, which makes the next call cheap. Use
``np.ascontiguousarray`` where C order matters.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pe_env.params import GameParams

__all__ = [
    "StepResult",
    "project_to_unit_disk",
    "propagate",
    "pursuer_motion",
    "step",
    "time_to_max_speed",
]

FloatArray = NDArray[np.float64]

# Speed bookkeeping on the cap. A speed is "on the cap" once its square exceeds
# v̄² (1 - _CAP_REL); velocities computed on the cap (the slide) and speeds above that threshold in
# the input are given the norm v̄ (1 - _SPEED_MARGIN). Rounding then never takes a stored speed
# above v̄, however the norm is evaluated (hypot, sqrt of a sum of squares), and zero thrust never
# counts as sliding. The margin (3.6e-15 relative) is far below any tolerance of the tests.
_SPEED_MARGIN = 2.0**-48
_CAP_REL = 2.0**-49
# Rows per block of the batched kernels: keeps the temporaries in cache (about 2x faster than one
# pass over 65536 rows on the 2-core reference box).
_CHUNK = 16384

# Capture search (see `step`). Each grid window is split into `_SPLIT` sub-intervals.
_SPLIT = 8
# Finest grid level: the chord error A h²/8 is below _POS_TOL times the scale of the positions,
# i.e. at the level of the rounding of the positions themselves.
_POS_TOL = 2.0**-48
# Newton has converged when its step is below _TIME_TOL * (1 + dt).
_TIME_TOL = 2.0**-50
# Hard cap on the search's iterations. Transversal contacts take ~5, the worst (double roots of
# |d|² - r², e.g. point capture r = 0, where Newton converges linearly) about 55.
_MAX_SEARCH_ITERATIONS = 200


def project_to_unit_disk(a: ArrayLike) -> FloatArray:
    """Project 2-D vectors onto the closed unit disk.

    Args:
        a: array of shape ``(..., 2)``.

    Returns:
        float64 array of the same shape: ``a`` unchanged where ``|a| <= 1``, else ``a / |a|``
        (unit norm up to rounding).
    """
    a = np.array(a, dtype=np.float64)
    norm2 = a[..., 0] * a[..., 0] + a[..., 1] * a[..., 1]
    over = norm2 > 1.0
    if np.any(over):
        a[over] /= np.sqrt(norm2[over])[:, None]
    return a


def time_to_max_speed(velocity: ArrayLike, thrust: ArrayLike, max_speed: float) -> FloatArray:
    """Time for the pursuer's speed to reach the cap under constant thrust, eq. (tptp).

    Args:
        velocity: ``(..., 2)`` pursuer velocity, ``|v| <= max_speed``.
        thrust: ``(..., 2)`` physical thrust.
        max_speed: the cap ``v̄_P > 0``.

    Returns:
        ``(...)`` float64: the positive root of ``|v + u t|² = v̄_P²``; ``0`` on the cap with
        ``u·v >= 0`` and ``u != 0``; ``-2 u·v / |u|²`` on the cap with inward thrust (the speed dips
        and comes back); ``inf`` for zero thrust.
    """
    v = np.asarray(velocity, dtype=np.float64)
    u = np.asarray(thrust, dtype=np.float64)
    vx, vy, ux, uy = np.broadcast_arrays(v[..., 0], v[..., 1], u[..., 0], u[..., 1])
    a = ux * ux + uy * uy
    with np.errstate(all="ignore"):
        t = _time_to_cap(vx, vy, ux, uy, a, float(max_speed))
    return np.where(a > 0.0, t, np.inf)


def _time_to_cap(vx, vy, ux, uy, a, vmax):
    """Positive root of ``a t² + 2 b t + c = 0``, ``a = |u|² > 0``, ``b = u·v``, ``c = |v|² - v̄²``.

    ``c`` is clamped to ``<= 0`` (a speed above the cap by rounding counts as on the cap), so the
    roots have opposite signs (product ``c/a <= 0``) and ``b² - ac >= 0``. With the cancellation-free
    ``q = -(b + sign(b) √(b² - ac))`` the roots are ``q/a`` and ``c/q``; the positive one is their
    ``fmax`` (which also skips the ``0/0`` of ``c/q`` when ``b = c = 0``: on the cap with
    perpendicular thrust, root ``q/a = 0``).
    """
    b = ux * vx + uy * vy
    c = np.minimum(vx * vx + vy * vy - vmax * vmax, 0.0)
    q = -(b + np.copysign(np.sqrt(b * b - a * c), b))
    return np.fmax(q / a, c / q)


def _motion(px, py, vx, vy, ux, uy, t, vmax):
    """Closed-form pursuer motion on 1-D component arrays of equal length (module docstring).

    ``t`` is an array of the same length or a scalar. Returns new arrays ``(px, py, vx, vy)`` at
    time ``t``. The caller sets ``np.errstate(all="ignore")``.
    """
    cap2 = vmax * vmax * (1.0 - _CAP_REL)
    s2 = vx * vx + vy * vy
    if s2.max(initial=0.0) > cap2:  # a speed above the cap (rounding, bad input): back on it
        over = np.flatnonzero(s2 > cap2)
        scale = (vmax * (1.0 - _SPEED_MARGIN)) / np.sqrt(s2[over])
        vx, vy = vx.copy(), vy.copy()
        vx[over] *= scale
        vy[over] *= scale
    # Free phase over the whole interval, eq. (pt) and eq. (vpt): p0 + t (v0 + u t / 2), v0 + u t.
    dvx = ux * t
    dvy = uy * t
    fpx = px + (vx + 0.5 * dvx) * t
    fpy = py + (vy + 0.5 * dvy) * t
    fvx = vx + dvx
    fvy = vy + dvy
    # The free-phase speed² is a convex function of t that starts <= v̄² (== only on the cap), so
    # it is above v̄² at t exactly when the cap was reached before t: only those rows need t_sat
    # and the slide. Zero thrust never gets here (its speed² stays <= cap2).
    capped = np.flatnonzero(fvx * fvx + fvy * fvy > cap2)
    if capped.size:
        if capped.size == px.size:
            cpx, cpy, cvx, cvy, cux, cuy, ct = px, py, vx, vy, ux, uy, t
        else:
            cpx, cpy, cvx, cvy = px[capped], py[capped], vx[capped], vy[capped]
            cux, cuy = ux[capped], uy[capped]
            ct = t[capped] if isinstance(t, np.ndarray) else t
        a = cux * cux + cuy * cuy
        t_sat = np.minimum(_time_to_cap(cvx, cvy, cux, cuy, a, vmax), ct)
        # Free phase up to t_sat (eq. (pt)), then the slide for the rest.
        svx = cvx + cux * t_sat
        svy = cvy + cuy * t_sat
        half = 0.5 * t_sat
        spx = cpx + (cvx + svx) * half
        spy = cpy + (cvy + svy) * half
        out = _slide(spx, spy, svx, svy, cux, cuy, a, ct - t_sat, vmax)
        if capped.size == px.size:
            return out
        fpx[capped], fpy[capped], fvx[capped], fvy[capped] = out
    return fpx, fpy, fvx, fvy


def _slide(px, py, vx, vy, ux, uy, a, tau, vmax):
    """Slide on the cap from ``(p, v)``, ``|v| = v̄``, ``u·v >= 0``, ``a = |u|² > 0``, ``tau >= 0``.

    ``k = tan(ψ0/2) = (v × u) / (|v||u| + v·u)`` (half-angle formula, stable for ``v·u >= 0``;
    ``|v| = v̄`` up to rounding); ``tan(ψ/2) = k e^{-cτ}``;
    ``ψ0 - ψ = 2 atan(-k expm1(-cτ) / (1 + k² e^{-cτ}))`` (difference of arctangents);
    ``∫₀^τ cos ψ = τ + log1p(k² expm1(-2cτ) / (1 + k²)) / c``, ``c = A/v̄``, ``g = 1/c = v̄/A``.
    Returns ``(px, py, vx, vy)``; the speed is ``v̄ (1 - _SPEED_MARGIN)`` up to rounding.
    """
    a_norm = np.sqrt(a)
    k = (vx * uy - vy * ux) / (vmax * a_norm + (vx * ux + vy * uy))
    g = vmax / a_norm
    x = tau * (-1.0 / g)  # -c τ
    e1 = np.exp(x)
    em1 = np.expm1(x)
    em2 = em1 * (e1 + 1.0)  # expm1(-2cτ) = (e^{-cτ} - 1)(e^{-cτ} + 1), accurate for cτ -> 0
    k2 = k * k
    kt = k * e1  # tan(ψ/2)
    kt2 = kt * kt
    gv = (1.0 - _SPEED_MARGIN) * g / (1.0 + kt2)  # v̄ (1 - margin) / A / (1 + tan²(ψ/2))
    cos_g = (1.0 - kt2) * gv  # cos ψ v̄ / A
    sin_g = (kt + kt) * gv  # sin ψ v̄ / A
    # v̄ ∫sin ψ / A = g² (ψ0 - ψ) and v̄ ∫cos ψ / A = g (τ + g log1p(...)).
    int_sin = np.arctan(k * em1 / (1.0 + k2 * e1)) * (-2.0 * g * g)
    int_cos = (tau + np.log1p(k2 * em2 / (1.0 + k2)) * g) * g
    # v = v̄ (cos ψ û - sin ψ û⊥), p = p1 + v̄ (∫cos ψ û - ∫sin ψ û⊥), û⊥ = (-ûy, ûx).
    return (
        px + int_cos * ux + int_sin * uy,
        py + int_cos * uy - int_sin * ux,
        cos_g * ux + sin_g * uy,
        cos_g * uy - sin_g * ux,
    )


def pursuer_motion(
    position: ArrayLike,
    velocity: ArrayLike,
    thrust: ArrayLike,
    t: ArrayLike,
    max_speed: float,
) -> tuple[FloatArray, FloatArray]:
    """Pursuer position and velocity after holding ``thrust`` constant for time ``t`` (closed form).

    Args:
        position: ``(N, 2)`` pursuer position (any leading shape broadcasting with the others).
        velocity: ``(N, 2)`` pursuer velocity, ``|v| <= max_speed`` (a speed above it is treated as
            on the cap).
        thrust: ``(N, 2)`` thrust in physical units (``|u| <= ā_P``; not checked here).
        t: ``(N,)`` or scalar elapsed time, ``>= 0``.
        max_speed: the speed cap ``v̄_P``.

    Returns:
        ``(position, velocity)``, each ``(N, 2)`` float64, the speed ``<= max_speed``: eq. (pt)
        before the speed reaches the cap, the slide along it afterwards (module docstring).
    """
    p = np.asarray(position, dtype=np.float64)
    v = np.asarray(velocity, dtype=np.float64)
    u = np.asarray(thrust, dtype=np.float64)
    shape = np.broadcast_shapes(p.shape, v.shape, u.shape)
    t = np.asarray(t, dtype=np.float64)
    shape = np.broadcast_shapes(shape, (*t.shape, 2) if t.ndim else shape)
    lead = shape[:-1]
    px, py, vx, vy, ux, uy, tt = (
        np.ascontiguousarray(np.broadcast_to(c, lead)).ravel()
        for c in (p[..., 0], p[..., 1], v[..., 0], v[..., 1], u[..., 0], u[..., 1], t)
    )
    with np.errstate(all="ignore"):
        ox, oy, ovx, ovy = _motion(px, py, vx, vy, ux, uy, tt, float(max_speed))
    return (
        np.stack((ox, oy), axis=-1).reshape(shape),
        np.stack((ovx, ovy), axis=-1).reshape(shape),
    )


def _rows_of(a: FloatArray, lo: int, hi: int) -> FloatArray:
    """The components of rows ``lo:hi`` of an ``(N, k)`` array as a ``(k, hi - lo)`` array whose
    rows are contiguous: a view for column-major input, else one transposing copy."""
    block = a[lo:hi].T
    return block if block.strides[1] == block.itemsize else np.ascontiguousarray(block)


def _prepare(state: ArrayLike, thrust: ArrayLike, evader_velocity: ArrayLike, t: ArrayLike):
    state = np.asarray(state, dtype=np.float64)
    u = np.asarray(thrust, dtype=np.float64)
    w = np.asarray(evader_velocity, dtype=np.float64)
    if state.ndim != 2 or state.shape[1] != 6:
        raise ValueError(f"state must have shape (N, 6), got {state.shape}")
    n = state.shape[0]
    if u.shape != (n, 2) or w.shape != (n, 2):
        raise ValueError(
            f"thrust and evader_velocity must have shape ({n}, 2) to match state, got "
            f"{u.shape} and {w.shape}"
        )
    t = np.asarray(t, dtype=np.float64)
    if t.ndim:
        t = np.ascontiguousarray(np.broadcast_to(t, (n,)))
    else:
        t = float(t)
    return state, u, w, n, t


def _advance_block(state, u, w, t, lo, hi, vmax, out_t):
    """Rows ``lo:hi`` advanced by ``t`` into ``out_t[:, lo:hi]`` (``out_t`` is ``(6, N)``)."""
    tb = t[lo:hi] if isinstance(t, np.ndarray) else t
    px, py, vx, vy, ex, ey = _rows_of(state, lo, hi)
    ux, uy = _rows_of(u, lo, hi)
    wx, wy = _rows_of(w, lo, hi)
    out_t[0, lo:hi], out_t[1, lo:hi], out_t[2, lo:hi], out_t[3, lo:hi] = _motion(
        px, py, vx, vy, ux, uy, tb, vmax
    )
    np.add(ex, wx * tb, out=out_t[4, lo:hi])  # eq. (et)
    np.add(ey, wy * tb, out=out_t[5, lo:hi])
    return tb, px, py, ex, ey, wx, wy


def propagate(
    state: ArrayLike,
    thrust: ArrayLike,
    evader_velocity: ArrayLike,
    t: ArrayLike,
    params: GameParams,
) -> FloatArray:
    """State after holding both controls constant for time ``t`` (no capture check).

    Args:
        state: ``(N, 6)`` states ``(xP, yP, vPx, vPy, xE, yE)``.
        thrust: ``(N, 2)`` pursuer thrust, physical units.
        evader_velocity: ``(N, 2)`` evader velocity, physical units.
        t: ``(N,)`` or scalar elapsed time, ``>= 0``.
        params: the game bounds (only ``pursuer_max_speed`` is used).

    Returns:
        ``(N, 6)`` float64 state at time ``t`` (column-major).
    """
    state, u, w, n, t = _prepare(state, thrust, evader_velocity, t)
    out_t = np.empty((6, n))
    vmax = float(params.pursuer_max_speed)
    with np.errstate(all="ignore"):
        for lo in range(0, n, _CHUNK):
            _advance_block(state, u, w, t, lo, min(lo + _CHUNK, n), vmax, out_t)
    return out_t.T


@dataclass(frozen=True)
class StepResult:
    """Outcome of :func:`step` for ``N`` rows.

    Attributes:
        state: ``(N, 6)`` state at the end of the step, or at the capture instant for captured
            rows (equal to :func:`propagate` at ``capture_time``); column-major.
        captured: ``(N,)`` bool: the distance reached ``capture_radius`` at some time in ``[0, dt]``.
        capture_time: ``(N,)`` float64 time since the start of the step of the first contact; NaN
            where not captured.
    """

    state: FloatArray
    captured: NDArray[np.bool_]
    capture_time: FloatArray


def step(
    state: ArrayLike,
    thrust: ArrayLike,
    evader_velocity: ArrayLike,
    dt: ArrayLike,
    params: GameParams,
) -> StepResult:
    """Advance ``N`` games by ``dt`` under constant controls, stopping rows at their first capture.

    Args:
        state: ``(N, 6)`` states ``(xP, yP, vPx, vPy, xE, yE)``, ``|vP| <= v̄_P``.
        thrust: ``(N, 2)`` pursuer thrust, physical units (``|u| <= ā_P``, validated upstream).
        evader_velocity: ``(N, 2)`` evader velocity, physical units.
        dt: ``(N,)`` or scalar step length, ``>= 0``.
        params: the game bounds; capture is ``|p_E - p_P| <= params.capture_radius``.

    Returns:
        A :class:`StepResult`. A row already within the radius at ``t = 0`` is captured at 0.

    Capture detection (first contact to ~1e-15 in time for transversal contacts; no tunnelling):

    1. Early-out on all rows: ``|d(t)| >= |d0| - (v̄_P + |w|) t - A t²/2``; rows with this bound
       above ``r`` at ``t = dt`` are done. The few others are checked with the chord bound on
       ``[0, dt]`` (module docstring), and the remaining candidates are searched, compressed.
    2. Search, vectorised over the candidates with a bounded iteration count. Each row keeps
       ``t_safe`` (no contact on ``[0, t_safe]``) and is in one of two modes:

       * grid: the window ``[t_safe, t_safe + H]`` is split into ``_SPLIT`` sub-intervals and
         their chord bounds evaluated from the closed form. If none can touch, ``t_safe`` jumps to
         the window's end and the window grows. Else the *first* sub-interval that may touch is
         taken: if ``f = |d|² - r²`` is certified convex on it (``f'' >= 2(v_min² - A d_max) > 0``
         from the relative velocities and distances at its ends) it goes to Newton mode; else the
         search zooms into it, down to sub-intervals so short that the chord error ``A h²/8`` is
         below the rounding of the positions, where the contact is the entry of the chord into the
         disk (a stable quadratic root) and a chord that misses the disk clears the sub-interval.
       * Newton on ``f`` from the left end of a convex sub-interval: every step is safe (the tangent
         is below ``f``). It ends at a contact (step below ``~1e-15 (1 + dt)``, quadratic
         convergence for transversal contacts) or, if the tangent's root leaves the sub-interval or
         ``f' >= 0``, with the sub-interval cleared and the row back in grid mode.
    3. Captured rows get their state from :func:`propagate` at the capture time.

    Grazing contacts (a tangential touch: closest approach equal to ``r`` within ~1e-15 relative,
    a set of measure zero) may be reported either way. With ``r = 0`` (point capture) a row is
    captured when the agents pass within ~1e-15 of each other, e.g. head-on collisions.
    """
    state, u, w, n, dt = _prepare(state, thrust, evader_velocity, dt)
    vmax = float(params.pursuer_max_speed)
    r = float(params.capture_radius)
    vmax_margin = vmax * (1.0 + 1e-12)  # speeds are <= v̄ up to rounding
    out_t = np.empty((6, n))
    blocks = []
    with np.errstate(all="ignore"):
        for lo in range(0, n, _CHUNK):
            hi = min(lo + _CHUNK, n)
            tb, px, py, ex, ey, wx, wy = _advance_block(state, u, w, dt, lo, hi, vmax, out_t)
            # Crude lower bound of the distance over the step: |d'| <= |vP| + |w| <= v̄ + |w|.
            reach = r + (vmax_margin + np.sqrt(wx * wx + wy * wy)) * tb
            dx = ex - px
            dy = ey - py
            near = np.flatnonzero(dx * dx + dy * dy <= reach * reach)
            if near.size:
                blocks.append(near + lo)
        captured = np.zeros(n, dtype=bool)
        capture_time = np.full(n, np.nan)
        if blocks:
            rows = np.concatenate(blocks)
            _capture(state, u, w, dt, out_t, rows, vmax, r, captured, capture_time)
    out = out_t.T
    if np.any(captured):
        rows = np.flatnonzero(captured)
        out[rows] = propagate(state[rows], u[rows], w[rows], capture_time[rows], params)
    return StepResult(state=out, captured=captured, capture_time=capture_time)


def _capture(state, u, w, dt, out_t, rows, vmax, r, captured, capture_time):
    """Resolve the candidate ``rows`` of `step` (chord test on ``[0, dt]``, then the search)."""
    s = state[rows]
    px, py, vx, vy, ex, ey = (np.ascontiguousarray(s[:, j]) for j in range(6))
    ux, uy = u[rows, 0], u[rows, 1]
    wx, wy = w[rows, 0], w[rows, 1]
    t_end = dt[rows] if isinstance(dt, np.ndarray) else np.full(rows.size, dt)
    d0x, d0y = ex - px, ey - py
    d1x, d1y = out_t[4, rows] - out_t[0, rows], out_t[5, rows] - out_t[1, rows]
    a_norm = np.sqrt(ux * ux + uy * uy)
    inside = d0x * d0x + d0y * d0y <= r * r
    bound = r + 0.125 * a_norm * t_end * t_end
    search = ~inside & (_segment_dist2(d0x, d0y, d1x, d1y) <= bound * bound)
    captured[rows[inside]] = True
    capture_time[rows[inside]] = 0.0
    if not np.any(search):
        return
    k = np.flatnonzero(search)
    hit, t_hit = _first_contact(
        px[k], py[k], vx[k], vy[k], ux[k], uy[k], ex[k], ey[k], wx[k], wy[k], t_end[k],
        d1x[k], d1y[k], wx[k] - out_t[2, rows[k]], wy[k] - out_t[3, rows[k]], vmax, r,
    )  # fmt: skip
    captured[rows[k[hit]]] = True
    capture_time[rows[k[hit]]] = t_hit[hit]


def _segment_dist2(lx, ly, rx, ry):
    """Squared distance from the origin to the segments ``[l, r]`` (arrays of equal shapes)."""
    ex = rx - lx
    ey = ry - ly
    s = np.clip(-(lx * ex + ly * ey) / np.maximum(ex * ex + ey * ey, 1e-300), 0.0, 1.0)
    qx = lx + s * ex
    qy = ly + s * ey
    return qx * qx + qy * qy


def _convex(ax, ay, avx, avy, bx, by, bvx, bvy, a_norm, h):
    """Whether ``f = |d|² - r²`` is certified convex on ``[a, b]`` (``h = b - a``).

    ``|d'(t)| >= max(|d'(a)| - A(t-a), |d'(b)| - A(b-t)) >= (|d'(a)| + |d'(b)| - A h)/2 = v_min``
    and ``|d| <= max(|d(a)|, |d(b)|) + A h²/8`` (chord bound), so ``f'' >= 2(v_min² - A d_max)``.
    """
    v_min = 0.5 * (np.sqrt(avx * avx + avy * avy) + np.sqrt(bvx * bvx + bvy * bvy) - a_norm * h)
    d_max = np.sqrt(np.maximum(ax * ax + ay * ay, bx * bx + by * by)) + 0.125 * a_norm * h * h
    return (v_min > 0.0) & (v_min * v_min > a_norm * d_max)


class _Search:
    """Per-row state of the capture search of `step` over ``n`` candidate rows (all ``(n,)``)."""

    def __init__(self, px, py, vx, vy, ux, uy, ex, ey, wx, wy, dt, vmax, r):
        self.p = (px, py, vx, vy, ux, uy, ex, ey, wx, wy)
        self.dt = dt
        self.vmax = vmax
        self.r = r
        n = px.size
        self.a_norm = np.sqrt(ux * ux + uy * uy)
        scale = 1.0 + np.abs(px) + np.abs(py) + np.abs(ex) + np.abs(ey) + r
        scale += (vmax + np.sqrt(wx * wx + wy * wy)) * dt
        # Zero thrust: chords are exact (h_fine = inf).
        self.h_fine = np.sqrt(8.0 * _POS_TOL * scale / self.a_norm)
        self.tol = _TIME_TOL * (1.0 + dt)
        # Grid mode: lower end t_safe of the window, relative position and velocity there, width.
        self.lo = [np.zeros(n), ex - px, ey - py, wx - vx, wy - vy]
        self.window = dt.copy()
        # Newton mode: next point, and the certified sub-interval's upper end (time, d, d', width).
        self.t_newton = np.zeros(n)
        self.hi = [np.zeros(n) for _ in range(5)]
        self.width = np.zeros(n)
        self.hit = np.zeros(n, dtype=bool)
        self.t_hit = np.full(n, np.nan)

    def evaluate(self, rows, t):
        """Relative position and velocity ``d, d'`` of ``rows`` at times ``t`` (flat arrays)."""
        px, py, vx, vy, ux, uy, ex, ey, wx, wy = (c[rows] for c in self.p)
        qx, qy, qvx, qvy = _motion(px, py, vx, vy, ux, uy, t, self.vmax)
        return ex + wx * t - qx, ey + wy * t - qy, wx - qvx, wy - qvy

    def regrid(self, rows, t, d, window):
        """Rows cleared up to ``t`` (d, d' there) go (back) to grid mode; returns those not done."""
        self.lo[0][rows] = t
        for j in range(4):
            self.lo[j + 1][rows] = d[j]
        self.window[rows] = np.minimum(window, self.dt[rows] - t)
        return rows[t < self.dt[rows]]

    def enter_newton(self, rows, a, da, b, db):
        """Start Newton on the certified ``[a, b]`` from ``a``; returns ``(newton, grid)`` rows."""
        self.hi[0][rows] = b
        for j in range(4):
            self.hi[j + 1][rows] = db[j]
        self.width[rows] = b - a
        return self.newton(rows, a, da)

    def newton(self, rows, t, d):
        """One Newton step on ``f = |d|² - r²`` from ``t`` for ``rows``; ``(newton, grid)`` rows."""
        dx, dy, dvx, dvy = d
        f = dx * dx + dy * dy - self.r * self.r
        fp = 2.0 * (dx * dvx + dy * dvy)
        t_next = t - f / fp
        b = self.hi[0][rows]
        contact = f <= 0.0  # only by rounding next to a root: every iterate is outside
        passed = ~contact & ((fp >= 0.0) | ~(t_next <= b))
        converged = ~contact & ~passed & (t_next - t <= self.tol[rows])
        done = contact | converged
        self.hit[rows[done]] = True
        self.t_hit[rows[done]] = np.where(contact, t, t_next)[done]
        going = ~done & ~passed
        self.t_newton[rows[going]] = t_next[going]
        cleared = rows[passed]
        grid = self.regrid(
            cleared,
            self.hi[0][cleared],
            [self.hi[j][cleared] for j in range(1, 5)],
            self.width[cleared] * _SPLIT,
        )
        return rows[going], grid

    def grid(self, rows, tg, d):
        """One grid iteration for ``rows`` (times ``tg`` ``(n, m)``); ``(newton, grid)`` rows."""
        m = _SPLIT
        dx, dy, dvx, dvy = (c.reshape(-1, m) for c in d)
        t0 = self.lo[0][rows]
        t_end = tg[:, -1]
        h = (t_end - t0) / m
        left = [np.concatenate((self.lo[j + 1][rows, None], c[:, :-1]), axis=1) for j, c in
                enumerate((dx, dy, dvx, dvy))]  # fmt: skip
        dist2 = _segment_dist2(left[0], left[1], dx, dy)
        bound = self.r + 0.125 * self.a_norm[rows] * h * h
        maybe = dist2 <= (bound * bound)[:, None]
        any_maybe = maybe.any(axis=1)
        # Nothing can touch in the window: clear it and grow the window.
        none = ~any_maybe
        grid_rows = [
            self.regrid(
                rows[none], t_end[none], [c[none, -1] for c in (dx, dy, dvx, dvy)],
                (t_end - t0)[none] * m,
            )
        ]  # fmt: skip
        sel = np.flatnonzero(any_maybe)
        k = maybe[sel].argmax(axis=1)
        rows = rows[sel]
        t0, h = t0[sel], h[sel]
        a = np.where(k > 0, tg[sel, k - 1], t0)
        b = tg[sel, k]
        da = [c[sel, k] for c in left]
        db = [c[sel, k] for c in (dx, dy, dvx, dvy)]
        a_norm = self.a_norm[rows]
        convex = _convex(*da, *db, a_norm, b - a)
        fine = ~convex & (h <= self.h_fine[rows])
        zoom = ~convex & ~fine
        # Convex sub-interval: Newton from its left end.
        j = np.flatnonzero(convex)
        newton_rows, more = self.enter_newton(
            rows[j], a[j], [c[j] for c in da], b[j], [c[j] for c in db]
        )
        grid_rows.append(more)
        # Zoom into the first sub-interval that may touch.
        j = np.flatnonzero(zoom)
        grid_rows.append(self.regrid(rows[j], a[j], [c[j] for c in da], b[j] - a[j]))
        # Finest level: the chord's entry into the disk, or the sub-interval is cleared.
        j = np.flatnonzero(fine)
        if j.size:
            ax, ay = da[0][j], da[1][j]
            cx, cy = db[0][j] - ax, db[1][j] - ay
            cc = cx * cx + cy * cy
            dot = ax * cx + ay * cy
            excess = ax * ax + ay * ay - self.r * self.r  # > 0: a is outside the disk
            disc = dot * dot - cc * excess  # >= 0 iff the chord's line meets the disk
            # First root of |a + s c|² = r², rationalised: s = excess / (√disc - a·c), in [0, 1].
            s = excess / (np.sqrt(np.maximum(disc, 0.0)) - dot)
            enters = (disc >= 0.0) & (dot < 0.0) & (s <= 1.0)
            t_c = a[j] + s * (b[j] - a[j])
            self.hit[rows[j[enters]]] = True
            self.t_hit[rows[j[enters]]] = t_c[enters]
            j = j[~enters]
            grid_rows.append(self.regrid(rows[j], b[j], [c[j] for c in db], (b[j] - a[j]) * m))
        return newton_rows, np.concatenate(grid_rows)


def _first_contact(px, py, vx, vy, ux, uy, ex, ey, wx, wy, dt, d1x, d1y, dv1x, dv1y, vmax, r):
    """First ``t`` in ``(0, dt]`` with ``|d(t)| <= r`` for rows with ``|d(0)| > r`` (see `step`).

    All arguments are ``(n,)`` component arrays of the candidate rows (``vmax``, ``r`` scalars);
    ``d1``, ``dv1`` are the relative position and velocity at ``dt``. Returns
    ``(hit (n,) bool, t (n,) float64)``, ``t`` NaN where not ``hit``.
    """
    srch = _Search(px, py, vx, vy, ux, uy, ex, ey, wx, wy, dt, vmax, r)
    m = _SPLIT
    n = px.size
    all_rows = np.arange(n)
    # Whole step certified convex: Newton from t = 0 directly.
    convex = _convex(*[c for c in srch.lo[1:]], d1x, d1y, dv1x, dv1y, srch.a_norm, dt)
    j = all_rows[convex]
    newton_rows, grid_more = srch.enter_newton(
        j, np.zeros(j.size), [c[j] for c in srch.lo[1:]], dt[j], [d1x[j], d1y[j], dv1x[j], dv1y[j]]
    )
    grid_rows = np.concatenate((all_rows[~convex], grid_more))
    fractions = np.arange(1, m + 1, dtype=np.float64) / m
    for _ in range(_MAX_SEARCH_ITERATIONS):
        ng, nn = grid_rows.size, newton_rows.size
        if ng + nn == 0:
            break
        t0 = srch.lo[0][grid_rows]
        t_end = np.minimum(t0 + srch.window[grid_rows], srch.dt[grid_rows])
        tg = t0[:, None] + (t_end - t0)[:, None] * fractions
        tg[:, -1] = t_end
        eval_rows = np.concatenate((np.repeat(grid_rows, m), newton_rows))
        eval_t = np.concatenate((tg.ravel(), srch.t_newton[newton_rows]))
        d = srch.evaluate(eval_rows, eval_t)
        new_newton, new_grid = srch.newton(newton_rows, eval_t[ng * m :], [c[ng * m :] for c in d])
        g_newton, g_grid = srch.grid(grid_rows, tg, [c[: ng * m] for c in d])
        newton_rows = np.concatenate((new_newton, g_newton))
        grid_rows = np.concatenate((new_grid, g_grid))
    else:
        if grid_rows.size + newton_rows.size:
            warnings.warn(
                f"capture search did not converge for {grid_rows.size + newton_rows.size} rows "
                f"in {_MAX_SEARCH_ITERATIONS} iterations (grazing contacts); counting the ones in "
                "Newton mode as captured at their last iterate. Please report the states.",
                RuntimeWarning,
                stacklevel=4,
            )
            srch.hit[newton_rows] = True
            srch.t_hit[newton_rows] = srch.t_newton[newton_rows]
    return srch.hit, srch.t_hit
