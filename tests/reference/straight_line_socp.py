"""The earliest capture of an evader on a straight line, by convex programming (an oracle).

Against an evader that keeps the velocity ``w`` (``|w| <= v̄E``), the pursuer can be within ``r``
of the evader at time ``T`` iff the distance from ``xE + w T`` to the set of positions the capped
double integrator reaches at ``T`` is at most ``r``. The dynamics are linear and the bounds
(``|u| <= āP``, ``|v| <= v̄P``) convex, so that set is convex and the distance is a second-order
cone program. Over piecewise-constant thrust on ``n_steps`` equal steps, with the exact hold
discretisation (the velocity is linear within a step, so ``|v| <= v̄P`` at the nodes holds
throughout), every discrete trajectory is a continuous one: the program's distance is an upper
bound of the continuous one, and it converges as the steps shrink. The earliest capture time is
then found by a scan for the first feasible ``T`` and a bisection below it.

This is independent of the project's solvers (no bang-coast assumption, no shared code): it is
how the tests check :func:`baselines.intercept.first_reach` where bang-coast is exact (the cap
out of reach) and measure what bang-coast leaves on the table where the pursuer reaches its cap
(there a pursuer that keeps thrusting on its cap and turns does better). Needs cvxpy (the
``dev`` extra) with its bundled Clarabel solver; a few hundredths of a second per program.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from pe_env.params import GameParams

FloatArray = npt.NDArray[np.float64]


_PROGRAMS: dict[tuple[int, float, float], tuple] = {}


def _program(n_steps: int, params: GameParams) -> tuple:
    """The cone program for ``n_steps`` and the bounds, with the step, its square, the start and
    the target as parameters (built once, then re-solved with new values)."""
    import cvxpy as cp

    key = (n_steps, params.pursuer_max_accel, params.pursuer_max_speed)
    if key not in _PROGRAMS:
        h, h2 = cp.Parameter(nonneg=True), cp.Parameter(nonneg=True)
        start, velocity, target = cp.Parameter(2), cp.Parameter(2), cp.Parameter(2)
        u = cp.Variable((n_steps, 2))
        v = cp.Variable((n_steps + 1, 2))
        position = start + h * cp.sum(v[:-1], axis=0) + 0.5 * h2 * cp.sum(u, axis=0)
        constraints = [
            v[0] == velocity,
            v[1:] == v[:-1] + h * u,
            cp.norm(u, axis=1) <= params.pursuer_max_accel,
            cp.norm(v[1:], axis=1) <= params.pursuer_max_speed,
        ]
        problem = cp.Problem(cp.Minimize(cp.norm(position - target)), constraints)
        _PROGRAMS[key] = (problem, h, h2, start, velocity, target)
    return _PROGRAMS[key]


_SUPPORTS: dict[tuple[int, float, float], tuple] = {}


def support(
    velocity: npt.ArrayLike, direction: npt.ArrayLike, T: float, params: GameParams, n_steps: int
) -> float:
    """``max d·p(T)`` from the origin at ``velocity`` over piecewise-constant thrust on
    ``n_steps`` steps (a lower bound of the continuous support function, converging to it)."""
    import cvxpy as cp

    key = (n_steps, params.pursuer_max_accel, params.pursuer_max_speed)
    if key not in _SUPPORTS:
        h = cp.Parameter(nonneg=True)
        start, dh, dh2 = cp.Parameter(2), cp.Parameter(2), cp.Parameter(2)
        u = cp.Variable((n_steps, 2))
        v = cp.Variable((n_steps + 1, 2))
        # d·p(T) = (h d)·Σ v + (h² d / 2)·Σ u, the products given as parameters (DPP).
        objective = dh @ cp.sum(v[:-1], axis=0) + dh2 @ cp.sum(u, axis=0)
        constraints = [
            v[0] == start,
            v[1:] == v[:-1] + h * u,
            cp.norm(u, axis=1) <= params.pursuer_max_accel,
            cp.norm(v[1:], axis=1) <= params.pursuer_max_speed,
        ]
        _SUPPORTS[key] = (cp.Problem(cp.Maximize(objective), constraints), h, start, dh, dh2)
    problem, h, start, dh, dh2 = _SUPPORTS[key]
    step = T / n_steps
    d = np.asarray(direction, dtype=np.float64)
    h.value = step
    start.value = np.asarray(velocity, dtype=np.float64)
    dh.value, dh2.value = step * d, 0.5 * step * step * d
    problem.solve(solver="CLARABEL")
    if problem.status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"the cone program did not solve: {problem.status}")
    return float(problem.value)


def miss_distance(
    state: npt.ArrayLike, evader_velocity: npt.ArrayLike, T: float, params: GameParams, n_steps: int
) -> float:
    """The least distance at time ``T`` between the pursuer and the evader's line point, over
    piecewise-constant thrust on ``n_steps`` steps (an upper bound of the continuous one)."""
    x = np.asarray(state, dtype=np.float64)
    w = np.asarray(evader_velocity, dtype=np.float64)
    if T <= 0.0:
        return float(np.hypot(*(x[4:6] - x[0:2])))
    problem, h, h2, start, velocity, target = _program(n_steps, params)
    h.value, h2.value = T / n_steps, (T / n_steps) ** 2
    start.value, velocity.value, target.value = x[0:2], x[2:4], x[4:6] + w * T
    problem.solve(solver="CLARABEL")
    if problem.status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"the cone program did not solve: {problem.status}")
    return float(problem.value)


def earliest_capture(
    state: npt.ArrayLike,
    evader_velocity: npt.ArrayLike,
    params: GameParams,
    n_steps: int = 200,
    t_max: float = 30.0,
    scan: float = 0.05,
    tol: float = 1e-6,
) -> float:
    """The earliest ``T`` with :func:`miss_distance` ``<= params.capture_radius`` (``inf`` if none
    by ``t_max``): the first feasible time of a scan at ``scan`` seconds, then a bisection to
    ``tol`` between it and the last infeasible one. A scan can step over a window of feasibility
    narrower than ``scan``; an evader on a straight line slower than the pursuer's cap gives none
    (once reachable, it stays reachable)."""
    r = params.capture_radius
    x = np.asarray(state, dtype=np.float64)
    if np.hypot(*(x[4:6] - x[0:2])) <= r:
        return 0.0
    lo, hi = 0.0, math.inf
    t = scan
    while t <= t_max + 1e-12:
        if miss_distance(state, evader_velocity, t, params, n_steps) <= r:
            hi = t
            break
        lo, t = t, t + scan
    if math.isinf(hi):
        return math.inf
    return _bisect(
        lambda t: miss_distance(state, evader_velocity, t, params, n_steps) <= r, lo, hi, tol
    )


def _bisect(reach, lo: float, hi: float, tol: float) -> float:
    """The first time ``reach`` holds in ``(lo, hi]`` (it does at ``hi``, not at ``lo``), to
    ``tol``."""
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if reach(mid):
            hi = mid
        else:
            lo = mid
    return hi


def earliest_capture_near(
    state: npt.ArrayLike,
    evader_velocity: npt.ArrayLike,
    params: GameParams,
    n_steps: int,
    guess: float,
    halfwidth: float = 1e-3,
    scan: float = 0.1,
    tol: float = 1e-8,
) -> float:
    """:func:`earliest_capture` where an answer near ``guess`` is expected: a scan at ``scan``
    seconds from 0 to ``guess - halfwidth`` (a feasible time there is returned as found, bisected
    in its scan step), then a bisection in ``[guess - halfwidth, guess + halfwidth]`` (widened
    upwards until feasible). The scan steps over windows of feasibility narrower than ``scan``
    (a flyby seen edge-on)."""
    r = params.capture_radius

    def reach(t: float) -> bool:
        return miss_distance(state, evader_velocity, t, params, n_steps) <= r

    x = np.asarray(state, dtype=np.float64)
    if np.hypot(*(x[4:6] - x[0:2])) <= r:
        return 0.0
    lo = max(guess - halfwidth, 0.0)
    t = scan
    prev = 0.0
    while t < lo:
        if reach(t):
            lo, hi = prev, t
            break
        prev, t = t, t + scan
    else:
        hi = guess + halfwidth
        while not reach(hi):
            lo, hi = hi, hi + 2.0 * halfwidth
            halfwidth *= 2.0
        if reach(lo):  # the scan's last step holds the first feasible time
            lo = prev
    return _bisect(reach, lo, hi, tol)


def main() -> int:
    """Scenario II's Nash line at radius 0.01: the earliest capture at 100, 200 and 400 steps,
    beside bang-coast's."""
    import time
    import warnings

    from baselines.intercept import first_reach
    from baselines.nash import solve
    from pe_env.params import SCENARIOS

    sc = SCENARIOS["II"]
    x = sc.initial_state
    heading = float(solve(x, sc.params).evader_heading)
    w = sc.params.evader_max_speed * np.array([math.cos(heading), math.sin(heading)])
    with warnings.catch_warnings():  # below the side-step radius on purpose: the paper's game
        warnings.simplefilter("ignore", UserWarning)
        params = sc.params.replace(capture_radius=0.01)
    bang_coast = float(first_reach(x[None], w[None], sc.params)[0][0])
    print(f"Scenario II, the paper's Nash line (heading {heading:.6f} rad), radius 0.01")
    print(f"bang-coast (point capture, baselines.intercept.first_reach): {bang_coast:.5f} s")
    for n in (100, 200, 400):
        start = time.perf_counter()
        t = earliest_capture(x, w, params, n_steps=n, scan=0.1)
        print(f"cone program, {n} steps: {t:.5f} s ({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
