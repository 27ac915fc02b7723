"""Expert and heuristic policies for both roles, in the environments' action convention.

Every policy acts from the *raw* game state ``(xP, yP, vPx, vPy, xE, yE)``: a (6,) state gives a
(2,) action, an (N, 6) batch gives (N, 2) actions. Actions follow the environments' convention: a
vector in the unit disk, scaled by ``pursuer_max_accel`` (pursuer thrust) or ``evader_max_speed``
(evader velocity). They implement the :class:`pe_env.policy.Policy` protocol (``act`` and
``reset``), so any of them can serve as a role environment's ``opponent``, by object or by name:

==========================  ===============================  =====================================
name                        pursuer                          evader
==========================  ===============================  =====================================
``"paper_replanned"``                  :class:`NashPursuer` (ours)      :class:`NashEvader`
``"paper_open_loop"``        :class:`NashPursuerOpenLoop`     :class:`NashEvaderOpenLoop`
``"paper_published"``            :class:`PaperNashPursuer`        :class:`NashEvader`
``"paper_open_loop"``  :class:`NashPursuerOpenLoop`     :class:`NashEvaderOpenLoop`
``"pure_pursuit"``          :class:`PurePursuit`             --
``"pure_evasion"``          --                               :class:`PureEvasion`
==========================  ===============================  =====================================

The paper's strategies (eqs. (ops1) and (opst2)) are computed by :func:`baselines.nash.solve`,
with point capture by default (the paper's game; ``radius_aware=True`` plans at the game's capture
radius, about 5x slower: :func:`planning_params`).
Planned once at :meth:`reset` and then followed (full thrust along the planned heading until the
speed cap, then coast: "paper_open_loop", also named "paper_open_loop"), they are how the
paper's figures were made, and Nash vs Nash then ends at V(x0). Re-planned from the current state
at every step ("paper_published"), the paper's pursuer can settle behind the evader at matched
velocity and never capture (``docs/paper.md``, closed loop, item 2), so the "paper_replanned"
*pursuer* is this project's
:class:`NashPursuer`: the Nash plan at the first step, then the fastest interception of the
evader's observed course, which captures every evader of the closed-loop suite from Scenario I's
and II's initial states at radius 0.01 (not every one under Scenario I's bounds from random
states: ``docs/closed_loop.md``). Wherever :mod:`baselines.guarantee` proves capture by a time
``T`` against every evader, both Nash pursuers fly that law instead (``guarantee=True``).
The "paper_replanned" evader is the paper's, re-planned every step.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from baselines.guarantee import guaranteed_capture_time, guaranteed_thrust, side_step_direction
from baselines.intercept import first_reach
from baselines.nash import solve, time_to_cap_along
from pe_env.params import GameParams
from pe_env.policy import EvaderTracker, as_state_batch, require_dt

__all__ = [
    "GovernedNashPursuer",
    "NashEvader",
    "NashEvaderOpenLoop",
    "NashPursuer",
    "NashPursuerOpenLoop",
    "PaperNashPursuer",
    "PureEvasion",
    "PurePursuit",
    "SideStepEvader",
    "approach_speed_limit",
    "first_reach",
    "limit_norm",
    "planning_params",
]

FloatArray = npt.NDArray[np.float64]

# Relative tolerance (of the time v̄P/āP) under which the time left before the cap counts as zero.
_CAP_TIME_TOL = 1e-9


def _unit(vectors: FloatArray) -> FloatArray:
    """Row-wise unit vectors; zero rows stay zero (no direction to follow)."""
    norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, norm, out=np.zeros_like(vectors), where=norm > 0.0)


def limit_norm(vectors: FloatArray, limit: float) -> FloatArray:
    """``(..., 2)`` vectors scaled down to norm ``limit`` where longer (rounding above a speed
    bound, an estimate or a target velocity beyond it); shorter ones unchanged."""
    norm = np.hypot(vectors[..., 0], vectors[..., 1])
    return vectors * np.minimum(1.0, limit / np.maximum(norm, 1e-300))[..., None]


def heading_vector(heading: FloatArray) -> FloatArray:
    return np.stack([np.cos(heading), np.sin(heading)], axis=-1)


def unbatched(actions: FloatArray, single: bool) -> FloatArray:
    return actions[0] if single else actions


def planning_params(params: GameParams, radius_aware: bool) -> GameParams:
    """The bounds the Nash policies plan with: point capture (the paper's strategies, and the
    fast solver) unless ``radius_aware``; the game's capture radius still decides capture.

    :func:`baselines.nash.solve` honours ``capture_radius > 0`` (the pursuer's reachable region
    dilated by it) at about a fifth of the point-capture speed in a batch (``docs/solver.md``);
    for most states the two values differ by about ``r / (v̄P - v̄E)``.
    """
    return params if radius_aware else params.replace(capture_radius=0.0)


class _Stateless:
    """Base of the policies of this module: ``params``, ``dt`` and the planning bounds;
    ``reset`` does nothing (policies that keep a plan, :class:`_OpenLoop`, override it).

    ``radius_aware`` (Nash policies only): plan with ``solve`` at the game's capture radius
    instead of point capture (:func:`planning_params`).
    """

    role: str

    def __init__(
        self, params: GameParams, dt: float | None = None, radius_aware: bool = False
    ) -> None:
        self.params = params
        self.dt = dt
        self.radius_aware = bool(radius_aware)
        self.plan_params = planning_params(params, self.radius_aware)

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        """No plan to make."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params})"


