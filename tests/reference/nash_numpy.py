"""The NumPy implementation of the solver that ``baselines.nash``'s compiled kernels replaced,
kept as the tests' oracle (``tests/baselines/test_nash.py``,
``python -m tests.reference.compare_solver``,
``python benchmarks/bench_solver.py --compare tests/reference/nash_numpy.py``).

It computes the same quantity by the same three tiers (grid, certificate, full search) and, with
a capture radius, the dilated first contacts and the search over evader headings; the algorithm
is described once, in ``baselines/nash/__init__.py``'s docstring. Only :func:`solve` is public.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import numpy.typing as npt

from baselines.nash import NashSolution  # the result container
from baselines.numerics import golden_min  # a generic 1-D search, not the game's maths
from pe_env.params import GameParams

__all__ = ["NashSolution", "solve"]

FloatArray = npt.NDArray[np.float64]

# Coarse thrust-heading grid that locates the saturated components of Z (uniform, offset so
# that no grid heading is exactly along an axis of a symmetric state).
_N_COARSE = 40
# The coarse grid of the full search's second try at a state where the first found no contact.
_N_COARSE_RETRY = 1440
# Samples per saturated component (cosine-clustered towards its ends).
_N_SAT = 24
# Uniform heading grid of the cheap first tier.
_N_UNIFORM = 48
# Extra samples per component for the headings perpendicular to a (nearly) capped velocity,
# and the margin 1 - |v|²/v̄P² under which a pursuer counts as nearly capped.
_N_KINK = 14
_NEAR_CAP = 1e-2
# Samples (in τ) per interval between consecutive tangency roots, on the circular arc.
_N_ARC = 24
# Offset (rad) on both sides of a fold at which the envelope is evaluated.
_FOLD_EPS = 1e-9
# A critical point of a quartic with |value| <= _DOUBLE_ROOT_TOL * (scale of its terms) is a
# double root.
_DOUBLE_ROOT_TOL = 1e-14
# Relative slack of the "first contact is the top point itself" certificate.
_CERT_TOL = 1e-10
# States per block: large enough to amortise the Python overhead of the refinement loops (which
# is per call, not per state), small enough for the (block, headings) temporaries (~6 MB each).
_CHUNK = 16384
# States per block of the full search.
_CHUNK_FULL = 512
# Worker threads for large batches.
_THREADS = 2
_TWO_PI = 2.0 * np.pi
# Capture radius r > 0 (see the module docstring): thrust headings sampled per evader line for
# the dilated first contact (plus 14 round the perpendiculars to v), evader headings of the first
# grid, the grid's local maxima zoomed into (besides the point-capture heading) and the fraction
# of the best sample they must reach, zoom levels, steps and headings per step of the search onto
# a jump, golden-section steps, states per block.
_N_DILATED = 64
_N_EVADER_GRID = 64
_N_ZOOM_SEEDS = 3
_SEED_FLOOR = 0.8
_ZOOM_LEVELS = 14
_BISECT_STEPS = 9
_BISECT_POINTS = 7
_GOLDEN_ITER = 26
_CHUNK_DILATED = 128
# Saturated contacts whose best sample is later than this times the best known are not refined.
_LATE = 1.25
# A radius below this (scaled) is point capture: it changes V by less than ~1e-12 relative.
_MIN_RADIUS = 1e-12
# A distance below this (scaled, but not 0) is solved at this distance in the same direction:
# the squared distances the tiers use would underflow, and V is continuous in the distance for
# d > 0 (V(d) - V(0+) = O(sqrt(d)), ~1e-75 here; V(0+) need not be 0: a fleeing evader).
_COINCIDENT = 1e-150


# --------------------------------------------------------------------------------------------
# Closed-form pieces (scaled units: ā_P = v̄_P = 1)
# --------------------------------------------------------------------------------------------


def _cap_terms(vx, vy, ux, uy):
    """Eq. (tptp) in scaled units: ``s = v·u``, ``w = v×u``, ``S = sqrt(1 - w²)``, ``t_θ = S - s``.

    Returns ``(w, S, t_θ)``. ``S`` is computed as ``sqrt((1 - |v|²) + s²)`` and ``t_θ`` as
    ``(1 - |v|²) / (S + s)`` when ``s > 0``, both free of cancellation on and near the cap; a speed
    above the cap by rounding counts as on the cap.
    """
    s = vx * ux + vy * uy
    w = vx * uy - vy * ux
    big_s, tcap = _cap_time(s, _cap_spare(vx, vy))
    return w, big_s, tcap


def _cap_spare(vx, vy):
    """``max(1 - |v|², 0)`` in scaled units: the per-velocity term of eq. (tptp)."""
    return np.maximum(1.0 - (vx * vx + vy * vy), 0.0)


def _cap_time(s, spare):
    """``(S, t_θ)`` of :func:`_cap_terms` from ``s = v·u`` and ``spare`` (:func:`_cap_spare`,
    broadcastable to ``s``): callers that scan many headings per velocity compute ``spare`` once.
    """
    # S² = 1 - w² = (1 - |v|²) + s²: both terms >= 0, no cancellation near the cap.
    big_s = np.sqrt(spare + s * s)
    # big_s + s >= 2 s > 0 where it is used; the floor keeps the other entries finite.
    tcap = np.where(s > 0.0, spare / np.maximum(big_s + s, 1e-300), big_s - s)
    return big_s, tcap


def _sat_terms(dx, dy, vx, vy, ux, uy):
    """Saturated motion along u, eq. (pq): relative virtual origin O and capped velocity p.

    After the cap the pursuer's position relative to xE is ``O + p τ`` (eq. (op')), with
    ``O = d - (t_θ²/2) u`` and ``p = v + t_θ u`` (``|p| = 1``).
    """
    w, big_s, tcap = _cap_terms(vx, vy, ux, uy)
    half = 0.5 * tcap * tcap
    ox = dx - half * ux
    oy = dy - half * uy
    px = big_s * ux + w * uy
    py = big_s * uy - w * ux
    return ox, oy, px, py, tcap


def _sat_roots(ox, oy, px, py, tcap, e):
    """Both roots of eq. (t2t) ``(1 - e²) τ² + 2 (O·p) τ + |O|² = 0`` and their validity.

    Returns ``(tau_hi, tau_lo, ok_hi, ok_lo, disc)``; a root is valid when it is real, positive and
    not before the cap time (``τ >= t_θ``: only then does eq. (op') describe the motion).
    """
    a2 = 1.0 - e * e
    b = ox * px + oy * py
    c = ox * ox + oy * oy
    disc = b * b - a2 * c
    sq = np.sqrt(np.maximum(disc, 0.0))
    hi = (sq - b) / a2
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.where(hi > 0.0, c / (a2 * hi), -1.0)
    real = (disc >= 0.0) & (hi > 0.0)
    return hi, lo, real & (hi >= tcap), real & (lo >= tcap) & (lo > 0.0), disc


def _circle_points(dx, dy, vx, vy, e, r, tau, sign):
    """Points of the circular-arc part of Z at time τ (scaled units).

    The circle of E's reachable positions (centre xE = 0, radius e τ) meets the circle of eq. (cp)
    (centre ``c = d + v τ``, radius ``τ²/2 + r``). ``sign = ±1`` picks the intersection. Returns
    ``(thE, mx, my, valid, margin)``: the evader heading of the point, the point, whether the
    contact direction (from ``c``) is still unsaturated at τ (``t_θ >= τ``) and the circles meet,
    and a continuous margin of that condition (``>= 0`` where valid).
    """
    cx = dx + vx * tau
    cy = dy + vy * tau
    dist = np.hypot(cx, cy)
    rp = 0.5 * tau * tau + r
    re = e * tau
    with np.errstate(divide="ignore", invalid="ignore"):
        safe = np.where(dist > 0.0, dist, 1.0)
        along = (dist * dist + re * re - rp * rp) / (2.0 * safe)
        h2 = re * re - along * along
        h = np.sqrt(np.maximum(h2, 0.0)) * sign
        ux, uy = cx / safe, cy / safe
        mx = along * ux - h * uy
        my = along * uy + h * ux
        qx, qy = mx - cx, my - cy
        qn = np.hypot(qx, qy)
        qn = np.where(qn > 0.0, qn, 1.0)
        _, _, tcap = _cap_terms(vx, vy, qx / qn, qy / qn)
    valid = (h2 >= 0.0) & (dist > 0.0) & (tcap >= tau * (1.0 - 1e-12))
    margin = np.minimum(h2 / (re * re + 1e-300), (tcap - tau) / (tcap + tau + 1e-300))
    return np.arctan2(my, mx), mx, my, valid, margin


def _circle_contact(dx, dy, vx, vy, wx, wy, r, tmax):
    """First contact of evader lines with the unsaturated (circular) arc dilated by ``r``.

    The roots of ``|D + w s| = s²/2 + r`` (``D = -d``, ``w = e u_E - v``; a quartic) up to
    ``tmax`` at which the contact direction from ``c(s)`` is still unsaturated (its cap time
    ``>= s``). Returns ``(t, thp)``, each (q,): the earliest such root (``inf`` if none) and the
    thrust heading of that contact.
    """
    rts = _quartic_roots(
        dx * dx + dy * dy - r * r,
        -2.0 * (dx * wx + dy * wy),
        wx * wx + wy * wy - r,
        np.zeros(len(dx)),
        tmax * (1.0 + 1e-9),
    )
    s = np.where(np.isnan(rts), 0.0, rts)
    relx = -dx[:, None] + wx[:, None] * s
    rely = -dy[:, None] + wy[:, None] * s
    rn = np.hypot(relx, rely)
    rn = np.where(rn > 0.0, rn, 1.0)
    _, _, tc = _cap_terms(vx[:, None], vy[:, None], relx / rn, rely / rn)
    s_circ = np.where(~np.isnan(rts) & (tc >= s * (1.0 - 1e-12)), s, np.inf)
    j = np.argmin(s_circ, axis=1)
    ar = np.arange(len(dx))
    return s_circ[ar, j], np.arctan2(rely[ar, j], relx[ar, j])


def _wrap(a):
    """Angle to (-π, π]."""
    return np.pi - np.mod(np.pi - a, _TWO_PI)


# --------------------------------------------------------------------------------------------
# Polynomial roots
# --------------------------------------------------------------------------------------------


def _cubic_real_roots(b, c, d):
    """Real roots of ``t³ + b t² + c t + d = 0``, shape ``(..., 3)``, NaN where not real.

    Trigonometric form for three real roots, Cardano (cancellation-free) for one; two Newton
    polishing steps.
    """
    p = c - b * b / 3.0
    q = (2.0 * b * b / 27.0 - c / 3.0) * b + d
    disc = (0.5 * q) ** 2 + (p / 3.0) ** 3
    out = np.full((*b.shape, 3), np.nan)
    with np.errstate(all="ignore"):
        three = disc < 0.0
        m = 2.0 * np.sqrt(np.maximum(-p / 3.0, 0.0))
        arg = np.clip(3.0 * q / np.where(three, p * m, 1.0), -1.0, 1.0)
        phi = np.arccos(arg) / 3.0
        for k in range(3):
            out[..., k] = np.where(three, m * np.cos(phi - _TWO_PI * k / 3.0), np.nan)
        sq = np.sqrt(np.maximum(disc, 0.0))
        u = np.cbrt(-0.5 * q - np.where(q >= 0.0, sq, -sq))
        one = np.where(u != 0.0, u - p / (3.0 * np.where(u != 0.0, u, 1.0)), 0.0)
        out[..., 0] = np.where(three, out[..., 0], one)
        t = out - (b / 3.0)[..., None]
        bb, cc, dd = b[..., None], c[..., None], d[..., None]
        for _ in range(2):
            f = ((t + bb) * t + cc) * t + dd
            fp = (3.0 * t + 2.0 * bb) * t + cc
            step = np.where(fp != 0.0, f / np.where(fp != 0.0, fp, 1.0), 0.0)
            t = t - np.where(np.abs(step) < 1e-3 * (1.0 + np.abs(t)), step, 0.0)
    return t


def _quartic_roots(c0, c1, c2, c3, hi):
    """Roots in ``(0, hi]`` of ``f(t) = -t⁴/4 + c3 t³ + c2 t² + c1 t + c0`` (1-D arrays).

    Returns ``(n, 4)`` roots, sorted, NaN-padded. The critical points (roots of the cubic ``f'``)
    split ``[0, hi]`` into monotone pieces; a piece with a sign change holds exactly one root,
    found by safeguarded Newton (Illinois regula falsi when a step leaves the bracket) to full
    precision. A critical point where ``|f|`` is at rounding level of the terms is a double root
    and is kept.
    """
    n = c0.shape[0]
    roots = np.full((n, 4), np.nan)
    if n == 0:
        return roots
    crit = _cubic_real_roots(-3.0 * c3, -2.0 * c2, -c1)
    crit = np.where((crit > 0.0) & (crit < hi[:, None]), crit, np.nan)
    crit = np.sort(crit, axis=1)
    ends = np.empty((n, 5))
    ends[:, 0] = 0.0
    prev = ends[:, 0]
    for k in range(3):
        prev = np.where(np.isnan(crit[:, k]), prev, crit[:, k])
        ends[:, k + 1] = prev
    ends[:, 4] = np.maximum(hi, prev)
    a3, a2, a1, a0 = c3[:, None], c2[:, None], c1[:, None], c0[:, None]
    fe = (((-0.25 * ends + a3) * ends + a2) * ends + a1) * ends + a0
    sc = (((0.25 * ends + np.abs(a3)) * ends + np.abs(a2)) * ends + np.abs(a1)) * ends + np.abs(a0)
    double = (np.abs(fe[:, 1:4]) <= _DOUBLE_ROOT_TOL * sc[:, 1:4]) & ~np.isnan(crit)
    lo, up = ends[:, :-1], ends[:, 1:]
    flo, fup = fe[:, :-1], fe[:, 1:]
    change = (flo * fup < 0.0) & (up > lo)
    ir, ic = np.nonzero(change)
    if len(ir):
        a = lo[ir, ic].copy()
        b = up[ir, ic].copy()
        fa = flo[ir, ic].copy()
        fb = fup[ir, ic].copy()
        k3, k2, k1, k0 = c3[ir], c2[ir], c1[ir], c0[ir]
        scale = (np.abs(k3), np.abs(k2), np.abs(k1), np.abs(k0))
        t = a - fa * (b - a) / (fb - fa)
        side = np.zeros(len(t))

        def step(tt, a, b, fa, fb, side, q3, q2, q1, q0, s3, s2, s1, s0):
            """One safeguarded Newton step on a bracket (Illinois-weighted regula falsi when a
            Newton step leaves it); returns the updated bracket and whether it has converged:
            the step is at rounding level, or f(t) is (below the evaluation error of Horner's
            rule, ~1e-15 of the sum of the terms' magnitudes, a smaller value means nothing)."""
            ft = (((-0.25 * tt + q3) * tt + q2) * tt + q1) * tt + q0
            fp = ((-tt + 3.0 * q3) * tt + 2.0 * q2) * tt + q1
            at = np.abs(tt)
            noise = ((((0.25 * at + s3) * at + s2) * at + s1) * at + s0) * 1e-15
            left = np.signbit(ft) == np.signbit(fa)
            a2 = np.where(left, tt, a)
            b2 = np.where(left, b, tt)
            fa2 = np.where(left, ft, np.where(side < 0, 0.5 * fa, fa))
            fb2 = np.where(left, np.where(side > 0, 0.5 * fb, fb), ft)
            with np.errstate(all="ignore"):
                tn = tt - ft / fp
                rf = a2 - fa2 * (b2 - a2) / (fb2 - fa2)
            rf = np.where((rf > a2) & (rf < b2), rf, 0.5 * (a2 + b2))
            # A Newton step that overshoots an end of the bracket by a rounding-level amount puts
            # the root at that end (otherwise the safeguard would bisect towards it for ~40
            # steps, since regula falsi cannot leave the end either).
            near_a = (tn <= a2) & (a2 - tn <= 2e-15 * (1.0 + np.abs(a2)))
            near_b = (tn >= b2) & (tn - b2 <= 2e-15 * (1.0 + np.abs(b2)))
            inside = (tn > a2) & (tn < b2)
            tn = np.where(inside, tn, np.where(near_a, a2, np.where(near_b, b2, rf)))
            conv = (np.abs(tn - tt) <= 2e-15 * (1.0 + at)) | (np.abs(ft) <= noise) | (b2 <= a2)
            conv |= near_a | near_b
            tn = np.where(ft == 0.0, tt, tn)
            return tn, a2, b2, fa2, fb2, np.where(left, 1.0, -1.0), conv

        # Full-width steps while most brackets converge (~8-10 steps from the regula falsi
        # start), then the stragglers alone.
        for _ in range(9):
            t, a, b, fa, fb, side, conv = step(t, a, b, fa, fb, side, k3, k2, k1, k0, *scale)
        live = np.nonzero(~conv)[0]
        for _ in range(60):
            if len(live) == 0:
                break
            out = step(
                t[live],
                a[live],
                b[live],
                fa[live],
                fb[live],
                side[live],
                k3[live],
                k2[live],
                k1[live],
                k0[live],
                *(z[live] for z in scale),
            )
            t[live], a[live], b[live], fa[live], fb[live], side[live] = out[:6]
            live = live[~out[6]]
        roots[ir, ic] = t
    # A double root at the critical point closing piece k, where neither neighbour found a root.
    for k in range(3):
        put = double[:, k] & np.isnan(roots[:, k]) & np.isnan(roots[:, k + 1])
        roots[:, k] = np.where(put, crit[:, k], roots[:, k])
    return np.sort(roots, axis=1)


# --------------------------------------------------------------------------------------------
# The per-block problem
# --------------------------------------------------------------------------------------------


class _Block:
    """Scaled data of a block of states, the tangency roots and the sampled contact curve Z."""

    uniform = False

    def __init__(self, d, v, e, r, tangency=True, n_coarse=_N_COARSE):
        self.n_coarse = n_coarse
        self.dx, self.dy = d[:, 0].copy(), d[:, 1].copy()
        self.vx, self.vy = v[:, 0].copy(), v[:, 1].copy()
        self.e, self.r = e, r
        self.n = len(d)
        speed = np.hypot(self.vx, self.vy)
        # Every heading is saturated after t_max = 1 + |v| (Lemma 5, scaled).
        self.tmax = 1.0 + np.minimum(speed, 1.0)
        self._sat_components()
        if tangency:
            self._tangency()

    def tangency_for(self, rows):
        """Compute the tangency roots for ``rows`` only (the others keep none)."""
        n = self.n
        self.tan_t = np.full((n, 8), np.nan)
        self.tan_the = np.zeros((n, 8))
        self.tan_thp = np.zeros((n, 8))
        self.tan_ok = np.zeros((n, 8), bool)
        if len(rows):
            t, the, thp, ok = self._tangency_rows(rows)
            self.tan_t[rows], self.tan_the[rows], self.tan_thp[rows], self.tan_ok[rows] = (
                t,
                the,
                thp,
                ok,
            )

    # ---- closed-form evaluations at arbitrary (row, parameter) ----
    def sat_terms(self, rows, theta):
        return _sat_terms(
            self.dx[rows], self.dy[rows], self.vx[rows], self.vy[rows], np.cos(theta), np.sin(theta)
        )

    def support(self, rows, theta):
        """``min over τ >= t_θ`` of the quadratic (t2t); ``<= 0`` where θ has saturated contacts."""
        ox, oy, px, py, tcap = self.sat_terms(rows, theta)
        a2 = 1.0 - self.e * self.e
        b = ox * px + oy * py
        c = ox * ox + oy * oy
        tt = np.maximum(-b / a2, tcap)
        return (a2 * tt + 2.0 * b) * tt + c

    def sat_at(self, rows, theta, branch):
        """(τ, θE, valid) of the saturated branch (0: larger root, 1: smaller) at headings."""
        ox, oy, px, py, tcap = self.sat_terms(rows, theta)
        hi, lo, ok_hi, ok_lo, _ = _sat_roots(ox, oy, px, py, tcap, self.e)
        tau = np.where(branch == 0, hi, lo)
        ok = np.where(branch == 0, ok_hi, ok_lo)
        the = np.arctan2(oy + py * tau, ox + px * tau)
        return tau, the, ok

    def sat_margin(self, rows, theta, branch):
        """A continuous margin of the validity of the saturated branch (``>= 0`` where valid):
        the scaled discriminant of eq. (t2t), and the scaled excess of the root over t_θ."""
        ox, oy, px, py, tcap = self.sat_terms(rows, theta)
        hi, lo, _, _, disc = _sat_roots(ox, oy, px, py, tcap, self.e)
        b = ox * px + oy * py
        c = ox * ox + oy * oy
        disc_n = disc / (b * b + (1.0 - self.e * self.e) * c + 1e-300)
        tau = np.where(branch == 0, hi, lo)
        late = (tau - tcap) / (np.abs(tau) + tcap + 1e-300)
        return np.where(disc < 0.0, disc_n, np.minimum(disc_n, late))

    def arc_at(self, rows, tau, sign):
        """(θE, valid) of the circular-arc branch ``sign`` at times τ."""
        the, _, _, ok, _ = _circle_points(
            self.dx[rows], self.dy[rows], self.vx[rows], self.vy[rows], self.e, self.r, tau, sign
        )
        return the, ok

    def arc_margin(self, rows, tau, sign):
        """A continuous margin of the validity of the circular-arc branch (``>= 0`` where valid)."""
        return _circle_points(
            self.dx[rows], self.dy[rows], self.vx[rows], self.vy[rows], self.e, self.r, tau, sign
        )[4]

    # ---- tangency quartics ----
    def _tangency(self):
        """Roots in (0, t_max] of Γ∓ (internal: eq. (queq); external) and their tangency points."""
        self.tan_t, self.tan_the, self.tan_thp, self.tan_ok = self._tangency_rows(np.arange(self.n))

    def _tangency_rows(self, rows):
        e, r = self.e, self.r
        dx, dy, vx, vy = self.dx[rows], self.dy[rows], self.vx[rows], self.vy[rows]
        d2 = dx * dx + dy * dy
        dv = dx * vx + dy * vy
        v2 = vx * vx + vy * vy
        # Both quartics in one call: Γσ(t) = |d + v t|² - (t²/2 + σ e t + r)², σ = -1 then +1.
        sig = np.concatenate([np.full(len(rows), -1.0), np.ones(len(rows))])
        two = lambda z: np.concatenate([z, z])  # noqa: E731
        rts = _quartic_roots(
            two(d2 - r * r),
            two(2.0 * dv) - 2.0 * sig * e * r,
            two(v2 - e * e - r),
            -sig * e,
            two(self.tmax[rows] * (1.0 + 1e-9)),
        )
        rts = np.concatenate([rts[: len(rows)], rts[len(rows) :]], axis=1)
        sigma = np.concatenate([np.full(4, -1.0), np.ones(4)])[None, :]
        t = np.where(np.isnan(rts), 0.0, rts)
        cx = dx[:, None] + vx[:, None] * t
        cy = dy[:, None] + vy[:, None] * t
        outward = np.arctan2(cy, cx)
        inward = np.arctan2(-cy, -cx)
        # Internal (σ = -1): E inside P (far side of E's circle) or P inside E. External: the
        # point of E's circle towards c, reached from c inwards.
        int_in = 0.5 * t * t + r >= e * t
        th_int = np.where(int_in, inward, outward)
        th_e = np.where(sigma < 0, th_int, outward)
        p_in = np.where(sigma < 0, int_in, True)
        th_p = np.where(p_in, inward, outward)
        # The thrust direction as a unit vector (±c/|c|) rather than cos/sin of θP.
        cn = np.hypot(cx, cy)
        sgn = np.where(p_in, -1.0, 1.0) / np.where(cn > 0.0, cn, 1.0)
        ux = np.where(cn > 0.0, sgn * cx, np.where(p_in, -1.0, 1.0))
        uy = sgn * cy
        _, _, tcap = _cap_terms(vx[:, None], vy[:, None], ux, uy)
        ok = ~np.isnan(rts) & (tcap >= t * (1.0 - 1e-12)) & (t > 0.0)
        return rts, th_e, th_p, ok

    # ---- saturated part of Z: components in θP and dense samples ----
    def _sat_components(self):
        n = self.n
        k0n = self.n_coarse
        step = _TWO_PI / k0n
        th0 = -np.pi + step * (np.arange(k0n) + 0.5)
        rows = np.arange(n)
        g0 = self.support(rows[:, None], th0[None, :])
        kmax = np.argmax(g0, axis=1)
        periodic = g0[rows, kmax] <= 0.0
        # Roll every row so that it starts at its largest (positive) sample: runs do not wrap.
        jj = np.arange(k0n)
        ang = th0[kmax][:, None] + step * jj[None, :]
        gr = g0[rows[:, None], (kmax[:, None] + jj[None, :]) % k0n]
        neg = gr <= 0.0
        neg[periodic] = False
        prev = np.concatenate([np.zeros((n, 1), bool), neg[:, :-1]], axis=1)
        nxt = np.concatenate([neg[:, 1:], np.zeros((n, 1), bool)], axis=1)
        sr, sj = np.nonzero(neg & ~prev)
        er, ej = np.nonzero(neg & ~nxt)
        # Boundaries of the runs: g changes sign in (ang[j-1], ang[j]) and (ang[j], ang[j+1]).
        lo_a, lo_b = ang[sr, sj - 1], ang[sr, sj]
        hi_a = ang[er, ej]
        hi_b = hi_a + step
        # Hidden components: local minima of g > 0 between samples.
        inner = np.zeros_like(neg)
        inner[:, 1:-1] = (
            (gr[:, 1:-1] > 0.0) & (gr[:, 1:-1] <= gr[:, :-2]) & (gr[:, 1:-1] <= gr[:, 2:])
        )
        inner[periodic] = False
        hr, hj = np.nonzero(inner)
        if len(hr):
            mid = _refine_extremum(
                lambda x: self.support(hr[:, None], x),
                ang[hr, hj] - step,
                ang[hr, hj] + step,
                np.zeros(len(hr), bool),
                n_first=3,
                n_polish=2,
            )
            dip = self.support(hr, mid) <= 0.0
            hr, hj, mid = hr[dip], hj[dip], mid[dip]
        else:
            mid = np.zeros(0)
        c_row = np.concatenate([sr, hr])
        a_lo = np.concatenate([lo_a, ang[hr, hj] - step])
        b_lo = np.concatenate([lo_b, mid])
        a_hi = np.concatenate([hi_a, mid])
        b_hi = np.concatenate([hi_b, ang[hr, hj] + step])
        m = len(c_row)
        ends = _illinois(
            lambda x, rows: self.support(rows, x),
            (np.concatenate([c_row, c_row]),),
            np.concatenate([a_lo, a_hi]),
            np.concatenate([b_lo, b_hi]),
            xtol=1e-12,
        )
        lo, hi = ends[:m], ends[m:]
        c_per = np.zeros(len(c_row), bool)
        pr = np.nonzero(periodic)[0]
        c_row = np.concatenate([c_row, pr])
        lo = np.concatenate([lo, th0[kmax[pr]]])
        hi = np.concatenate([hi, th0[kmax[pr]] + _TWO_PI])
        c_per = np.concatenate([c_per, np.ones(len(pr), bool)])
        order = np.lexsort((lo, c_row))
        self.c_row, c_lo, c_hi, self.c_per = c_row[order], lo[order], hi[order], c_per[order]
        # Dense samples: cosine-clustered towards the ends (turning points / junctions), or
        # uniform around the circle for a periodic component.
        kc = _N_SAT
        u_open = 0.5 * (1.0 - np.cos(np.pi * np.arange(kc) / (kc - 1)))
        u_per = np.arange(kc) / kc
        u = np.where(self.c_per[:, None], u_per[None, :], u_open[None, :])
        th = c_lo[:, None] + (c_hi - c_lo)[:, None] * u
        # Near the cap, t_θ changes fast across the headings perpendicular to v (over an angle
        # ~ sqrt(1 - |v|²); exactly on the cap t_θ = 2 max(-v·u, 0) has a kink there): extra
        # samples at ψ⊥ + w {0, ±1, ±3, ±10}, w = max(sqrt(1 - |v|²), 1e-4), inside the component.
        # Elsewhere the extra columns refine the base sampling (midpoints of its first gaps).
        extra = 0.5 * (th[:, 1 : _N_KINK + 1] + th[:, 2 : _N_KINK + 2])
        vx_c, vy_c = self.vx[self.c_row], self.vy[self.c_row]
        spare = _cap_spare(vx_c, vy_c)
        near_cap = spare < _NEAR_CAP
        if np.any(near_cap):
            ci = np.nonzero(near_cap)[0]
            heading = np.arctan2(vy_c[ci], vx_c[ci])
            w = np.maximum(np.sqrt(spare[ci]), 1e-4)
            offs = np.array([0.0, 1.0, -1.0, 3.0, -3.0, 10.0, -10.0])
            col = 0
            for side in (0.5 * np.pi, -0.5 * np.pi):
                kink = heading + side
                for o in offs:
                    pos = kink + o * w
                    pos = c_lo[ci] + np.mod(pos - c_lo[ci], _TWO_PI)
                    inside = pos < c_hi[ci]
                    extra[ci[inside], col] = pos[inside]
                    col += 1
        th = np.sort(np.concatenate([th, extra], axis=1), axis=1)
        kc = th.shape[1]
        cr = self.c_row[:, None]
        ox, oy, px, py, tcap = self.sat_terms(cr, th)
        hi_t, lo_t, ok_hi, ok_lo, _ = _sat_roots(ox, oy, px, py, tcap, self.e)
        # The exact ends are roots of the support function: clamp rounding there.
        ends = np.zeros(th.shape, bool)
        ends[:, [0, -1]] = ~self.c_per[:, None]
        if np.any(ends):
            a2 = 1.0 - self.e * self.e
            b = ox * px + oy * py
            c = ox * ox + oy * oy
            sq = np.sqrt(np.maximum(b * b - a2 * c, 0.0))
            hi_e = (sq - b) / a2
            with np.errstate(divide="ignore", invalid="ignore"):
                lo_e = np.where(hi_e > 0, c / (a2 * hi_e), -1.0)
            tol = tcap * (1.0 - 1e-9)
            hi_t = np.where(ends, hi_e, hi_t)
            lo_t = np.where(ends, lo_e, lo_t)
            ok_hi = np.where(ends, (hi_e > 0) & (hi_e >= tol), ok_hi)
            ok_lo = np.where(ends, (lo_e > 0) & (lo_e >= tol), ok_lo)
        self.c_lo, self.c_hi = c_lo, c_hi
        span = np.where(self.c_per, 1.0, c_hi - c_lo)
        rel = (th - c_lo[:, None]) / span[:, None]
        self.s_phi = np.where(
            self.c_per[:, None], th - c_lo[:, None], np.arccos(np.clip(1.0 - 2.0 * rel, -1.0, 1.0))
        )
        self.s_th = th
        self.s_o = (ox, oy)
        self.s_p = (px, py)
        self.s_tcap = tcap
        self.s_tau = (hi_t, lo_t)
        self.s_ok = (ok_hi, ok_lo)
        self.s_the = tuple(np.arctan2(oy + py * t, ox + px * t) for t in (hi_t, lo_t))

    # ---- exact first contact of evader lines ----
    def first_contact(self, rows, the, skip=None, below=None):
        """First time each evader line (state ``rows``, heading ``the``) is captured.

        Args:
            rows, the: ``(q,)`` state index and evader heading of each line.
            skip: optional ``(thp, tau)`` of a known saturated contact of each line (ignored).
            below: optional ``(q,)``: only contacts earlier than about this need to be exact
                (saturated meetings estimated later than ``1.05 below`` are not refined).

        Returns:
            ``(T, case, thp)``: the time (``inf`` if none), 1 if the contact is on the circular
            (unsaturated) arc, else 2, and the pursuer's thrust heading of the contact.
        """
        e, r = self.e, self.r
        uex, uey = np.cos(the), np.sin(the)
        dx, dy, vx, vy = self.dx[rows], self.dy[rows], self.vx[rows], self.vy[rows]
        # Circular arc: |D + w s| = s²/2 + r, D = xE - xP = -d, w = e u_E - v.
        wx, wy = e * uex - vx, e * uey - vy
        t_circ, thp_circ = _circle_contact(dx, dy, vx, vy, wx, wy, r, self.tmax[rows])
        t_sat, thp_sat = self._sat_contact(rows, uex, uey, skip, below)
        sat_first = t_sat < t_circ
        t = np.where(sat_first, t_sat, t_circ)
        case = np.where(sat_first, 2, 1)
        thp = np.where(sat_first, thp_sat, thp_circ)
        return t, case, thp

    def _cross(self, rows, theta, uex, uey):
        """``(O × W)/|W|``, ``-O·W/|W|²`` and t_θ at thrust headings θ (W = p - e u_E)."""
        ox, oy, px, py, tcap = self.sat_terms(rows, theta)
        wx, wy = px - self.e * uex, py - self.e * uey
        w2 = wx * wx + wy * wy
        return (ox * wy - oy * wx) / np.sqrt(w2), -(ox * wx + oy * wy) / w2, tcap

    def _sat_contact(self, rows, uex, uey, skip=None, below=None):
        """First meeting of each evader line with a saturated trajectory (inf if none).

        The relative motion ``O + (p - e u_E) s`` passes through 0 (a meeting at time
        ``s = -O·W/|W|²``, valid when ``s >= t_θ``) where the cross product ``O × W`` vanishes:
        its sign changes over the samples of the state's saturated components bracket the
        meetings, which are refined by Illinois.
        """
        q = len(rows)
        e = self.e
        best_t = np.full(q, np.inf)
        best_th = np.zeros(q)
        starts = np.searchsorted(self.c_row, rows, side="left")
        counts = np.searchsorted(self.c_row, rows, side="right") - starts
        total = int(counts.sum())
        if total == 0:
            return best_t, best_th
        qi = np.repeat(np.arange(q), counts)
        ci = np.repeat(starts - np.cumsum(counts) + counts, counts) + np.arange(total)
        if self.uniform and total == self.n and np.array_equal(ci, np.arange(self.n)):
            # One component per state in state order: no gather needed.
            ox, oy = self.s_o
            px, py = self.s_p
        else:
            ox, oy = self.s_o[0][ci], self.s_o[1][ci]
            px, py = self.s_p[0][ci], self.s_p[1][ci]
        wx, wy = px - e * uex[qi, None], py - e * uey[qi, None]
        # O × W unnormalised over the samples (its signs are those of (O × W)/|W|, and
        # 1 - e <= |W| <= 1 + e since |p| = 1); normalised, and -O·W/|W|², at the brackets only.
        cross = ox * wy - oy * wx
        per = self.c_per[ci]
        nxt = np.roll(cross, -1, axis=1)
        change = (cross == 0.0) | (cross * nxt < 0.0)
        change[:, -1] &= per
        # Samples on the line itself (|O × Ŵ| at rounding level): a flat stretch of Z, e.g. the
        # forward headings of a pursuer on its cap, which all coast along the same line.
        # (|Ox| + |Oy| is within a factor √2 of |O|; the threshold is a rounding level.)
        on_line = np.abs(cross) <= (1e-13 * (1.0 - e)) * (np.abs(ox) + np.abs(oy) + 1.0)
        change |= on_line
        ir, ic = np.nonzero(change)
        if len(ir) == 0:
            return best_t, best_th
        # Headings and cap times are read at the brackets only (no (components, samples) gather).
        cr = ci[ir]
        kc = cross.shape[1]
        icn = (ic + 1) % kc
        a = self.s_th[cr, ic]
        b = np.where(ic + 1 < kc, self.s_th[cr, icn], self.s_th[cr, icn] + _TWO_PI)

        def at(col):
            oxc, oyc, wxc, wyc = ox[ir, col], oy[ir, col], wx[ir, col], wy[ir, col]
            w2c = wxc * wxc + wyc * wyc
            return (oxc * wyc - oyc * wxc) / np.sqrt(w2c), -(oxc * wxc + oyc * wyc) / w2c

        chi_a, sv_a = at(ic)
        fb, sv_b = at(icn)
        fa = np.where(on_line[ir, ic], 0.0, chi_a)
        with np.errstate(all="ignore"):
            lam = np.where(fa != fb, fa / (fa - fb), 0.0)
        lam = np.clip(np.nan_to_num(lam), 0.0, 1.0)
        s_est = sv_a + lam * (sv_b - sv_a)
        th_est = a + lam * (b - a)
        qq = qi[ir]
        # A meeting counts only after the cap time (s >= t_θ): brackets clearly before it at
        # both ends are dropped.
        before = (sv_a < 0.9 * self.s_tcap[cr, ic]) & (sv_b < 0.9 * self.s_tcap[cr, icn])
        keep = (s_est > 0.0) & ~before
        if skip is not None:
            sk_thp, sk_tau = skip[0][qq], skip[1][qq]
            near = (np.abs(_wrap(th_est - sk_thp)) <= (b - a) + 1e-12) & (
                np.abs(s_est - sk_tau) <= 1e-2 * sk_tau
            )
            keep &= ~near
        if below is not None:
            keep &= s_est <= 1.05 * below[qq] + 1e-12
        sel = np.nonzero(keep)[0]
        if len(sel) == 0:
            return best_t, best_th
        qq = qq[sel]
        rr = rows[qq]
        ex, ey = uex[qq], uey[qq]
        root = _illinois(
            lambda x, rr, ex, ey: self._cross(rr, x, ex, ey)[0],
            (rr, ex, ey),
            a[sel],
            b[sel],
            fa[sel],
            fb[sel],
            n_iter=60,
            xtol=1e-13,
        )
        _, s_r, tcap_r = self._cross(rr, root, ex, ey)
        ok = (s_r > 0.0) & (s_r >= tcap_r * (1.0 - 1e-12))
        s_r = np.where(ok, s_r, np.inf)
        np.minimum.at(best_t, qq, s_r)
        hit = ok & (s_r == best_t[qq])
        best_th[qq[hit]] = _wrap(root[hit])
        return best_t, best_th


class _UniformBlock(_Block):
    """The saturated part of Z sampled on one uniform grid of thrust headings per state.

    The cheap first tier: the grid is a single periodic "component". It is only trusted
    (``suspect`` False) when the valid samples of the larger root form at most one run and the
    support function has no local minimum that dips to zero between samples (a component
    narrower than the grid).
    """

    uniform = True

    def __init__(self, d, v, e, r):
        self.dx, self.dy = d[:, 0].copy(), d[:, 1].copy()
        self.vx, self.vy = v[:, 0].copy(), v[:, 1].copy()
        self.e, self.r = e, r
        n = self.n = len(d)
        self.tmax = 1.0 + np.minimum(np.hypot(self.vx, self.vy), 1.0)
        k = _N_UNIFORM
        step = _TWO_PI / k
        th = -np.pi + step * (np.arange(k) + 0.5)
        self.c_row = np.arange(n)
        self.c_per = np.ones(n, bool)
        self.c_lo = np.full(n, th[0])
        self.c_hi = self.c_lo + _TWO_PI
        self.s_th = np.broadcast_to(th, (n, k))
        self.s_phi = np.broadcast_to(th - th[0], (n, k))
        g = _sat_terms(
            self.dx[:, None],
            self.dy[:, None],
            self.vx[:, None],
            self.vy[:, None],
            np.cos(th)[None, :],
            np.sin(th)[None, :],
        )
        ox, oy, px, py, tcap = g
        hi_t, lo_t, ok_hi, ok_lo, _ = _sat_roots(ox, oy, px, py, tcap, e)
        self.s_o, self.s_p, self.s_tcap = (ox, oy), (px, py), tcap
        self.s_tau, self.s_ok = (hi_t, lo_t), (ok_hi, ok_lo)
        self.s_the = (None, None)  # not needed by the first tier
        # Trust checks. Support g = Q(max(τ*, t_θ)) <= 0 exactly where the larger root is valid.
        a2 = 1.0 - e * e
        b = ox * px + oy * py
        c = ox * ox + oy * oy
        tt = np.maximum(-b / a2, tcap)
        sup = (a2 * tt + 2.0 * b) * tt + c
        dip = (sup > 0.0) & (sup <= np.roll(sup, 1, axis=1)) & (sup <= np.roll(sup, -1, axis=1))
        hr, hk = np.nonzero(dip)
        hidden = np.zeros(n, bool)
        if len(hr):
            # The first three samples of the search are the dip and its grid neighbours.
            near = sup[hr[:, None], (hk[:, None] + np.arange(-1, 2)[None, :]) % k]
            _, low = _refine_extremum(
                lambda z: self.support(hr[:, None], z),
                th[hk] - step,
                th[hk] + step,
                np.zeros(len(hr), bool),
                n_first=3,
                n_polish=2,
                f_first=near,
                value=True,
            )
            hidden[hr[low <= 0.0]] = True
        # Runs of valid larger roots (a run starts at a valid sample after an invalid one). The
        # highest point of Z_s is on the larger root; with one run, its refined maximum is it
        # (the refinement reports failure when the best sample ends the run).
        start = ok_hi & ~np.roll(ok_hi, 1, axis=1)
        spare = 1.0 - (self.vx**2 + self.vy**2)
        self.suspect = hidden | (start.sum(axis=1) > 1) | (spare < _NEAR_CAP)


# --------------------------------------------------------------------------------------------
# Refinement helpers
# --------------------------------------------------------------------------------------------


def _refine_extremum(fun, lo, hi, maximize, n_first=5, n_polish=4, f_first=None, value=False):
    """Extremum of ``fun`` on ``[lo, hi]`` per row: a stacked sample, then parabolic polishing.

    ``fun(x)`` takes ``(m, k)`` parameters. ``n_first`` equally spaced samples locate the best
    point (``f_first``: their values, ``(m, n_first)``, where the caller has them already);
    parabolas through a 3-point stencil kept inside the bracket (its width shrinking 8-fold each
    time) converge on a smooth extremum. The best point seen is returned (and its value, NaN
    mapped to ``∓inf``, with ``value=True``), so an extremum at an end of the bracket (or at a
    kink) is found too.
    """
    sgn = np.where(maximize, 1.0, -1.0)[:, None]
    u = np.linspace(0.0, 1.0, n_first)[None, :]
    x = lo[:, None] + (hi - lo)[:, None] * u
    f = sgn * (fun(x) if f_first is None else f_first)
    f = np.where(np.isnan(f), -np.inf, f)
    k = np.argmax(f, axis=1)
    ar = np.arange(len(lo))
    best_x, best_f = x[ar, k], f[ar, k]
    h = 0.5 * (hi - lo) / (n_first - 1)
    for _ in range(n_polish):
        c = np.clip(best_x, lo + h, hi - h)
        xs = np.stack([c - h, c, c + h], axis=1)
        fs = sgn * fun(xs)
        fs = np.where(np.isnan(fs), -np.inf, fs)
        f0, f1, f2 = fs[:, 0], fs[:, 1], fs[:, 2]
        # Vertex of the parabola through (c - h, f0), (c, f1), (c + h, f2).
        den = f0 - 2.0 * f1 + f2
        with np.errstate(all="ignore"):
            step = np.where(den < 0.0, 0.5 * h * (f0 - f2) / den, 0.0)
        step = np.clip(np.nan_to_num(step, nan=0.0, posinf=0.0, neginf=0.0), -h, h)
        xv = np.clip(c + step, lo, hi)
        fv = sgn[:, 0] * fun(xv[:, None])[:, 0]
        fv = np.where(np.isnan(fv), -np.inf, fv)
        cand_x = np.concatenate([xs, xv[:, None], best_x[:, None]], axis=1)
        cand_f = np.concatenate([fs, fv[:, None], best_f[:, None]], axis=1)
        j = np.argmax(cand_f, axis=1)
        best_x, best_f = cand_x[ar, j], cand_f[ar, j]
        h = h / 8.0
    if value:
        return best_x, sgn[:, 0] * best_f
    return best_x


def _local_max(fun, sub, x, h, n_iter=8, h_min=1e-7):
    """Local maximum of ``fun(x, sub)`` near ``x`` by parabolas through 3-point stencils.

    Each stencil is centred on the previous vertex with a half-width equal to the last step
    (at most the previous half-width, at least ``h_min``), so the iteration converges
    superlinearly on a smooth maximum. Returns ``(x, ok)``; ``ok`` is False for rows where a
    stencil left the valid set (``fun`` not finite) or was not concave.
    """
    ok = np.ones(len(x), bool)
    for _ in range(n_iter):
        fs = fun(np.stack([x - h, x, x + h], axis=1), sub)
        f0, f1, f2 = fs[:, 0], fs[:, 1], fs[:, 2]
        den = f0 - 2.0 * f1 + f2
        good = np.isfinite(den) & (den < 0.0)
        ok &= good
        with np.errstate(all="ignore"):
            step = np.where(good, 0.5 * h * (f0 - f2) / den, 0.0)
        step = np.clip(step, -2.0 * h, 2.0 * h)
        x = x + step
        h = np.clip(np.abs(step), h_min, h)
        if not np.any(ok & (np.abs(step) > h_min)):
            break
    return x, ok


def _illinois(fun, args, a, b, fa=None, fb=None, n_iter=100, xtol=1e-15):
    """Vectorised Illinois (safeguarded regula falsi) root of ``fun(x, *args)`` in ``[a, b]``.

    ``args`` are arrays aligned with ``a`` (subset as rows converge); ``fun(a)`` and ``fun(b)``
    must have opposite signs or one of them be zero. A row stops when its step falls below
    ``xtol (1 + |x|)`` or the bracket closes.
    """
    a = np.array(a, dtype=np.float64)
    b = np.array(b, dtype=np.float64)
    fa = fun(a, *args) if fa is None else np.array(fa, dtype=np.float64)
    fb = fun(b, *args) if fb is None else np.array(fb, dtype=np.float64)
    x = np.where(fb == 0.0, b, a)
    side = np.zeros(a.shape)

    def step(x, a, b, fa, fb, side, args):
        with np.errstate(all="ignore"):
            m = b - fb * (b - a) / (fb - fa)
        lo_, hi_ = np.minimum(a, b), np.maximum(a, b)
        # A secant point on an end (to within the tolerance) steps half a tolerance inside it,
        # so that a root at that end closes the bracket at once instead of by bisection.
        tol_m = xtol * (1.0 + np.abs(m))
        inside = (m > lo_) & (m < hi_)
        nudge_lo = ~inside & (np.abs(m - lo_) <= tol_m) & (hi_ - lo_ > tol_m)
        nudge_hi = ~inside & (np.abs(m - hi_) <= tol_m) & (hi_ - lo_ > tol_m)
        m = np.where(
            inside,
            m,
            np.where(
                nudge_lo, lo_ + 0.5 * tol_m, np.where(nudge_hi, hi_ - 0.5 * tol_m, 0.5 * (a + b))
            ),
        )
        fm = fun(m, *args)
        left = np.signbit(fm) == np.signbit(fa)
        a2 = np.where(left, m, a)
        fa2 = np.where(left, fm, np.where(side < 0, 0.5 * fa, fa))
        b2 = np.where(left, b, m)
        fb2 = np.where(left, np.where(side > 0, 0.5 * fb, fb), fm)
        tol = xtol * (1.0 + np.abs(m))
        done = (fm == 0.0) | (np.abs(b2 - a2) <= tol) | (np.abs(m - x) <= tol)
        return m, a2, b2, fa2, fb2, np.where(left, 1.0, -1.0), done

    start = (fa != 0.0) & (fb != 0.0)
    live = np.nonzero(start)[0]
    # A few full-width steps when most rows are live (no gathers), then the stragglers alone.
    n_full = min(5, n_iter) if len(live) == len(a) else 0
    done = ~start
    for _ in range(n_full):
        x, a, b, fa, fb, side, done = step(x, a, b, fa, fb, side, args)
    if n_full:
        live = np.nonzero(~done)[0]
    for _ in range(n_iter - n_full):
        if len(live) == 0:
            break
        out = step(
            x[live], a[live], b[live], fa[live], fb[live], side[live], [z[live] for z in args]
        )
        x[live], a[live], b[live], fa[live], fb[live], side[live] = out[:6]
        live = live[~out[6]]
    return x


# --------------------------------------------------------------------------------------------
# Sampled branches of Z as circular sequences
# --------------------------------------------------------------------------------------------


class _Seqs:
    """Circular sequences of samples along Z (the saturated or the circular-arc part).

    Sequence ``i`` belongs to state ``state[i]`` and to a component whose branch parameter ``x``
    (θP on the saturated part, τ on the circular arc) runs over ``[lo[i], hi[i]]``. Samples are
    indexed by the cosine parameter ``φ`` (``x = lo + (hi - lo)(1 - cos φ)/2``, ``φ ∈ [0, π]``;
    ``x = lo + φ`` on a periodic component): the square-root behaviour of Z at the ends of a
    component (a merge of two branches at a tangency or a turning point) is smooth in φ.
    Arrays ``(m, S)``: ``phi``, ``br`` (branch: 0/1 saturated root, ±1 circle intersection),
    ``tau``, ``the``, ``ok``.
    """

    def __init__(self, blk, kind, state, lo, hi, periodic, phi, br, tau, the, ok):
        self.blk, self.kind = blk, kind
        self.state, self.lo, self.hi, self.periodic = state, lo, hi, periodic
        self.phi, self.br = phi, br
        self.tau, self.the, self.ok = tau, the, ok

    def param(self, i, phi):
        lo, hi = self.lo[i], self.hi[i]
        return np.where(self.periodic[i], lo + phi, lo + (hi - lo) * 0.5 * (1.0 - np.cos(phi)))

    def evaluate(self, i, phi, br):
        """``(τ, θE, valid, x)`` at sequence ``i``, cosine parameter ``phi``, branch ``br``."""
        x = self.param(i, phi)
        rows = self.state[i]
        if self.kind == "sat":
            tau, the, ok = self.blk.sat_at(rows, x, br.astype(np.int64))
            return tau, the, ok, x
        the, ok = self.blk.arc_at(rows, x, br)
        return x, the, ok, x

    def margin(self, i, phi, br):
        """Continuous validity margin (``>= 0`` where valid) at sequence ``i``, parameter φ."""
        x = self.param(i, phi)
        if self.kind == "sat":
            return self.blk.sat_margin(self.state[i], x, br.astype(np.int64))
        return self.blk.arc_margin(self.state[i], x, br)

    def boundary(self, i, br, a, b):
        """End of validity between ``a`` (valid) and ``b`` (invalid), by Illinois on the margin;
        the returned point is on the valid side (``a`` where there is no sign change)."""
        fa = self.margin(i, a, br)
        fb = self.margin(i, b, br)
        change = (fa >= 0.0) & (fb < 0.0)
        x = a.copy()
        k = np.nonzero(change)[0]
        if len(k):
            root = _illinois(
                lambda z, ik, bk: self.margin(ik, z, bk),
                (i[k], br[k]),
                a[k],
                b[k],
                fa[k],
                fb[k],
                n_iter=40,
                xtol=1e-13,
            )
            ok = self.margin(i[k], root, br[k]) >= 0.0
            # Step back to the valid side if the root landed just past the boundary.
            x[k] = np.where(ok, root, a[k] + (root - a[k]) * (1.0 - 1e-9))
        return x

    def neighbours(self, i, j, step):
        jn = (j + step) % self.phi.shape[1]
        return jn, self.br[i, jn] == self.br[i, j]

    def neighbour_phi(self, i, j, jn, step):
        """φ of the neighbour ``jn = j + step`` (mod the length) of sample ``j``, unwrapped on a
        periodic sequence (``± 2π`` across its seam), so that the bracket between the two is one
        sampling step and not the rest of the circle."""
        phi = self.phi[i, jn]
        seam = (jn < j) if step > 0 else (jn > j)
        return np.where(self.periodic[i] & seam, phi + step * _TWO_PI, phi)


def _loop(a0, a1):
    """Concatenate a branch forward and the other backward (a closed loop of samples)."""
    return np.concatenate([a0, a1[:, ::-1]], axis=1)


def _sat_sequences(blk, rows_mask=None):
    """Saturated part: open components as loops (larger root forward, smaller back), periodic
    components as one loop per root."""
    sel = np.ones(len(blk.c_row), bool) if rows_mask is None else rows_mask[blk.c_row]
    out = []
    op = np.nonzero(sel & ~blk.c_per)[0]
    if len(op):
        phi = blk.s_phi[op]
        zeros = np.zeros(phi.shape)
        out.append(
            _Seqs(
                blk,
                "sat",
                blk.c_row[op],
                blk.c_lo[op],
                blk.c_hi[op],
                blk.c_per[op],
                _loop(phi, phi),
                _loop(zeros, zeros + 1.0),
                _loop(blk.s_tau[0][op], blk.s_tau[1][op]),
                _loop(blk.s_the[0][op], blk.s_the[1][op]),
                _loop(blk.s_ok[0][op], blk.s_ok[1][op]),
            )
        )
    pe = np.nonzero(sel & blk.c_per)[0]
    whole = len(pe) == len(blk.c_row) and blk.uniform
    for b in (0, 1) if len(pe) else ():

        def take(z, whole=whole, pe=pe):
            return z if whole else z[pe]

        phi = take(blk.s_phi)
        the = None if blk.s_the[b] is None else take(blk.s_the[b])
        out.append(
            _Seqs(
                blk,
                "sat",
                take(blk.c_row),
                take(blk.c_lo),
                take(blk.c_hi),
                take(blk.c_per),
                phi,
                np.full(phi.shape, float(b)),
                take(blk.s_tau[b]),
                the,
                take(blk.s_ok[b]),
            )
        )
    return out


def _arc_sequences(blk, sub):
    """Circular-arc part: one loop per interval between consecutive tangency roots where the
    circles meet (intersection +1 forward in τ, -1 back)."""
    times = np.sort(np.where(np.isnan(blk.tan_t[sub]), np.inf, blk.tan_t[sub]), axis=1)
    tmax = blk.tmax[sub][:, None]
    brk = np.concatenate([np.zeros((len(sub), 1)), np.minimum(times, tmax), tmax], axis=1)
    lo_t, hi_t = brk[:, :-1], brk[:, 1:]
    ir, ic = np.nonzero(hi_t - lo_t > 1e-13 * tmax)
    if len(ir) == 0:
        return []
    rows = sub[ir]
    a_t, b_t = lo_t[ir, ic], hi_t[ir, ic]
    mid = 0.5 * (a_t + b_t)
    cx = blk.dx[rows] + blk.vx[rows] * mid
    cy = blk.dy[rows] + blk.vy[rows] * mid
    dist = np.hypot(cx, cy)
    rp = 0.5 * mid * mid + blk.r
    re = blk.e * mid
    meet = (dist >= np.abs(rp - re)) & (dist <= rp + re)
    rows, a_t, b_t = rows[meet], a_t[meet], b_t[meet]
    if len(rows) == 0:
        return []
    phi1 = np.linspace(0.0, np.pi, _N_ARC)
    phi1[0], phi1[-1] = 2e-6, np.pi - 2e-6
    u = 0.5 * (1.0 - np.cos(phi1))
    taus = a_t[:, None] + (b_t - a_t)[:, None] * u[None, :]
    rr = np.repeat(rows[:, None], _N_ARC, axis=1)
    the_p, ok_p = blk.arc_at(rr, taus, 1.0)
    the_m, ok_m = blk.arc_at(rr, taus, -1.0)
    phi = np.repeat(phi1[None, :], len(rows), axis=0)
    ones = np.ones(taus.shape)
    return [
        _Seqs(
            blk,
            "arc",
            rows,
            a_t,
            b_t,
            np.zeros(len(rows), bool),
            _loop(phi, phi),
            _loop(ones, -ones),
            _loop(taus, taus),
            _loop(the_p, the_m),
            _loop(ok_p, ok_m),
        )
    ]


def _refine_segments(seq, i, j, value, maximize):
    """Refine an extremum of ``value`` ('tau' or 'the') next to sample (i, j) of ``seq``.

    Each neighbouring segment of the same branch is searched separately (so a kink at a
    sample, e.g. the cap kink, bounds both searches). Returns ``[(states, tau, the, ok, x)]`` of
    the refined points (x: the branch parameter), one entry per side.
    """
    here = seq.phi[i, j]
    br = seq.br[i, j]
    ref = seq.the[i, j]
    ii, bb = i[:, None], br[:, None]
    if value == "tau":

        def fun(x):
            tau, _, ok, _ = seq.evaluate(ii, x, bb)
            return np.where(ok, tau, -np.inf)

    else:

        def fun(x):
            _, the, ok, _ = seq.evaluate(ii, x, bb)
            return np.where(ok, _wrap(the - ref[:, None]), np.nan)

    mx = np.full(len(i), maximize) if np.ndim(maximize) == 0 else maximize
    out = []
    for step in (-1, 1):
        jn, same = seq.neighbours(i, j, step)
        other = np.where(same & seq.ok[i, jn], seq.neighbour_phi(i, j, jn, step), here)
        phi = _refine_extremum(fun, np.minimum(here, other), np.maximum(here, other), mx)
        tau, the, ok, x = seq.evaluate(i, phi, br)
        out.append((seq.state[i], tau, the, ok, x))
    return out


def _discrete_extrema(seq, values, valid):
    """Samples that are local extrema of ``values`` along the sequence among valid triples.

    Differences at rounding level count as flat, and the ends of a flat run count as extrema
    (a pursuer on its cap coasts along one line for a whole range of thrust headings, so Z has
    plateaus there). Returns ``(i, j, is_max)``.
    """
    prev_ok = np.roll(valid, 1, axis=1)
    next_ok = np.roll(valid, -1, axis=1)
    with np.errstate(invalid="ignore"):
        d1 = values - np.roll(values, 1, axis=1)
        d2 = np.roll(values, -1, axis=1) - values
    tol = 1e-12 * (1.0 + np.abs(np.where(np.isfinite(values), values, 0.0)))
    s1 = np.where(np.abs(d1) <= tol, 0, np.sign(d1))
    s2 = np.where(np.abs(d2) <= tol, 0, np.sign(d2))
    both = valid & prev_ok & next_ok
    is_max = both & (s1 >= 0) & (s2 <= 0) & ((s1 != 0) | (s2 != 0))
    is_min = both & (s1 <= 0) & (s2 >= 0) & ((s1 != 0) | (s2 != 0))
    i, j = np.nonzero(is_max | is_min)
    return i, j, is_max[i, j]


# --------------------------------------------------------------------------------------------
# Solve a block
# --------------------------------------------------------------------------------------------


def _top_of_z(blk):
    """Highest point of Z per state: ``(τ, θE, θP, case)`` (``τ = -inf`` where Z is empty)."""
    n = blk.n
    ar = np.arange(n)
    tv = np.where(blk.tan_ok, blk.tan_t, -np.inf)
    jt = np.argmax(tv, axis=1)
    top_val = tv[ar, jt]
    top_the = blk.tan_the[ar, jt]
    top_thp = blk.tan_thp[ar, jt]
    top_case = np.ones(n, dtype=np.int64)

    def offer(rows, tau_c, the_c, ok_c, thp_c):
        nonlocal top_val
        val = np.where(ok_c, tau_c, -np.inf)
        best_row = np.full(n, -np.inf)
        np.maximum.at(best_row, rows, val)
        upd = best_row > top_val
        top_val = np.where(upd, best_row, top_val)
        win = upd[rows] & (val == best_row[rows])
        top_the[rows[win]] = the_c[win]
        top_thp[rows[win]] = thp_c[win]
        top_case[rows[win]] = 2

    for seq in _sat_sequences(blk):
        tau = np.where(seq.ok, seq.tau, -np.inf)
        # The best sample (a maximum even where its neighbours are invalid) ...
        i = np.arange(tau.shape[0])
        j = np.argmax(tau, axis=1)
        x = seq.param(i, seq.phi[i, j])
        offer(seq.state[i], seq.tau[i, j], seq.the[i, j], seq.ok[i, j], x)
        # ... and every discrete local maximum, refined on both neighbouring segments.
        i, j, is_max = _discrete_extrema(seq, tau, seq.ok)
        i, j = i[is_max], j[is_max]
        if len(i):
            for cand in _refine_segments(seq, i, j, "tau", True):
                offer(*cand)
    return top_val, top_the, _wrap(top_thp), top_case


def _top_fast(blk):
    """Highest point of Z per state, cheaply: ``(τ, θE, θP, case, exact)``.

    The best saturated sample is refined by parabolas (through it and its neighbours, then two
    polishing steps) and checked for stationarity; ``exact`` is False where that cannot be
    trusted (a run end, a plateau, a failed check), and the caller then falls back on the full
    search. Valid tangency roots compete exactly.
    """
    n = blk.n
    ar = np.arange(n)
    top_val = np.full(n, -np.inf)
    top_the = np.zeros(n)
    top_thp = np.zeros(n)
    top_case = np.full(n, 2, dtype=np.int64)
    exact = np.ones(n, dtype=bool)
    seqs = _sat_sequences(blk)
    # Best sample of each sequence, then of each state.
    best = np.full(n, -np.inf)
    picks = []
    for seq in seqs:
        tau = np.where(seq.ok, seq.tau, -np.inf)
        j = np.argmax(tau, axis=1)
        i = np.arange(len(j))
        val = tau[i, j]
        np.maximum.at(best, seq.state, val)
        picks.append((i, j, val))
    for seq, (i, j, val) in zip(seqs, picks, strict=True):
        win = np.isfinite(val) & (val == best[seq.state]) & (val > top_val[seq.state])
        i, j = i[win], j[win]
        if len(i) == 0:
            continue
        st = seq.state[i]
        jm, same_m = seq.neighbours(i, j, -1)
        jp, same_p = seq.neighbours(i, j, 1)
        br = seq.br[i, j]
        x0, x1, x2 = seq.neighbour_phi(i, j, jm, -1), seq.phi[i, j], seq.neighbour_phi(i, j, jp, 1)
        f0, f1, f2 = seq.tau[i, jm], seq.tau[i, j], seq.tau[i, jp]
        interior = same_m & same_p & seq.ok[i, jm] & seq.ok[i, jp] & (x0 != x1) & (x2 != x1)
        tol = 1e-12 * (1.0 + np.abs(f1))
        # Two equal neighbours: a flat stretch (a pursuer on its cap coasting for a range of
        # headings). One tie (a symmetric pair around the maximum) is fine for the parabola.
        plateau = (np.abs(f0 - f1) <= tol) & (np.abs(f2 - f1) <= tol)
        ok_here = interior & ~plateau
        ii, bb = i[:, None], br[:, None]

        def fun(x, sub=None, ii=ii, bb=bb, seq=seq):
            if sub is not None:
                ii, bb = ii[sub], bb[sub]
            tau, _, ok, _ = seq.evaluate(ii, x, bb)
            return np.where(ok, tau, -np.inf)

        with np.errstate(all="ignore"):
            num = (x1 - x0) ** 2 * (f1 - f2) - (x1 - x2) ** 2 * (f1 - f0)
            den = (x1 - x0) * (f1 - f2) - (x1 - x2) * (f1 - f0)
            xv = x1 - 0.5 * num / den
        lo, hi = np.minimum(x0, x2), np.maximum(x0, x2)
        xv = np.where(np.isfinite(xv), np.clip(xv, lo, hi), x1)
        h = 0.05 * (hi - lo)
        for _ in range(2):
            c = np.clip(xv, lo + h, hi - h)
            fs = fun(np.stack([c - h, c, c + h], axis=1))
            d2 = fs[:, 0] - 2.0 * fs[:, 1] + fs[:, 2]
            with np.errstate(all="ignore"):
                step = np.where(d2 < 0.0, 0.5 * h * (fs[:, 0] - fs[:, 2]) / d2, 0.0)
            step = np.clip(np.nan_to_num(step, nan=0.0, posinf=0.0, neginf=0.0), -h, h)
            xv = np.clip(c + step, lo, hi)
            h = h * 0.02
        # Stationarity check: no larger value a little to either side.
        dx = 1e-6 * (hi - lo)
        fc = fun(np.stack([xv - dx, xv, xv + dx], axis=1))
        stationary = (fc[:, 1] >= fc[:, 0] - 1e-13 * np.abs(fc[:, 1])) & (
            fc[:, 1] >= fc[:, 2] - 1e-13 * np.abs(fc[:, 1])
        )
        # A best sample that ends its run (the next sample is invalid): the maximum can lie
        # between it and the end of validity; search from the other neighbour to that end and
        # accept an interior, stationary maximum (one at the end continues into the circular
        # arc, where the tangency roots take over).
        # A lone valid sample (a component narrower than two grid steps) is searched between
        # both ends of validity.
        valid_m = same_m & seq.ok[i, jm]
        valid_p = same_p & seq.ok[i, jp]
        run_end = (valid_m ^ valid_p) | (~valid_m & ~valid_p & same_m & same_p)
        if np.any(run_end):
            k = np.nonzero(run_end)[0]
            # Most such maxima are smooth and within a grid step of the sample (a narrow
            # component, typical of a slow evader): a local parabolic ascent settles them; the
            # others search between the ends of validity below.
            gap = np.minimum(np.abs(x1[k] - x0[k]), np.abs(x2[k] - x1[k]))
            xa, ok_a = _local_max(fun, k, x1[k], 0.25 * gap)
            dxa = 1e-6 * gap
            fa_ = fun(np.stack([xa - dxa, xa, xa + dxa], axis=1), k)
            ok_a &= (fa_[:, 1] >= fa_[:, 0] - 1e-13 * np.abs(fa_[:, 1])) & (
                fa_[:, 1] >= fa_[:, 2] - 1e-13 * np.abs(fa_[:, 1])
            )
            ok_a &= fa_[:, 1] >= f1[k]
            xv[k[ok_a]] = xa[ok_a]
            stationary[k[ok_a]] = True
            ok_here[k[ok_a]] = True
            k = k[~ok_a]
        else:
            k = np.zeros(0, dtype=np.int64)
        if len(k):
            ik, bk = i[k], br[k]

            def side(valid, same, xn, x1=x1[k], ik=ik, bk=bk, seq=seq):
                towards = np.where(same, xn, x1)
                return np.where(valid, xn, seq.boundary(ik, bk, x1, towards))

            end_m = side(valid_m[k], same_m[k], x0[k])
            end_p = side(valid_p[k], same_p[k], x2[k])
            end = np.where(valid_m[k], end_p, end_m)
            lo_k, hi_k = np.minimum(end_m, end_p), np.maximum(end_m, end_p)

            def fun_k(x, ik=ik, bk=bk, seq=seq):
                tau, _, ok, _ = seq.evaluate(ik[:, None], x, bk[:, None])
                return np.where(ok, tau, -np.inf)

            xk = _refine_extremum(fun_k, lo_k, hi_k, np.ones(len(k), bool), n_first=9)
            dxk = 1e-6 * (hi_k - lo_k)
            fk = fun_k(np.stack([xk - dxk, xk, xk + dxk], axis=1))
            stat_k = (fk[:, 1] >= fk[:, 0] - 1e-13 * np.abs(fk[:, 1])) & (
                fk[:, 1] >= fk[:, 2] - 1e-13 * np.abs(fk[:, 1])
            )
            lone = ~valid_m[k] & ~valid_p[k]
            interior_k = np.where(
                lone,
                (xk - lo_k > 1e-6 * (hi_k - lo_k)) & (hi_k - xk > 1e-6 * (hi_k - lo_k)),
                np.abs(xk - end) > 1e-6 * (hi_k - lo_k),
            )
            xv[k] = xk
            stationary[k] = stat_k & interior_k
            ok_here[k] = True
        tau_r, the_r, ok_r, x_r = seq.evaluate(i, xv, br)
        good = ok_here & ok_r & stationary & (tau_r >= f1)
        val = np.where(good, tau_r, f1)
        upd = val > top_val[st]
        st_u = st[upd]
        top_val[st_u] = val[upd]
        the_s = seq.evaluate(i, x1, br)[1] if seq.the is None else seq.the[i, j]
        top_the[st_u] = np.where(good, the_r, the_s)[upd]
        top_thp[st_u] = np.where(good, x_r, seq.param(i, seq.phi[i, j]))[upd]
        exact[st_u] = good[upd]
    # Tangency roots (eq. (queq) and the external one) lie at τ <= t_max: needed only where the
    # saturated maximum is below that.
    need = np.nonzero(~(top_val > blk.tmax * (1.0 + 1e-9)))[0]
    blk.tangency_for(need)
    tv = np.where(blk.tan_ok, blk.tan_t, -np.inf)
    jt = np.argmax(tv, axis=1)
    tan_val = tv[ar, jt]
    use = tan_val >= top_val
    top_val = np.where(use, tan_val, top_val)
    top_the = np.where(use, blk.tan_the[ar, jt], top_the)
    top_thp = np.where(use, blk.tan_thp[ar, jt], top_thp)
    top_case = np.where(use, 1, top_case)
    exact = np.where(use, True, exact)
    return top_val, top_the, _wrap(top_thp), top_case, exact


def _certify(blk):
    """Top of Z and its certificate for a block: value (scaled), θE*, θP*, case, certified."""
    n = blk.n
    rows_all = np.arange(n)
    top_val, top_the, top_thp, top_case, exact = _top_fast(blk)
    # Certificate: V <= max τ over Z; if the top point's evader line meets nothing earlier, V is
    # that maximum. Its own contact is skipped (saturated tops) or found exactly (tangencies).
    skip = (top_thp, np.where(top_case == 2, top_val, -1.0))
    t_c, case_c, thp_c = blk.first_contact(rows_all, top_the, skip=skip, below=top_val)
    t_c = np.where(top_case == 2, np.minimum(t_c, top_val), t_c)
    cert = exact & np.isfinite(top_val) & (np.abs(t_c - top_val) <= _CERT_TOL * top_val + 1e-14)
    value = np.where(cert, top_val, -np.inf)
    thp_out = np.where(top_case == 2, top_thp, thp_c)
    case_out = np.where(top_case == 2, 2, case_c)
    return value, top_the, thp_out, case_out, cert


def _solve_uniform(d, v, e, r):
    """First tier: the uniform heading grid (see ``_UniformBlock``)."""
    blk = _UniformBlock(d, v, e, r)
    value, the, thp, case, cert = _certify(blk)
    return value, the, thp, case, cert & ~blk.suspect


def _solve_block(d, v, e, r):
    """Second tier: component-adaptive sampling of the saturated part (see ``_Block``)."""
    return _certify(_Block(d, v, e, r, tangency=False))


def _solve_full(d, v, e, r):
    """Third tier: the full search (see ``_full_search``).

    A state where no candidate line meets the pursuer has a saturated component narrower than
    the coarse grid of ``_Block`` (e.g. a pursuer on its cap flying just past the evader, which
    must turn by a degree or two: the trajectories that do so are those thrusting within a
    degree of the perpendicular to its velocity); it is searched again on a grid
    ``_N_COARSE_RETRY / _N_COARSE`` times finer.
    """
    blk = _Block(d, v, e, r)
    out = _full_search(blk, np.arange(blk.n))
    miss = np.nonzero(~np.isfinite(out[0]))[0]
    if len(miss):
        fine = _Block(d[miss], v[miss], e, r, n_coarse=_N_COARSE_RETRY)
        again = _full_search(fine, np.arange(len(miss)))
        for dst, src in zip(out, again, strict=True):
            dst[miss] = src
    return out


def _full_search(blk, todo):
    """V = max of the first-contact time over the candidate headings of the states ``todo``:
    smooth maxima of τ along Z, tangency points, and both sides of every fold and run end."""
    q_rows, q_the = [], []

    def add(rows, the, ok=None):
        rows = np.asarray(rows)
        the = np.asarray(the, dtype=np.float64)
        good = np.isfinite(the) if ok is None else (ok & np.isfinite(the))
        q_rows.append(rows[good])
        q_the.append(the[good])

    def add_fold(rows, the, ok=None):
        add(rows, the + _FOLD_EPS, ok)
        add(rows, the - _FOLD_EPS, ok)

    mask = np.zeros(blk.n, bool)
    mask[todo] = True
    ir, ic = np.nonzero(blk.tan_ok[todo])
    add(todo[ir], blk.tan_the[todo][ir, ic])
    seqs = _sat_sequences(blk, mask)
    for seq in seqs:
        # Smooth maxima of τ.
        tau = np.where(seq.ok, seq.tau, -np.inf)
        i, j, is_max = _discrete_extrema(seq, tau, seq.ok)
        i, j = i[is_max], j[is_max]
        if len(i):
            for rows, _, the, ok, _ in _refine_segments(seq, i, j, "tau", True):
                add(rows, the, ok)
    seqs = seqs + _arc_sequences(blk, todo)
    for seq in seqs:
        # Folds: local extrema of θE (unwrapped differences) along valid runs.
        the_u = np.unwrap(seq.the, axis=1)
        i, j, is_max = _discrete_extrema(seq, the_u, seq.ok)
        if len(i):
            for rows, _, the, ok, _ in _refine_segments(seq, i, j, "the", is_max):
                add_fold(rows, the, ok)
        # Run ends: the last valid sample before an invalid one. The extremum can sit on
        # either side of it: one bracket from the valid neighbour to the exact end of validity
        # (bisection), searched both ways, and the exact end itself.
        for step in (-1, 1):
            nb_ok = np.roll(seq.ok, -step, axis=1)
            i, j = np.nonzero(seq.ok & ~nb_ok)
            if len(i) == 0:
                continue
            rows = seq.state[i]
            br = seq.br[i, j]
            ref = seq.the[i, j]
            here = seq.phi[i, j]
            jn, same = seq.neighbours(i, j, step)

            end = seq.boundary(i, br, here, np.where(same, seq.neighbour_phi(i, j, jn, step), here))
            end = np.where(same, end, here)
            _, the_e, ok_e, _ = seq.evaluate(i, end, br)
            add_fold(rows, the_e, ok_e)
            jb, same_b = seq.neighbours(i, j, -step)
            back = np.where(same_b & seq.ok[i, jb], seq.neighbour_phi(i, j, jb, -step), here)
            lo, hi = np.minimum(back, end), np.maximum(back, end)
            ii, bb = i[:, None], br[:, None]

            def fun(x, ii=ii, bb=bb, ref=ref, seq=seq):
                _, the_, ok_, _ = seq.evaluate(ii, x, bb)
                return np.where(ok_, _wrap(the_ - ref[:, None]), np.nan)

            for mx in (True, False):
                x = _refine_extremum(fun, lo, hi, np.full(len(i), mx), n_first=9)
                _, the_x, ok_x, _ = seq.evaluate(i, x, br)
                add_fold(rows, the_x, ok_x)
    q_rows = np.concatenate(q_rows)
    q_the = _wrap(np.concatenate(q_the))
    # Drop duplicates (both sides of a refinement often converge on the same point).
    order = np.lexsort((q_the, q_rows))
    q_rows, q_the = q_rows[order], q_the[order]
    dup = np.zeros(len(q_rows), bool)
    dup[1:] = (q_rows[1:] == q_rows[:-1]) & (np.abs(q_the[1:] - q_the[:-1]) <= 1e-13)
    q_rows, q_the = q_rows[~dup], q_the[~dup]
    t, case, thp = blk.first_contact(q_rows, q_the)
    # Every line is caught eventually: a line with no contact found is a numerical miss (it
    # happens at distances near rounding level), not a candidate.
    t = np.where(np.isfinite(t), t, -np.inf)
    best = np.full(blk.n, -np.inf)
    np.maximum.at(best, q_rows, t)
    win = np.nonzero(t == best[q_rows])[0]
    uniq, first = np.unique(q_rows[win], return_index=True)
    pick = win[first]
    out_v = best[todo]
    out_the = np.zeros(len(todo))
    out_thp = np.zeros(len(todo))
    out_case = np.ones(len(todo), dtype=np.int64)
    pos = np.searchsorted(todo, uniq)
    out_the[pos] = q_the[pick]
    out_thp[pos] = thp[pick]
    out_case[pos] = case[pick]
    return out_v, out_the, out_thp, out_case


# --------------------------------------------------------------------------------------------
# Capture radius r > 0: the supremum over evader headings of the exact dilated first contact
# --------------------------------------------------------------------------------------------


def _dilated_terms(dx, dy, vx, vy, e, r, uex, uey, ux, uy):
    """A saturated trajectory (thrust along u, then coast) against the evader line along u_E.

    After the cap the relative position pursuer - evader is ``O + W s`` with ``W = p - e u_E``
    (eq. (op')), a straight line. Returns ``(chi, s_lo, s_hi, t_θ)``: the signed miss distance
    ``chi = (O × W)/|W|`` of that line from the evader, and the times at which it enters and
    leaves the disk of radius r about the evader (meaningful where ``|chi| <= r``).
    """
    ox, oy, px, py, tcap = _sat_terms(dx, dy, vx, vy, ux, uy)
    return (*_entry_exit(ox, oy, px, py, e, r, uex, uey), tcap)


def _entry_exit(ox, oy, px, py, e, r, uex, uey):
    """``(chi, s_lo, s_hi)`` of ``_dilated_terms`` from the saturated terms ``O``, ``p``."""
    wx = px - e * uex
    wy = py - e * uey
    w2 = wx * wx + wy * wy
    wn = np.sqrt(w2)
    chi = (ox * wy - oy * wx) / wn
    mid = -(ox * wx + oy * wy) / w2
    half = np.sqrt(np.maximum(r * r - chi * chi, 0.0)) / wn
    return chi, mid - half, mid + half


def _contact_objective(chi, s_lo, s_hi, tcap, r):
    """``(G, inside, late)`` of :meth:`_Lines.objective` from the terms of ``_dilated_terms``:
    ``G = max(s_lo, t_θ)`` where the line enters the r-disk while or after the pursuer coasts
    (``late``: ``s_hi >= t_θ``), ``2 t_θ - s_hi`` before that, ``+inf`` where it misses the disk
    (``inside``: ``|chi| <= r``)."""
    inside = np.abs(chi) <= r
    late = s_hi >= tcap
    g = np.where(late, np.maximum(s_lo, tcap), 2.0 * tcap - s_hi)
    return np.where(inside, g, np.inf), inside, late


def _thrust_grid(dx, dy, vx, vy):
    """Per state: the thrust headings the dilated first contact scans, sorted, ``(n, K)``, with
    their cyclic neighbours and the saturated terms ``(O, p, t_θ)`` there.

    Uniform headings, and extra ones round the two perpendiculars to v: near the cap t_θ changes
    fast there (on the cap it has a kink, with a plateau of identical coasting trajectories on the
    outward side), at ψ⊥ + w {0, ±1, ±3, ±10}, w = sqrt(1 - |v|²) clipped to [1e-4, step/4].
    """
    n = len(dx)
    k = _N_DILATED
    step = _TWO_PI / k
    spare = _cap_spare(vx, vy)
    w = np.clip(np.sqrt(spare), 1e-4, 0.25 * step)
    psi = np.arctan2(vy, vx)
    offs = np.array([0.0, 1.0, -1.0, 3.0, -3.0, 10.0, -10.0])
    extra = np.concatenate(
        [psi[:, None] + side + w[:, None] * offs[None, :] for side in (0.5 * np.pi, -0.5 * np.pi)],
        axis=1,
    )
    base = -np.pi + step * (np.arange(k) + 0.5)
    th = np.sort(np.concatenate([np.broadcast_to(base, (n, k)), _wrap(extra)], axis=1), axis=1)
    th_prev = np.concatenate([th[:, -1:] - _TWO_PI, th[:, :-1]], axis=1)
    th_next = np.concatenate([th[:, 1:], th[:, :1] + _TWO_PI], axis=1)
    sat = _sat_terms(dx[:, None], dy[:, None], vx[:, None], vy[:, None], np.cos(th), np.sin(th))
    return th, th_prev, th_next, sat


class _Lines:
    """Straight-line evaders (one state each, scaled units) and their dilated first contact."""

    def __init__(self, dx, dy, vx, vy, e, r, the, grid=None):
        """``grid``: optional ``(index, _thrust_grid(...))`` of the lines' states (index: the
        state of each line), so that the lines of one state share its thrust-heading scan."""
        self.dx, self.dy, self.vx, self.vy = dx, dy, vx, vy
        self.e, self.r = e, r
        self.uex, self.uey = np.cos(the), np.sin(the)
        self.tmax = 1.0 + np.minimum(np.hypot(vx, vy), 1.0)
        self.grid = grid

    def terms(self, i, theta):
        """``_dilated_terms`` of lines ``i`` (broadcast with ``theta``) at thrust headings θ."""
        return _dilated_terms(
            self.dx[i],
            self.dy[i],
            self.vx[i],
            self.vy[i],
            self.e,
            self.r,
            self.uex[i],
            self.uey[i],
            np.cos(theta),
            np.sin(theta),
        )

    def objective(self, i, theta):
        """``(G, valid)``: the capture time of trajectory θ after its cap, ``max(s_lo, t_θ)``,
        where the line enters the r-disk while or after the pursuer coasts (``s_hi >= t_θ``),
        continued past that by ``2 t_θ - s_hi`` (not a capture: ``valid`` False); ``+inf``
        where the line misses the disk."""
        g, inside, late = _contact_objective(*self.terms(i, theta), self.r)
        return g, inside & late

    def margin(self, i, theta):
        """``r - |chi|``: ``>= 0`` where the line passes within r of the trajectory."""
        return self.r - np.abs(self.terms(i, theta)[0])

    def first_contact(self):
        """``(T, case, thp)`` of every line: the first time the evader is within r of the
        pursuer's region (``inf`` if none is found), 1 if on the unsaturated arc, else 2, and the
        thrust heading of the trajectory that gets there."""
        e, r = self.e, self.r
        dx, dy, vx, vy = self.dx, self.dy, self.vx, self.vy
        # Unsaturated arc: |D + w s| = s²/2 + r (D = xE - xP, w = e u_E - v), the first root at
        # which the direction from c(s) to the evader is still unsaturated.
        wx, wy = e * self.uex - vx, e * self.uey - vy
        t_circ, thp_circ = _circle_contact(dx, dy, vx, vy, wx, wy, r, self.tmax)
        t_sat, thp_sat = self._sat_contact(t_circ)
        sat_first = t_sat < t_circ
        return (
            np.where(sat_first, t_sat, t_circ),
            np.where(sat_first, 2, 1),
            np.where(sat_first, thp_sat, thp_circ),
        )

    def _sat_contact(self, below):
        """``min over θ`` of the valid objective: the first time a coasting trajectory comes
        within r of the evader line, and its heading (``inf`` where none does).

        The thrust headings θ at which the relative line passes within r (``|chi| <= r``) form
        intervals. They are found on a uniform grid: runs of samples inside, a sign change of
        chi between two samples outside (a narrow interval round a zero of chi), and a local
        minimum of ``|chi|`` between samples (refined: a narrow interval with no zero). The
        objective is minimised by golden sections around each discrete local minimum on the
        grid and across each narrow interval; the ends of the intervals are roots of
        ``r - |chi|`` (Illinois). Only minima whose sample is below ``_LATE`` times the best
        contact known (``below``: the unsaturated arc's, or a valid sample) are refined: the
        others cannot come first.
        """
        q = len(self.dx)
        if self.grid is None:
            index = np.arange(q)
            th, th_prev, th_next, sat = _thrust_grid(self.dx, self.dy, self.vx, self.vy)
        else:
            index, (th, th_prev, th_next, sat) = self.grid
        th, th_prev, th_next = th[index], th_prev[index], th_next[index]
        ox, oy, px, py, tcap = (z[index] for z in sat)
        chi, s_lo, s_hi = _entry_exit(
            ox, oy, px, py, self.e, self.r, self.uex[:, None], self.uey[:, None]
        )
        g, inside, late = _contact_objective(chi, s_lo, s_hi, tcap, self.r)
        g_ok = np.where(inside & late, g, np.inf)
        jb = np.argmin(g_ok, axis=1)
        best_t = g_ok[np.arange(q), jb]
        best_th = th[np.arange(q), jb]
        cut = _LATE * np.minimum(best_t, below)
        prev_in = np.roll(inside, 1, axis=1)
        next_in = np.roll(inside, -1, axis=1)
        brk_i, brk_lo, brk_hi = [], [], []
        # Discrete local minima of the objective among the samples inside.
        loc = inside & (g <= np.roll(g, 1, axis=1)) & (g <= np.roll(g, -1, axis=1))
        loc &= g <= cut[:, None]
        ia, ja = np.nonzero(loc)
        if len(ia):
            c = th[ia, ja]
            lo = th_prev[ia, ja]
            hi = th_next[ia, ja]
            lo = np.where(prev_in[ia, ja], lo, self._end(ia, c, lo))
            hi = np.where(next_in[ia, ja], hi, self._end(ia, c, hi))
            brk_i.append(ia)
            brk_lo.append(lo)
            brk_hi.append(hi)
        # Narrow intervals between two samples outside: round a zero of chi, or round a local
        # minimum of |chi| that dips below r.
        chi_n = np.roll(chi, -1, axis=1)
        out2 = ~inside & ~next_in
        ib, jc = np.nonzero(out2 & (chi * chi_n < 0.0))
        mids = []
        if len(ib):
            a = th[ib, jc]
            b = th_next[ib, jc]
            z = _illinois(
                lambda x, i: self.terms(i, x)[0], (ib,), a, b, chi[ib, jc], chi_n[ib, jc], 30, 1e-15
            )
            mids.append((ib, z, a, b))
        ach = np.abs(chi)
        dip = ~inside & (ach <= np.roll(ach, 1, axis=1)) & (ach <= np.roll(ach, -1, axis=1))
        dip &= chi * np.roll(chi, 1, axis=1) > 0.0
        dip &= chi * chi_n > 0.0
        idp, jd = np.nonzero(dip)
        if len(idp):
            a, b = th_prev[idp, jd], th_next[idp, jd]
            x, low = _refine_extremum(
                lambda x: np.abs(self.terms(idp[:, None], x)[0]),
                a,
                b,
                np.zeros(len(idp), bool),
                n_first=5,
                n_polish=6,
                value=True,
            )
            hit = low <= self.r
            if np.any(hit):
                mids.append((idp[hit], x[hit], a[hit], b[hit]))
        for i, z, a, b in mids:
            f, _ = self.objective(i, z)
            ok = (self.margin(i, z) >= 0.0) & (f <= cut[i])
            i, z, a, b = i[ok], z[ok], a[ok], b[ok]
            brk_i.append(i)
            brk_lo.append(self._end(i, z, a))
            brk_hi.append(self._end(i, z, b))
        if brk_i:
            i = np.concatenate(brk_i)
            lo = np.concatenate(brk_lo)
            hi = np.concatenate(brk_hi)
            x, _ = golden_min(lambda z: self.objective(i, z)[0], lo, hi, _GOLDEN_ITER)
            f, ok = self.objective(i, x)
            f = np.where(ok, f, np.inf)
            better = np.full(q, np.inf)
            np.minimum.at(better, i, f)
            win = (f == better[i]) & (f < best_t[i])
            best_t[i[win]] = f[win]
            best_th[i[win]] = x[win]
        return best_t, _wrap(best_th)

    def _end(self, i, inner, outer):
        """The end of the interval ``r - |chi| >= 0`` between ``inner`` (inside) and ``outer``."""
        fa = self.margin(i, inner)
        fb = self.margin(i, outer)
        change = (fa >= 0.0) & (fb < 0.0)
        x = np.where(fb >= 0.0, outer, inner)
        k = np.nonzero(change)[0]
        if len(k):
            # Only a bracket for the minimisation (the objective falls steeply from the ends
            # inwards, so its minimum is never there): a loose tolerance, kept on the inside.
            root = _illinois(
                lambda z, ik: self.margin(ik, z),
                (i[k],),
                inner[k],
                outer[k],
                fa[k],
                fb[k],
                16,
                1e-9,
            )
            ok = self.margin(i[k], root) >= 0.0
            x[k] = np.where(ok, root, inner[k] + (root - inner[k]) * (1.0 - 1e-6))
        return x


def _dilated_first_contact(d, v, e, r, rows, the):
    """``(T, case, thp)`` of the evader lines ``(rows, the)`` of states ``(d, v)`` (scaled)."""
    states, index = np.unique(rows, return_inverse=True)
    grid = (index, _thrust_grid(d[states, 0], d[states, 1], v[states, 0], v[states, 1]))
    lines = _Lines(d[rows, 0], d[rows, 1], v[rows, 0], v[rows, 1], e, r, the, grid)
    return lines.first_contact()


def _solve_dilated(d, v, e, r, seed_the):
    """V with capture radius r > 0 (scaled): ``max over θE`` of the dilated first contact.

    A uniform grid of ``_N_EVADER_GRID`` evader headings, then nested zooms (9 headings over
    ``± h``, h divided by 4 each level; a parabola through the best three where they are concave)
    around the best ``_N_ZOOM_SEEDS`` local maxima of the grid (those within ``_SEED_FLOOR`` of
    the best sample) and around ``seed_the`` (the point-capture solution's heading). A zoom stops
    on a smooth maximum (no neighbour far below) once a level gains less than 1e-10 of the value,
    or after ``_ZOOM_LEVELS`` levels. From the third level on, a best sample with one neighbour
    far below it (a jump of T: at a fold the supremum is the one-sided limit) is handed to a
    search onto the jump from the high side: ``_BISECT_POINTS`` headings per step across the
    bracket, keeping the leading run over which T rises (``_BISECT_STEPS`` steps, ~1e-11 rad).
    """
    n = len(d)
    m = _N_EVADER_GRID
    grid = -np.pi + (_TWO_PI / m) * (np.arange(m) + 0.5)
    rows = np.repeat(np.arange(n), m)
    t, case, thp = _dilated_first_contact(d, v, e, r, rows, np.tile(grid, n))
    t = np.where(np.isfinite(t), t, -np.inf).reshape(n, m)
    jbest = np.argmax(t, axis=1)
    ar = np.arange(n)
    best = t[ar, jbest]
    best_the = grid[jbest]
    flat = ar * m + jbest
    best_thp, best_case = thp[flat], case[flat]
    # Seeds: the largest local maxima of the grid, and the point-capture heading.
    is_max = (t >= np.roll(t, 1, axis=1)) & (t >= np.roll(t, -1, axis=1)) & np.isfinite(t)
    # Local maxima far below the best sample cannot hold the supremum within a grid step.
    is_max &= t >= _SEED_FLOOR * best[:, None]
    order = np.argsort(-np.where(is_max, t, -np.inf), axis=1)[:, :_N_ZOOM_SEEDS]
    top = np.take_along_axis(is_max, order, axis=1)
    sr, sk = np.nonzero(top)
    s_rows = np.concatenate([sr, ar])
    s_the = np.concatenate([grid[order[sr, sk]], seed_the])
    s_val = np.concatenate([t[sr, order[sr, sk]], np.full(n, -np.inf)])
    s_thp = np.zeros(len(s_rows))
    s_case = np.ones(len(s_rows), dtype=np.int64)
    h = np.full(len(s_rows), _TWO_PI / m)
    offs = np.linspace(-1.0, 1.0, 9)
    live = np.arange(len(s_rows))
    bis = []
    for level in range(_ZOOM_LEVELS):
        if len(live) == 0:
            break
        xs = s_the[live, None] + h[live, None] * offs[None, :]
        rr = np.repeat(s_rows[live], 9)
        tz, cz, pz = _dilated_first_contact(d, v, e, r, rr, xs.reshape(-1))
        tz = np.where(np.isfinite(tz), tz, -np.inf).reshape(-1, 9)
        cz, pz = cz.reshape(-1, 9), pz.reshape(-1, 9)
        j = np.argmax(tz, axis=1)
        li = np.arange(len(live))
        # A parabola through the best point and its neighbours, where they are concave.
        jc = np.clip(j, 1, 7)
        f0, f1, f2 = tz[li, jc - 1], tz[li, jc], tz[li, jc + 1]
        den = f0 - 2.0 * f1 + f2
        with np.errstate(all="ignore"):
            vert = xs[li, jc] + 0.5 * (h[live] / 4.0) * (f0 - f2) / den
        use = np.isfinite(vert) & (den < 0.0) & (np.abs(vert - xs[li, jc]) < h[live] / 4.0)
        cand_t, cand_the = tz[li, j], xs[li, j]
        cand_c, cand_p = cz[li, j], pz[li, j]
        if np.any(use):
            u = np.nonzero(use)[0]
            tv, cv, pv = _dilated_first_contact(d, v, e, r, s_rows[live[u]], vert[u])
            tv = np.where(np.isfinite(tv), tv, -np.inf)
            win = tv > cand_t[u]
            w = u[win]
            cand_t[w], cand_the[w], cand_c[w], cand_p[w] = tv[win], vert[u][win], cv[win], pv[win]
        gain = cand_t - s_val[live]
        upd = cand_t > s_val[live]
        lu = live[upd]
        s_val[lu], s_the[lu], s_case[lu], s_thp[lu] = (
            cand_t[upd],
            cand_the[upd],
            cand_c[upd],
            cand_p[upd],
        )
        h[live] /= 4.0
        # Converged on a smooth maximum: no gain, and the best sample's neighbours lie close
        # below it (next to a jump one of them is far below, and the zoom goes on).
        drop = tz[li, j] - np.minimum(tz[li, np.maximum(j - 1, 0)], tz[li, np.minimum(j + 1, 8)])
        smooth = (j > 0) & (j < 8) & (drop <= 1e-3 * np.abs(tz[li, j]))
        done = smooth & (gain <= 1e-10 * np.abs(s_val[live])) & (level >= 1)
        if level >= 2:
            # Next to a jump (one neighbour far below, the other not): the supremum is the
            # limit at the jump from the high side, found by bisection.
            big = 1e-3 * np.abs(tz[li, j])
            low_m = (j > 0) & (tz[li, j] - tz[li, np.maximum(j - 1, 0)] > big)
            low_p = (j < 8) & (tz[li, j] - tz[li, np.minimum(j + 1, 8)] > big)
            jump = (low_m ^ low_p) & (s_the[live] == xs[li, j]) & ~done
            if np.any(jump):
                q = np.nonzero(jump)[0]
                other = np.where(low_m[q], xs[li[q], np.maximum(j[q] - 1, 0)], 0.0)
                other = np.where(low_p[q], xs[li[q], np.minimum(j[q] + 1, 8)], other)
                bis.append((live[q], other))
                done = done | jump
        live = live[~done]
    if bis:
        sk = np.concatenate([b[0] for b in bis])
        far = np.concatenate([b[1] for b in bis])
        near = s_the[sk].copy()
        frac = np.arange(1, _BISECT_POINTS + 1) / (_BISECT_POINTS + 1.0)
        for _ in range(_BISECT_STEPS):
            # Headings from the high side towards the jump: keep the leading run over which T
            # keeps rising; the jump lies between its last point and the next.
            pts = near[:, None] + (far - near)[:, None] * frac[None, :]
            tm, cm, pm = _dilated_first_contact(
                d, v, e, r, np.repeat(s_rows[sk], _BISECT_POINTS), pts.reshape(-1)
            )
            tm = np.where(np.isfinite(tm), tm, -np.inf).reshape(pts.shape)
            cm, pm = cm.reshape(pts.shape), pm.reshape(pts.shape)
            prev = np.concatenate([s_val[sk][:, None], tm[:, :-1]], axis=1)
            run = np.cumprod(tm >= prev, axis=1).astype(bool)
            c = run.sum(axis=1)
            ar_b = np.arange(len(sk))
            last = np.maximum(c - 1, 0)
            new_far = np.where(
                c < _BISECT_POINTS, pts[ar_b, np.minimum(c, _BISECT_POINTS - 1)], far
            )
            up = c > 0
            u = sk[up]
            s_val[u] = tm[ar_b, last][up]
            s_the[u] = pts[ar_b, last][up]
            s_case[u] = cm[ar_b, last][up]
            s_thp[u] = pm[ar_b, last][up]
            near = np.where(up, pts[ar_b, last], near)
            far = new_far
    win = s_val > best[s_rows]
    np.maximum.at(best, s_rows, s_val)
    hit = np.nonzero(win & (s_val == best[s_rows]))[0]
    best_the[s_rows[hit]] = s_the[hit]
    best_thp[s_rows[hit]] = s_thp[hit]
    best_case[s_rows[hit]] = s_case[hit]
    return best, best_the, _wrap(best_thp), best_case


# --------------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------------


def _run_blocks(fun, rows, chunk):
    """``[(idx, fun(idx))]`` over blocks of ``chunk`` of ``rows``; the blocks of a large batch
    run on :data:`_THREADS` threads (NumPy releases the GIL inside its array loops). Infinite
    and NaN placeholders (invalid samples) are part of the arithmetic: no warnings."""

    def run(idx):
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            return fun(idx)

    blocks = [rows[i : i + chunk] for i in range(0, len(rows), chunk)]
    if len(blocks) > 1 and _THREADS > 1:
        with ThreadPoolExecutor(_THREADS) as pool:
            return list(zip(blocks, pool.map(run, blocks), strict=True))
    return [(idx, run(idx)) for idx in blocks]


def _as_states(states):
    arr = np.asarray(states, dtype=np.float64)
    if arr.ndim not in (1, 2) or arr.shape[-1] != 6:
        raise ValueError(f"states must have shape (6,) or (N, 6), got {arr.shape}")
    return arr.reshape(-1, 6), arr.ndim == 1


def solve(states: npt.ArrayLike, params: GameParams) -> NashSolution:
    """Game value and Nash headings.

    Args:
        states: ``(6,)`` or ``(N, 6)`` states ``(xP, yP, vPx, vPy, xE, yE)``; a pursuer speed above
            the cap (by rounding) counts as on the cap.
        params: the game's bounds; ``capture_radius > 0`` dilates the pursuer's region (see
            the module docstring, "Capture radius": ~35 times slower than point capture).

    Returns:
        A ``NashSolution`` (scalars for a single state, arrays for a batch).
    """
    batch, single = _as_states(states)
    if not np.all(np.isfinite(batch)):
        raise ValueError("states must be finite")
    a = params.pursuer_max_accel
    vm = params.pursuer_max_speed
    length = vm * vm / a
    tscale = vm / a
    e = params.evader_max_speed / vm
    # The point-capture value comes first (three tiers); with a capture radius it seeds the
    # search of the dilated value (see the module docstring, "Capture radius").
    r_now = params.capture_radius / length
    r = 0.0
    d = (batch[:, 0:2] - batch[:, 4:6]) / length
    v = batch[:, 2:4] / vm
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
    caught = dist <= r_now
    away = np.arctan2(-d[:, 1], -d[:, 0])
    the[caught] = away[caught]
    thp[caught] = away[caught]
    live = np.nonzero(~caught)[0]
    # Three tiers, each on the rows the previous one could not certify (`_run_blocks`).
    tiers = (
        (_solve_uniform, _CHUNK, True),
        (_solve_block, _CHUNK, True),
        (_solve_full, _CHUNK_FULL, False),
    )
    for tier, chunk, certifies in tiers:
        if len(live) == 0:
            break
        todo = []
        for idx, res in _run_blocks(lambda idx, tier=tier: tier(d[idx], v[idx], e, r), live, chunk):
            value_[idx], the[idx], thp[idx], case[idx] = res[:4]
            if certifies:
                todo.append(idx[~res[4]])
        live = np.concatenate(todo) if todo else np.zeros(0, dtype=np.int64)
    if r_now > _MIN_RADIUS:
        live = np.nonzero(~caught)[0]

        def run_dilated(idx):
            return _solve_dilated(d[idx], v[idx], e, r_now, the[idx])

        for idx, res in _run_blocks(run_dilated, live, _CHUNK_DILATED):
            # A state where no evader line met the dilated region (a numerical miss; none is
            # known) keeps its point-capture solution, an upper bound of V.
            ok = np.isfinite(res[0])
            idx = idx[ok]
            value_[idx], the[idx], thp[idx], case[idx] = (z[ok] for z in res)
    t_out = value_ * tscale
    point = batch[:, 4:6] + params.evader_max_speed * t_out[:, None] * np.stack(
        [np.cos(the), np.sin(the)], axis=1
    )
    the = _wrap(the)
    thp = _wrap(thp)
    if single:
        return NashSolution(float(t_out[0]), float(thp[0]), float(the[0]), int(case[0]), point[0])
    return NashSolution(t_out, thp, the, case, point)
