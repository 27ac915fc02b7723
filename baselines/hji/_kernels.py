"""Numba kernels of the HJI solvers in :mod:`baselines.hji` (optional extra ``hji``: numba).

Imported only when a value function is *solved*; interpolating a cached result
(:func:`baselines.hji.feedback_value`) and the HJI policies need NumPy alone.

Grid of the symmetry-reduced game (see :mod:`baselines.hji`): ``rho = r + q (exp(u) - 1)``, ``u``
uniform with step ``du`` over ``nu`` nodes; ``v_par`` uniform in ``[-vg, vg]`` with step ``dv``
over ``n1`` nodes; ``v_perp`` uniform in ``[0, vg]`` with the same step over ``n2`` nodes. The
values stored are Kruzkov-transformed times ``W = 1 - exp(-T)``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _interp(w, rho, vpar, vperp, r, q, du, nu, vg, dv, n1, n2, slope, si, sj, sk):
    """Trilinear interpolation of ``w`` (nu, n1, n2) at one reduced state; beyond the last
    ``rho`` node the time grows by ``(rho - rho_max) * slope`` (closing at ``v̄P - v̄E``).

    Returns ``(value, alpha)``: ``alpha`` is the derivative of the value with respect to the node
    ``(si, sj, sk)`` (0 unless it is a corner of the cell), which lets the sweep solve a node's
    dependence on itself exactly."""
    x = math.log1p((rho - r) / q) / du
    extra = 0.0
    if x >= nu - 1:
        extra = (rho - (r + q * math.expm1((nu - 1) * du))) * slope
        x = nu - 1.0
    if x < 0.0:
        x = 0.0
    y = (vpar + vg) / dv
    if y < 0.0:
        y = 0.0
    if y > n1 - 1:
        y = n1 - 1.0
    z = vperp / dv
    if z < 0.0:
        z = 0.0
    if z > n2 - 1:
        z = n2 - 1.0
    i = min(int(x), nu - 2)
    j = min(int(y), n1 - 2)
    k = min(int(z), n2 - 2)
    fx = x - i
    fy = y - j
    fz = z - k
    c00 = w[i, j, k] * (1.0 - fx) + w[i + 1, j, k] * fx
    c01 = w[i, j, k + 1] * (1.0 - fx) + w[i + 1, j, k + 1] * fx
    c10 = w[i, j + 1, k] * (1.0 - fx) + w[i + 1, j + 1, k] * fx
    c11 = w[i, j + 1, k + 1] * (1.0 - fx) + w[i + 1, j + 1, k + 1] * fx
    c0 = c00 * (1.0 - fy) + c10 * fy
    c1 = c01 * (1.0 - fy) + c11 * fy
    value = c0 * (1.0 - fz) + c1 * fz
    alpha = 0.0
    di = si - i
    dj = sj - j
    dk = sk - k
    if 0 <= di <= 1 and 0 <= dj <= 1 and 0 <= dk <= 1:
        alpha = (
            (fx if di == 1 else 1.0 - fx)
            * (fy if dj == 1 else 1.0 - fy)
            * (fz if dk == 1 else 1.0 - fz)
        )
    if extra > 0.0:
        damp = math.exp(-extra)
        value = 1.0 - (1.0 - value) * damp
        alpha *= damp
    return value, alpha


@nb.njit(cache=True, inline="always")
def _segment_hit(x0, y0, x1, y1, r):
    """First fraction ``s`` in [0, 1] at which the segment from (x0, y0) to (x1, y1) is within
    ``r`` of the origin, or -1 if it never is."""
    dx = x1 - x0
    dy = y1 - y0
    a = dx * dx + dy * dy
    b = x0 * dx + y0 * dy
    c = x0 * x0 + y0 * y0 - r * r
    if c <= 0.0:
        return 0.0
    if a <= 0.0:
        return -1.0
    disc = b * b - a * c
    if disc < 0.0:
        return -1.0
    s = (-b - math.sqrt(disc)) / a
    if 0.0 <= s <= 1.0:
        return s
    return -1.0


@nb.njit(cache=True, inline="always")
def _solve_node(a_mat, b_mat, w0, upper):
    """Fixed point of ``W = min_a max_e (A + B W)`` (``upper``) or ``max_e min_a (A + B W)``,
    ``0 <= B < 1``: Newton steps on the piecewise-linear right-hand side (exact once the active
    pair repeats), then one plain application. Starts from ``w0``."""
    na, nw = a_mat.shape
    w = w0
    for _ in range(12):
        best = 2.0 if upper else -1.0
        ba = 0
        be = 0
        if upper:
            for a in range(na):
                inner = -1.0
                ie = 0
                for e in range(nw):
                    v = a_mat[a, e] + b_mat[a, e] * w
                    if v > inner:
                        inner = v
                        ie = e
                if inner < best:
                    best = inner
                    ba = a
                    be = ie
        else:
            for e in range(nw):
                inner = 2.0
                ia = 0
                for a in range(na):
                    v = a_mat[a, e] + b_mat[a, e] * w
                    if v < inner:
                        inner = v
                        ia = a
                if inner > best:
                    best = inner
                    ba = ia
                    be = e
        new = a_mat[ba, be] / (1.0 - b_mat[ba, be])
        if abs(new - w) <= 1e-15:
            w = new
            break
        w = new
    # One plain application: the result is g(w) for the w found.
    best = 2.0 if upper else -1.0
    if upper:
        for a in range(na):
            inner = -1.0
            for e in range(nw):
                v = a_mat[a, e] + b_mat[a, e] * w
                if v > inner:
                    inner = v
            if inner < best:
                best = inner
    else:
        for e in range(nw):
            inner = 2.0
            for a in range(na):
                v = a_mat[a, e] + b_mat[a, e] * w
                if v < inner:
                    inner = v
            if inner > best:
                best = inner
    return best


@nb.njit(cache=True, inline="always")
def _wrap(c, n):
    """The control index ``c`` of a ring of ``n``, for ``-n <= c < 2 n``."""
    if c >= n:
        return c - n
    if c < 0:
        return c + n
    return c


@nb.njit(cache=True, inline="always")
def _captured(a_up, b_up, a_lo, b_lo, a, e, s, h):
    """Control pair ``(a, e)`` captures at fraction ``s`` of the step: its value is the Kruzkov
    cost ``1 - exp(-s h)`` of getting there, in both games, with no dependence on the node."""
    cost = _capture_cost(s, h)
    a_up[a, e] = cost
    a_lo[a, e] = cost
    b_up[a, e] = 0.0
    b_lo[a, e] = 0.0


@nb.njit(cache=True, inline="always")
def _close_node(a_up, b_up, a_lo, b_lo, self_up, self_lo):
    """The node's new upper and lower values (:func:`_solve_node`) and the larger of their
    changes, measured in time: ``dT = dW / (1 - W)``."""
    up = _solve_node(a_up, b_up, self_up, True)
    lo = _solve_node(a_lo, b_lo, self_lo, False)
    return up, lo, max(_time_change(up, self_up), _time_change(lo, self_lo))


@nb.njit(cache=True, inline="always")
def _time_change(new, old):
    """A node's change of Kruzkov value ``W`` measured in time: ``dT = dW / (1 - W)``."""
    return abs(new - old) / max(1.0 - max(new, old), 1e-300)