def bang_coast_thrust(
    velocity: FloatArray, heading: FloatArray, params: GameParams, dt: float | None
) -> FloatArray:
    """Thrust (unit-disk action) that follows "full thrust along ``heading``, then coast".

    The time left before the cap along ``heading`` is eq. (tptp) from the current velocity. When it
    is at least ``dt`` the thrust is full; when it is zero the pursuer coasts; in the step that
    straddles it the thrust is scaled by ``t_cap / dt``, which ends the step with exactly the
    velocity of the plan (the free phase is linear in the thrust) and a position within
    ``pursuer_max_accel * dt**2 / 8`` of it. With ``dt=None`` that step gets full thrust.
    """
    t_cap = np.atleast_1d(time_to_cap_along(velocity, heading, params))
    if dt is None:
        tolerance = _CAP_TIME_TOL * params.pursuer_max_speed / params.pursuer_max_accel
        scale = (t_cap > tolerance).astype(np.float64)
    else:
        scale = np.clip(t_cap / dt, 0.0, 1.0)
    return heading_vector(heading) * scale[:, None]


class PaperNashPursuer(_Stateless):
    """The paper's pursuer strategy, re-planned from the current state at every call
    ("paper_published").

    Against an evader that does not follow the Nash line it can trail the evader at matched
    velocity without ever capturing (``docs/paper.md``, closed loop, item 2;
    ``docs/closed_loop.md``).

    Full thrust along ``theta_P*``; in case 2 full thrust until the plan has the pursuer at its top
    speed, then none (eq. (opst2): ``a_P* = 0`` when ``v_P = v̄_P``), the step that straddles the
    cap handled as in :func:`bang_coast_thrust` when ``dt`` (the env's control period) is given.
    """

    role = "pursuer"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        sol = solve(batch, self.plan_params)
        heading = np.atleast_1d(sol.pursuer_heading)
        thrust = heading_vector(heading)
        case2 = np.atleast_1d(sol.case) == 2
        if np.any(case2):
            thrust[case2] = bang_coast_thrust(
                batch[case2, 2:4], heading[case2], self.params, self.dt
            )
        return unbatched(thrust, single)


class NashEvader(_Stateless):
    """The paper's evader strategy, re-planned at every call: full speed along ``theta_E*``."""

    role = "evader"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        sol = solve(batch, self.plan_params)
        return unbatched(heading_vector(np.atleast_1d(sol.evader_heading)), single)


class _OpenLoop(_Stateless):
    """Plans with :func:`baselines.nash.solve` at :meth:`reset` and then follows the plan.

    ``reset(states, mask)`` (re)plans the rows where ``mask`` is true (all rows when ``mask`` is
    None); the batch size is fixed by the first ``reset``. Calling ``act`` before ``reset`` plans
    from the first states it sees.
    """

    def __init__(
        self, params: GameParams, dt: float | None = None, radius_aware: bool = False
    ) -> None:
        super().__init__(params, dt, radius_aware)
        self._heading: FloatArray | None = None

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        batch, _ = as_state_batch(states)
        if mask is None or self._heading is None or len(self._heading) != len(batch):
            self._heading = self._headings(batch)
        else:  # plan only the rows that start again
            rows = np.asarray(mask, dtype=bool).reshape(-1)
            if rows.any():
                self._heading[rows] = self._headings(batch[rows])

    def _headings(self, batch: FloatArray) -> FloatArray:
        sol = solve(batch, self.plan_params)
        heading = sol.pursuer_heading if self.role == "pursuer" else sol.evader_heading
        return np.array(heading, dtype=np.float64).reshape(len(batch))

    def _plan_for(self, batch: FloatArray) -> FloatArray:
        if self._heading is None or len(self._heading) != len(batch):
            self.reset(batch)
        assert self._heading is not None
        return self._heading


