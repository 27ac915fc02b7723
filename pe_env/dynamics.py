"""Exact, closed-form, batched dynamics of the game and in-step capture detection.

This module is the single implementation of the motion shared by every layer of the project (the
PettingZoo env, the Gymnasium role envs, the batched vector env and the Nash solver's rollouts). It
is float64, batched over a leading axis ``N`` and free of any Gymnasium import. The motion of each
row runs in compiled loops (:mod:`pe_env._kernels`, numba, imported on the first step) around
NumPy's ``expm1``, ``arctan`` and ``log1p``; the capture search of the few rows that may meet
within a step is NumPy.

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
* Rounding at the cap: speeds computed on the cap are stored as ``v̄_P (1 - 2^-48)`` (so no norm
  evaluates above ``v̄_P``), and a speed within ``2^-46`` (relative) of ``v̄_P`` counts as on the
  cap. These relative ``~1e-14`` offsets are the only departures from the exact solution beyond
  floating-point rounding.

Evader (single integrator): ``p_E(t) = p_E0 + w t`` (eq. (et)).

Capture (:func:`step`): the first ``t`` in ``[0, dt]`` with ``|p_E(t) - p_P(t)| <= r``. The relative
position ``d(t) = p_E(t) - p_P(t)`` is C¹ with ``|d''| <= A`` (the pursuer's acceleration is ``u``
off the cap and its tangential part on it). Hence, for ``s >= 0``,
``|d(t + s)| >= |d(t) + d'(t) s| - A s²/2`` (Taylor), which drives a conservative advancement
toward the first contact that never steps over it, and on any interval ``[a, b]`` of width ``h``
the chord ``L`` between ``d(a)`` and ``d(b)`` satisfies ``|d - L| <= A (t-a)(b-t)/2 <= A h²/8``, so
``dist(0, chord) - A h²/8`` is a rigorous lower bound of ``|d|`` on ``[a, b]`` (the early-out of a
whole step, and a branch-and-bound fallback). See :func:`step`.

Arrays returned by :func:`propagate` and :func:`step` are column-major (Fortran-ordered) ``(N, 6)``
arrays: each state component is contiguous, which makes the next call cheap. Use
``np.ascontiguousarray`` where C order matters.
"""

from __future__ import annotations

import importlib
import math
import sys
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
    "scaled_unit_disk",
    "step",
    "step_actions",
    "step_one",
    "step_one_actions",
    "time_to_max_speed",
]

FloatArray = NDArray[np.float64]

# Rows per block: the compiled passes of the motion run block by block, NumPy's transcendental
# functions on each block's sliding rows between them (their buffer of 10 rows of 8192 floats,
# 640 KiB, stays in cache); the capture search handles its candidates in blocks of this size too.
_CHUNK = 8192


# Capture search (see `step`). Stage 1, conservative advancement: iterations before a row is
# handed to stage 2 (transversal contacts take 2-6).
_ADVANCE_ITERATIONS = 12
# Stage 1 contact: a step below _TIME_TOL * (1 + dt), or a gap |d| - r below _POS_TOL times the
# scale of the positions (the rounding of |d| itself).
_TIME_TOL = 2.0**-50
# Stage 2, grid: each window is split into _SPLIT sub-intervals; bounded iteration count.
_SPLIT = 8
_MAX_GRID_ITERATIONS = 200
# Finest grid level: the chord error A h²/8 is below _POS_TOL times the scale of the positions,
# i.e. at the level of the rounding of the positions themselves.
_POS_TOL = 2.0**-50

_KERNELS = None


def kernels():
    """The compiled kernels (:mod:`pe_env._kernels`), imported on first use: importing numba
    costs about 0.4 s, which ``import pe_env`` does not pay. Without numba (not installed, or
    blocked in ``sys.modules``), a fresh import of the module, whose functions then run
    interpreted; it is not kept, so the compiled kernels return with numba."""
    global _KERNELS
    if _KERNELS is not None and sys.modules.get("numba") is not None:
        return _KERNELS
    name = "pe_env._kernels"
    kept = sys.modules.pop(name, None)
    module = importlib.import_module(name)
    if module.COMPILED:
        _KERNELS = module
    else:
        del sys.modules[name]
        if kept is not None:
            sys.modules[name] = kept
            sys.modules["pe_env"]._kernels = kept  # type: ignore[attr-defined]
    return module


