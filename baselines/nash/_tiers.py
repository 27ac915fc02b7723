"""The three tiers of the solver over one state: the top of the contact curve Z, its
certificate, component-adaptive sampling and the full search (compiled, scaled units).

See :mod:`baselines.nash` for the algorithm, and its modules ``_closed_form``, ``_searches``,
``_tangency`` and ``_dilated`` for the pieces.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from baselines.nash._closed_form import (
    cap_spare,
    circle_points,
    sat_floor,
    sat_quadratic,
    sat_roots,
    sat_terms,
    support,
    wrap,
)
from baselines.nash._constants import (
    ARC_PHI,
    ARC_U,
    F_SEQ_TAU,
    F_SEQ_THE,
    F_SUPPORT,
    FOLD_EPS,
    INF,
    KIND_ARC,
    KINK_OFFS,
    N_ARC,
    N_COARSE,
    N_COARSE_RETRY,
    N_KINK,
    N_SAT,
    N_UNIFORM,
    NAN,
    NEAR_CAP,
    NO_SAMPLES,
    P_BR,
    P_DX,
    P_DY,
    P_E,
    P_LEN,
    P_R,
    P_REF,
    P_UEX,
    P_UEY,
    P_VX,
    P_VY,
    PI,
    TWO_PI,
    U_OPEN,
    U_PER,
    UNI_COS,
    UNI_PHI,
    UNI_SIN,
    UNI_STEP,
    UNI_TH,
)
from baselines.nash._searches import (
    boundary,
    fn,
    illinois,
    refine_extremum,
    seq_eval,
    set_state,
)
from baselines.nash._sequences import (
    certify,
    nb_phi,
    set_sequence,
)
from baselines.nash._tangency import (
    first_contact,
    tangency,
)


@njit(cache=True, error_model="numpy")
def make_workspace():
    """Scratch arrays of the first tier (one set per thread)."""
    k = N_UNIFORM
    comps = (
        np.empty((1, k)),
        np.empty((1, k, 2)),
        np.empty((1, k, 2)),
        np.empty((1, k)),
        np.ones(1, dtype=np.bool_),
    )
    sq = (
        np.empty((2, k)),
        np.empty((2, k)),
        np.empty((2, k)),
        np.empty((2, k)),
        np.empty((2, k), dtype=np.bool_),
        np.empty(2),
        np.empty(2),
        np.ones(2, dtype=np.bool_),
        np.zeros(2),
        np.full(2, k),
    )
    tan = (np.empty(8), np.empty(8), np.empty(8), np.empty(8, dtype=np.bool_))
    return comps, sq, tan, np.empty(4), np.empty(P_LEN), np.empty((5, k))


@njit(cache=True, error_model="numpy")
def uniform_grid(dx, dy, vx, vy, e, r, ws):
    """The saturated part of Z on one uniform grid of thrust headings (the first tier), into the
    workspace; whether the grid can be trusted: the pursuer is not within 1% of its cap (checked
    first: such a state leaves the workspace unfilled), the valid samples of the larger root
    form at most one run and the support function has no dip to zero between samples (a
    component narrower than the grid)."""
    comps, sq, _, roots, p, scratch = ws
    c_th, c_o, c_p, c_tcap, _ = comps
    phi, br, tau, _, ok, lo, hi, _, _, _ = sq
    k = N_UNIFORM
    set_state(p, dx, dy, vx, vy, e, r)
    if 1.0 - (vx * vx + vy * vy) < NEAR_CAP:
        return False
    a2 = 1.0 - e * e
    sup = scratch[4]
    # Straight-line arithmetic into rows (the compiler turns this loop into SIMD), then the
    # interleaved layout the later tiers read.
    for j in range(k):
        ox, oy, px, py, tcap = sat_terms(dx, dy, vx, vy, UNI_COS[j], UNI_SIN[j])
        t_hi, t_lo, ok_hi, ok_lo, _ = sat_roots(ox, oy, px, py, tcap, e, r)
        scratch[0, j] = ox
        scratch[1, j] = oy
        scratch[2, j] = px
        scratch[3, j] = py
        c_tcap[0, j] = tcap
        tau[0, j] = t_hi
        tau[1, j] = t_lo
        ok[0, j] = ok_hi
        ok[1, j] = ok_lo
        # Support g = Q(max(τ*, t_θ)) <= 0 exactly where the larger root is valid.
        b, c = sat_quadratic(ox, oy, px, py, e, r)
        tt = max(-b / a2, sat_floor(tcap, e, r))
        sup[j] = (a2 * tt + 2.0 * b) * tt + c
    for j in range(k):
        c_th[0, j] = UNI_TH[j]
        c_o[0, j, 0] = scratch[0, j]
        c_o[0, j, 1] = scratch[1, j]
        c_p[0, j, 0] = scratch[2, j]
        c_p[0, j, 1] = scratch[3, j]
        phi[0, j] = UNI_PHI[j]
        phi[1, j] = UNI_PHI[j]
        br[0, j] = 0.0
        br[1, j] = 1.0
    lo[0] = UNI_TH[0]
    lo[1] = UNI_TH[0]
    hi[0] = UNI_TH[0] + TWO_PI
    hi[1] = UNI_TH[0] + TWO_PI
    starts = 0
    for j in range(k):
        if ok[0, j] and not ok[0, j - 1]:
            starts += 1
    if starts > 1:
        return False
    for j in range(k):
        jm, jp = (j - 1) % k, (j + 1) % k
        if sup[j] > 0.0 and sup[j] <= sup[jm] and sup[j] <= sup[jp]:
            # The first three samples of the search are the dip and its grid neighbours (held
            # in the quartics' scratch, unused here).
            f3 = roots[:3]
            f3[0], f3[1], f3[2] = sup[jm], sup[j], sup[jp]
            _, low = refine_extremum(
                F_SUPPORT, p, UNI_TH[j] - UNI_STEP, UNI_TH[j] + UNI_STEP, False, 3, 2, f3
            )
            if low <= 0.0:
                return False
    return True


@njit(cache=True, error_model="numpy")
def tier_uniform(dx, dy, vx, vy, e, ws):
    """First tier (point capture): :func:`uniform_grid` and its certificate. Returns ``(V, θE,
    θP, case, certified)``."""
    if not uniform_grid(dx, dy, vx, vy, e, 0.0, ws):
        return -INF, 0.0, 0.0, 1, False
    comps, sq, tan, roots, p, _ = ws
    tmax = 1.0 + min(math.hypot(vx, vy), 1.0)
    return certify(p, tmax, sq, 2, False, comps, 1, N_UNIFORM, tan, roots)


@njit(cache=True, error_model="numpy")
def sat_components(p, n_coarse):
    """The saturated part of Z in θP: its components and dense samples (second and third tier).

    The components are located by the minima of the support function on a coarse grid of
    ``n_coarse`` headings (runs of samples ``<= 0``, and dips to zero between samples), their
    ends found by Illinois; each is resampled with :data:`N_SAT` cosine-clustered headings (a
    periodic component: uniformly) and :data:`N_KINK` more (round the perpendiculars to a
    nearly capped velocity, else midpoints of the first gaps). Returns ``(m, lo, hi, per,
    samples)`` with ``samples = (th, O, p, t_θ, τ_hi, τ_lo, ok_hi, ok_lo, φ, θE_hi, θE_lo)``,
    sorted by ``lo``.
    """
    dx, dy, vx, vy, e, r = p[P_DX], p[P_DY], p[P_VX], p[P_VY], p[P_E], p[P_R]
    k0n = n_coarse
    step = TWO_PI / k0n
    g0 = np.empty(k0n)
    kmax = 0
    for j in range(k0n):
        g0[j] = support(dx, dy, vx, vy, e, r, -PI + step * (j + 0.5))
        if g0[j] > g0[kmax]:
            kmax = j
    th_kmax = -PI + step * (kmax + 0.5)
    periodic = g0[kmax] <= 0.0
    # Rolled so that the samples start at the largest (positive) one: runs do not wrap.
    ang = np.empty(k0n)
    gr = np.empty(k0n)
    for j in range(k0n):
        ang[j] = th_kmax + step * j
        gr[j] = g0[(kmax + j) % k0n]
    cap = k0n + 2
    a_lo = np.empty(cap)
    b_lo = np.empty(cap)
    a_hi = np.empty(cap)
    b_hi = np.empty(cap)
    m = 0
    if not periodic:
        j = 0
        while j < k0n:
            if gr[j] <= 0.0:
                s0 = j
                while j + 1 < k0n and gr[j + 1] <= 0.0:
                    j += 1
                a_lo[m], b_lo[m] = ang[s0 - 1], ang[s0]
                a_hi[m], b_hi[m] = ang[j], ang[j] + step
                m += 1
            j += 1
        # Hidden components: local minima of g > 0 between samples that dip to zero.
        for j in range(1, k0n - 1):
            if gr[j] > 0.0 and gr[j] <= gr[j - 1] and gr[j] <= gr[j + 1]:
                mid, _ = refine_extremum(
                    F_SUPPORT, p, ang[j] - step, ang[j] + step, False, 3, 2, NO_SAMPLES
                )
                if support(dx, dy, vx, vy, e, r, mid) <= 0.0:
                    a_lo[m], b_lo[m] = ang[j] - step, mid
                    a_hi[m], b_hi[m] = mid, ang[j] + step
                    m += 1
    lo = np.empty(max(m, 1))
    hi = np.empty(max(m, 1))
    per = np.zeros(max(m, 1), dtype=np.bool_)
    for c in range(m):
        lo[c] = illinois(
            F_SUPPORT,
            p,
            a_lo[c],
            b_lo[c],
            fn(F_SUPPORT, a_lo[c], p),
            fn(F_SUPPORT, b_lo[c], p),
            100,
            1e-12,
        )
        hi[c] = illinois(
            F_SUPPORT,
            p,
            a_hi[c],
            b_hi[c],
            fn(F_SUPPORT, a_hi[c], p),
            fn(F_SUPPORT, b_hi[c], p),
            100,
            1e-12,
        )
    if periodic:
        m = 1
        lo[0] = th_kmax
        hi[0] = th_kmax + TWO_PI
        per[0] = True
    order = np.argsort(lo[:m], kind="mergesort")
    lo = lo[order]
    hi = hi[order]
    per = per[order]
    kc = N_SAT + N_KINK
    th = np.empty((m, kc))
    spare = cap_spare(vx, vy)
    near_cap = spare < NEAR_CAP
    heading = math.atan2(vy, vx)
    w = max(math.sqrt(spare), 1e-4)
    base = np.empty(N_SAT)
    for c in range(m):
        for q in range(N_SAT):
            u = U_PER[q] if per[c] else U_OPEN[q]
            base[q] = lo[c] + (hi[c] - lo[c]) * u
        for q in range(N_SAT):
            th[c, q] = base[q]
        # Near the cap, t_θ changes fast across the headings perpendicular to v (on the cap it
        # has a kink there): extra samples at ψ⊥ + w {0, ±1, ±3, ±10} inside the component.
        # Elsewhere the extra columns refine the base sampling (midpoints of its first gaps).
        for q in range(N_KINK):
            th[c, N_SAT + q] = 0.5 * (base[1 + q] + base[2 + q])
        if near_cap:
            col = 0
            for side in range(2):
                kink = heading + (0.5 * PI if side == 0 else -0.5 * PI)
                for o in range(7):
                    pos = kink + KINK_OFFS[o] * w
                    pos = lo[c] + (pos - lo[c]) % TWO_PI
                    if pos < hi[c]:
                        th[c, N_SAT + col] = pos
                    col += 1
        th[c, :] = np.sort(th[c, :])
    o_ = np.empty((m, kc, 2))
    p_ = np.empty((m, kc, 2))
    tcap_ = np.empty((m, kc))
    t_hi = np.empty((m, kc))
    t_lo = np.empty((m, kc))
    ok_hi = np.empty((m, kc), dtype=np.bool_)
    ok_lo = np.empty((m, kc), dtype=np.bool_)
    s_phi = np.empty((m, kc))
    the_hi = np.empty((m, kc))
    the_lo = np.empty((m, kc))
    a2 = 1.0 - e * e
    for c in range(m):
        span = 1.0 if per[c] else hi[c] - lo[c]
        for q in range(kc):
            t = th[c, q]
            ox, oy, px, py, tcap = sat_terms(dx, dy, vx, vy, math.cos(t), math.sin(t))
            h_, l_, okh, okl, _ = sat_roots(ox, oy, px, py, tcap, e, r)
            if not per[c] and (q == 0 or q == kc - 1):
                # The exact ends are roots of the support function: clamp rounding there.
                b, cc = sat_quadratic(ox, oy, px, py, e, r)
                sq = math.sqrt(max(b * b - a2 * cc, 0.0))
                h_ = (sq - b) / a2
                l_ = cc / (a2 * h_) if h_ > 0 else -1.0
                tol = sat_floor(tcap, e, r) * (1.0 - 1e-9)
                okh = h_ > 0 and h_ >= tol
                okl = l_ > 0 and l_ >= tol
            o_[c, q, 0], o_[c, q, 1] = ox, oy
            p_[c, q, 0], p_[c, q, 1] = px, py
            tcap_[c, q] = tcap
            t_hi[c, q], t_lo[c, q] = h_, l_
            ok_hi[c, q], ok_lo[c, q] = okh, okl
            if per[c]:
                s_phi[c, q] = t - lo[c]
            else:
                rel = (t - lo[c]) / span
                s_phi[c, q] = math.acos(min(max(1.0 - 2.0 * rel, -1.0), 1.0))
            the_hi[c, q] = math.atan2(oy + py * h_, ox + px * h_)
            the_lo[c, q] = math.atan2(oy + py * l_, ox + px * l_)
    return m, lo, hi, per, (th, o_, p_, tcap_, t_hi, t_lo, ok_hi, ok_lo, s_phi, the_hi, the_lo)


@njit(cache=True, error_model="numpy")
def sat_sequences(m, lo, hi, per, samples, n_arc_max):
    """Sequences of the saturated part (open components as loops: larger root forward, smaller
    back; periodic components as one sequence per root), with room for ``n_arc_max`` more."""
    th, _, _, _, t_hi, t_lo, ok_hi, ok_lo, s_phi, the_hi, the_lo = samples
    kc = th.shape[1] if m > 0 else N_SAT + N_KINK
    n_open = 0
    n_per = 0
    for c in range(m):
        if per[c]:
            n_per += 1
        else:
            n_open += 1
    total = n_open + 2 * n_per + n_arc_max
    width = max(2 * kc, 2 * N_ARC)
    phi = np.zeros((total, width))
    br = np.zeros((total, width))
    tau = np.zeros((total, width))
    the = np.zeros((total, width))
    ok = np.zeros((total, width), dtype=np.bool_)
    s_lo = np.zeros(total)
    s_hi = np.zeros(total)
    s_per = np.zeros(total, dtype=np.bool_)
    kind = np.zeros(total)
    length = np.zeros(total, dtype=np.int64)
    s = 0
    for c in range(m):
        if per[c]:
            continue
        for q in range(kc):
            r_ = 2 * kc - 1 - q
            phi[s, q] = s_phi[c, q]
            phi[s, r_] = s_phi[c, q]
            br[s, q] = 0.0
            br[s, r_] = 1.0
            tau[s, q] = t_hi[c, q]
            tau[s, r_] = t_lo[c, q]
            the[s, q] = the_hi[c, q]
            the[s, r_] = the_lo[c, q]
            ok[s, q] = ok_hi[c, q]
            ok[s, r_] = ok_lo[c, q]
        s_lo[s], s_hi[s], s_per[s], length[s] = lo[c], hi[c], False, 2 * kc
        s += 1
    for b in range(2):
        for c in range(m):
            if not per[c]:
                continue
            for q in range(kc):
                phi[s, q] = s_phi[c, q]
                br[s, q] = float(b)
                tau[s, q] = t_hi[c, q] if b == 0 else t_lo[c, q]
                the[s, q] = the_hi[c, q] if b == 0 else the_lo[c, q]
                ok[s, q] = ok_hi[c, q] if b == 0 else ok_lo[c, q]
            s_lo[s], s_hi[s], s_per[s], length[s] = lo[c], hi[c], True, kc
            s += 1
    return s, (phi, br, tau, the, ok, s_lo, s_hi, s_per, kind, length)


@njit(cache=True, error_model="numpy")
def _comps_of(samples, per):
    th, o_, p_, tcap_ = samples[0], samples[1], samples[2], samples[3]
    return th, o_, p_, tcap_, per


@njit(cache=True, error_model="numpy")
def tier_block(p, block, ws):
    """Second tier: component-adaptive sampling of the saturated part (``block``: the
    :func:`sat_components` of the state in ``p``), same certificate."""
    _, _, tan, roots, _, _ = ws
    tmax = 1.0 + min(math.hypot(p[P_VX], p[P_VY]), 1.0)
    m, lo, hi, per, samples = block
    n_seq, sq = sat_sequences(m, lo, hi, per, samples, 0)
    comps = _comps_of(samples, per)
    return certify(p, tmax, sq, n_seq, True, comps, m, samples[0].shape[1], tan, roots)


@njit(cache=True, error_model="numpy")
def arc_sequences(p, tmax, tan_t, sq, s0):
    """Append the circular-arc part of Z to the sequences from index ``s0``: one loop per
    interval between consecutive tangency roots where the circles meet (intersection +1 forward
    in τ, -1 back). Returns the new number of sequences."""
    phi, br, tau, the, ok, s_lo, s_hi, s_per, kind, length = sq
    dx, dy, vx, vy, e, r = p[P_DX], p[P_DY], p[P_VX], p[P_VY], p[P_E], p[P_R]
    times = np.empty(8)
    for q in range(8):
        times[q] = INF if math.isnan(tan_t[q]) else tan_t[q]
    times = np.sort(times)
    brk = np.empty(10)
    brk[0] = 0.0
    for q in range(8):
        brk[q + 1] = min(times[q], tmax)
    brk[9] = tmax
    s = s0
    for q in range(9):
        a_t, b_t = brk[q], brk[q + 1]
        if not (b_t - a_t > 1e-13 * tmax):
            continue
        mid = 0.5 * (a_t + b_t)
        cx = dx + vx * mid
        cy = dy + vy * mid
        dist = math.hypot(cx, cy)
        rp = 0.5 * mid * mid + r
        re = e * mid
        if not (dist >= abs(rp - re) and dist <= rp + re):
            continue
        n = N_ARC
        for k in range(n):
            t = a_t + (b_t - a_t) * ARC_U[k]
            the_p, ok_p, _ = circle_points(dx, dy, vx, vy, e, r, t, 1.0)
            the_m, ok_m, _ = circle_points(dx, dy, vx, vy, e, r, t, -1.0)
            r_ = 2 * n - 1 - k
            phi[s, k] = ARC_PHI[k]
            phi[s, r_] = ARC_PHI[k]
            br[s, k] = 1.0
            br[s, r_] = -1.0
            tau[s, k] = t
            tau[s, r_] = t
            the[s, k] = the_p
            the[s, r_] = the_m
            ok[s, k] = ok_p
            ok[s, r_] = ok_m
        s_lo[s], s_hi[s], s_per[s], kind[s], length[s] = a_t, b_t, False, KIND_ARC, 2 * n
        s += 1
    return s


@njit(cache=True, error_model="numpy")
def _extremum_flags(vals, ok, n, j):
    """Whether sample ``j`` is a local maximum / minimum of ``vals`` along the (circular)
    sequence among valid triples; differences at rounding level count as flat and the ends of a
    flat run count as extrema (Z has plateaus where a capped pursuer coasts along one line)."""
    jm, jp = (j - 1) % n, (j + 1) % n
    if not (ok[j] and ok[jm] and ok[jp]):
        return False, False
    v = vals[j]
    tol = 1e-12 * (1.0 + (abs(v) if math.isfinite(v) else 0.0))
    d1 = v - vals[jm]
    d2 = vals[jp] - v
    s1 = 0.0 if abs(d1) <= tol else (1.0 if d1 > 0 else (-1.0 if d1 < 0 else NAN))
    s2 = 0.0 if abs(d2) <= tol else (1.0 if d2 > 0 else (-1.0 if d2 < 0 else NAN))
    moves = s1 != 0.0 or s2 != 0.0
    return (s1 >= 0 and s2 <= 0 and moves), (s1 <= 0 and s2 >= 0 and moves)


@njit(cache=True, error_model="numpy")
def _push(buf, count, the, hint):
    """Append a candidate evader heading and the time of the point of Z it comes from (the
    order in which candidates are tried) to a growable ``(2, cap)`` buffer."""
    if count >= buf.shape[1]:
        grown = np.empty((2, 2 * buf.shape[1]))
        grown[:, : buf.shape[1]] = buf
        buf = grown
    buf[0, count] = the
    buf[1, count] = hint
    return buf, count + 1


@njit(cache=True, error_model="numpy")
def _refine_sides(p, phi, br, ok, the, n, per, j, fid, maximize, cand, nc, fold):
    """Refine an extremum of τ (``F_SEQ_TAU``) or θE (``F_SEQ_THE``) next to sample ``j`` on
    each neighbouring segment of the same branch; append the evader headings found (``± FOLD_EPS``
    about them where ``fold``)."""
    here = phi[j]
    p[P_BR] = br[j]
    p[P_REF] = the[j]
    for step in (-1, 1):
        jn = (j + step) % n
        same = br[jn] == br[j]
        other = nb_phi(phi, j, jn, step, per) if (same and ok[jn]) else here
        x, _ = refine_extremum(
            fid, p, min(here, other), max(here, other), maximize, 5, 4, NO_SAMPLES
        )
        tau_x, th_x, ok_x, _ = seq_eval(p, x, br[j])
        if ok_x and math.isfinite(th_x):
            if fold:
                cand, nc = _push(cand, nc, th_x + FOLD_EPS, tau_x)
                cand, nc = _push(cand, nc, th_x - FOLD_EPS, tau_x)
            else:
                cand, nc = _push(cand, nc, th_x, tau_x)
    return cand, nc


@njit(cache=True, error_model="numpy")
def _unwrap_row(the, n, out):
    """``np.unwrap`` of ``the[:n]`` (discontinuity π, period 2π) into ``out``."""
    out[0] = the[0]
    corr = 0.0
    for k in range(1, n):
        dd = the[k] - the[k - 1]
        ddmod = (dd + PI) % TWO_PI - PI
        if ddmod == -PI and dd > 0:
            ddmod = PI
        ph = ddmod - dd
        if abs(dd) < PI:
            ph = 0.0
        corr += ph
        out[k] = the[k] + corr


@njit(cache=True, error_model="numpy")
def full_search(p, block, tan, roots):
    """V = max of the first-contact time over the candidate evader headings: smooth maxima of τ
    along Z, tangency points, and both sides of every fold and run end of the sampled branches
    (saturated and circular); ``block``: the :func:`sat_components` of the state in ``p``.
    Returns ``(V, θE, θP, case)`` (``V = -inf`` where no candidate line meets the pursuer)."""
    tan_t, tan_the, tan_thp, tan_ok = tan
    tmax = 1.0 + min(math.hypot(p[P_VX], p[P_VY]), 1.0)
    tangency(
        p[P_DX],
        p[P_DY],
        p[P_VX],
        p[P_VY],
        p[P_E],
        p[P_R],
        tmax,
        tan_t,
        tan_the,
        tan_thp,
        tan_ok,
        roots,
    )
    m, lo, hi, per, samples = block
    n_sat, sq = sat_sequences(m, lo, hi, per, samples, 9)
    phi, br, tau, the, ok, s_lo, s_hi, s_per, kind, length = sq
    cand = np.empty((2, 256))
    nc = 0
    for q in range(8):
        if tan_ok[q] and math.isfinite(tan_the[q]):
            cand, nc = _push(cand, nc, tan_the[q], tan_t[q])
    # Smooth maxima of τ along the saturated part.
    for s in range(n_sat):
        n = length[s]
        set_sequence(p, s_lo[s], s_hi[s], s_per[s], kind[s])
        vals = np.empty(n)
        for j in range(n):
            vals[j] = tau[s, j] if ok[s, j] else -INF
        for j in range(n):
            is_max, _ = _extremum_flags(vals, ok[s], n, j)
            if is_max:
                cand, nc = _refine_sides(
                    p,
                    phi[s],
                    br[s],
                    ok[s],
                    the[s],
                    n,
                    s_per[s],
                    j,
                    F_SEQ_TAU,
                    True,
                    cand,
                    nc,
                    False,
                )
    n_seq = arc_sequences(p, tmax, tan_t, sq, n_sat)
    the_u = np.empty(phi.shape[1])
    for s in range(n_seq):
        n = length[s]
        set_sequence(p, s_lo[s], s_hi[s], s_per[s], kind[s])
        # Folds: local extrema of θE (unwrapped) along valid runs.
        _unwrap_row(the[s], n, the_u)
        for j in range(n):
            is_max, is_min = _extremum_flags(the_u, ok[s], n, j)
            if is_max or is_min:
                cand, nc = _refine_sides(
                    p,
                    phi[s],
                    br[s],
                    ok[s],
                    the[s],
                    n,
                    s_per[s],
                    j,
                    F_SEQ_THE,
                    is_max,
                    cand,
                    nc,
                    True,
                )
        # Run ends: the last valid sample before an invalid one. The extremum can sit on either
        # side of it: a bracket from the valid neighbour to the exact end of validity, searched
        # both ways, and the exact end itself.
        for step in (-1, 1):
            for j in range(n):
                if not (ok[s, j] and not ok[s, (j + step) % n]):
                    continue
                b = br[s, j]
                p[P_BR] = b
                p[P_REF] = the[s, j]
                here = phi[s, j]
                jn = (j + step) % n
                same = br[s, jn] == b
                towards = nb_phi(phi[s], j, jn, step, s_per[s]) if same else here
                end = boundary(p, here, towards) if same else here
                tau_e, the_e, ok_e, _ = seq_eval(p, end, b)
                if ok_e and math.isfinite(the_e):
                    cand, nc = _push(cand, nc, the_e + FOLD_EPS, tau_e)
                    cand, nc = _push(cand, nc, the_e - FOLD_EPS, tau_e)
                jb = (j - step) % n
                same_b = br[s, jb] == b
                back = nb_phi(phi[s], j, jb, -step, s_per[s]) if (same_b and ok[s, jb]) else here
                a_, b_ = min(back, end), max(back, end)
                for mx in (True, False):
                    x, _ = refine_extremum(F_SEQ_THE, p, a_, b_, mx, 9, 4, NO_SAMPLES)
                    tau_x, the_x, ok_x, _ = seq_eval(p, x, b)
                    if ok_x and math.isfinite(the_x):
                        cand, nc = _push(cand, nc, the_x + FOLD_EPS, tau_x)
                        cand, nc = _push(cand, nc, the_x - FOLD_EPS, tau_x)
    if nc == 0:
        return -INF, 0.0, 0.0, 1
    q_the = np.empty(nc)
    for q in range(nc):
        q_the[q] = wrap(cand[0, q])
    order = np.argsort(q_the, kind="mergesort")
    # Drop duplicates (both sides of a refinement often converge on the same point), then try
    # the candidates whose point of Z is latest first: a line that meets the pursuer before the
    # best time found so far cannot hold the maximum, and its search stops there.
    keep = np.empty(nc, dtype=np.int64)
    nk = 0
    for q in range(nc):
        if q > 0 and abs(q_the[order[q]] - q_the[order[q - 1]]) <= 1e-13:
            continue
        keep[nk] = order[q]
        nk += 1
    hint = np.empty(nk)
    for q in range(nk):
        hint[q] = -cand[1, keep[q]]
    trial = np.argsort(hint, kind="mergesort")
    comps = _comps_of(samples, per)
    c_th, c_o, c_p, c_tcap, c_per = comps
    kc = c_th.shape[1]
    best = -INF
    best_the = 0.0
    best_thp = 0.0
    best_case = 1
    for q in range(nk):
        th_e = q_the[keep[trial[q]]]
        p[P_UEX] = math.cos(th_e)
        p[P_UEY] = math.sin(th_e)
        t, case, thp = first_contact(
            p, tmax, c_th, c_o, c_p, c_tcap, c_per, m, kc, 0.0, -1.0, INF, roots, best
        )
        # Every line is caught eventually: a line with no contact found is a numerical miss
        # (at distances near rounding level), not a candidate. Ties go to the smallest heading.
        if math.isfinite(t) and (t > best or (t == best and th_e < best_the)):
            best, best_the, best_thp, best_case = t, th_e, thp, case
    return best, best_the, best_thp, best_case


@njit(cache=True, error_model="numpy")
def solve_point_one(dx, dy, vx, vy, e, ws):
    """``(V, θE, θP, case, tier)`` of one state (scaled units, point capture).

    The third tier is :func:`full_search`, run again on a coarse grid 36 times finer where no
    candidate line met the pursuer (a saturated component narrower than the coarse grid, e.g. a
    pursuer on its cap flying just past the evader, which must turn by a degree or two).
    """
    v, the, thp, case, cert = tier_uniform(dx, dy, vx, vy, e, ws)
    if cert:
        return v, the, thp, case, 1
    _, _, tan, roots, p, _ = ws
    set_state(p, dx, dy, vx, vy, e, 0.0)
    block = sat_components(p, N_COARSE)
    v, the, thp, case, cert = tier_block(p, block, ws)
    if cert:
        return v, the, thp, case, 2
    v, the, thp, case = full_search(p, block, tan, roots)
    if not math.isfinite(v):
        v, the, thp, case = full_search(p, sat_components(p, N_COARSE_RETRY), tan, roots)
    return v, the, thp, case, 3


@njit(cache=True, nogil=True, error_model="numpy")
def solve_point_rows(d, v, e, out_v, out_the, out_thp, out_case, out_tier, lo, hi):
    """:func:`solve_point_one` over the rows ``lo:hi`` of ``d``, ``v`` (``(n, 2)`` scaled); the
    GIL is released, so threads can share a batch (:func:`baselines.numerics.run_rows`)."""
    ws = make_workspace()
    for i in range(lo, hi):
        val, the, thp, case, tier = solve_point_one(d[i, 0], d[i, 1], v[i, 0], v[i, 1], e, ws)
        out_v[i] = val
        out_the[i] = the
        out_thp[i] = thp
        out_case[i] = case
        out_tier[i] = tier


@njit(cache=True, nogil=True, error_model="numpy")
def intercept_point_rows(d, v, e, the, out_t, lo, hi):
    """The exact first contact (point capture) of the evader line ``the[i]`` of each state."""
    ws = make_workspace()
    _, _, _, roots, p, _ = ws
    for i in range(lo, hi):
        set_state(p, d[i, 0], d[i, 1], v[i, 0], v[i, 1], e, 0.0)
        m, _, _, per, samples = sat_components(p, N_COARSE)
        c_th, c_o, c_p, c_tcap, c_per = _comps_of(samples, per)
        p[P_UEX] = math.cos(the[i])
        p[P_UEY] = math.sin(the[i])
        tmax = 1.0 + min(math.hypot(v[i, 0], v[i, 1]), 1.0)
        out_t[i] = first_contact(
            p, tmax, c_th, c_o, c_p, c_tcap, c_per, m, c_th.shape[1], 0.0, -1.0, INF, roots
        )[0]
