"""Expert and heuristic policies for both roles, in the environments' action convention.

Every policy acts from the *raw* game state ``(xP, yP, vPx, vPy, xE, yE)``: a (6,) state gives a
(2,) action, an (N, 6) batch gives (N, 2) actions. Actions follow the environments' convention: a
vector in the unit disk, scaled by ``pursuer_max_accel`` (pursuer thrust) or ``evader_max_speed``
(evader velocity). They implement the :class:`pe_env.policy.Policy` protocol (``act`` and
``reset``), so any of them can serve as a role environment's ``opponent``, by object or by name:

==========================  ===============================  =====================================
name                        pursuer                          evader
==========================  ===============================  =====================================
``"nash"``                  :class:`NashPursuer` (ours)      :class:`NashEvader`
``"nash_open_loop"``        :class:`NashPursuerOpenLoop`     :class:`NashEvaderOpenLoop`
``"nash_paper"``            :class:`PaperNashPursuer`        :class:`NashEvader`
``"nash_paper_open_loop"``  :class:`NashPursuerOpenLoop`     :class:`NashEvaderOpenLoop`
``"pure_pursuit"``          :class:`PurePursuit`             --
``"pure_evasion"``          --                               :class:`PureEvasion`
==========================  ===============================  =====================================

The paper's strategies (eqs. (ops1) and (opst2)) are computed by :func:`baselines.nash.solve`.
Planned once at :meth:`reset` and then followed (full thrust along the planned heading until the
speed cap, then coast: "nash_open_loop", also named "nash_paper_open_loop"), they are how the
paper's figures were made, and Nash vs Nash then ends at V(x0). Re-planned from the current state
at every step ("nash_paper"), the paper's pursuer can settle behind the evader at matched
velocity and never capture (``PAPER_NOTES.md`` item 2), so the "nash" *pursuer* is this project's
:class:`NashPursuer`: the Nash plan at the first step, then the fastest interception of the
evader's observed course, which captures every evader of the closed-loop suite
(``docs/closed_loop.md``). The "nash" evader is the paper's, re-planned every step.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from baselines.nash import solve, time_to_max_speed
from pe_env.params import GameParams
from pe_env.policy import as_state_batch

__all__ = [
    "NashEvader",
    "NashEvaderOpenLoop",
    "NashPursuer",
    "NashPursuerOpenLoop",
    "PaperNashPursuer",
    "PureEvasion",
    "PurePursuit",
]

FloatArray = npt.NDArray[np.float64]

# Relative tolerance (of the time v̄P/āP) under which the time left before the cap counts as zero.
_CAP_TIME_TOL = 1e-9


def _unit(vectors: FloatArray) -> FloatArray:
    """Row-wise unit vectors; zero rows stay zero (no direction to follow)."""
    norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, norm, out=np.zeros_like(vectors), where=norm > 0.0)


def _heading_vector(heading: FloatArray) -> FloatArray:
    return np.stack([np.cos(heading), np.sin(heading)], axis=-1)


def _out(actions: FloatArray, single: bool) -> FloatArray:
    return actions[0] if single else actions


class _Stateless:
    """Base for policies that keep no plan: ``reset`` does nothing."""

    role: str

    def __init__(self, params: GameParams, dt: float | None = None) -> None:
        self.params = params
        self.dt = dt

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        """No plan to make."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params})"


def _bang_coast_thrust(
    velocity: FloatArray, heading: FloatArray, params: GameParams, dt: float | None
) -> FloatArray:
    """Thrust (unit-disk action) that follows "full thrust along ``heading``, then coast".

    The time left before the cap along ``heading`` is eq. (tptp) from the current velocity. When it
    is at least ``dt`` the thrust is full; when it is zero the pursuer coasts; in the step that
    straddles it the thrust is scaled by ``t_cap / dt``, which ends the step with exactly the
    velocity of the plan (the free phase is linear in the thrust) and a position within
    ``pursuer_max_accel * dt**2 / 8`` of it. With ``dt=None`` that step gets full thrust.
    """
    t_cap = np.atleast_1d(time_to_max_speed(velocity, heading, params))
    if dt is None:
        tolerance = _CAP_TIME_TOL * params.pursuer_max_speed / params.pursuer_max_accel
        scale = (t_cap > tolerance).astype(np.float64)
    else:
        scale = np.clip(t_cap / dt, 0.0, 1.0)
    return _heading_vector(heading) * scale[:, None]