def project_to_unit_disk(a: ArrayLike) -> FloatArray:
    """Project 2-D vectors onto the closed unit disk.

    Args:
        a: array of shape ``(..., 2)``.

    Returns:
        float64 array of the same shape: ``a`` unchanged where ``|a| <= 1``, else ``a / |a|``
        (unit norm up to rounding).
    """
    a = np.asarray(a)
    if a.ndim == 0 or a.shape[-1] != 2:
        raise ValueError(f"vectors must have shape (..., 2), got {a.shape}")
    return np.ascontiguousarray(scaled_unit_disk(a.reshape(-1, 2), 1.0)).reshape(a.shape)


def scaled_unit_disk(a: ArrayLike, scale: float) -> FloatArray:
    """``scale * project_to_unit_disk(a)`` of ``(N, 2)`` vectors: the actions as physical controls.

    The one implementation of the projection (:func:`project_to_unit_disk` calls it with
    ``scale = 1``, and :func:`step_actions` runs its kernel row by row inside the step). ``a`` may
    be float32 (converted exactly) or any real dtype. Returns a column-major ``(N, 2)`` float64
    array: ``scale * (a / sqrt(max(|a|², 1)))``, whose short vectors are unchanged, bit for bit,
    and whose multiplication by ``scale = 1`` is skipped (it is exact).
    """
    a = _as_vectors(a)
    out = np.empty((2, a.shape[0]))
    kernels().unit_disk_rows(a, float(scale), out)
    return out.T


def _as_vectors(a: ArrayLike) -> NDArray[np.floating]:
    """``a`` as an ``(N, 2)`` float32 or float64 array (converted to float64 if of another type)."""
    a = np.asarray(a)
    if a.dtype != np.float64 and a.dtype != np.float32:
        a = a.astype(np.float64)
    if a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"vectors must have shape (N, 2), got {a.shape}")
    return a


class _Controls:
    """One agent's ``(N, 2)`` controls as `step` reads them: physical controls as given
    (``scale`` None), or actions that the kernel projects onto the unit disk and scales row by
    row (:func:`scaled_unit_disk`'s kernel, hence the same bits)."""

    def __init__(self, a: ArrayLike, scale: float | None = None) -> None:
        self.scale = None if scale is None else float(scale)
        self.a = np.asarray(a, dtype=np.float64) if scale is None else _as_vectors(a)

    @property
    def kernel_scale(self) -> float:
        """The kernels' convention: the scale of the actions, 0 for physical controls."""
        return 0.0 if self.scale is None else self.scale

    def rows(self, rows: NDArray[np.intp]) -> FloatArray:
        """The physical controls of ``rows``, ``(len(rows), 2)``."""
        if self.scale is None:
            return self.a[rows]
        return scaled_unit_disk(self.a[rows], self.scale)

    def norm_bound(self) -> float:
        """An upper bound of the controls' norms."""
        if self.a.shape[0] == 0:
            return 0.0
        if self.scale is None:
            return math.sqrt(2.0) * max(float(self.a.max()), -float(self.a.min()))
        # A projected vector has norm 1 up to a few ulps (at most 1 where it was inside).
        return abs(self.scale) * (1.0 + 1e-12)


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
    vx, vy, ux, uy = (
        np.ascontiguousarray(c).ravel()
        for c in np.broadcast_arrays(v[..., 0], v[..., 1], u[..., 0], u[..., 1])
    )
    out = np.empty(vx.size)
    kernels().time_to_cap_rows(vx, vy, ux, uy, float(max_speed), out)
    return out.reshape(np.broadcast_shapes(v.shape[:-1], u.shape[:-1]))