@nb.njit(cache=True, inline="always")
def _capture_cost(s, h):
    """The Kruzkov cost ``1 - exp(-s h)`` of a capture at fraction ``s`` of the step."""
    return 1.0 - math.exp(-s * h)


@nb.njit(cache=True, inline="always")
def _pair(w, i, j, k, a, e, own, disp, vnew, evader_step, rho, r, q, du, vg, dv, h, slope, decay):
    """``(A, B)`` of control pair ``(a, e)`` at node ``(i, j, k)``: the step's Kruzkov value is
    ``A + B W`` in the node's own value ``W`` (``B = 0`` where the pair captures, at the Kruzkov
    cost of getting there); ``decay = exp(-h)``."""
    nu, n1, n2 = w.shape
    x1 = rho + evader_step[e, 0] - disp[j, k, a, 0]
    y1 = evader_step[e, 1] - disp[j, k, a, 1]
    s = _segment_hit(rho, 0.0, x1, y1, r)
    if s >= 0.0:
        return _capture_cost(s, h), 0.0
    vx = vnew[j, k, a, 0]
    vy = vnew[j, k, a, 1]
    rho1 = math.sqrt(x1 * x1 + y1 * y1)
    ex = x1 / rho1
    ey = y1 / rho1
    vpar = vx * ex + vy * ey
    vperp = abs(vy * ex - vx * ey)
    value, alpha = _interp(w, rho1, vpar, vperp, r, q, du, nu, vg, dv, n1, n2, slope, i, j, k)
    return (1.0 - decay) + decay * (value - alpha * own), decay * alpha