class PaperNashPursuer(_Stateless):
    """The paper's pursuer strategy, re-planned from the current state at every call
    ("nash_paper").

    Against an evader that does not follow the Nash line it can trail the evader at matched
    velocity without ever capturing (``PAPER_NOTES.md`` item 2; ``docs/closed_loop.md``).

    Full thrust along ``theta_P*``; in case 2 full thrust until the plan has the pursuer at its top
    speed, then none (eq. (opst2): ``a_P* = 0`` when ``v_P = v̄_P``), the step that straddles the
    cap handled as in :func:`_bang_coast_thrust` when ``dt`` (the env's control period) is given.
    """

    role = "pursuer"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        sol = solve(batch, self.params)
        heading = np.atleast_1d(sol.pursuer_heading)
        thrust = _heading_vector(heading)
        case2 = np.atleast_1d(sol.case) == 2
        if np.any(case2):
            thrust[case2] = _bang_coast_thrust(
                batch[case2, 2:4], heading[case2], self.params, self.dt
            )
        return _out(thrust, single)


class NashEvader(_Stateless):
    """The paper's evader strategy, re-planned at every call: full speed along ``theta_E*``."""

    role = "evader"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        sol = solve(batch, self.params)
        return _out(_heading_vector(np.atleast_1d(sol.evader_heading)), single)


class _OpenLoop:
    """Plans with :func:`baselines.nash.solve` at :meth:`reset` and then follows the plan.

    ``reset(states, mask)`` (re)plans the rows where ``mask`` is true (all rows when ``mask`` is
    None); the batch size is fixed by the first ``reset``. Calling ``act`` before ``reset`` plans
    from the first states it sees.
    """

    role: str

    def __init__(self, params: GameParams, dt: float | None = None) -> None:
        self.params = params
        self.dt = dt
        self._heading: FloatArray | None = None

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        batch, _ = as_state_batch(states)
        sol = solve(batch, self.params)
        heading = np.atleast_1d(
            sol.pursuer_heading if self.role == "pursuer" else sol.evader_heading
        )
        if mask is None or self._heading is None or len(self._heading) != len(batch):
            self._heading = heading.copy()
        else:
            rows = np.asarray(mask, dtype=bool).reshape(-1)
            self._heading[rows] = heading[rows]

    def _plan_for(self, batch: FloatArray) -> FloatArray:
        if self._heading is None or len(self._heading) != len(batch):
            self.reset(batch)
        assert self._heading is not None
        return self._heading

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params})"


class NashPursuerOpenLoop(_OpenLoop):
    """The paper's pursuer as in its figures: the plan made at reset, flown open loop.

    Full thrust along the planned ``theta_P*`` until the pursuer reaches its top speed, then zero
    thrust (coast straight at the cap), eqs. (ops1)/(opst2) evaluated once at the initial state.
    Whether the cap is reached is read from the state (eq. (tptp) along the planned heading), so a
    pursuer that starts at its cap with the plan thrusting against its velocity first slows down,
    then coasts once it is back at the cap; see :func:`_bang_coast_thrust` for the straddling step.
    """

    role = "pursuer"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        heading = self._plan_for(batch)
        return _out(_bang_coast_thrust(batch[:, 2:4], heading, self.params, self.dt), single)


class NashEvaderOpenLoop(_OpenLoop):
    """The paper's evader as in its figures: full speed along the ``theta_E*`` planned at reset."""

    role = "evader"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        return _out(_heading_vector(self._plan_for(batch)), single)


class PurePursuit(_Stateless):
    """Thrust always points at the evader's current position (the paper's comparison pursuer)."""

    role = "pursuer"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        return _out(_unit(batch[:, 4:6] - batch[:, 0:2]), single)


class PureEvasion(_Stateless):
    """Velocity always along the line from the pursuer to the evader (the paper's comparison)."""

    role = "evader"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        return _out(_unit(batch[:, 4:6] - batch[:, 0:2]), single)


