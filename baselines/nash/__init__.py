"""Value and Nash headings of the game of arXiv 2508.01570, computed from the definition.

State ``x = (xP, yP, vPx, vPy, xE, yE)``: the pursuer P is a double integrator with thrust
``|u| <= ā_P`` and a hard speed cap ``|v_P| <= v̄_P``, the evader E a single integrator with speed
``<= v̄_E < v̄_P``. P minimises the capture time, E maximises it.

The quantity computed (``docs/paper.md``, "What the value is") is

    V(x) = sup over evader headings θE of T(θE),
    T(θE) = the first time t at which the straight-line evader xE + v̄E t (cos θE, sin θE) lies in
            P's reachable region R(t) at time t,

where R(t) is bounded by the "full thrust along θ until the cap, then coast" positions
``X(θ, t)`` of eqs. (pt) and (op'). That curve is star-shaped about ``c(t) = xP + vP t``: with
``m = min(t, t_θ)`` (``t_θ`` of eq. (tptp)), ``X(θ, t) = c(t) + ā_P (m t - m²/2) (cos θ, sin θ)``,
and partial thrust fills the segment from ``c(t)``. The curve is C¹ across the switch
``t = t_θ`` between the circular arc of eq. (cp) and the saturated arc of eq. (op') (and, as
checked numerically, convex).

Algorithm
---------
All computations run in units where ``ā_P = v̄_P = 1`` (lengths ``v̄P²/āP``, times ``v̄P/āP``).

* **Contact curve Z.** Its points are the pairs (thrust heading θP, time τ) at which
  ``X(θP, τ)`` lies on E's reachable circle ``|X - xE| = v̄E τ``; each maps to the evader heading
  θE at which the two meet. On the saturated arc (τ >= t_θ) a θP gives at most two times, the
  roots of the quadratic (t2t)/(tpm) (the larger is the paper's eq. (oppr) objective), kept only
  where ``τ >= t_θ`` (the paper does not check this; it is what makes (oppr)'s spurious maxima,
  docs/paper.md). On the circular arc (τ <= t_θ) Z is the intersection of two circles, sampled in τ
  between consecutive roots of the tangency quartics ``Γ∓(τ) = |c_P - c_E|² - (R_P ∓ R_E)²``
  (the internal one is eq. (queq); the external one bounds the intervals where the circles meet).
* **Lower envelope.** ``T(θE)`` is the smallest τ over the points of Z above θE. Because the curve
  is star-shaped, two points of Z at the same (θE, τ) are the same point, so Z's image is a set of
  simple curves; the envelope's supremum is either a smooth local maximum of τ along Z (a
  tangency of E's circle with the region boundary: a root of eq. (queq), or a stationary point of
  (oppr)'s roots over θP), or a **fold**: a point where Z turns back in θE, across which the
  envelope jumps up to another sheet (a "sweep", e.g. the pursuer passing through E's circle). The
  supremum there is the envelope just beyond the fold.
* **Exact first contact.** For any heading θE, ``T(θE)`` is computed from the definition: the first
  positive root of the quartic ``|xE + v̄E t u_E - c(t)|² = R_P(t)²`` at which the contact
  direction is still unsaturated, and the first meeting with a saturated trajectory (a sign change
  of ``O × W`` over the sampled thrust headings, refined by Illinois). Every such value is a lower
  bound of V, and V <= max τ over Z.
* **Three tiers**, each on the states the previous one could not settle:

  1. *Uniform grid* (``_UniformBlock``, 48 thrust headings): the highest point of Z (the best
     saturated sample refined by parabolas and checked for stationarity, or a valid tangency
     root) is V if its own evader line meets nothing earlier (the certificate). Trusted only with
     one run of valid samples, no support dip narrower than the grid, and a pursuer not within 1%
     of its cap. A best sample next to an invalid one (a component narrower than two grid steps,
     typical of a slow evader: a third of the states at v̄E/v̄P = 0.075) is refined by a local
     parabolic ascent (``_local_max``); only where that leaves the valid set are the ends of
     validity searched.
  2. *Component-adaptive sampling* (``_Block``): the saturated part of Z is located by the minima
     of the support function ``min over τ >= t_θ`` of (t2t) on a coarse grid, each component
     bounded exactly and resampled (cosine-clustered; extra samples around v⊥ near the cap);
     same certificate.
  3. *Full search* (``_full_search``, folds and end games): V is the maximum of ``T`` over all
     smooth maxima, tangency points and both sides (``± 1e-9`` rad) of every fold and run end of
     the sampled branches of Z (saturated and circular), each refined by a stacked-sample
     parabolic search in the cosine parameter of its component. A state where no candidate line
     meets the pursuer (a saturated component narrower than the coarse grid) is searched again
     on a 36 times finer one.

  On a mixed batch (āP = 1, v̄P = 4, v̄E = 0.3, the evader within half a natural length) about
  95% of the states are settled by tier 1, 2.5% by tier 2 and 2.5% reach tier 3, which tries its
  candidate lines latest-first and abandons a line as soon as it meets the pursuer before the
  best time found (the answer is the same; ``docs/solver.md`` has the timings).

Quartic roots (eq. (queq) and the line quartic): the roots in ``(0, t_max]`` are bracketed between
the critical points (closed-form cubic, polished by Newton) and refined by safeguarded Newton; a
critical point where ``|Γ|`` is at rounding level counts as a double root (a tangency that
rounding would turn into a complex pair), so nothing near-double is dropped, and no root filter
of the form ``t >= 2 v̄E/āP`` (Algorithm 1; docs/paper.md, erratum 2) is used.

Capture radius
--------------
With ``params.capture_radius = r > 0`` the pursuer captures when within r of the evader, so the
region to reach at time t is R(t) dilated by r (the points within r of it), and

    T_r(θE) = the first t with dist(xE + v̄E t u_E, R(t)) <= r,   V = sup over θE of T_r(θE).

(``r = 0`` is the point capture above; states already within r have V = 0.)

* **Certified tiers.** Let Z_r be the contact curve of the dilated region: the points
  ``Y = X + r n`` of its boundary (n the outward normal of R(τ) at X) on E's circle
  ``|Y| = e τ``. Along Z_r, τ is stationary in θP exactly where Y is parallel to n, i.e. where
  ``X = (e τ - r) n``: where the trajectory point touches E's circle *shrunk by r*. So the
  stationary points of the saturated part of Z_r are those of eq. (t2t) with the circle's radius
  ``e τ - r``: ``(1 - e²) τ² + 2 (O·p + e r) τ + |O|² - r² = 0`` (with ``τ >= max(t_θ, r/e)``),
  and on the circular arc the tangency quartics with r. Tiers 1 and 2 run on that quadratic,
  and the certificate is the exact dilated first contact (below) of the top point's line: if it
  is the top itself, V is the top. A top earlier than ``r / e`` (E's shrunk circle still of
  negative radius) is not certified: every saturated stationary point left out lies before it.
* **Dilated first contact** of an evader line: the first root of the quartic
  ``|xE + v̄E t u_E - c(t)| = ā_P t²/2 + r`` at which the contact direction is unsaturated, or a
  coasting trajectory: after its cap it moves on the straight line ``O + W s`` relative to the
  evader (eq. (op')), which enters the r-disk at the smaller root of a quadratic,
  ``s_lo = -O·W/|W|² - sqrt(r² - χ²)/|W|`` (``χ``: its miss distance), valid where
  ``|χ| <= r`` and the exit ``s_hi >= t_θ``. The earliest over thrust headings is a minimum,
  not a sign change: the intervals ``|χ| <= r`` are found on a grid of 64 headings (plus 14 round
  the perpendiculars to v, where near the cap t_θ has a kink and the outward headings a plateau
  of identical coasting lines), including intervals narrower than the grid (a zero of χ, or a
  dip of ``|χ|`` below r, between two samples), and ``max(s_lo, t_θ)`` is minimised by golden
  sections round each discrete local minimum. Minima whose sample is 25% later than the best
  contact known are not refined.
* **Search** (tier 3: folds of Z_r, ends of validity, a pursuer near its cap, capture before
  ``r / e``; about 3% of a mixed batch): 64 evader headings, then zooms (9 headings over
  ``± h``, h / 4 per level, with a parabola through the best three) round the grid's largest
  local maxima (at most 3, within 80% of the best) and round the point-capture θE*, and a
  search onto a jump of T_r (7 headings a step, the bracket shrinking 8-fold: a fold, where the
  supremum is the limit from the high side). This is a search, not a certificate: it is checked
  against the brute force of ``tests/bruteforce.py`` (the same definition with polygons and a
  rigorous branch and bound in time) and, where both apply, the certified tiers agree with it
  to ~2e-12 relative.

Headings: θP* is the trajectory whose position at V is the nearest point of R(V) to the capture
point (at distance exactly r), case 1 if it is on the unsaturated arc. A radius below 1e-12
natural lengths counts as point capture.

Implementation
--------------
The maths runs in compiled per-state kernels (``numba``, cached to disk on first use):
``_constants`` (the grids, the parameter layout), ``_closed_form`` (the closed forms of the
contact curve), ``_searches`` (its 1-D functions and the root finders over them), ``_tangency``
(the exact first contact of a line at point capture), ``_dilated`` (the same with a capture
radius), ``_sequences`` (the sampled branches of the curve, the top and its certificate),
``_tiers`` (the solver's three tiers) and ``_radius`` (the capture radius' value).
A batch is shared by a few threads (the kernels release the GIL;
:func:`baselines.numerics.set_threads`). The first call in a fresh installation compiles them
(about two minutes; ``python -m baselines.nash --compile`` does it ahead), later processes load
them from the cache.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from baselines.numerics import run_rows
from pe_env.params import GameParams
from pe_env.policy import check_game_states

__all__ = [
    "NashSolution",
    "hamiltonian_gap",
    "hji_residual",
    "intercept_time",
    "pursuer_reachable_boundary",
    "solve",
    "time_to_cap_along",
    "time_to_max_speed",
    "value",
]

FloatArray = npt.NDArray[np.float64]

# A radius below this (scaled) is point capture: it changes V by less than ~1e-12 relative.
_MIN_RADIUS = 1e-12
# A distance below this (scaled, but not 0) is solved at this distance in the same direction:
# the squared distances the tiers use would underflow, and V is continuous in the distance for
# d > 0 (V(d) - V(0+) = O(sqrt(d)), ~1e-75 here; V(0+) need not be 0: a fleeing evader).
_COINCIDENT = 1e-150


@dataclass(frozen=True)
class NashSolution:
    """Value and equilibrium headings at one state, or at each of a batch of states.

    Where the supremum over evader headings is a one-sided limit (a fold of the contact curve),
    ``evader_heading`` is 1e-9 rad to the good side of it and ``capture_time`` its exact
    intercept time (within ~1e-9 relative of the supremum).

    Attributes:
        capture_time: the game value V(x), seconds; ``()`` or ``(N,)`` (with the capture
            radius: the pursuer's region dilated by it; zero where the agents are within
            ``capture_radius`` already).
        pursuer_heading: thrust direction θP* (rad, in (-π, π]) of the bang-coast trajectory that
            meets the evader at V (with a capture radius r: whose position at V is the nearest
            point of the region to ``capture_point``, r from it).
        evader_heading: the maximising evader heading θE* (rad).
        case: 1 if the capture comes before the pursuer reaches its top speed along θP*
            (``V <= t_θ(θP*)``), else 2. ``int`` or ``(N,)`` int array.
        capture_point: ``(2,)`` or ``(N, 2)``: where the two meet, ``xE + v̄E V (cos θE*, sin θE*)``.
    """

    capture_time: float | FloatArray
    pursuer_heading: float | FloatArray
    evader_heading: float | FloatArray
    case: int | npt.NDArray[np.int64]
    capture_point: FloatArray


_KERNELS: tuple | None = None


def _kernels():
    """The compiled modules, imported on first use (importing numba costs ~0.4 s)."""
    global _KERNELS
    if _KERNELS is None:
        from baselines.nash import _closed_form, _radius, _tiers

        _KERNELS = (_closed_form, _tiers, _radius)
    return _KERNELS


def _as_states(states):
    arr = np.asarray(states, dtype=np.float64)
    if arr.ndim not in (1, 2) or arr.shape[-1] != 6:
        raise ValueError(f"states must have shape (6,) or (N, 6), got {arr.shape}")
    return arr.reshape(-1, 6), arr.ndim == 1


# The slowest evader, relative to the pursuer's cap, that the tiers' tolerances resolve (below
# ~3e-7 states fail), and the farthest distance (natural lengths v̄P²/āP) whose squares stay in
# float64's range with room to spare.
MIN_SPEED_RATIO = 1e-6
MAX_DISTANCE = 1e100


def _check(batch: FloatArray, params: GameParams) -> None:
    """``TypeError``/``ValueError`` for inputs outside the solver's domain (the messages say it)."""
    if not isinstance(params, GameParams):
        raise TypeError(f"params must be a pe_env.GameParams, got {params!r}")
    check_game_states(batch, params)
    ratio = params.evader_max_speed / params.pursuer_max_speed
    if ratio < MIN_SPEED_RATIO:
        raise ValueError(
            f"evader_max_speed / pursuer_max_speed = {ratio:g} is below {MIN_SPEED_RATIO:g}, "
            f"where the solver's tolerances no longer resolve the evader's motion"
        )
    length = params.pursuer_max_speed**2 / params.pursuer_max_accel
    dist = np.hypot(batch[:, 4] - batch[:, 0], batch[:, 5] - batch[:, 1])
    far = dist > MAX_DISTANCE * length
    if np.any(far):
        raise ValueError(
            f"distance {dist[far].max():g} is beyond {MAX_DISTANCE:g} natural lengths "
            f"(v̄P²/āP = {length:g}) in {int(far.sum())} state(s)"
        )