def _motion(px, py, vx, vy, ux, uy, t, vmax):
    """Closed-form pursuer motion (module docstring) of each row of 1-D contiguous component
    arrays of equal length; ``t`` an array of that length or a scalar. Returns
    ``(px, py, vx, vy)`` at time ``t``."""
    t = np.ascontiguousarray(t, dtype=np.float64).reshape(-1)
    n = px.size
    out = np.empty((4, n))
    k = kernels()
    rows, buf = _slide_buffers(n)
    for lo in range(0, n, _CHUNK):
        m = k.motion_rows(px, py, vx, vy, ux, uy, t, vmax, lo, min(lo + _CHUNK, n), out, rows, buf)
        if m:
            _finish_slides(k, buf, m, rows, vmax, out)
    return out[0], out[1], out[2], out[3]


def _slide_buffers(n: int) -> tuple[NDArray[np.intp], FloatArray]:
    """The indices and the data of a block's sliding rows (:mod:`pe_env._kernels`)."""
    size = max(1, min(_CHUNK, n))
    return np.empty(size, dtype=np.intp), np.empty((kernels().SLIDE_FIELDS, size))


def _finish_slides(k, buf, m, rows, vmax, out):
    """The pursuer's state at the end of the ``m`` slides of a block (``buf``: their data, the
    argument of ``expm1`` in its row) into the columns ``rows[:m]`` of ``out``: NumPy's
    ``expm1``, ``arctan`` and ``log1p`` (in place) between the compiled passes."""
    em1 = buf[k.EXPM1, :m]
    np.expm1(em1, out=em1)
    k.slide_arguments(buf, m)
    arctan, log1p = buf[k.ARCTAN, :m], buf[k.LOG1P, :m]
    np.arctan(arctan, out=arctan)
    np.log1p(log1p, out=log1p)
    k.slide_finish(buf, m, rows, vmax, out)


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


def _checked_batch(state: ArrayLike, u_shape: tuple, w_shape: tuple, t: ArrayLike):
    """``(state, n, t)``: the (N, 6) float64 state, its N, and ``t`` as a float or an (N,)
    contiguous array, after checking that the controls' shapes are (N, 2)."""
    state = np.asarray(state, dtype=np.float64)
    if state.ndim != 2 or state.shape[1] != 6:
        raise ValueError(f"state must have shape (N, 6), got {state.shape}")
    n = state.shape[0]
    if u_shape != (n, 2) or w_shape != (n, 2):
        raise ValueError(
            f"thrust and evader_velocity must have shape ({n}, 2) to match state, got "
            f"{u_shape} and {w_shape}"
        )
    t = np.asarray(t, dtype=np.float64)
    if t.ndim:
        t = np.ascontiguousarray(np.broadcast_to(t, (n,)))
    else:
        t = float(t)
    return state, n, t


def _advance(state, u, w, t, vmax, r, w_bound):
    """Every row advanced over ``t`` (:func:`pe_env._kernels.step_rows`, block by block): the
    ``(6, N)`` states at ``t`` (no capture), the ``(N,)`` flags of the rows that may meet within
    the step (``r``: the capture radius, ``w_bound``: a bound of the evader's speeds) and their
    count."""
    n = state.shape[0]
    out_t = np.empty((6, n))
    near = np.empty(n, dtype=np.bool_)
    times = t if isinstance(t, np.ndarray) else np.full(1, t)
    k = kernels()
    rows, buf = _slide_buffers(n)
    count = 0
    with np.errstate(all="ignore"):
        for lo in range(0, n, _CHUNK):
            m, c = k.step_rows(
                state, u.a, w.a, u.kernel_scale, w.kernel_scale, times, vmax, r, w_bound,
                lo, min(lo + _CHUNK, n), out_t, near, rows, buf,
            )  # fmt: skip
            count += c
            if m:
                _finish_slides(k, buf, m, rows, vmax, out_t)
    return out_t, near, count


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
    u, w = _Controls(thrust), _Controls(evader_velocity)
    state, _, t = _checked_batch(state, u.a.shape, w.a.shape, t)
    out_t, _, _ = _advance(state, u, w, t, float(params.pursuer_max_speed), 0.0, 0.0)
    return out_t.T


