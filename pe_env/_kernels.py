"""The compiled kernels of :mod:`pe_env.dynamics` (numba, cached to disk), imported on first use.

The one implementation of the motion over a step: the actions' projection onto the unit disk,
the pursuer's free phase, its time to reach the cap, its slide along the cap, the evader's
straight motion and the early-out of the capture test (see :mod:`pe_env.dynamics`, whose
docstring gives the maths). Every row of a batch and the one game of the scalar envs run the same
row functions (inlined into the compiled loops), so they give the same bits.

The slide needs ``expm1``, ``arctan`` and ``log1p``. Those are NumPy's ufuncs, called between the
compiled passes on the batch's sliding rows (the C library's functions, which a compiled loop
would call, differ from NumPy's SIMD versions in the last bit, and are slower): a pass gives
each sliding row the argument of ``expm1`` (:func:`step_rows`, :func:`motion_rows`), the next the
arguments of ``arctan`` and ``log1p`` (:func:`slide_arguments`), the last the state
(:func:`slide_finish`). The sliding rows' data travels in a ``(SLIDE_FIELDS, m)`` buffer.

Importing numba costs about 0.4 s, so ``import pe_env`` does not import this module:
:func:`pe_env.dynamics.kernels` does, on the first step. Without numba (it is a dependency of
the package; a test removes it) the same functions run interpreted, far slower, with the same
bits: their arithmetic is Python's (IEEE double, no fused operations), and they divide by zero
only on NumPy's floats, whose IEEE results are numba's. No ``parallel=True``: the evaluation
forks worker processes, which a GNU OpenMP runtime started in the parent would abort.
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit

    COMPILED = True
except ImportError:  # NumPy alone: the same functions, interpreted (slowly)
    COMPILED = False

    def njit(*args, **kwargs):
        """No numba: the functions run as they are written."""
        return args[0] if args and callable(args[0]) else (lambda function: function)


# Speed bookkeeping on the cap (relative to v̄, far below any tolerance of interest):
# * velocities computed on the cap, and input speeds found above it, get the norm
#   v̄ (1 - _SPEED_MARGIN), so that rounding never takes a stored speed above v̄, however the norm is
#   evaluated (hypot, sqrt of a sum of squares);
# * a row starts on the cap when its speed² exceeds v̄² (1 - _ON_CAP_REL) (this includes the
#   stored speeds), and then slides from t = 0 if u·v > 0;
# * a free-phase speed² above v̄² (1 - _OVER_CAP_REL) at the end of the interval means that the
#   cap was reached (or is exceeded by rounding) before it. Stored speeds are below that, so zero
#   or inward thrust on the cap stays on the free-phase path.
_SPEED_MARGIN = 2.0**-48
_ON_CAP_REL = 2.0**-45
_OVER_CAP_REL = 2.0**-49
_TINY_THRUST = 1e-100  # |u| / v̄ below which a thrust counts as zero on the cap

# IEEE arithmetic as NumPy's: a division by zero gives an infinity or NaN, not an exception.
_jit = njit(cache=True, error_model="numpy", nogil=True)
# The row functions are inlined into the loops that call them (numba compiles each function on
# its own, so LLVM would not inline them, and a call of a function of tuples costs more than
# its arithmetic).
_inline = njit(cache=True, error_model="numpy", nogil=True, inline="always")

# Rows of the slide buffer: the slide's start position, the thrust, |u|, the slide's duration,
# k = tan(ψ0/2), then the arguments (in place: the values) of expm1, arctan and log1p.
_PX, _PY, _UX, _UY, _A_NORM, _TAU, _K, _EXPM1, _ARCTAN, _LOG1P = range(10)
SLIDE_FIELDS = 10
EXPM1, ARCTAN, LOG1P = _EXPM1, _ARCTAN, _LOG1P


@_inline
def _fmax(x, y):
    """``np.fmax`` of two floats: the larger, ignoring a NaN."""
    return x if (y != y or x >= y) else y


@_inline
def unit_disk(x, y, scale):
    """``scale * (a / sqrt(max(|a|², 1)))``: the vector ``a = (x, y)`` projected onto the unit
    disk (unchanged, bit for bit, where ``|a| <= 1``) and scaled (skipped for ``scale = 1``).
    ``max`` as ``np.maximum``: a NaN propagates."""
    norm2 = x * x + y * y
    if norm2 < 1.0:
        norm2 = 1.0
    norm = math.sqrt(norm2)
    x = x / norm  # exact where the norm is 1
    y = y / norm
    if scale != 1.0:
        x = x * scale
        y = y * scale
    return x, y


@_inline
def time_to_cap(vx, vy, ux, uy, a, vmax):
    """Positive root of ``a t² + 2 b t + c = 0``, ``a = |u|² > 0``, ``b = u·v``, ``c = |v|² - v̄²``.

    ``c`` is clamped to ``<= 0`` (a speed above the cap by rounding counts as on the cap), so the
    roots have opposite signs (product ``c/a <= 0``) and ``b² - ac >= 0``. With the
    cancellation-free ``q = -(b + sign(b) √(b² - ac))`` the roots are ``q/a`` and ``c/q``; the
    positive one is their ``fmax`` (which also skips the ``0/0`` of ``c/q`` when ``b = c = 0``: on
    the cap with perpendicular thrust, root ``q/a = 0``).
    """
    b = ux * vx + uy * vy
    c = vx * vx + vy * vy - vmax * vmax
    if c > 0.0:  # as np.minimum(c, 0): NaN stays NaN
        c = 0.0
    q = -(b + math.copysign(math.sqrt(b * b - a * c), b))
    # q = 0 only for b = c = 0: c/q is 0/0, NaN, which fmax skips (written out for the
    # interpreted functions, whose floats would raise ZeroDivisionError)
    return _fmax(q / a, c / q if q != 0.0 else math.nan)


@_inline
def pursuer_start(px, py, vx, vy, ux, uy, t, vmax):
    """The pursuer's motion over ``t`` up to the slide's transcendental functions.

    Returns ``(sliding, x0, x1, x2, x3, a_norm, tau, k)``. Not sliding: ``(x0, x1, x2, x3)`` is
    the state ``(px, py, vx, vy)`` at ``t``. Sliding: the slide starts at position ``(x0, x1)``,
    lasts ``tau`` under the thrust ``u`` (``a_norm = |u| > 0``) with ``k = tan(ψ0/2)``
    (:func:`slide_arguments`, :func:`slide_end`).

    On the cap (up to the rounding margin) with ``u·v > 0`` (the bound on ``u·v`` also keeps
    ``|u| > 1e-100 v̄``: ``v̄/|u|`` must not overflow): the slide from ``t = 0``. Else the free
    phase, eq. (vpt) and eq. (pt): ``v0 + u t``, ``p0 + (v0 + v(t)) t / 2``, whose speed² is a
    convex function of ``t`` that starts ``<= v̄²``, so it is above ``v̄²`` at ``t`` exactly when
    the cap was reached before ``t``: then free until ``t_sat`` (eq. (tptp)) and the slide after.
    Zero thrust (below ``1e-100 v̄``), or a cap not reached before ``t`` (the speed is above the
    threshold only by rounding, or the input speed is above ``v̄``), keeps the free phase with the
    velocity put back on the cap.
    """
    vmax2 = vmax * vmax
    b = ux * vx + uy * vy
    if vx * vx + vy * vy > vmax2 * (1.0 - _ON_CAP_REL) and b > _TINY_THRUST * vmax2:
        a_norm = math.sqrt(ux * ux + uy * uy)
        return True, px, py, 0.0, 0.0, a_norm, t, slide_k(vx, vy, ux, uy, a_norm, b, vmax)
    half_t = 0.5 * t
    fvx = ux * t + vx
    fvy = uy * t + vy
    fpx = (vx + fvx) * half_t + px
    fpy = (vy + fvy) * half_t + py
    if not fvx * fvx + fvy * fvy > vmax2 * (1.0 - _OVER_CAP_REL):
        return False, fpx, fpy, fvx, fvy, 0.0, 0.0, 0.0
    a = ux * ux + uy * uy
    t_sat = 0.0
    if not a < (_TINY_THRUST * vmax) ** 2:
        t_sat = time_to_cap(vx, vy, ux, uy, a, vmax)
    if a < (_TINY_THRUST * vmax) ** 2 or not t_sat < t:
        scale = (vmax * (1.0 - _SPEED_MARGIN)) / math.sqrt(fvx * fvx + fvy * fvy)
        return False, fpx, fpy, fvx * scale, fvy * scale, 0.0, 0.0, 0.0
    svx = vx + ux * t_sat
    svy = vy + uy * t_sat
    half = 0.5 * t_sat
    spx = px + (vx + svx) * half
    spy = py + (vy + svy) * half
    a_norm = math.sqrt(a)
    k = slide_k(svx, svy, ux, uy, a_norm, svx * ux + svy * uy, vmax)
    return True, spx, spy, 0.0, 0.0, a_norm, t - t_sat, k


# The slide on the cap from (p, v), |v| = v̄, u·v >= 0, A = |u| > 0, for tau >= 0, in three
# parts around NumPy's transcendental functions:
#   k = tan(ψ0/2) = (v × u) / (|v||u| + v·u) (half-angle formula, stable for v·u >= 0; |v| = v̄ up
#   to rounding); tan(ψ/2) = k e^{-cτ};
#   ψ0 - ψ = 2 atan(-k expm1(-cτ) / (1 + k² e^{-cτ})) (difference of arctangents);
#   ∫₀^τ cos ψ = τ + log1p(k² expm1(-2cτ) / (1 + k²)) / c, c = A/v̄, g = 1/c = v̄/A.
# The speed is v̄ (1 - _SPEED_MARGIN) up to rounding.


@_inline
def slide_k(vx, vy, ux, uy, a_norm, dot, vmax):
    """``k = tan(ψ0/2)`` of the slide from velocity ``v`` (``a_norm = |u|``, ``dot = u·v``)."""
    return (vx * uy - vy * ux) / (vmax * a_norm + dot)


@_inline
def slide_expm1_argument(a_norm, tau, vmax):
    """``-cτ``, whose ``expm1`` is ``e^{-cτ} - 1``."""
    return tau * (a_norm * (-1.0 / vmax))


@_inline
def slide_arctan_log1p_arguments(k, em1):
    """The arguments of ``arctan`` and ``log1p`` from ``k`` and ``em1 = expm1(-cτ)``."""
    e1 = em1 + 1.0  # e^{-cτ}; its absolute accuracy is all that is needed
    em2 = em1 * (e1 + 1.0)  # expm1(-2cτ) = (e^{-cτ} - 1)(e^{-cτ} + 1), accurate for cτ -> 0
    k2 = k * k
    return k * em1 / (1.0 + k2 * e1), k2 * em2 / (1.0 + k2)


@_inline
def slide_end(px, py, ux, uy, a_norm, tau, vmax, k, em1, arctan, log1p):
    """The pursuer's ``(px, py, vx, vy)`` at the slide's end from the slide's data and the values
    of ``expm1``, ``arctan`` and ``log1p``."""
    g = vmax / a_norm
    e1 = em1 + 1.0
    kt = k * e1  # tan(ψ/2)
    kt2 = kt * kt
    gv = ((1.0 - _SPEED_MARGIN) * g) / (1.0 + kt2)  # v̄ (1 - margin) / A / (1 + tan²(ψ/2))
    cos_g = (1.0 - kt2) * gv  # cos ψ v̄ / A
    sin_g = (kt + kt) * gv  # sin ψ v̄ / A
    # v̄ ∫sin ψ / A = g² (ψ0 - ψ) and v̄ ∫cos ψ / A = g (τ + g log1p(...)).
    int_sin = arctan * (g * (-2.0 * g))
    int_cos = (tau + log1p * g) * g
    # v = v̄ (cos ψ û - sin ψ û⊥), p = p1 + v̄ (∫cos ψ û - ∫sin ψ û⊥), û⊥ = (-ûy, ûx).
    return (
        px + int_cos * ux + int_sin * uy,
        py + int_cos * uy - int_sin * ux,
        cos_g * ux + sin_g * uy,
        cos_g * uy - sin_g * ux,
    )


@_inline
def _may_meet(px, py, ex, ey, r, speed_bound, t):
    """Whether the agents may meet within ``t``: ``False`` proves they do not, the distance
    staying above ``|d0| - speed_bound t`` (``speed_bound``: a bound of ``|vP| + |w|``)."""
    reach = r + speed_bound * t
    dx = ex - px
    dy = ey - py
    return dx * dx + dy * dy <= reach * reach


@_inline
def _place(i, m, sliding, x0, x1, x2, x3, ux, uy, a_norm, tau, k, vmax, out, rows, buf):
    """Row ``i``'s :func:`pursuer_start`: a finished motion into ``out[:, i]``, a slide left
    unfinished into column ``m`` of the slide buffer (its row in ``rows[m]``). Returns the
    number of sliding rows with it."""
    if not sliding:
        out[0, i] = x0
        out[1, i] = x1
        out[2, i] = x2
        out[3, i] = x3
        return m
    rows[m] = i
    buf[_PX, m] = x0
    buf[_PY, m] = x1
    buf[_UX, m] = ux
    buf[_UY, m] = uy
    buf[_A_NORM, m] = a_norm
    buf[_TAU, m] = tau
    buf[_K, m] = k
    buf[_EXPM1, m] = slide_expm1_argument(a_norm, tau, vmax)
    return m + 1


@_jit
def step_rows(
    state, thrust, velocity, u_scale, w_scale, dt, vmax, r, w_bound, lo, hi, out, near, rows, buf
):
    """Rows ``lo:hi`` of a batch advanced over ``dt``, the slides left unfinished.

    ``state`` ``(N, 6)``; ``thrust``, ``velocity`` ``(N, 2)`` (float32 or float64): physical
    controls (scale 0) or actions projected onto the unit disk and scaled (``u_scale``,
    ``w_scale`` > 0); ``dt`` ``(N,)`` or ``(1,)``. Writes the state at ``dt`` into ``out``
    ``(6, N)`` (component-major; the sliding rows' pursuer comes with :func:`slide_finish`), and
    into ``near`` whether the agents may meet within the step: ``False`` proves they do not,
    since ``|d'| <= |vP| + |w|``, stored speeds are ``<= v̄`` up to rounding (the ``1e-12``
    margin) and ``|w| <= w_bound``, so the distance stays above ``|d0| - (v̄ + w_bound) t``.
    The sliding rows' indices go to ``rows``, their data to the columns of ``buf`` from 0.
    Returns ``(number of sliding rows, number of near rows)``.
    """
    one_dt = dt.shape[0] == 1
    vmax_margin = vmax * (1.0 + 1e-12)
    m = 0
    count = 0
    for i in range(lo, hi):
        t = dt[0] if one_dt else dt[i]
        ux = np.float64(thrust[i, 0])
        uy = np.float64(thrust[i, 1])
        wx = np.float64(velocity[i, 0])
        wy = np.float64(velocity[i, 1])
        if u_scale > 0.0:
            ux, uy = unit_disk(ux, uy, u_scale)
        if w_scale > 0.0:
            wx, wy = unit_disk(wx, wy, w_scale)
        px = state[i, 0]
        py = state[i, 1]
        ex = state[i, 4]
        ey = state[i, 5]
        sliding, x0, x1, x2, x3, a_norm, tau, k = pursuer_start(
            px, py, state[i, 2], state[i, 3], ux, uy, t, vmax
        )
        m = _place(i, m, sliding, x0, x1, x2, x3, ux, uy, a_norm, tau, k, vmax, out, rows, buf)
        out[4, i] = wx * t + ex  # eq. (et)
        out[5, i] = wy * t + ey
        close = _may_meet(px, py, ex, ey, r, vmax_margin + w_bound, t)
        near[i] = close
        count += close
    return m, count


@_jit
def motion_rows(px, py, vx, vy, ux, uy, t, vmax, lo, hi, out, rows, buf):
    """The pursuer's motion of rows ``lo:hi`` of ``(n,)`` component arrays over ``t`` (``(n,)``
    or ``(1,)``) into ``out`` ``(4, n)``, the slides left unfinished as in :func:`step_rows`.
    Returns the number of sliding rows."""
    one_t = t.shape[0] == 1
    m = 0
    for i in range(lo, hi):
        sliding, x0, x1, x2, x3, a_norm, tau, k = pursuer_start(
            px[i], py[i], vx[i], vy[i], ux[i], uy[i], t[0] if one_t else t[i], vmax
        )
        m = _place(
            i, m, sliding, x0, x1, x2, x3, ux[i], uy[i], a_norm, tau, k, vmax, out, rows, buf
        )
    return m


@_jit
def slide_arguments(buf, m):
    """The arguments of ``arctan`` and ``log1p`` of the first ``m`` sliding rows of ``buf``,
    whose ``expm1`` row holds the values."""
    for j in range(m):
        buf[_ARCTAN, j], buf[_LOG1P, j] = slide_arctan_log1p_arguments(buf[_K, j], buf[_EXPM1, j])


@_jit
def slide_finish(buf, m, rows, vmax, out):
    """The pursuer's state at the end of the first ``m`` slides of ``buf`` (the transcendental
    functions' values in their rows) into the columns ``rows`` of ``out`` ``(>= 4, N)``."""
    for j in range(m):
        i = rows[j]
        out[0, i], out[1, i], out[2, i], out[3, i] = slide_end(
            buf[_PX, j], buf[_PY, j], buf[_UX, j], buf[_UY, j], buf[_A_NORM, j], buf[_TAU, j], vmax,
            buf[_K, j], buf[_EXPM1, j], buf[_ARCTAN, j], buf[_LOG1P, j],
        )  # fmt: skip