@nb.njit(cache=True, inline="always")
def _minmax(
    x, a_mat, b_mat, seen, stamp, a0, e0, a_offs, e_offs, upper,
    w, i, j, k, own, disp, vnew, evader_step, rho, r, q, du, vg, dv, h, slope, decay,
):  # fmt: skip
    """``min_a max_e (A + B W)`` (``upper``) or ``max_e min_a`` at ``W = x``, with its
    first (lowest-index) minimising and maximising pair, as the plain double loop in index order
    finds them: ``(value, a, e)``.

    The pairs' ``(A, B)`` are computed on first use (:func:`_pair`, kept in ``a_mat``,
    ``b_mat`` where ``seen == stamp``), and a row is dropped as soon as its partial max (min)
    cannot beat the best row so far, counting ties by index: the result is the plain loop's, to
    the bit, while most pairs are never computed. Rows and columns are scanned outwards from
    ``(a0, e0)`` (offsets ``a_offs``, ``e_offs``), the pair the node's previous update chose."""
    na = a_offs.shape[0]
    nw = e_offs.shape[0]
    if upper:
        n_out, n_in, o0, i0, outs, ins = na, nw, a0, e0, a_offs, e_offs
        best = 2.0
    else:
        n_out, n_in, o0, i0, outs, ins = nw, na, e0, a0, e_offs, a_offs
        best = -1.0
    b_out = 0
    b_in = 0
    for oo in range(n_out):
        o = _wrap(o0 + outs[oo], n_out)
        inner = -1.0 if upper else 2.0
        i_in = 0
        dropped = False
        for ii in range(n_in):
            c = _wrap(i0 + ins[ii], n_in)
            a = o if upper else c
            e = c if upper else o
            if seen[a, e] != stamp:
                seen[a, e] = stamp
                a_mat[a, e], b_mat[a, e] = _pair(
                    w, i, j, k, a, e, own, disp, vnew, evader_step, rho, r, q, du, vg, dv, h,
                    slope, decay,
                )  # fmt: skip
            v = a_mat[a, e] + b_mat[a, e] * x
            if upper:
                if v > inner or (v == inner and c < i_in) or ii == 0:
                    inner = v
                    i_in = c
                if inner > best or (inner == best and o > b_out):
                    dropped = True
                    break
            else:
                if v < inner or (v == inner and c < i_in) or ii == 0:
                    inner = v
                    i_in = c
                if inner < best or (inner == best and o > b_out):
                    dropped = True
                    break
        if dropped:
            continue
        if upper:
            take = inner < best or (inner == best and o < b_out)
        else:
            take = inner > best or (inner == best and o < b_out)
        if take:
            best = inner
            b_out = o
            b_in = i_in
    if upper:
        return best, b_out, b_in
    return best, b_in, b_out