@dataclass(frozen=True)
class StepResult:
    """Outcome of :func:`step` for ``N`` rows.

    Attributes:
        state: ``(N, 6)`` state at the end of the step, or at the capture instant for captured
            rows (equal to :func:`propagate` at ``capture_time``); column-major.
        captured: ``(N,)`` bool: the distance reached ``capture_radius`` at some time in
            ``[0, dt]``.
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

    Capture detection (first contact to ~1e-13 in time for transversal contacts; no tunnelling).
    With ``d(t) = p_E(t) - p_P(t)``, ``A = |u|``, ``r`` the capture radius:

    1. Early-out on all rows: ``|d(t)| >= |d0| - (v̄_P + max|w|) t``; rows where that bound
       stays above ``r`` up to ``dt`` are done. The few others get the chord bound on ``[0, dt]``
       (``dist(0, [d0, d(dt)]) - A dt²/8 > r``: done) and the rest are searched, compressed.
    2. Conservative advancement (vectorised over the candidates, at most 12 iterations): with
       ``|d''| <= A``, ``|d(t + s)| >= |d + d' s| - A s²/2 >= |d| + (d̂·d') s - A s²/2`` for all
       ``s >= 0``; each iteration advances to a point before the first ``s`` where these lower
       bounds could reach ``r`` (`_safe_step`), so it never steps over a contact. Quadratic
       convergence for transversal contacts, one step for straight head-on motion, and fast for
       grazing ones too (the vector bound sees the tangential motion). A gap ``|d| - r`` below
       ``~1e-15 (1 + |coordinates|)`` (the rounding of the positions) or a step below
       ``~1e-15 (1 + dt)`` is the contact; a step past ``dt`` means no capture.
    3. Rows still unresolved (none in the tests; very slow approaches) go to a chord-bound
       branch-and-bound: the window after the last safe time is split into 8 sub-intervals whose
       chord bounds are evaluated; cleared sub-intervals are skipped, the *first* one that may
       touch is refined, down to sub-intervals so short that the chord error ``A h²/8`` is below
       the rounding of the positions, where the contact is the entry of the chord into the disk
       (a stable quadratic root) and a chord missing the disk clears the sub-interval.
    4. Captured rows get their state from :func:`propagate` at the capture time; a row's result
       does not depend on the other rows of the batch (bit for bit).

    Grazing contacts (a tangential touch, closest approach equal to ``r`` up to the tolerance
    above, a set of measure zero) may be reported either way. With ``r = 0`` (point capture) a
    row is captured when the agents pass within that tolerance of each other, e.g. head-on.
    """
    return _step(state, _Controls(thrust), _Controls(evader_velocity), dt, params)


def _prepare_step(state, u, w, dt):
    return _checked_batch(state, u.a.shape, w.a.shape, dt)


def step_actions(
    state: ArrayLike,
    pursuer_actions: ArrayLike,
    evader_actions: ArrayLike,
    dt: ArrayLike,
    params: GameParams,
) -> StepResult:
    """:func:`step` with the environments' actions: each projected onto the unit disk and
    scaled (by ``ā_P`` for the thrust, ``v̄_E`` for the evader's velocity) inside the step,
    block by block while the block is in cache (the same bits as projecting first)."""
    thrust = _Controls(pursuer_actions, params.pursuer_max_accel)
    velocity = _Controls(evader_actions, params.evader_max_speed)
    return _step(state, thrust, velocity, dt, params)


def _step(state, u, w, dt, params):
    """:func:`step` with the controls as `_Controls` (physical, or actions projected in the
    kernel: :func:`pe_env.core.transition`)."""
    state, n, dt = _prepare_step(state, u, w, dt)
    vmax = float(params.pursuer_max_speed)
    r = float(params.capture_radius)
    out_t, near, count = _advance(state, u, w, dt, vmax, r, w.norm_bound())
    captured = np.zeros(n, dtype=bool)
    capture_time = np.full(n, np.nan)
    if count:
        candidates = near.nonzero()[0]
        with np.errstate(all="ignore"):
            for lo in range(0, candidates.size, _CHUNK):
                rows = candidates[lo : lo + _CHUNK]
                _capture(state, u.rows(rows), w.rows(rows), dt, out_t, rows, vmax, r, captured,
                         capture_time)  # fmt: skip
    out = out_t.T
    if count and captured.any():
        rows = np.flatnonzero(captured)
        out[rows] = propagate(state[rows], u.rows(rows), w.rows(rows), capture_time[rows], params)
    return StepResult(state=out, captured=captured, capture_time=capture_time)