@_jit
def step_one(state, thrust, velocity, u_scale, w_scale, t, vmax, r):
    """:func:`step_rows` of one game (tuples of floats; ``|w|`` bounded by ``w_scale (1 +
    1e-12)`` for actions, by its norm for physical controls). Returns ``(state, near, sliding,
    slide)``: the ``(6,)`` state at ``t``, whose pursuer's part :func:`slide_end_one` gives where
    ``sliding``, and the slide's data (a column of the slide buffer, the argument of ``expm1``
    last)."""
    ux, uy = thrust
    wx, wy = velocity
    if u_scale > 0.0:
        ux, uy = unit_disk(ux, uy, u_scale)
    if w_scale > 0.0:
        wx, wy = unit_disk(wx, wy, w_scale)
        w_bound = w_scale * (1.0 + 1e-12)
    else:
        w_bound = math.sqrt(wx * wx + wy * wy)
    px, py, vx, vy, ex, ey = state
    sliding, x0, x1, x2, x3, a_norm, tau, k = pursuer_start(px, py, vx, vy, ux, uy, t, vmax)
    near = _may_meet(px, py, ex, ey, r, vmax * (1.0 + 1e-12) + w_bound, t)
    return (
        (x0, x1, x2, x3, wx * t + ex, wy * t + ey),
        near,
        sliding,
        (x0, x1, ux, uy, a_norm, tau, k, slide_expm1_argument(a_norm, tau, vmax)),
    )