class NashPursuerOpenLoop(_OpenLoop):
    """The paper's pursuer as in its figures: the plan made at reset, flown open loop.

    Full thrust along the planned ``theta_P*`` until the pursuer reaches its top speed, then zero
    thrust (coast straight at the cap), eqs. (ops1)/(opst2) evaluated once at the initial state.
    Whether the cap is reached is read from the state (eq. (tptp) along the planned heading), so a
    pursuer that starts at its cap with the plan thrusting against its velocity first slows down,
    then coasts once it is back at the cap; see :func:`bang_coast_thrust` for the straddling step.
    """

    role = "pursuer"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        heading = self._plan_for(batch)
        return unbatched(bang_coast_thrust(batch[:, 2:4], heading, self.params, self.dt), single)


class NashEvaderOpenLoop(_OpenLoop):
    """The paper's evader as in its figures: full speed along the ``theta_E*`` planned at reset."""

    role = "evader"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        return unbatched(heading_vector(self._plan_for(batch)), single)


class PurePursuit(_Stateless):
    """Thrust always points at the evader's current position (the paper's comparison pursuer)."""

    role = "pursuer"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        return unbatched(_unit(batch[:, 4:6] - batch[:, 0:2]), single)


class PureEvasion(_Stateless):
    """Velocity always along the line from the pursuer to the evader (the paper's comparison)."""

    role = "evader"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        return unbatched(_unit(batch[:, 4:6] - batch[:, 0:2]), single)


class SideStepEvader(_Stateless):
    """Full speed away from where the pursuer would be after coasting for the horizon that
    threatens most ("side_step"; :func:`baselines.guarantee.side_step_direction`).

    It holds the margin :func:`baselines.guarantee.evasion_margin`: below the side-step radius
    ``v̄E²/(2 āP)`` (0.125 at the default bounds; the default radius, 0.2, is above it) no pursuer
    of this project captured it from any state measured, and the margin never fell below ``v̄E²/(2
    āP) - r`` (``docs/closed_loop.md``, "Below the side-step radius"); at or above that radius it
    gives no protection and the guarantee of :mod:`baselines.guarantee` captures it. Far from the
    pursuer it flees the pursuer's coasting position, much like pure evasion.
    """

    role = "evader"

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        return unbatched(side_step_direction(batch, self.params), single)


# ------------------------------------------------------------------------------------------------
# Intercepting the evader's observed line
# ------------------------------------------------------------------------------------------------


def approach_speed_limit(
    distance: FloatArray, params: GameParams, gain: float, braking: float = 0.5
) -> FloatArray:
    """The end-game governor's cap on the closing speed (m/s) at ``distance`` (m).

    A side-step of the evader at time-to-go ``τ`` opens a lateral miss ``v̄E τ`` that full thrust
    closes by ``āP τ²/2``: it is matched only when ``τ >= 2 v̄E/āP``. Closing at ``c <= gain ρ``
    keeps the time-to-go ``ρ / c`` at least ``1 / gain``; the brief's ``āP / (2 v̄E)`` is the
    gain that makes it ``2 v̄E/āP``. That line is flown with a braking demand of
    ``gain c``, so above ``c_k = āP / (2 gain)`` (half the thrust, the other half kept for the
    lateral corrections) the cap is the braking curve ``c² = c_k² + āP (ρ - ρ_k)``,
    ``ρ_k = c_k / gain``, that reaches the line with that braking.
    """
    half = braking * params.pursuer_max_accel
    c_k = half / gain
    rho_k = c_k / gain
    return np.where(
        distance <= rho_k,
        gain * distance,
        np.sqrt(c_k * c_k + 2.0 * half * np.maximum(distance - rho_k, 0.0)),
    )