State = tuple[float, float, float, float, float, float]


def step_one(
    state: State,
    thrust: tuple[float, float],
    evader_velocity: tuple[float, float],
    dt: float,
    params: GameParams,
) -> tuple[State, bool, float]:
    """:func:`step` of one game in Python floats, for the scalar envs.

    Args:
        state: ``(xP, yP, vPx, vPy, xE, yE)`` as six floats.
        thrust, evader_velocity: ``(x, y)`` floats, physical units.
        dt: the step length (float).
        params: the game bounds.

    Returns:
        ``(state, captured, capture_time)``: the six floats, bool and float (NaN if not captured)
        of row 0 of :func:`step` on the one-row batch, bit for bit: the compiled row functions
        that :func:`step` runs on each row, on floats (NumPy's per-call overhead, about 1 µs a
        ufunc on tiny arrays, would dominate a single game), and NumPy's ``expm1``, ``arctan``
        and ``log1p`` on floats for a slide along the cap; a game that may be captured within
        the step (rare: the last step of an episode) goes through :func:`step` itself.
    """
    return _step_one(state, thrust, evader_velocity, 0.0, 0.0, dt, params)


def step_one_actions(
    state: State,
    pursuer_action: tuple[float, float],
    evader_action: tuple[float, float],
    dt: float,
    params: GameParams,
) -> tuple[State, bool, float]:
    """:func:`step_one` with the environments' actions (``(x, y)`` floats), projected and scaled
    in the kernel as :func:`step_actions` does: row 0 of :func:`step_actions`, bit for bit."""
    return _step_one(
        state,
        pursuer_action,
        evader_action,
        float(params.pursuer_max_accel),
        float(params.evader_max_speed),
        dt,
        params,
    )


def _step_one(state, u, w, u_scale, w_scale, dt, params):
    """`step_one` (scales 0: physical controls) and `step_one_actions` (the actions' scales)."""
    k = kernels()
    vmax = params.pursuer_max_speed
    dt = float(dt)
    px, py, vx, vy, ex, ey = state
    state = (float(px), float(py), float(vx), float(vy), float(ex), float(ey))
    u = (float(u[0]), float(u[1]))
    w = (float(w[0]), float(w[1]))
    result, near, sliding, slide = k.step_one(
        state, u, w, u_scale, w_scale, dt, vmax, params.capture_radius
    )
    if near:
        u = _Controls(np.array((u,)), u_scale or None)
        w = _Controls(np.array((w,)), w_scale or None)
        step = _step(np.array((state,)), u, w, dt, params)
        return tuple(step.state[0].tolist()), bool(step.captured[0]), float(step.capture_time[0])
    if sliding:  # NumPy's functions on a float: the bits of their loops on arrays
        em1 = float(np.expm1(slide[-1]))
        arctan, log1p = k.slide_arguments_one(slide[-2], em1)
        px, py, vx, vy = k.slide_end_one(
            slide, vmax, em1, float(np.arctan(arctan)), float(np.log1p(log1p))
        )
        return (px, py, vx, vy, result[4], result[5]), False, math.nan
    return result, False, math.nan