# ------------------------------------------------------------------------------------------------
# Intercepting the evader's observed line
# ------------------------------------------------------------------------------------------------

# Samples of the first-contact search in time, and bisection steps after the first sign change.
_N_TIME = 160
_N_GEOM = 64
_N_BISECT = 40
_GRID_BLOCK = 24


def first_reach(states: FloatArray, evader_velocity: FloatArray, params: GameParams):
    """Earliest interception of an evader that keeps a given velocity, and the thrust heading.

    The pursuer's reachable region at time ``t`` is star-shaped about ``c(t) = xP + vP t``, its
    boundary in the direction θ at distance ``ā_P (m t - m²/2)``, ``m = min(t, t_θ)`` (eqs. (pt),
    (op'), (tptp); the region :func:`baselines.nash.solve` uses). The evader's point
    ``p(t) = xE + w t`` is reachable at ``t`` iff ``|p - c| <= ā_P (m t - m²/2)`` along
    ``θ = angle(p - c)``; the first such ``t`` is found on a grid of :data:`_N_TIME` times up to a
    bound on the answer and refined by bisection, and the trajectory that meets it is "full thrust
    along θ until the cap, then coast".

    Args:
        states: (N, 6) raw states.
        evader_velocity: (N, 2) evader velocities, ``|w| < v̄_P``.
        params: the game's bounds.

    Returns:
        ``(time, heading)``, each (N,): seconds (0 where already within the capture radius) and
        the thrust heading (rad).
    """
    a, vmax = params.pursuer_max_accel, params.pursuer_max_speed
    d0 = states[:, 4:6] - states[:, 0:2]
    vp = states[:, 2:4]
    rel = evader_velocity - vp
    dist = np.hypot(d0[:, 0], d0[:, 1])
    speed = np.minimum(np.hypot(evader_velocity[:, 0], evader_velocity[:, 1]), vmax)
    # Reaching the cap takes at most 2 v̄P / āP (from -v̄P); after that the pursuer closes on any
    # straight line at v̄P - |w| at least, having lost at most that time's travel.
    horizon = 2.0 * vmax / a + (dist + 2.0 * (vmax + speed) * vmax / a) / (vmax - speed)

    def gap(t, rows=slice(None)):
        q = d0[rows, None, :] + rel[rows, None, :] * t[..., None]
        heading = np.arctan2(q[..., 1], q[..., 0])
        t_cap = np.asarray(time_to_max_speed(vp[rows, None, :], heading, params))
        m = np.minimum(t, t_cap)
        return a * (m * t - 0.5 * m * m) - np.hypot(q[..., 0], q[..., 1]), heading

    # Uniform in t and geometric (relative spacing ~11%), so that a short window of contact is
    # found both far ahead and just before the end.
    grid = np.union1d(np.linspace(0.0, 1.0, _N_TIME + 1)[1:], np.geomspace(1e-3, 1.0, _N_GEOM))
    n = len(states)
    lo = np.zeros(n)
    hi = horizon.copy()
    todo = np.arange(n)
    for start in range(0, len(grid), _GRID_BLOCK):
        cols = grid[max(0, start - 1) : start + _GRID_BLOCK]
        times = horizon[todo, None] * cols
        inside = gap(times, todo)[0] >= 0.0
        inside[:, 0] &= start == 0  # the first column overlaps the previous block
        first = np.argmax(inside, axis=1)
        some = inside[np.arange(len(todo)), first]
        rows = todo[some]
        hi[rows] = times[some, first[some]]
        lo[rows] = np.where(first[some] > 0, times[some, first[some] - 1], 0.0)
        todo = todo[~some]
        if len(todo) == 0:
            break
    for _ in range(_N_BISECT):
        mid = 0.5 * (lo + hi)
        inside = gap(mid[:, None])[0][:, 0] >= 0.0
        hi = np.where(inside, mid, hi)
        lo = np.where(inside, lo, mid)
    heading = gap(hi[:, None])[1][:, 0]
    caught = dist <= params.capture_radius
    return np.where(caught, 0.0, hi), heading