class NashPursuer:
    """This project's re-planning pursuer ("paper_replanned"): the Nash plan at the start, then at
    every step the fastest interception of the line the evader is on (optionally with an
    approach-speed governor once the evader has turned; off by default, see below).

    At the first step of an episode (no evader motion seen yet) it thrusts along the paper's
    ``theta_P*`` (:func:`baselines.nash.solve`), the best plan against an evader that may commit
    to any line. From then on it estimates the evader's velocity ``w`` from its last two
    positions (an exponential average with time constant ``smoothing``, capped at ``v̄_E``) and
    flies the bang-coast trajectory that meets the point ``xE + w t`` first
    (:func:`first_reach`): the pursuer's best response to the evader's current course. Capture
    then needs no tie-break of the Nash value: the paper's re-planned pursuer hedges at every step
    against the evader's *best* line, and in the end game (``Γ(t)`` with a double root at
    ``t = 2 v̄E/āP``, ``docs/paper.md``, closed loop, item 2) that hedge has it trail the evader
    at matched velocity forever; this one commits to the line the evader is actually on, so against
    a straight line it captures at the line's intercept time (``<= V(x0)``), and an evader that
    turns only restarts the interception from the new state.

    **End-game governor** (``governor_gain`` finite; off by default because it did not capture
    more: measured in ``docs/closed_loop.md``). An evader that has once left its first observed
    course (the step's
    displacement differs from the first one by more than ``turn_tolerance * v̄E * dt``) may
    side-step again at the last moment: a pursuer that arrives at several m/s cannot follow a
    side-step ``v̄E τ`` made at time-to-go ``τ < 2 v̄E/āP`` (``āP τ²/2 < v̄E τ``) and passes by,
    then restarts a chase that costs about ``2 c/āP`` (``docs/closed_loop.md``). From the first
    such turn on (per row, until reset) the closing speed ``c`` toward the evader, relative to its
    last observed velocity ``w``, is capped by :func:`approach_speed_limit`; where the intercept
    would exceed the cap the pursuer instead steers its velocity to ``w + cap · (line of sight)``
    (null the line-of-sight rate, close at the cap), with the thrust that reaches it in one step
    projected onto the unit disk. An evader that has never turned (straight lines, the committed
    Nash line) never meets the governor, so against it the intercept is untouched. Measured
    against the re-planned Nash evader at radius 0.01 under Scenario I's bounds it does not
    restore capture (the evader rushes the pursuer, which lifts the closing speed above any cap
    faster than full braking can follow, and side-steps at the end), and it cost time elsewhere.

    **Guaranteed end game** (``guarantee``, on by default). Wherever
    :func:`baselines.guarantee.guaranteed_capture_time` ``T`` is finite, the pursuer flies the
    zero-effort-miss law of :mod:`baselines.guarantee` instead of everything above: capture by
    ``T`` against every evader, proved in continuous time (measured in the environment: no
    capture later than ``T(x0)`` from funnel states, ``tests/baselines/test_guarantee.py``). The
    set where ``T`` is finite is large when the capture radius is at least
    :func:`baselines.guarantee.side_step_radius` (``v̄E²/(2 āP)``) and the pursuer is not near
    its cap; below that radius it covers only the last ~``(v̄E - sqrt(v̄E² - 2 āP r))/āP``
    seconds of an approach (0.28 s in the default game, whose radius 0.1 is below 0.125).

    Why the intercept and not a hedge: hedging against every line of a cone about the observed
    course (the paper's max-min restricted to the cone) was tried and fails like the paper's
    (no capture of a straight-line evader, cone 30°, Scenario I), because the worst line of the
    cone is never the one the evader is on; ``docs/closed_loop.md`` has the measurements. The
    price of committing is exploitability by late turns (``baselines.exploit``).

    The policy keeps per-row memory (the last relative position and thrust, the velocity
    estimates, whether the evader has turned); ``reset(states, mask)`` forgets the rows of
    ``mask``, and a row whose evader jumps (a new episode without ``reset``) starts over. The
    velocity comes from :class:`pe_env.policy.EvaderTracker`: the same on raw states and on the
    canonical states of :func:`pe_env.core.state_from_observation`. It needs ``dt`` (a
    ``TypeError`` without it; the envs and the rollouts pass theirs).

    Args:
        params: the game's bounds.
        dt: the control period (seconds).
        smoothing: time constant of the velocity estimate (seconds); 0 uses the last step's
            displacement. 0.2 s measured best of {0, 0.05, 0.2, 0.5} against the closed-loop
            suite (random and re-planned Nash evaders).
        governor_gain: the governor's ``c / ρ`` (1/s) near the evader (the side-step bound is
            ``āP / (2 v̄E)``); ``inf`` (the default) switches the governor off.
        turn_tolerance: the change of the evader's velocity, as a fraction of ``v̄E``, that
            counts as a turn.
        braking: the share of the thrust the governor's braking curve assumes (the rest is
            left for lateral corrections).
        radius_aware: plan the first step with ``solve`` at the game's capture radius instead
            of point capture (:func:`planning_params`).
        guarantee: wherever :func:`baselines.guarantee.guaranteed_capture_time` is finite,
            fly :func:`baselines.guarantee.guaranteed_thrust` instead (capture by that time
            against every evader; see "Guaranteed end game" above). ``False`` leaves it out
            (the plan and the interception only); ``"after_turn"`` flies it only once the evader
            has left its first observed course (``turn_tolerance``), so that an evader on one
            line meets the interception alone.
    """

    role = "pursuer"

    def __init__(
        self,
        params: GameParams,
        dt: float | None = None,
        smoothing: float = 0.2,
        governor_gain: float = math.inf,
        turn_tolerance: float = 0.01,
        braking: float = 0.5,
        radius_aware: bool = False,
        guarantee: bool | str = True,
    ) -> None:
        if not (math.isfinite(smoothing) and smoothing >= 0.0):
            raise ValueError(f"smoothing must be a finite number of seconds >= 0, got {smoothing}")
        if not (governor_gain > 0.0):  # also rejects nan
            raise ValueError(
                f"governor_gain must be > 0 (1/s; inf: no governor), got {governor_gain}"
            )
        if not (math.isfinite(turn_tolerance) and turn_tolerance > 0.0):
            raise ValueError(f"turn_tolerance must be a finite number > 0, got {turn_tolerance}")
        self.params = params
        self.dt = require_dt(dt, type(self).__name__)
        self.radius_aware = bool(radius_aware)
        self.plan_params = planning_params(params, self.radius_aware)
        self.smoothing = float(smoothing)
        self.governor_gain = float(governor_gain)
        self.turn_tolerance = float(turn_tolerance)
        if not (0.0 < braking <= 1.0):
            raise ValueError(f"braking must be a share of the thrust in (0, 1], got {braking}")
        self.braking = float(braking)
        if guarantee not in (True, False, "after_turn"):
            raise ValueError(f"guarantee must be True, False or 'after_turn', got {guarantee!r}")
        self.guarantee = guarantee
        self._tracker = EvaderTracker(params, self.dt)
        self._course: FloatArray | None = None
        self._latest: FloatArray | None = None
        self._first: FloatArray | None = None
        self._turned: npt.NDArray[np.bool_] | None = None

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        batch, _ = as_state_batch(states)
        self._forget(len(batch), mask)

    def _forget(self, n: int, mask: npt.ArrayLike | None) -> None:
        if mask is None or self._course is None or len(self._course) != n:
            self._tracker.forget(n)
            self._course = np.full((n, 2), np.nan)
            self._latest = np.full((n, 2), np.nan)
            self._first = np.full((n, 2), np.nan)
            self._turned = np.zeros(n, dtype=bool)
        else:
            rows = np.asarray(mask, dtype=bool).reshape(-1)
            self._tracker.forget(n, rows)
            self._forget_course(rows)

    def _forget_course(self, rows: npt.NDArray[np.bool_]) -> None:
        """Forget the course estimate and the turn of ``rows`` (the tracker keeps its state)."""
        assert self._course is not None and self._latest is not None
        assert self._first is not None and self._turned is not None
        for memory in (self._course, self._latest, self._first):
            memory[rows] = np.nan
        self._turned[rows] = False

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        if self._course is None or len(self._course) != len(batch):
            self._forget(len(batch), None)
        assert self._course is not None and self._turned is not None
        assert self._latest is not None and self._first is not None
        p = self.params
        governor = math.isfinite(self.governor_gain)
        observed = self._tracker.observe(batch)
        fresh = np.isfinite(observed[:, 0])
        # A row whose evader jumped (a new episode without reset, or a moved state) starts over.
        jumped = ~fresh & np.isfinite(self._course[:, 0])
        if np.any(jumped):
            self._forget_course(jumped)
        first = fresh & ~np.isfinite(self._course[:, 0])
        gain = self.dt / (self.smoothing + self.dt)
        self._course[first] = observed[first]
        upd = fresh & ~first
        self._course[upd] += gain * (observed[upd] - self._course[upd])
        if governor or self.guarantee == "after_turn":  # the first and latest velocity, a turn
            self._first[first] = observed[first]
            self._latest[fresh] = observed[fresh]
            change = np.hypot(*(observed - self._first).T)
            self._turned |= fresh & (change > self.turn_tolerance * p.evader_max_speed)
        known = np.isfinite(self._course[:, 0])
        thrust = self._line_thrust(
            batch, known, limit_norm(self._course[known], p.evader_max_speed)
        )
        governed = np.flatnonzero(self._turned & known) if governor else ()
        if len(governed):
            thrust[governed] = self._govern(batch[governed], thrust[governed], governed)
        if self.guarantee:
            deadline = np.atleast_1d(guaranteed_capture_time(batch, p))
            sure = np.isfinite(deadline) & (deadline > 0.0)
            if self.guarantee == "after_turn":
                sure &= self._turned
            sure = np.flatnonzero(sure)
            if len(sure):
                thrust[sure] = guaranteed_thrust(batch[sure], p, deadline[sure])
        self._tracker.commanded(thrust)
        return unbatched(thrust, single)

    def _line_thrust(
        self, batch: FloatArray, known: npt.NDArray[np.bool_], course: FloatArray
    ) -> FloatArray:
        """The thrust of the plan: the paper's ``theta_P*`` where no course is known yet, else
        the bang-coast interception of the line ``course`` (the rows of ``known``)."""
        heading = np.zeros(len(batch))
        if np.any(~known):
            heading[~known] = np.atleast_1d(solve(batch[~known], self.plan_params).pursuer_heading)
        if np.any(known):
            _, heading[known] = first_reach(batch[known], course, self.params)
        return bang_coast_thrust(batch[:, 2:4], heading, self.params, self.dt)

    def _govern(self, x: FloatArray, thrust: FloatArray, rows: npt.NDArray[np.intp]) -> FloatArray:
        """Where the closing speed exceeds :func:`approach_speed_limit`, the thrust that steers
        the velocity to ``w + cap · (line of sight)`` (``w``: the last observed evader velocity)."""
        assert self._latest is not None and self.dt is not None
        p = self.params
        w = limit_norm(self._latest[rows], p.evader_max_speed)
        los = x[:, 4:6] - x[:, 0:2]
        distance = np.hypot(los[:, 0], los[:, 1])
        los = los / np.maximum(distance, 1e-300)[:, None]
        velocity = x[:, 2:4]
        closing = np.einsum("ij,ij->i", velocity - w, los)
        cap = approach_speed_limit(distance, p, self.governor_gain, self.braking)
        over = closing > cap
        wanted = limit_norm(w + cap[:, None] * los, p.pursuer_max_speed)
        steer = (wanted - velocity) / (p.pursuer_max_accel * self.dt)
        norm = np.hypot(steer[:, 0], steer[:, 1])
        steer /= np.maximum(1.0, norm)[:, None]
        return np.where(over[:, None], steer, thrust)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}({self.params}, dt={self.dt}, smoothing={self.smoothing}, "
            f"governor_gain={self.governor_gain:g}, turn_tolerance={self.turn_tolerance:g}, "
            f"guarantee={self.guarantee})"
        )