@nb.njit(cache=True, nogil=True)
def sweep3(
    w,
    disp,
    vnew,
    evader_step,
    rho_nodes,
    r,
    q,
    du,
    vg,
    dv,
    h,
    slope,
    order,
    upper,
    choice,
):
    """One Gauss-Seidel sweep of the upper or the lower semi-Lagrangian operator, in place.

    Args:
        w: (nu, n1, n2) Kruzkov values of the upper (``upper``: ``min_a max_w``, the evader
            sees the pursuer's control of the step) or the lower (``max_w min_a``) game. The two
            games never read each other's values, so their sweeps can run at once (the GIL is
            released).
        disp, vnew: (n1, n2, na, 2) pursuer displacement and final velocity over one step of
            length ``h`` from each velocity node, per thrust direction (exact dynamics).
        evader_step: (nw, 2) evader displacements ``w h``.
        rho_nodes: (nu,) distances of the ``u`` nodes.
        order: 0-7, the sweep's directions (bit 0: ``rho`` from outside in, bit 1: ``v_par``
            descending, bit 2: ``v_perp`` descending); cycling them propagates information along
            characteristics in every direction (fast sweeping).
        choice: (nu, n1, n2, 2) int32, each node's last chosen pair ``(a, e)`` (updated; -1 for
            none yet: the node before it in the sweep lends its own): where the node's next
            min-max starts scanning.

    Each node's dependence on itself (the weight of its own value in the interpolation) is
    solved exactly: Newton steps on the piecewise-linear min-max (exact once the active pair
    repeats), then one plain application, so slow cells converge in one sweep; the fixed point is
    the scheme's, whatever the order. The min-max drops a pursuer control (evader control, in
    the lower game) once it cannot beat the best so far and computes a pair's step only when it
    is read (:func:`_minmax`): the same floats as the full double loop.

    Returns:
        The largest change of the time ``T = -log(1 - W)`` over the nodes.
    """
    nu, n1, n2 = w.shape
    na = disp.shape[2]
    nw = evader_step.shape[0]
    decay = math.exp(-h)
    worst = 0.0
    a_mat = np.empty((na, nw))
    b_mat = np.empty((na, nw))
    seen = np.zeros((na, nw), np.int64)
    a_offs = _outwards(na)
    e_offs = _outwards(nw)
    stamp = 0
    ba = 0
    be = 0
    for ii in range(1, nu):
        i = nu - ii if order & 1 else ii
        rho = rho_nodes[i]
        for jj in range(n1):
            j = n1 - 1 - jj if order & 2 else jj
            for kk in range(n2):
                k = n2 - 1 - kk if order & 4 else kk
                own = w[i, j, k]
                stamp += 1
                if choice[i, j, k, 0] >= 0:
                    ba = choice[i, j, k, 0]
                    be = choice[i, j, k, 1]
                x = own
                for _ in range(12):
                    _, ba, be = _minmax(
                        x, a_mat, b_mat, seen, stamp, ba, be, a_offs, e_offs, upper,
                        w, i, j, k, own, disp, vnew, evader_step,
                        rho, r, q, du, vg, dv, h, slope, decay,
                    )  # fmt: skip
                    new = a_mat[ba, be] / (1.0 - b_mat[ba, be])
                    if abs(new - x) <= 1e-15:
                        x = new
                        break
                    x = new
                # One plain application: the result is g(x) for the x found.
                new, _, _ = _minmax(
                    x, a_mat, b_mat, seen, stamp, ba, be, a_offs, e_offs, upper,
                    w, i, j, k, own, disp, vnew, evader_step,
                    rho, r, q, du, vg, dv, h, slope, decay,
                )  # fmt: skip
                choice[i, j, k, 0] = ba
                choice[i, j, k, 1] = be
                change = _time_change(new, own)
                if change > worst:
                    worst = change
                w[i, j, k] = new
    return worst


@nb.njit(cache=True)
def _outwards(n):
    """Offsets 0, 1, -1, 2, -2, ... covering ``n`` consecutive indices once (mod ``n``)."""
    out = np.empty(n, np.int64)
    out[0] = 0
    m = 1
    for step in range(1, n):
        out[m] = step
        m += 1
        if m < n:
            out[m] = -step
            m += 1
        if m >= n:
            break
    return out