class NashPursuer:
    """This project's re-planning pursuer ("nash"): the Nash plan at the start, then at every
    step the fastest interception of the line the evader is on.

    At the first step of an episode (no evader motion seen yet) it thrusts along the paper's
    ``theta_P*`` (:func:`baselines.nash.solve`), the best plan against an evader that may commit
    to any line. From then on it estimates the evader's velocity ``w`` from its last two
    positions (an exponential average with time constant ``smoothing``, capped at ``v̄_E``) and
    flies the bang-coast trajectory that meets the point ``xE + w t`` first
    (:func:`first_reach`): the pursuer's best response to the evader's current course. Capture
    then needs no tie-break of the Nash value: the paper's re-planned pursuer hedges at every step
    against the evader's *best* line, and in the end game (``Γ(t)`` with a double root at
    ``t = 2 v̄E/āP``, ``PAPER_NOTES.md`` item 2) that hedge has it trail the evader at matched
    velocity forever; this one commits to the line the evader is actually on, so against a
    straight line it captures at the line's intercept time (``<= V(x0)``), and an evader that
    turns only restarts the interception from the new state.

    Why the intercept and not a hedge: hedging against every line of a cone about the observed
    course (the paper's max-min restricted to the cone) was tried and fails like the paper's
    (no capture of a straight-line evader, cone 30°, Scenario I), because the worst line of the
    cone is never the one the evader is on; ``docs/closed_loop.md`` has the measurements. The
    price of committing is exploitability by late turns: an evader that runs one way and turns
    when the pursuer is committed gains up to ~2.7 V(x0) in Scenario I (``baselines.exploit``).

    The policy keeps per-row memory (the last evader position and the velocity estimate);
    ``reset(states, mask)`` forgets the rows of ``mask``. It needs ``dt`` (the envs and the
    rollouts pass it); without ``dt`` it is the paper's pursuer re-planned every step.

    Args:
        params: the game's bounds.
        dt: the control period (seconds).
        smoothing: time constant of the velocity estimate (seconds); 0 uses the last step's
            displacement. 0.2 s measured best of {0, 0.05, 0.2, 0.5} against the closed-loop
            suite (random and re-planned Nash evaders).
    """

    role = "pursuer"

    def __init__(self, params: GameParams, dt: float | None = None, smoothing: float = 0.2) -> None:
        if not (math.isfinite(smoothing) and smoothing >= 0.0):
            raise ValueError(f"smoothing must be a finite number of seconds >= 0, got {smoothing}")
        self.params = params
        self.dt = dt
        self.smoothing = float(smoothing)
        self._last: FloatArray | None = None
        self._course: FloatArray | None = None

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        batch, _ = as_state_batch(states)
        if mask is None or self._last is None or len(self._last) != len(batch):
            self._last = np.full((len(batch), 2), np.nan)
            self._course = np.full((len(batch), 2), np.nan)
        else:
            rows = np.asarray(mask, dtype=bool).reshape(-1)
            self._last[rows] = np.nan
            self._course[rows] = np.nan

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        if self._last is None or len(self._last) != len(batch):
            self.reset(batch)
        assert self._last is not None and self._course is not None
        if self.dt is not None:
            observed = (batch[:, 4:6] - self._last) / self.dt
            fresh = np.isfinite(observed[:, 0])
            first = fresh & ~np.isfinite(self._course[:, 0])
            gain = self.dt / (self.smoothing + self.dt)
            self._course[first] = observed[first]
            upd = fresh & ~first
            self._course[upd] += gain * (observed[upd] - self._course[upd])
        known = np.isfinite(self._course[:, 0])
        heading = np.zeros(len(batch))
        if np.any(~known):
            heading[~known] = np.atleast_1d(solve(batch[~known], self.params).pursuer_heading)
        if np.any(known):
            w = self._course[known]
            speed = np.hypot(w[:, 0], w[:, 1])
            scale = np.minimum(1.0, self.params.evader_max_speed / np.maximum(speed, 1e-300))
            _, heading[known] = first_reach(batch[known], w * scale[:, None], self.params)
        self._last = batch[:, 4:6].copy()
        return _out(_bang_coast_thrust(batch[:, 2:4], heading, self.params, self.dt), single)

    def __repr__(self) -> str:
        return f"NashPursuer({self.params}, dt={self.dt}, smoothing={self.smoothing})"