class GovernedNashPursuer(NashPursuer):
    """:class:`NashPursuer` with the end-game governor on ("paper_governed"), its gain at the
    side-step bound ``āP / (2 v̄E)`` unless given.

    The intercept of the observed course is what learned evaders exploit: a PPO evader trained
    against "paper_replanned" draws it into passes about 0.2 m wide at about 1 m/s, turns it round
    and repeats (at radius 0.1 it is not captured within 60 s from 63% of the
    evaluation states). With the closing speed capped once the evader has turned, the same
    evaders are captured from every state measured (PPO evaders trained against this pursuer
    reached 1.30-1.47 V, three seeds). It is the alternative, not the default: it is slower
    against pure evasion (1.33 V against 1.00) and against evaders that run, then turn back
    (the open-loop search of :mod:`baselines.exploit` finds up to 4.4 V against it, 2.7 V
    against "paper_replanned"), and under Scenario I's bounds at radius 0.1 it missed one of three
    re-planned Nash evaders that "paper_replanned" captures (``docs/closed_loop.md``, "A less
    exploitable pursuer").
    """

    def __init__(
        self,
        params: GameParams,
        dt: float | None = None,
        governor_gain: float | None = None,
        **kwargs: Any,
    ) -> None:
        if governor_gain is None:
            governor_gain = params.pursuer_max_accel / (2.0 * params.evader_max_speed)
        super().__init__(params, dt, governor_gain=governor_gain, **kwargs)
