"""Expert and heuristic policies for both roles, in the environments' action convention.

Every policy acts from the *raw* game state ``(xP, yP, vPx, vPy, xE, yE)``: a (6,) state gives a
(2,) action, an (N, 6) batch gives (N, 2) actions. Actions follow the environments' convention: a
vector in the unit disk, scaled by ``pursuer_max_accel`` (pursuer thrust) or ``evader_max_speed``
(evader velocity). They implement the :class:`pe_env.policy.Policy` protocol (``act`` and
``reset``), so any of them can serve as a role environment's ``opponent``, by object or by name:

========================  ===============================  =========================================
name                      pursuer                          evader
========================  ===============================  =========================================
``"nash"``                :class:`NashPursuer`             :class:`NashEvader`
``"nash_open_loop"``      :class:`NashPursuerOpenLoop`     :class:`NashEvaderOpenLoop`
``"pure_pursuit"``        :class:`PurePursuit`             --
``"pure_evasion"``        --                               :class:`PureEvasion`
========================  ===============================  =========================================

The Nash policies are the paper's strategies (eqs. (ops1) and (opst2)) computed by
:func:`baselines.nash.solve`: "nash" re-plans from the current state at every call, "nash_open_loop"
plans once at :meth:`reset` and then follows that plan (full thrust along the planned heading until
the speed cap, then coast), which is how the paper's figures were made.
"""

from __future__ import annotations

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


class NashPursuer(_Stateless):
    """The paper's pursuer strategy, re-planned from the current state at every call.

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
