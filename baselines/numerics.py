"""Root finding shared by the solvers: one compiled copy of each method.

* :func:`cubic_real_roots` and :func:`quartic_roots` are scalar ``numba`` kernels (called from the
  other kernels); :func:`quartic_roots_batch` applies the quartic to arrays of coefficients.
* :func:`golden_min` is a vectorised golden-section search over rows for NumPy callers whose
  objective is a Python function (the HJI policy's refinement).

The quartic is the one every tangency and first-contact condition of the game reduces to:
``f(t) = -t⁴/4 + c3 t³ + c2 t² + c1 t + c0`` (``|d + v t|² - (R(t))²`` with a radius quadratic in
``t``). Its roots in ``(0, hi]`` are bracketed between the critical points (the closed-form cubic
``f' = 0``, polished by Newton), each monotone piece with a sign change holds one root, found by
safeguarded Newton (Illinois regula falsi when a step leaves the bracket) to full precision; a
critical point where ``|f|`` is at rounding level of the terms counts as a double root, so a
tangency that rounding would turn into a complex pair is kept. No root filter of the form
``t >= 2 v̄E/āP`` is used (the paper's Algorithm 1 has one; it drops the right root).

The bracketed 1-D searches over a solver's own functions (Illinois, golden section) live beside
those functions, one copy per solver: ``baselines.nash._searches`` (over the contact curve's
functions, chosen by id) and ``baselines.straight_line``. A single copy here would take the
function as an argument, and numba cannot cache a kernel that passes one ("Cannot cache
compiled function ... as it uses dynamic globals"): every process would compile the solvers
again.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import numpy.typing as npt
from numba import njit

from baselines._jit_cache import refresh

# Every kernel that calls another module's kernel imports this module: the disk cache is
# checked against the kernels' sources here, before any kernel is loaded from it.
refresh()

__all__ = [
    "cubic_real_roots",
    "golden_min",
    "quartic_roots",
    "quartic_roots_batch",
    "run_rows",
    "set_threads",
]

FloatArray = npt.NDArray[np.float64]

TWO_PI = 2.0 * math.pi
# A critical point of a quartic with |value| <= DOUBLE_ROOT_TOL * (scale of its terms) is a
# double root.
DOUBLE_ROOT_TOL = 1e-14
NAN = math.nan


@njit(cache=True, error_model="numpy")
def cubic_real_roots(b, c, d):
    """Real roots of ``t³ + b t² + c t + d = 0``: a tuple of three floats, NaN where not real.

    Trigonometric form for three real roots, Cardano (cancellation-free) for one; two Newton
    polishing steps.
    """
    p = c - b * b / 3.0
    q = (2.0 * b * b / 27.0 - c / 3.0) * b + d
    disc = (0.5 * q) ** 2 + (p / 3.0) ** 3
    if disc < 0.0:
        m = 2.0 * math.sqrt(max(-p / 3.0, 0.0))
        den = p * m
        arg = 3.0 * q / den if den != 0.0 else (math.inf if q > 0 else -math.inf)
        arg = min(max(arg, -1.0), 1.0)
        phi = math.acos(arg) / 3.0
        r0 = m * math.cos(phi)
        r1 = m * math.cos(phi - TWO_PI / 3.0)
        r2 = m * math.cos(phi - 2.0 * TWO_PI / 3.0)
    else:
        sq = math.sqrt(disc)
        u = np.cbrt(-0.5 * q - (sq if q >= 0.0 else -sq))
        r0 = u - p / (3.0 * u) if u != 0.0 else 0.0
        r1 = NAN
        r2 = NAN
    shift = b / 3.0
    r0 = _cubic_polish(r0 - shift, b, c, d)
    r1 = _cubic_polish(r1 - shift, b, c, d)
    r2 = _cubic_polish(r2 - shift, b, c, d)
    return r0, r1, r2


@njit(cache=True, error_model="numpy")
def _cubic_polish(t, b, c, d):
    for _ in range(2):
        f = ((t + b) * t + c) * t + d
        fp = (3.0 * t + 2.0 * b) * t + c
        step = f / fp if fp != 0.0 else 0.0
        if abs(step) < 1e-3 * (1.0 + abs(t)):
            t = t - step
    return t


@njit(cache=True, error_model="numpy")
def _sort4(r):
    """Sort a length-4 array in place, NaN last (as ``np.sort``)."""
    n = 0
    for i in range(4):
        if not math.isnan(r[i]):
            r[n] = r[i]
            n += 1
    for i in range(1, n):
        x = r[i]
        j = i - 1
        while j >= 0 and r[j] > x:
            r[j + 1] = r[j]
            j -= 1
        r[j + 1] = x
    for i in range(n, 4):
        r[i] = NAN


@njit(cache=True, error_model="numpy")
def _qf(t, c3, c2, c1, c0):
    return (((-0.25 * t + c3) * t + c2) * t + c1) * t + c0


@njit(cache=True, error_model="numpy")
def _qscale(t, s3, s2, s1, s0):
    return (((0.25 * t + s3) * t + s2) * t + s1) * t + s0


@njit(cache=True, error_model="numpy")
def _quartic_piece(a, b, fa, fb, c3, c2, c1, c0):
    """The root of the quartic in the monotone bracket ``[a, b]`` (``fa fb < 0``).

    Safeguarded Newton, Illinois-weighted regula falsi when a Newton step leaves the bracket; it
    stops when the step is at rounding level or ``f(t)`` is below the evaluation error of
    Horner's rule (~1e-15 of the sum of the terms' magnitudes).
    """
    s3, s2, s1, s0 = abs(c3), abs(c2), abs(c1), abs(c0)
    t = a - fa * (b - a) / (fb - fa)
    side = 0.0
    for it in range(69):
        ft = _qf(t, c3, c2, c1, c0)
        fp = ((-t + 3.0 * c3) * t + 2.0 * c2) * t + c1
        at = abs(t)
        noise = _qscale(at, s3, s2, s1, s0) * 1e-15
        left = (math.copysign(1.0, ft) < 0.0) == (math.copysign(1.0, fa) < 0.0)  # signbits
        if left:
            a2, b2, fa2 = t, b, ft
            fb2 = 0.5 * fb if side > 0 else fb
        else:
            a2, b2, fb2 = a, t, ft
            fa2 = 0.5 * fa if side < 0 else fa
        tn = t - ft / fp if fp != 0.0 else (math.inf if ft != 0.0 else math.nan)
        den = fb2 - fa2
        rf = a2 - fa2 * (b2 - a2) / den if den != 0.0 else math.nan
        if not (rf > a2 and rf < b2):
            rf = 0.5 * (a2 + b2)
        # A Newton step that overshoots an end of the bracket by a rounding-level amount puts
        # the root at that end (the safeguard would otherwise bisect towards it for ~40 steps).
        near_a = tn <= a2 and a2 - tn <= 2e-15 * (1.0 + abs(a2))
        near_b = tn >= b2 and tn - b2 <= 2e-15 * (1.0 + abs(b2))
        if tn > a2 and tn < b2:
            pass
        elif near_a:
            tn = a2
        elif near_b:
            tn = b2
        else:
            tn = rf
        conv = abs(tn - t) <= 2e-15 * (1.0 + at) or abs(ft) <= noise or b2 <= a2
        conv = conv or near_a or near_b
        if ft == 0.0:
            tn = t
        t, a, b, fa, fb = tn, a2, b2, fa2, fb2
        side = 1.0 if left else -1.0
        # Nine steps unconditionally (most brackets converge in 8-10), then until converged.
        if it >= 8 and conv:
            break
    return t


@njit(cache=True, error_model="numpy")
def quartic_roots(c0, c1, c2, c3, hi, out):
    """Roots in ``(0, hi]`` of ``f(t) = -t⁴/4 + c3 t³ + c2 t² + c1 t + c0``, written to ``out``
    (length 4), sorted, NaN-padded (module docstring)."""
    k0, k1, k2 = cubic_real_roots(-3.0 * c3, -2.0 * c2, -c1)
    crit = out  # scratch: the critical points, then the roots
    crit[0] = k0 if (k0 > 0.0 and k0 < hi) else NAN
    crit[1] = k1 if (k1 > 0.0 and k1 < hi) else NAN
    crit[2] = k2 if (k2 > 0.0 and k2 < hi) else NAN
    crit[3] = NAN
    _sort4(crit)
    cr0, cr1, cr2 = crit[0], crit[1], crit[2]
    e0 = 0.0
    prev = 0.0
    if not math.isnan(cr0):
        prev = cr0
    e1 = prev
    if not math.isnan(cr1):
        prev = cr1
    e2 = prev
    if not math.isnan(cr2):
        prev = cr2
    e3 = prev
    e4 = max(hi, prev)
    s3, s2, s1, s0 = abs(c3), abs(c2), abs(c1), abs(c0)
    f0 = _qf(e0, c3, c2, c1, c0)
    f1 = _qf(e1, c3, c2, c1, c0)
    f2 = _qf(e2, c3, c2, c1, c0)
    f3 = _qf(e3, c3, c2, c1, c0)
    f4 = _qf(e4, c3, c2, c1, c0)
    d0 = abs(f1) <= DOUBLE_ROOT_TOL * _qscale(e1, s3, s2, s1, s0) and not math.isnan(cr0)
    d1 = abs(f2) <= DOUBLE_ROOT_TOL * _qscale(e2, s3, s2, s1, s0) and not math.isnan(cr1)
    d2 = abs(f3) <= DOUBLE_ROOT_TOL * _qscale(e3, s3, s2, s1, s0) and not math.isnan(cr2)
    r0 = _quartic_piece(e0, e1, f0, f1, c3, c2, c1, c0) if (f0 * f1 < 0.0 and e1 > e0) else NAN
    r1 = _quartic_piece(e1, e2, f1, f2, c3, c2, c1, c0) if (f1 * f2 < 0.0 and e2 > e1) else NAN
    r2 = _quartic_piece(e2, e3, f2, f3, c3, c2, c1, c0) if (f2 * f3 < 0.0 and e3 > e2) else NAN
    r3 = _quartic_piece(e3, e4, f3, f4, c3, c2, c1, c0) if (f3 * f4 < 0.0 and e4 > e3) else NAN
    # A double root at the critical point closing piece k, where neither neighbour found a root.
    if d0 and math.isnan(r0) and math.isnan(r1):
        r0 = cr0
    if d1 and math.isnan(r1) and math.isnan(r2):
        r1 = cr1
    if d2 and math.isnan(r2) and math.isnan(r3):
        r2 = cr2
    out[0], out[1], out[2], out[3] = r0, r1, r2, r3
    _sort4(out)


@njit(cache=True, nogil=True, error_model="numpy")
def _quartic_rows(c0, c1, c2, c3, hi, out, lo_row, hi_row):
    for i in range(lo_row, hi_row):
        quartic_roots(c0[i], c1[i], c2[i], c3[i], hi[i], out[i])


def quartic_roots_batch(
    c0: FloatArray, c1: FloatArray, c2: FloatArray, c3: FloatArray, hi: FloatArray
) -> FloatArray:
    """:func:`quartic_roots` over 1-D arrays of coefficients: ``(n, 4)`` roots, sorted,
    NaN-padded."""
    arrays = [np.ascontiguousarray(z, dtype=np.float64) for z in (c0, c1, c2, c3, hi)]
    out = np.empty((len(arrays[0]), 4))
    run_rows(_quartic_rows, len(out), *arrays, out)
    return out


# Rows per task of a parallel batch, and the rows below which a batch runs on the calling
# thread alone (a task costs ~10 µs to hand out).
_TASK_ROWS = 256
_MIN_PARALLEL = 64
_pool: ThreadPoolExecutor | None = None
_threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


def set_threads(n: int) -> None:
    """The number of threads the compiled kernels share a batch over (default: the CPUs this
    process may run on; 1 runs every batch on the calling thread)."""
    global _threads, _pool
    if int(n) < 1:
        raise ValueError(f"threads must be >= 1, got {n}")
    _threads = int(n)
    if _pool is not None:
        _pool.shutdown(wait=False)
        _pool = None


def _forget_pool() -> None:
    # A forked child has none of the parent's threads: it builds its own pool when it needs one.
    global _pool
    _pool = None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def run_rows(kernel, n: int, *args) -> None:
    """``kernel(*args, lo, hi)`` over the rows ``0:n`` in tasks of :data:`_TASK_ROWS` rows,
    shared by :func:`set_threads` threads (the kernels release the GIL; the tasks are handed out
    as threads free up, so rare slow rows do not hold a whole share back)."""
    global _pool
    if n <= 0:
        return
    if _threads <= 1 or n < _MIN_PARALLEL:
        kernel(*args, 0, n)
        return
    if _pool is None:
        _pool = ThreadPoolExecutor(_threads, thread_name_prefix="pe-env-kernels")
    size = max(_MIN_PARALLEL, min(_TASK_ROWS, -(-n // (4 * _threads))))
    tasks = [_pool.submit(kernel, *args, lo, min(lo + size, n)) for lo in range(0, n, size)]
    for task in tasks:
        task.result()


def golden_min(fun, lo: FloatArray, hi: FloatArray, n_iter: int = 26):
    """Golden-section minimum of ``fun`` (vectorised over rows) on ``[lo, hi]``: ``(x, f)``,
    the best point evaluated (so a minimum at a kink or at an end of the bracket is found too)."""
    g = 0.5 * (np.sqrt(5.0) - 1.0)
    x1 = hi - g * (hi - lo)
    x2 = lo + g * (hi - lo)
    f1, f2 = fun(x1), fun(x2)
    for _ in range(n_iter):
        left = f1 <= f2
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        xn = np.where(left, hi - g * (hi - lo), lo + g * (hi - lo))
        fn = fun(xn)
        x2, f2, x1, f1 = (
            np.where(left, x1, xn),
            np.where(left, f1, fn),
            np.where(left, xn, x2),
            np.where(left, fn, f2),
        )
    return np.where(f1 <= f2, x1, x2), np.minimum(f1, f2)