def _capture(state, u, w, dt, out_t, rows, vmax, r, captured, capture_time):
    """Resolve the candidate ``rows`` of `step` (``u``, ``w``: their ``(len(rows), 2)`` controls):
    inside at 0, chord test on ``[0, dt]``, search."""
    s = state[rows]
    px, py, vx, vy, ex, ey = (np.ascontiguousarray(s[:, j]) for j in range(6))
    ux, uy = np.ascontiguousarray(u[:, 0]), np.ascontiguousarray(u[:, 1])
    wx, wy = np.ascontiguousarray(w[:, 0]), np.ascontiguousarray(w[:, 1])
    t_end = dt[rows] if isinstance(dt, np.ndarray) else np.full(rows.size, dt)
    d0x, d0y = ex - px, ey - py
    d1x, d1y = out_t[4, rows] - out_t[0, rows], out_t[5, rows] - out_t[1, rows]
    inside = d0x * d0x + d0y * d0y <= r * r
    # Chord bound over the whole step, widened by the distance tolerance of the search.
    pos_tol = _POS_TOL * _position_scale(px, py, ex, ey, wx, wy, t_end, vmax, r)
    bound = r + pos_tol + 0.125 * np.sqrt(ux * ux + uy * uy) * t_end * t_end
    search = np.flatnonzero(~inside & (_segment_dist2(d0x, d0y, d1x, d1y) <= bound * bound))
    captured[rows[inside]] = True
    capture_time[rows[inside]] = 0.0
    if search.size:
        k = search
        hit, t_hit = _first_contact(
            px[k], py[k], vx[k], vy[k], ux[k], uy[k], ex[k], ey[k], wx[k], wy[k], t_end[k],
            vmax, r,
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


def _safe_step(dx, dy, dvx, dvy, a_norm, r):
    """Conservative-advancement step from relative position ``d`` and velocity ``d'`` (``(n,)``).

    Returns ``(gap, s)``: ``gap = |d| - r`` and a step ``s >= 0`` (``inf`` if none is needed)
    such that no contact occurs in ``[0, s)`` (for ``gap > 0``):

    * radial bound ``|d| + ρ s - A s²/2`` (``ρ = d̂·d'``): its positive root ``s_r`` (it is concave
      and ``gap > 0`` at 0), in the stable form ``q/A``, ``-2 gap/q`` with
      ``q = ρ + sign(ρ) √(ρ² + 2 A gap)``. Quadratic convergence for transversal contacts.
    * vector bound ``|d + d' s| - A s²/2``: no contact while
      ``Q(s) = |d + d' s|² - (r + A s²/2)² > 0``, and on ``[0, S]``, ``Q`` is above the quadratic
      ``c0 + c1 s + c2 s²`` with ``c0 = |d|² - r²``, ``c1 = 2 d·d'``,
      ``c2 = |d'|² - r A - A² S²/4``. With ``S = 2 s_r`` its first positive root ``σ`` gives the
      step ``max(s_r, min(S, σ))``. It accounts for the tangential motion, so grazing
      approaches converge fast too. Its discriminant is computed without cancellation through
      Lagrange's identity ``(d·d')² - |d|²|d'|² = -(d × d')²``:
      ``c1²/4 - c0 c2 = r²|d'|² - (d × d')² + c0 (r A + A² S²/4)``; where it comes out negative
      (no root, or rounding at a graze) only ``s_r`` is used.
    """
    dist2 = dx * dx + dy * dy
    dist = np.sqrt(dist2)
    gap = dist - r
    dot = dx * dvx + dy * dvy
    rate = dot / dist  # d|d|/dt
    q = rate + np.copysign(np.sqrt(rate * rate + 2.0 * a_norm * gap), rate)
    # For A = 0 and rate = +0 (no approach at all) fmax gives -inf, made +inf by the abs.
    s_r = np.abs(np.fmax(q / a_norm, -2.0 * gap / q))
    big = s_r + s_r
    c0 = gap * (dist + r)
    speed2 = dvx * dvx + dvy * dvy
    cross = dx * dvy - dy * dvx
    slack = a_norm * (r + 0.25 * a_norm * big * big)
    c2 = speed2 - slack
    disc4 = r * r * speed2 - cross * cross + c0 * slack  # (c1² - 4 c0 c2) / 4
    qq = -(dot + np.copysign(np.sqrt(disc4), dot))  # roots qq/c2 and c0/qq; NaN: no real root
    sigma = np.where(dot < 0.0, c0 / qq, np.where(c2 < 0.0, qq / c2, np.inf))
    return gap, np.fmax(s_r, np.minimum(big, sigma))  # NaN sigma: s_r


def _position_scale(px, py, ex, ey, wx, wy, dt, vmax, r):
    """Magnitude of the coordinates over the step (for tolerances relative to their rounding)."""
    return (
        1.0
        + np.abs(px)
        + np.abs(py)
        + np.abs(ex)
        + np.abs(ey)
        + r
        + (vmax + np.sqrt(wx * wx + wy * wy)) * dt
    )


class _Rows:
    """Start data of the candidate rows of the capture search (all ``(n,)`` arrays)."""

    def __init__(self, px, py, vx, vy, ux, uy, ex, ey, wx, wy, dt, vmax, r):
        self.start = (px, py, vx, vy, ux, uy, ex, ey, wx, wy)
        self.dt = dt
        self.vmax = vmax
        self.r = r
        self.a_norm = np.sqrt(ux * ux + uy * uy)

    def separation(self, rows, t):
        """Relative position and velocity ``(dx, dy, dvx, dvy)`` of ``rows`` at times ``t``."""
        px, py, vx, vy, ux, uy, ex, ey, wx, wy = (c[rows] for c in self.start)
        qx, qy, qvx, qvy = _motion(px, py, vx, vy, ux, uy, t, self.vmax)
        return ex + wx * t - qx, ey + wy * t - qy, wx - qvx, wy - qvy


def _first_contact(px, py, vx, vy, ux, uy, ex, ey, wx, wy, dt, vmax, r):
    """First ``t`` in ``(0, dt]`` with ``|d(t)| <= r`` for rows with ``|d(0)| > r`` (see `step`).

    All arguments are ``(n,)`` component arrays of the candidate rows (``vmax``, ``r`` scalars).
    Returns ``(hit (n,) bool, t (n,) float64)``, ``t`` NaN where not ``hit``.
    """
    data = _Rows(px, py, vx, vy, ux, uy, ex, ey, wx, wy, dt, vmax, r)
    n = px.size
    hit = np.zeros(n, dtype=bool)
    t_hit = np.full(n, np.nan)
    tol = _TIME_TOL * (1.0 + dt)
    pos_tol = _POS_TOL * _position_scale(px, py, ex, ey, wx, wy, dt, vmax, r)
    rows = np.arange(n)
    t = np.zeros(n)
    d = (ex - px, ey - py, wx - vx, wy - vy)
    # Stage 1: conservative advancement. Since |d''| <= A, for all s >= 0
    #   |d(t + s)| >= |d + d' s| - A s²/2 >= d̂·(d + d' s) - A s²/2 = |d| + (d̂·d') s - A s²/2.
    # Each iteration advances to a point before the first s where one of these lower bounds can
    # reach r, so it never steps over a contact. See `_safe_step`.
    for _ in range(_ADVANCE_ITERATIONS):
        gap, s = _safe_step(*d, data.a_norm[rows], r)
        t_next = t + s
        contact = gap <= pos_tol[rows]
        passed = ~contact & ~(t_next <= data.dt[rows])
        converged = ~contact & ~passed & (s <= tol[rows])
        done = contact | converged
        hit[rows[done]] = True
        t_hit[rows[done]] = np.where(contact, t, t_next)[done]
        going = ~(done | passed)
        rows = rows[going]
        if rows.size == 0:
            return hit, t_hit
        t = t_next[going]
        d = data.separation(rows, t)
    # Stage 2 (rare): chord-bound grid search from the last safe time.
    grid_hit, grid_t = _grid_search(data, rows, t, d[0], d[1], pos_tol[rows])
    hit[rows] = grid_hit
    t_hit[rows] = grid_t
    return hit, t_hit


def _grid_search(data, rows, t_safe, dsx, dsy, pos_tol):
    """Chord-bound branch-and-bound for the first contact after ``t_safe`` of ``rows``.

    ``ds`` is the relative position at ``t_safe``, ``pos_tol`` the distance tolerance of each row
    (a chord passing within ``r + pos_tol`` touches). Returns ``(hit, t)`` for ``rows``.
    """
    n = rows.size
    m = _SPLIT
    dt = data.dt[rows]
    a_norm = data.a_norm[rows]
    r = data.r
    reach = r + pos_tol
    # Finest level: chord error A h²/8 below pos_tol (inf for zero thrust: chords are exact).
    h_fine = np.sqrt(8.0 * pos_tol / a_norm)
    t_safe = t_safe.copy()
    dsx, dsy = dsx.copy(), dsy.copy()
    window = dt - t_safe
    hit = np.zeros(n, dtype=bool)
    t_hit = np.full(n, np.nan)
    fractions = np.arange(1, m + 1, dtype=np.float64) / m
    active = np.arange(n)
    for _ in range(_MAX_GRID_ITERATIONS):
        if active.size == 0:
            return hit, t_hit
        ia = active
        t0 = t_safe[ia]
        t_end = np.minimum(t0 + window[ia], dt[ia])
        tg = t0[:, None] + (t_end - t0)[:, None] * fractions  # (na, m)
        tg[:, -1] = t_end
        h = (t_end - t0) / m
        rx, ry, _, _ = data.separation(np.repeat(rows[ia], m), tg.ravel())
        rx, ry = rx.reshape(-1, m), ry.reshape(-1, m)
        lx = np.concatenate((dsx[ia, None], rx[:, :-1]), axis=1)
        ly = np.concatenate((dsy[ia, None], ry[:, :-1]), axis=1)
        dist2 = _segment_dist2(lx, ly, rx, ry)
        bound = reach[ia] + 0.125 * a_norm[ia] * h * h
        maybe = dist2 <= (bound * bound)[:, None]
        any_maybe = maybe.any(axis=1)
        k = maybe.argmax(axis=1)  # first sub-interval that may touch
        sel = np.arange(ia.size)
        a_t = np.where(k > 0, tg[sel, k - 1], t0)
        b_t = tg[sel, k]
        ax, ay, bx, by = lx[sel, k], ly[sel, k], rx[sel, k], ry[sel, k]
        fine = any_maybe & (h <= h_fine[ia])
        # Finest level (the chord is the path up to pos_tol): the chord's first root of
        # |a + s c|² = r², rationalised to s = excess / (√disc - a·c), when it enters the disk;
        # else its closest point when that is within r + pos_tol (a touch within rounding).
        cx, cy = bx - ax, by - ay
        cc = cx * cx + cy * cy
        dot = ax * cx + ay * cy
        excess = ax * ax + ay * ay - r * r  # > 0: a is outside the disk
        cross = ax * cy - ay * cx
        disc = r * r * cc - cross * cross  # = (a·c)² - |c|² excess (Lagrange), no cancellation
        s = excess / (np.sqrt(np.maximum(disc, 0.0)) - dot)
        proper = (disc >= 0.0) & (dot < 0.0) & (s <= 1.0)
        s = np.where(proper, s, np.clip(-dot / np.maximum(cc, 1e-300), 0.0, 1.0))
        enter = fine & (proper | (dist2[sel, k] <= reach[ia] * reach[ia]))
        hit[ia[enter]] = True
        t_hit[ia[enter]] = (a_t + s * (b_t - a_t))[enter]
        clear_all = ~any_maybe  # nothing can touch in the window: skip it, grow the window
        clear_sub = fine & ~enter  # the chord misses the disk: skip the sub-interval
        zoom = any_maybe & ~fine
        new_t = np.where(clear_all, t_end, np.where(clear_sub, b_t, a_t))
        t_safe[ia] = new_t
        dsx[ia] = np.where(clear_all, rx[:, -1], np.where(clear_sub, bx, ax))
        dsy[ia] = np.where(clear_all, ry[:, -1], np.where(clear_sub, by, ay))
        grown = np.where(clear_all, t_end - t0, b_t - a_t) * m
        window[ia] = np.where(zoom, b_t - a_t, np.minimum(grown, dt[ia] - new_t))
        done = enter | (~zoom & ~(new_t < dt[ia]))
        active = ia[~done]
    if active.size:
        warnings.warn(
            f"capture search did not resolve {active.size} rows in {_MAX_GRID_ITERATIONS} "
            "iterations (grazing contacts?); they are reported as not captured. Please report "
            "the states.",
            RuntimeWarning,
            stacklevel=5,
        )
    return hit, t_hit