@nb.njit(cache=True, inline="always")
def _interp4(w, x, y, vx, vy, lo, dx, n, vlo, dvv, m, slope, si, sj, sk, sl):
    """Quadrilinear interpolation of the 4-D grid ``w`` (n, n, m, m) (positions uniform from
    ``lo`` with step ``dx``, velocities from ``vlo`` with step ``dvv``); outside the position box
    the time grows by ``(distance beyond the box) * slope``. Returns ``(value, alpha)`` as
    :func:`_interp` (``alpha``: the weight of node ``(si, sj, sk, sl)``)."""
    fx = (x - lo) / dx
    fy = (y - lo) / dx
    extra = 0.0
    hi = n - 1.0
    if fx < 0.0 or fx > hi or fy < 0.0 or fy > hi:
        cx = min(max(fx, 0.0), hi)
        cy = min(max(fy, 0.0), hi)
        extra = math.sqrt((fx - cx) ** 2 + (fy - cy) ** 2) * dx * slope
        fx = cx
        fy = cy
    gx = min(max((vx - vlo) / dvv, 0.0), m - 1.0)
    gy = min(max((vy - vlo) / dvv, 0.0), m - 1.0)
    i = min(int(fx), n - 2)
    j = min(int(fy), n - 2)
    k = min(int(gx), m - 2)
    l_ = min(int(gy), m - 2)
    tx = fx - i
    ty = fy - j
    tk = gx - k
    tl = gy - l_
    value = 0.0
    alpha = 0.0
    for di in range(2):
        wx = tx if di else 1.0 - tx
        for dj in range(2):
            wy = ty if dj else 1.0 - ty
            for dk in range(2):
                wk = tk if dk else 1.0 - tk
                for dl in range(2):
                    wl = tl if dl else 1.0 - tl
                    weight = wx * wy * wk * wl
                    value += weight * w[i + di, j + dj, k + dk, l_ + dl]
                    if i + di == si and j + dj == sj and k + dk == sk and l_ + dl == sl:
                        alpha = weight
    if extra > 0.0:
        damp = math.exp(-extra)
        value = 1.0 - (1.0 - value) * damp
        alpha *= damp
    return value, alpha


@nb.njit(cache=True)
def sweep4(w_up, w_lo, disp, vnew, evader_step, lo, dx, vlo, dvv, r, h, slope, order):
    """One Gauss-Seidel sweep of the 4-D (relative x, y, pursuer vx, vy) upper and lower
    operators, in place; ``disp``/``vnew`` (m, m, na, 2) as in :func:`sweep3` but in the world
    frame, ``order`` 0-15 the directions of the four loops, self-dependence solved as in
    :func:`sweep3`. Returns the largest change of ``T`` over the nodes."""
    n = w_up.shape[0]
    m = w_up.shape[2]
    na = disp.shape[2]
    nw = evader_step.shape[0]
    decay = math.exp(-h)
    step_cost = 1.0 - decay
    worst = 0.0
    a_up = np.empty((na, nw))
    b_up = np.empty((na, nw))
    a_lo = np.empty((na, nw))
    b_lo = np.empty((na, nw))
    for ii in range(n):
        i = n - 1 - ii if order & 1 else ii
        x = lo + i * dx
        for jj in range(n):
            j = n - 1 - jj if order & 2 else jj
            y = lo + j * dx
            if x * x + y * y <= r * r:
                w_up[i, j, :, :] = 0.0
                w_lo[i, j, :, :] = 0.0
                continue
            for kk in range(m):
                k = m - 1 - kk if order & 4 else kk
                for ll in range(m):
                    l_ = m - 1 - ll if order & 8 else ll
                    self_up = w_up[i, j, k, l_]
                    self_lo = w_lo[i, j, k, l_]
                    for a in range(na):
                        px = disp[k, l_, a, 0]
                        py = disp[k, l_, a, 1]
                        vx = vnew[k, l_, a, 0]
                        vy = vnew[k, l_, a, 1]
                        for e in range(nw):
                            x1 = x + evader_step[e, 0] - px
                            y1 = y + evader_step[e, 1] - py
                            s = _segment_hit(x, y, x1, y1, r)
                            if s >= 0.0:
                                _captured(a_up, b_up, a_lo, b_lo, a, e, s, h)
                                continue
                            value, alpha = _interp4(
                                w_up, x1, y1, vx, vy, lo, dx, n, vlo, dvv, m, slope, i, j, k, l_
                            )
                            a_up[a, e] = step_cost + decay * (value - alpha * self_up)
                            b_up[a, e] = decay * alpha
                            value, alpha = _interp4(
                                w_lo, x1, y1, vx, vy, lo, dx, n, vlo, dvv, m, slope, i, j, k, l_
                            )
                            a_lo[a, e] = step_cost + decay * (value - alpha * self_lo)
                            b_lo[a, e] = decay * alpha
                    up, low, change = _close_node(a_up, b_up, a_lo, b_lo, self_up, self_lo)
                    if change > worst:
                        worst = change
                    w_up[i, j, k, l_] = up
                    w_lo[i, j, k, l_] = low
    return worst