@_jit
def slide_arguments_one(k, em1):
    """:func:`slide_arguments` of one slide."""
    return slide_arctan_log1p_arguments(k, em1)


@_jit
def slide_end_one(slide, vmax, em1, arctan, log1p):
    """:func:`slide_finish` of one slide (``slide`` as returned by :func:`step_one`)."""
    px, py, ux, uy, a_norm, tau, k, _ = slide
    return slide_end(px, py, ux, uy, a_norm, tau, vmax, k, em1, arctan, log1p)


@_jit
def unit_disk_rows(a, scale, out):
    """:func:`unit_disk` of each row of ``a`` ``(N, 2)`` (float32 or float64) into ``out``
    ``(2, N)``."""
    for i in range(a.shape[0]):
        out[0, i], out[1, i] = unit_disk(np.float64(a[i, 0]), np.float64(a[i, 1]), scale)


@_jit
def time_to_cap_rows(vx, vy, ux, uy, vmax, out):
    """:func:`time_to_cap` of each element of ``(n,)`` arrays into ``out``; ``inf`` for zero
    thrust."""
    for i in range(vx.shape[0]):
        a = ux[i] * ux[i] + uy[i] * uy[i]
        out[i] = time_to_cap(vx[i], vy[i], ux[i], uy[i], a, vmax) if a > 0.0 else np.inf
