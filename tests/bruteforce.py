"""Brute-force reference for the game value, written from the *definition*.

The definition is the one of docs/paper.md, "What the value is":

    V(x) = sup over evader headings θE of T(θE),
    T(θE) = first time t at which the straight-line evader xE + v̄E t (cos θE, sin θE) lies in the
            pursuer's reachable region at time t, dilated by the capture radius r.

The region at time t is the one enclosed by the closed curve of "full thrust along θ, then coast at
the cap" positions over all thrust headings θ (eqs. (pt)/(op')). Nothing here uses the paper's
formulas (the quartic Γ, eq. (oppr)) or anything of ``baselines.nash``; the only model ingredient is
the bang-coast trajectory itself, written out below from the dynamics.

How a first hit is found, rigorously up to a polygon error that is then removed:

* The curve at time t is sampled at ``n_poly`` headings. For a point E the polygon gives the
  distance to the curve and, by the winding number (signed crossing rule: it does not assume the
  curve is simple), whether E is inside. The sampling error of the polygon is bounded by ``eps``
  (an upper estimate of the chord sagitta from second differences, times 2). Where E is within a
  few ``eps`` of the dilated boundary, the nearest point of the *true* curve is found by nested
  local resampling of the heading (three levels, to ~1e-11 of the curve's size) and the side is
  read from the outward normal there. This gives ``g(t) = signed distance - r`` (negative inside),
  exact near the boundary and a lower bound away from it.
* ``g`` is Lipschitz in t with constant ``v̄P + v̄E`` (each curve point moves at the pursuer's speed,
  at most v̄P, the evader at v̄E). A depth-first branch and bound over [0, t_max] certifies an
  interval [a, b] free of contact when ``(g(a) + g(b) - L (b - a)) / 2 > 0``, or, for long
  intervals near a graze, by a second-order bound (every boundary point accelerates at most
  ā_P, so it stays within ā_P h²/8 of its chord: see ``_Oracle.interval_bound``), and splits it
  otherwise; the first interval it cannot certify narrows to a bracket of the first contact,
  which a safeguarded secant (Illinois) polishes to ~1e-13.
* The supremum over θE: a uniform grid, then nested zooms around the best few grid points (the map
  θE -> T(θE) can jump at folds of the contact curve, where the supremum is a one-sided limit; the
  zoom converges to the jump).

The capture radius enters only through ``g`` (distance minus r) and the bounds, so ``r > 0`` is the
dilated game of ``baselines.nash`` ("Capture radius"); ``tests/baselines/test_nash.py`` checks this
first hit against a naive evaluation of the definition (the first time on a fine grid at which some
bang-coast trajectory is within r of the evader) and the value against a closed form.

Cost: a few tenths of a second per state (vectorised over the evader headings and over a batch of
states).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["BruteForceResult", "bang_coast_position", "brute_force_value", "first_hit_times"]


@dataclass(frozen=True)
class BruteForceResult:
    """Reference value of one state.

    Attributes:
        value: sup over evader headings of the first-hit time, seconds.
        evader_heading: the evader heading (rad) where the supremum was found.
        n_evaluations: how many first-hit times were computed.
    """

    value: float
    evader_heading: float
    n_evaluations: int


def _cap_time(vx, vy, ux, uy, accel, max_speed):
    """Time to the speed cap under full thrust along the unit vector u: the nonnegative root of
    ``|v + accel u s|² = max_speed²`` (a speed above the cap by rounding counts as on the cap)."""
    b = vx * ux + vy * uy
    c = np.minimum(vx * vx + vy * vy - max_speed * max_speed, 0.0)
    root = np.sqrt(b * b - c)
    # -b + root, written without cancellation when b > 0.
    return np.where(b > 0.0, -c / np.maximum(b + root, 1e-300), root - b) / accel


def bang_coast_position(state, accel, max_speed, theta, t):
    """Pursuer position after "full thrust along theta until the speed cap, then coast".

    Args:
        state: (6,) or (..., 6) game state (only xP, yP, vPx, vPy are used).
        accel, max_speed: the pursuer's bounds ā_P and v̄_P.
        theta: thrust headings, radians, broadcastable with ``t`` and the batch of ``state``.
        t: times, seconds, >= 0.

    Returns:
        (..., 2) positions.
    """
    state = np.asarray(state, dtype=np.float64)
    px, py, vx, vy = (state[..., i] for i in range(4))
    ux, uy = np.cos(theta), np.sin(theta)
    s = np.minimum(t, _cap_time(vx, vy, ux, uy, accel, max_speed))
    # Free phase for s, then coasting at the velocity reached: v + accel u s.
    coast = t - s
    gain = accel * s * (0.5 * s + coast)
    x = px + vx * t + gain * ux
    y = py + vy * t + gain * uy
    return np.stack([x, y], axis=-1)


class _Oracle:
    """Signed distance (minus the capture radius) from evader points to the pursuer's region."""

    def __init__(self, states, params, n_poly):
        self.states = np.asarray(states, dtype=np.float64)  # (B, 6)
        self.a = float(params.pursuer_max_accel)
        self.vm = float(params.pursuer_max_speed)
        self.ve = float(params.evader_max_speed)
        self.r = float(params.capture_radius)
        self.n = int(n_poly)
        self.theta = np.linspace(-np.pi, np.pi, self.n, endpoint=False)
        self.dtheta = 2 * np.pi / self.n
        self.lipschitz = self.vm + self.ve
        self.cos = np.cos(self.theta)[None, :]
        self.sin = np.sin(self.theta)[None, :]
        # Cap time of every (state, sampled heading), cached for the polygon.
        vx, vy = self.states[:, 2:3], self.states[:, 3:4]
        self.cap = _cap_time(vx, vy, self.cos, self.sin, self.a, self.vm)

    def g(self, rows, theta_e, t):
        """``signed distance - r`` (a lower bound where it is not refined), shape (R,)."""
        rows = np.asarray(rows)
        t = np.asarray(t, dtype=np.float64)
        st = self.states[rows]
        ex = (st[:, 4] + self.ve * t * np.cos(theta_e))[:, None]
        ey = (st[:, 5] + self.ve * t * np.sin(theta_e))[:, None]
        # Polygon vertices: bang-coast positions at the sampled headings (cap times cached).
        s = np.minimum(t[:, None], self.cap[rows])
        gain = self.a * s * (t[:, None] - 0.5 * s)
        ax = st[:, 0:1] + st[:, 2:3] * t[:, None] + gain * self.cos
        ay = st[:, 1:2] + st[:, 3:4] * t[:, None] + gain * self.sin
        bx = np.roll(ax, -1, axis=1)
        by = np.roll(ay, -1, axis=1)
        dx, dy = bx - ax, by - ay
        wx, wy = ex - ax, ey - ay
        len2 = dx * dx + dy * dy
        lam = np.clip((wx * dx + wy * dy) / np.maximum(len2, 1e-300), 0.0, 1.0)
        qx, qy = wx - lam * dx, wy - lam * dy
        dist2 = qx * qx + qy * qy
        k = np.argmin(dist2, axis=1)
        ar = np.arange(len(rows))
        dist = np.sqrt(dist2[ar, k])
        cross = dx * wy - dy * wx
        up = (ay <= ey) & (by > ey) & (cross > 0)
        down = (ay > ey) & (by <= ey) & (cross < 0)
        winding = up.sum(axis=1) - down.sum(axis=1)
        # Polygon error: chord sagitta ~ |second difference| / 8, doubled for safety.
        sx = dx - np.roll(dx, 1, axis=1)
        sy = dy - np.roll(dy, 1, axis=1)
        eps = 2.0 * np.sqrt((sx * sx + sy * sy).max(axis=1)) / 8.0 + 1e-15
        # Orientation of the curve (sign of the polygon's area).
        area = (ax * by - bx * ay).sum(axis=1)
        orient = np.where(area >= 0.0, 1.0, -1.0)
        inside = winding != 0
        out = np.where(inside, -dist - self.r, dist - eps - self.r)
        near = (np.abs(dist - self.r) <= 3.0 * eps) | ((dist <= 3.0 * eps) & (self.r < 4.0 * eps))
        if np.any(near):
            idx = np.nonzero(near)[0]
            e = np.stack([ex[idx, 0], ey[idx, 0]], axis=-1)
            out[idx] = self._refine(rows[idx], e, t[idx], k[idx], orient[idx], inside[idx])
        return out

    def interval_bound(self, rows, theta_e, ta, tb):
        """Lower bound of ``distance - r`` over ``[ta, tb]`` (E outside the region at both ends).

        Every boundary point X (a vertex or a point of a polygon edge) moves with acceleration at
        most ā_P and E moves straight, so the relative position stays within ``ā_P h²/8`` of its
        chord between ``ta`` and ``tb`` (h = tb - ta). The chords of an edge's points fill the
        convex hull of the edge's two end positions at the two times, hence
        ``distance >= min over edges of dist(0, hull) - ā_P h²/8 - eps``. The five edges nearest
        to the origin are redone on a 32 times finer polygon (eps ~1000 times smaller).
        """
        st = self.states[rows]
        h = tb - ta
        coarse, eps = self._hull_bound(st, theta_e, ta, tb, self.theta[None, :], self.cap[rows])
        k = np.argmin(coarse, axis=1)
        sub = 32
        off = (np.arange(5 * sub + 1) / sub - 2.0) * self.dtheta
        th = self.theta[k][:, None] + off[None, :]
        cap = _cap_time(st[:, 2:3], st[:, 3:4], np.cos(th), np.sin(th), self.a, self.vm)
        fine, eps_f = self._hull_bound(st, theta_e, ta, tb, th, cap, closed=False)
        window = (np.arange(coarse.shape[1])[None, :] - k[:, None]) % coarse.shape[1]
        window = (window <= 2) | (window >= coarse.shape[1] - 2)
        rest = np.where(window, np.inf, coarse - eps[:, None]).min(axis=1)
        near = fine.min(axis=1) - eps_f
        return np.minimum(rest, near) - self.a * h * h / 8.0 - 1e-15 - self.r

    def _hull_bound(self, st, theta_e, ta, tb, th, cap, closed=True):
        """Per-edge distance from 0 to the hull of its relative end positions at ta and tb, and
        the polygon error (chord sagitta, doubled) of the sampled headings."""
        pts = []
        cos, sin = np.cos(th), np.sin(th)
        for t in (ta, tb):
            ex = st[:, 4] + self.ve * t * np.cos(theta_e)
            ey = st[:, 5] + self.ve * t * np.sin(theta_e)
            s = np.minimum(t[:, None], cap)
            gain = self.a * s * (t[:, None] - 0.5 * s)
            x = st[:, 0:1] + st[:, 2:3] * t[:, None] + gain * cos - ex[:, None]
            y = st[:, 1:2] + st[:, 3:4] * t[:, None] + gain * sin - ey[:, None]
            if closed:
                xn, yn = np.roll(x, -1, axis=1), np.roll(y, -1, axis=1)
            else:
                x, xn, y, yn = x[:, :-1], x[:, 1:], y[:, :-1], y[:, 1:]
            pts.append((x, y, xn, yn))
        (x1, y1, x3, y3), (x2, y2, x4, y4) = pts
        quad = [(x1, y1), (x2, y2), (x3, y3), (x4, y4)]
        best = np.full(x1.shape, np.inf)
        for i in range(4):
            for j in range(i + 1, 4):
                ax, ay = quad[i]
                bx, by = quad[j]
                dx, dy = bx - ax, by - ay
                len2 = dx * dx + dy * dy
                lam = np.clip(-(ax * dx + ay * dy) / np.maximum(len2, 1e-300), 0.0, 1.0)
                qx, qy = ax + lam * dx, ay + lam * dy
                best = np.minimum(best, qx * qx + qy * qy)
        dist = np.sqrt(best)
        # The origin inside one of the four triangles of the hull: distance 0.
        for i, j, k in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)):
            (ax, ay), (bx, by), (cx, cy) = quad[i], quad[j], quad[k]
            c1 = ax * by - ay * bx
            c2 = bx * cy - by * cx
            c3 = cx * ay - cy * ax
            inside = ((c1 >= 0) & (c2 >= 0) & (c3 >= 0)) | ((c1 <= 0) & (c2 <= 0) & (c3 <= 0))
            dist = np.where(inside, 0.0, dist)
        eps = np.zeros(len(st))
        for x, y, xn, yn in pts:
            dx, dy = xn - x, yn - y
            sx, sy = dx[:, 1:] - dx[:, :-1], dy[:, 1:] - dy[:, :-1]
            eps = np.maximum(eps, 2.0 * np.sqrt((sx * sx + sy * sy).max(axis=1)) / 8.0)
        return dist, eps + 1e-15

    def _refine(self, rows, e, t, k, orient, inside_poly):
        """Exact signed distance - r near the curve, by nested local resampling of the heading."""
        st = self.states[rows][:, None, :]
        lo = self.theta[k] - 1.5 * self.dtheta
        width = np.full(len(rows), 4.0 * self.dtheta)
        n_sub = 33
        grid = np.linspace(0.0, 1.0, n_sub)
        for _ in range(4):
            th = lo[:, None] + width[:, None] * grid[None, :]
            pts = bang_coast_position(st, self.a, self.vm, th, t[:, None])
            d2 = ((pts - e[:, None, :]) ** 2).sum(axis=-1)
            j = np.argmin(d2, axis=1)
            step = width / (n_sub - 1)
            lo = th[np.arange(len(rows)), j] - step
            width = 2.0 * step
        # Final: distance to the fine polyline around the best sample (3 points).
        th = lo[:, None] + width[:, None] * np.array([0.0, 0.5, 1.0])[None, :]
        pts = bang_coast_position(st, self.a, self.vm, th, t[:, None])
        best = np.full(len(rows), np.inf)
        for i in range(2):
            a_, b_ = pts[:, i], pts[:, i + 1]
            d = b_ - a_
            w = e - a_
            lam = np.clip((w * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0.0, 1.0)
            q = w - lam[:, None] * d
            best = np.minimum(best, np.sqrt((q * q).sum(-1)))
        # Side from the outward normal at the nearest point (tangent rotated by -90° for a
        # counterclockwise curve).
        tangent = pts[:, 2] - pts[:, 0]
        normal = np.stack([tangent[:, 1], -tangent[:, 0]], axis=-1) * orient[:, None]
        side = ((e - pts[:, 1]) * normal).sum(-1)
        tiny = (tangent**2).sum(-1) < 1e-28
        inside = np.where(tiny, inside_poly, side < 0.0)
        return np.where(inside, -best, best) - self.r


def _upper_time(state, params):
    """A time by which every straight-line evader is surely caught (checked, doubled if not)."""
    a, vm, ve = params.pursuer_max_accel, params.pursuer_max_speed, params.evader_max_speed
    v = np.hypot(state[2], state[3])
    t_sat = (vm + v) / a
    centre = state[0:2] + vm * state[2:4] / a
    dist = np.hypot(*(state[4:6] - centre))
    t_fit = (dist + (v * v + vm * vm) / (2 * a)) / (vm - ve)
    return 1.2 * max(t_sat, t_fit) + 1e-3


def first_hit_times(oracle, rows, theta_e, t_max, n_grid=16, rel_width=1e-7):
    """First time each (state row, evader heading) pair is within the capture radius.

    Args:
        oracle: the signed-distance oracle of the batch.
        rows: (R,) state index of each query; theta_e: (R,) evader headings; t_max: (R,) horizon.

    Returns:
        (R,) first-hit times (``inf`` where none before ``t_max``).
    """
    rows = np.asarray(rows)
    theta_e = np.asarray(theta_e, dtype=np.float64)
    t_max = np.asarray(t_max, dtype=np.float64)
    n = len(rows)
    lip = oracle.lipschitz
    width_min = rel_width * t_max
    # Stack of right endpoints (time, g) per row; the initial grid pushed in reverse order.
    frac = (np.arange(1, n_grid + 1) / n_grid) ** 2
    depth = n_grid + 80
    st_t = np.zeros((n, depth))
    st_g = np.zeros((n, depth))
    grid_t = t_max[:, None] * frac[None, :]
    g_grid = oracle.g(
        np.repeat(rows, n_grid), np.repeat(theta_e, n_grid), grid_t.reshape(-1)
    ).reshape(n, n_grid)
    st_t[:, :n_grid] = grid_t[:, ::-1]
    st_g[:, :n_grid] = g_grid[:, ::-1]
    top = np.full(n, n_grid - 1)
    a_t = np.zeros(n)
    a_g = oracle.g(rows, theta_e, a_t)
    result = np.full(n, np.inf)
    bracket = np.zeros((n, 4))  # a_t, a_g, b_t, b_g for the polish
    active = a_g > 0.0
    result[~active] = 0.0
    need_polish = np.zeros(n, dtype=bool)
    for _ in range(100000):
        if not np.any(active):
            break
        # Pop every certified interval.
        while True:
            idx = np.nonzero(active)[0]
            b_t, b_g = st_t[idx, top[idx]], st_g[idx, top[idx]]
            w = b_t - a_t[idx]
            safe = (b_g > 0) & ((a_g[idx] + b_g - lip * w > 0) | (w <= width_min[idx]))
            if not np.any(safe):
                break
            s = idx[safe]
            a_t[s], a_g[s] = b_t[safe], b_g[safe]
            top[s] -= 1
            done = top[s] < 0
            active[s[done]] = False  # no contact before t_max
        idx = np.nonzero(active)[0]
        if len(idx) == 0:
            break
        b_t, b_g = st_t[idx, top[idx]], st_g[idx, top[idx]]
        w = b_t - a_t[idx]
        # A narrow bracket with a hit at its right end: polish it.
        fin = (b_g <= 0) & (w <= width_min[idx])
        if np.any(fin):
            f = idx[fin]
            bracket[f] = np.stack([a_t[f], a_g[f], b_t[fin], b_g[fin]], axis=1)
            need_polish[f] = True
            active[f] = False
        split = ~fin
        s = idx[split]
        if len(s) == 0:
            continue
        # Long intervals near a graze: try the second-order (chord) bound before splitting.
        b_t, b_g = st_t[s, top[s]], st_g[s, top[s]]
        w = b_t - a_t[s]
        long = (b_g > 0) & (a_g[s] > 0) & (w * lip > 4.0 * (a_g[s] + b_g))
        if np.any(long):
            li = s[long]
            lb = oracle.interval_bound(rows[li], theta_e[li], a_t[li], b_t[long])
            ok = lb > 0.0
            if np.any(ok):
                pop = li[ok]
                a_t[pop], a_g[pop] = st_t[pop, top[pop]], st_g[pop, top[pop]]
                top[pop] -= 1
                active[pop[top[pop] < 0]] = False
                s = np.setdiff1d(s, pop)
                if len(s) == 0:
                    continue
        m_t = 0.5 * (a_t[s] + st_t[s, top[s]])
        m_g = oracle.g(rows[s], theta_e[s], m_t)
        top[s] += 1
        if np.any(top >= depth):
            raise RuntimeError("branch and bound stack overflow")
        st_t[s, top[s]] = m_t
        st_g[s, top[s]] = m_g
    # Illinois polish on the brackets [a, b], g(a) > 0 >= g(b), row by row until converged.
    idx = np.nonzero(need_polish)[0]
    at, ag, bt, bg = (bracket[idx, i].copy() for i in range(4))
    side = np.zeros(len(idx))
    live = np.arange(len(idx))
    for _ in range(100):
        if len(live) == 0:
            break
        a0, b0, ga, gb = at[live], bt[live], ag[live], bg[live]
        denom = ga - gb
        m = np.where(
            denom > 0, b0 + gb * (b0 - a0) / np.where(denom > 0, denom, 1.0), 0.5 * (a0 + b0)
        )
        m = np.clip(m, a0, b0)
        gm = oracle.g(rows[idx[live]], theta_e[idx[live]], m)
        left = gm > 0
        at[live] = np.where(left, m, a0)
        bt[live] = np.where(left, b0, m)
        ag[live] = np.where(left, gm, np.where(side[live] < 0, 0.5 * ga, ga))
        bg[live] = np.where(left, np.where(side[live] > 0, 0.5 * gb, gb), gm)
        side[live] = np.where(left, 1.0, -1.0)
        conv = (bt[live] - at[live] <= 1e-13 * (1.0 + bt[live])) | (gm == 0.0)
        live = live[~conv]
    result[idx] = bt
    return result


def brute_force_value(
    states,
    params,
    n_evader=96,
    n_poly=256,
    n_zoom=7,
    n_best=3,
    zoom_points=9,
):
    """Reference values of a batch of states.

    Args:
        states: (6,) or (B, 6).
        params: a ``GameParams``.
        n_evader: evader headings on the first grid.
        n_poly: headings of the polygon that samples the pursuer's region boundary.
        n_zoom: zoom levels (each divides the heading step by 4).
        n_best: local maxima of the first grid that are zoomed into.
        zoom_points: headings per zoom window.

    Returns:
        list of ``BruteForceResult`` (one per state).
    """
    states = np.atleast_2d(np.asarray(states, dtype=np.float64))
    nb = len(states)
    oracle = _Oracle(states, params, n_poly)
    t_max = np.array([_upper_time(s, params) for s in states])
    theta = np.linspace(-np.pi, np.pi, n_evader, endpoint=False)
    rows = np.repeat(np.arange(nb), n_evader)
    th = np.tile(theta, nb)
    times = first_hit_times(oracle, rows, th, t_max[rows]).reshape(nb, n_evader)
    for _ in range(8):
        missing = ~np.isfinite(times).all(axis=1)
        if not np.any(missing):
            break
        # Double the horizon of the states with an evader not caught yet, and redo those.
        t_max[missing] *= 2.0
        redo = np.nonzero(~np.isfinite(times.reshape(-1)))[0]
        times.reshape(-1)[redo] = first_hit_times(oracle, rows[redo], th[redo], t_max[rows[redo]])
    else:
        raise RuntimeError("some evader was never caught")
    n_eval = np.full(nb, n_evader)
    # Candidates: the n_best largest local maxima of the first grid (circular).
    cands = []
    for b in range(nb):
        tb = times[b]
        is_max = (tb >= np.roll(tb, 1)) & (tb >= np.roll(tb, -1))
        order = np.argsort(-np.where(is_max, tb, -np.inf))[:n_best]
        cands.append([(theta[j], tb[j]) for j in order if is_max[j]])
    best_val = times.max(axis=1)
    best_th = theta[times.argmax(axis=1)]
    step0 = 2 * np.pi / n_evader
    # Zoom all candidates of all states together.
    c_rows = np.array([b for b in range(nb) for _ in cands[b]])
    c_th = np.array([c[0] for b in range(nb) for c in cands[b]])
    c_val = np.array([c[1] for b in range(nb) for c in cands[b]])
    step = step0
    offs = np.linspace(-1.0, 1.0, zoom_points)
    for _ in range(n_zoom):
        q_th = (c_th[:, None] + step * offs[None, :]).reshape(-1)
        q_rows = np.repeat(c_rows, zoom_points)
        tq = first_hit_times(oracle, q_rows, q_th, t_max[q_rows]).reshape(-1, zoom_points)
        np.add.at(n_eval, c_rows, zoom_points)
        j = np.argmax(tq, axis=1)
        v = tq[np.arange(len(c_rows)), j]
        better = v > c_val
        c_val = np.where(better, v, c_val)
        c_th = np.where(better, q_th.reshape(-1, zoom_points)[np.arange(len(c_rows)), j], c_th)
        step /= 4.0
    for i, b in enumerate(c_rows):
        if c_val[i] > best_val[b]:
            best_val[b] = c_val[i]
            best_th[b] = c_th[i]
    return [
        BruteForceResult(float(best_val[b]), float(best_th[b]), int(n_eval[b])) for b in range(nb)
    ]