def _scaled(batch: FloatArray, params: GameParams):
    """``(d, v, e, r)``: the states in units where ``ā_P = v̄_P = 1`` (lengths ``v̄P²/āP``)."""
    a = params.pursuer_max_accel
    vm = params.pursuer_max_speed
    length = vm * vm / a
    d = np.ascontiguousarray((batch[:, 0:2] - batch[:, 4:6]) / length)
    v = np.ascontiguousarray(batch[:, 2:4] / vm)
    return d, v, params.evader_max_speed / vm, params.capture_radius / length


def _wrap(a):
    """Angle to (-π, π]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def solve(states: npt.ArrayLike, params: GameParams) -> NashSolution:
    """Game value and Nash headings.

    Args:
        states: ``(6,)`` or ``(N, 6)`` states ``(xP, yP, vPx, vPy, xE, yE)``; a pursuer speed above
            the cap (by rounding) counts as on the cap.
        params: the game's bounds; ``capture_radius > 0`` dilates the pursuer's region (see
            the module docstring, "Capture radius").

    Returns:
        A ``NashSolution`` (scalars for a single state, arrays for a batch).
    """
    arr = np.asarray(states, dtype=np.float64)
    if arr.shape == (6,) and isinstance(params, GameParams):
        return _solve_single(arr, params)
    batch, single = _as_states(arr)
    _check(batch, params)
    _, tiers, radius = _kernels()
    d, v, e, r = _scaled(batch, params)
    n = len(batch)
    value_ = np.zeros(n)
    the = np.zeros(n)
    thp = np.zeros(n)
    case = np.ones(n, dtype=np.int64)
    dist = np.hypot(d[:, 0], d[:, 1])
    tiny = (dist > 0.0) & (dist < _COINCIDENT)
    if np.any(tiny):
        d[tiny] *= (_COINCIDENT / dist[tiny])[:, None]
        dist[tiny] = np.hypot(d[tiny, 0], d[tiny, 1])
    caught = dist <= r
    away = np.arctan2(-d[:, 1], -d[:, 0])
    the[caught] = away[caught]
    thp[caught] = away[caught]
    live = np.flatnonzero(~caught)
    if len(live):
        dl = d if len(live) == n else np.ascontiguousarray(d[live])
        vl = v if len(live) == n else np.ascontiguousarray(v[live])
        m = len(live)
        out_v, out_the, out_thp = np.empty(m), np.empty(m), np.empty(m)
        out_case, out_tier = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64)
        outs = (out_v, out_the, out_thp, out_case, out_tier)
        if r > _MIN_RADIUS:
            run_rows(radius.solve_radius_rows, m, dl, vl, e, r, *outs)
        else:
            run_rows(tiers.solve_point_rows, m, dl, vl, e, *outs)
        value_[live], the[live], thp[live], case[live] = out_v, out_the, out_thp, out_case
    t_out = value_ * (params.pursuer_max_speed / params.pursuer_max_accel)
    point = batch[:, 4:6] + params.evader_max_speed * t_out[:, None] * np.stack(
        [np.cos(the), np.sin(the)], axis=1
    )
    the = _wrap(the)
    thp = _wrap(thp)
    if single:
        return NashSolution(float(t_out[0]), float(thp[0]), float(the[0]), int(case[0]), point[0])
    return NashSolution(t_out, thp, the, case, point)


def _solve_single(x: FloatArray, params: GameParams) -> NashSolution:
    """:func:`solve` for one (6,) state: the same kernels, called with scalars."""
    xp, yp, vpx, vpy, xe, ye = x.tolist()
    a, vm, ve = params.pursuer_max_accel, params.pursuer_max_speed, params.evader_max_speed
    length = vm * vm / a
    finite = math.isfinite
    if not (
        finite(xp) and finite(yp) and finite(vpx) and finite(vpy) and finite(xe) and finite(ye)
        and vpx * vpx + vpy * vpy <= (vm * (1.0 + 1e-9)) ** 2
        and ve >= MIN_SPEED_RATIO * vm
        and math.hypot(xe - xp, ye - yp) <= MAX_DISTANCE * length
    ):  # fmt: skip
        _check(x[None], params)
    radius = (_KERNELS or _kernels())[2]
    t, thp, the, case = radius.solve_state(
        xp, yp, vpx, vpy, xe, ye, a, vm, ve, params.capture_radius, _MIN_RADIUS * length,
        _COINCIDENT,
    )  # fmt: skip
    point = np.array([xe + ve * t * math.cos(the), ye + ve * t * math.sin(the)])
    return NashSolution(t, thp, the, case, point)


def value(states: npt.ArrayLike, params: GameParams) -> float | FloatArray:
    """The game value V(x) (= ``solve(states, params).capture_time``)."""
    return solve(states, params).capture_time


def intercept_time(
    states: npt.ArrayLike, headings: npt.ArrayLike, params: GameParams
) -> float | FloatArray:
    """``T(θE)``: the pursuer's minimum intercept time against a straight-line evader.

    The first time the evader running at full speed along ``headings`` is within
    ``params.capture_radius`` of the pursuer's bang-coast region (the quantity whose supremum over
    headings is V; in the region itself for point capture); zero where the agents are within the
    capture radius already.

    Args:
        states: ``(6,)`` or ``(N, 6)`` states.
        headings: evader headings (rad), broadcastable with the batch.
        params: the game's bounds.

    Returns:
        Seconds, float for a single state and heading, else ``(N,)``.
    """
    batch, single = _as_states(states)
    _check(batch, params)
    th = np.ascontiguousarray(
        np.broadcast_to(np.asarray(headings, dtype=np.float64), (len(batch),))
    )
    _, tiers, radius = _kernels()
    d, v, e, r = _scaled(batch, params)
    t = np.empty(len(batch))
    if r > _MIN_RADIUS:
        run_rows(radius.intercept_rows, len(batch), d, v, e, r, th, t)
    else:
        run_rows(tiers.intercept_point_rows, len(batch), d, v, e, th, t)
    t = t * (params.pursuer_max_speed / params.pursuer_max_accel)
    t[np.hypot(*(batch[:, 0:2] - batch[:, 4:6]).T) <= params.capture_radius] = 0.0
    return float(t[0]) if single and np.ndim(headings) == 0 else t


def time_to_cap_along(
    velocity: npt.ArrayLike, heading: npt.ArrayLike, params: GameParams
) -> float | FloatArray:
    """Eq. (tptp): time for the pursuer to reach ``v̄_P`` under full thrust along ``heading``.

    Args:
        velocity: ``(2,)`` or ``(..., 2)`` pursuer velocity.
        heading: thrust heading(s), radians, broadcastable with ``velocity[..., 0]``.
        params: the game's bounds.

    Returns:
        Seconds, ``>= 0`` (0 on the cap when thrusting outward); float for scalar inputs.
    """
    curve, _, _ = _kernels()
    vel = np.asarray(velocity, dtype=np.float64) / params.pursuer_max_speed
    th = np.asarray(heading, dtype=np.float64)
    tcap = curve.time_to_cap(vel[..., 0], vel[..., 1], np.cos(th), np.sin(th))
    out = tcap * (params.pursuer_max_speed / params.pursuer_max_accel)
    return float(out) if np.ndim(out) == 0 else out


def time_to_max_speed(
    velocity: npt.ArrayLike, heading: npt.ArrayLike, params: GameParams
) -> float | FloatArray:
    """Deprecated alias of :func:`time_to_cap_along` (kept for one release; the name is
    :func:`pe_env.dynamics.time_to_max_speed`'s, which takes a thrust vector)."""
    warnings.warn(
        "baselines.nash.time_to_max_speed is renamed time_to_cap_along (the env's "
        "pe_env.dynamics.time_to_max_speed takes a thrust vector, not a heading)",
        DeprecationWarning,
        stacklevel=2,
    )
    return time_to_cap_along(velocity, heading, params)


def pursuer_reachable_boundary(
    state: npt.ArrayLike, params: GameParams, t: float, headings: npt.ArrayLike
) -> FloatArray:
    """Positions of "full thrust along each heading until the cap, then coast" at time ``t``.

    Eqs. (pt) before the cap time and (op') after it; the closed curve they trace over all headings
    bounds the pursuer's reachable region at time ``t``.

    Args:
        state: ``(6,)`` state (only the pursuer's part is used).
        params: the game's bounds.
        t: time, seconds, ``>= 0``.
        headings: ``(K,)`` thrust headings, radians.

    Returns:
        ``(K, 2)`` positions.
    """
    x = np.asarray(state, dtype=np.float64).reshape(6)
    th = np.asarray(headings, dtype=np.float64)
    a = params.pursuer_max_accel
    tcap = np.asarray(time_to_cap_along(x[2:4], th, params))
    m = np.minimum(t, tcap)
    gain = a * m * (t - 0.5 * m)
    return np.stack(
        [x[0] + x[2] * t + gain * np.cos(th), x[1] + x[3] * t + gain * np.sin(th)], axis=-1
    )


def _nash_dynamics(states, params, sol):
    """``f(x, u*, w*)`` under the Nash headings: thrust along θP* while the cap is ahead."""
    x = np.asarray(states, dtype=np.float64).reshape(-1, 6)
    thp = np.atleast_1d(sol.pursuer_heading)
    the = np.atleast_1d(sol.evader_heading)
    tcap = np.atleast_1d(time_to_cap_along(x[:, 2:4], thp, params))
    # Full thrust until the cap (eq. (opst2): a* = ā while |v| < v̄), none on it.
    thrust = np.where(tcap > 1e-12 * params.pursuer_max_speed / params.pursuer_max_accel, 1.0, 0.0)
    f = np.empty_like(x)
    f[:, 0:2] = x[:, 2:4]
    f[:, 2] = params.pursuer_max_accel * thrust * np.cos(thp)
    f[:, 3] = params.pursuer_max_accel * thrust * np.sin(thp)
    f[:, 4] = params.evader_max_speed * np.cos(the)
    f[:, 5] = params.evader_max_speed * np.sin(the)
    return f


def hji_residual(states: npt.ArrayLike, params: GameParams, h: float = 1e-5) -> FloatArray:
    """Numerical HJI check along the Nash controls, eq. (hji): ``dV/dt + 1`` by central differences.

    Args:
        states: ``(6,)`` or ``(N, 6)`` states (keep the pursuer below its cap, so that the
            backward step stays admissible).
        params: the game's bounds.
        h: time step of the central difference, seconds.

    Returns:
        ``(N,)``: ``(V(x + f h) - V(x - f h)) / (2 h) + 1`` with ``f = f(x, u*, w*)``; zero where
        V decreases at unit rate along the equilibrium motion.
    """
    x = np.asarray(states, dtype=np.float64).reshape(-1, 6)
    f = _nash_dynamics(x, params, solve(x, params))
    both = solve(np.concatenate([x + h * f, x - h * f]), params).capture_time
    n = len(x)
    return (both[:n] - both[n:]) / (2.0 * h) + 1.0


def hamiltonian_gap(
    states: npt.ArrayLike, params: GameParams, h: float = 1e-6
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Min-max check of the Hamiltonian ``H(u, w) = ∇V·f(x, u, w) + 1`` at the Nash controls.

    ``∇V`` is taken by central differences (step ``h`` in every state coordinate). With
    ``H = V_xP·v_P + V_vP·u + V_xE·w + 1``, the pursuer's best thrust is ``-ā V_vP/|V_vP|`` and
    the evader's best velocity ``v̄E V_xE/|V_xE|``.

    Returns:
        ``(hji, gap_pursuer, gap_evader)``, each ``(N,)``: ``H(u*, w*)`` (the HJI residual from
        the gradient), ``H(u*, w*) - min_u H(u, w*)`` and ``max_w H(u*, w) - H(u*, w*)``; both
        gaps are ``>= 0`` and vanish where u* minimises and w* maximises the Hamiltonian.
        Where the pursuer coasts on its cap (``u* = 0``) the thrust gap is NaN (thrust there
        only turns the velocity; the unconstrained minimum is not admissible).
    """
    x = np.asarray(states, dtype=np.float64).reshape(-1, 6)
    n = len(x)
    sol = solve(x, params)
    f = _nash_dynamics(x, params, sol)
    probes = [x]
    for k in range(6):
        dx = np.zeros(6)
        dx[k] = h
        probes += [x + dx, x - dx]
    vals = solve(np.concatenate(probes[1:]), params).capture_time.reshape(12, n)
    grad = np.stack([(vals[2 * k] - vals[2 * k + 1]) / (2.0 * h) for k in range(6)], axis=1)
    hji = np.einsum("ij,ij->i", grad, f) + 1.0
    g_vp = grad[:, 2:4]
    g_xe = grad[:, 4:6]
    a, ve = params.pursuer_max_accel, params.evader_max_speed
    u_term = np.einsum("ij,ij->i", g_vp, f[:, 2:4])
    coasting = np.hypot(f[:, 2], f[:, 3]) == 0.0
    gap_p = np.where(coasting, np.nan, u_term + a * np.hypot(g_vp[:, 0], g_vp[:, 1]))
    gap_e = ve * np.hypot(g_xe[:, 0], g_xe[:, 1]) - np.einsum("ij,ij->i", g_xe, f[:, 4:6])
    return hji, gap_p, gap_e
