"""The episode as pure functions over a spec, in the manner of Gymnasium's functional envs.

Every environment of the package is a thin layer over this module: the PettingZoo parallel env
(and its AEC view) over one game in Python floats, the Gymnasium role envs over the parallel
env, and the batched engine of the vector envs (:class:`pe_env.vector_env.GameBatch`) over
``(N,)`` arrays. The rules of an episode are written here once:

* :class:`EpisodeSpec`: everything fixed for an episode (the game's bounds, ``dt``, the time
  limit, the observation bound, the reward's bonus and shaping), validated once
  (:meth:`EpisodeSpec.make`, whose keywords are the environments').
* :class:`GameState`: the state of one game (Python scalars) or of a batch (arrays with a
  leading axis): the raw state ``(xP, yP, vPx, vPy, xE, yE)``, the steps played, the episode
  time, the running sum of the time charged, the last step's charge, the shaping potential,
  the capture time (NaN before capture) and whether the step into it ended in capture.
* :func:`start` (an episode's first state), :func:`advance` (the bookkeeping of one step after
  the physics), :func:`reward` (the pursuer's; the evader's is its negation), :func:`terminated`,
  :func:`truncated`, :func:`observation` and :func:`info` / :func:`infos` / :func:`batch_info`:
  elementwise, so the same function serves one game and a batch and gives the same bits.

The physics of a step is :func:`pe_env.core.transition` (a batch) or
:func:`pe_env.core.transition_one` (one game, the same bits), over :func:`pe_env.dynamics.step`.
:class:`PursuitEvasionFunctional` puts the pieces together as a Gymnasium ``FuncEnv``
(``initial``, ``transition``, ``observation``, ``reward``, ``terminal``, ``state_info`` over a
params object, here an :class:`EpisodeSpec`) on batches of games.

Rewards: each step charges the pursuer the game time it lasted (``-elapsed``; the last step of
an episode charges ``time - clock``, so that the rewards summed in order give exactly minus the
episode time), plus ``capture_bonus`` on the capture step, plus, with a potential ``Φ``,
``shaping_gamma * Φ(s') - Φ(s)`` with ``Φ = 0`` at capture.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from pe_env import core
from pe_env.params import SCENARIOS, GameParams, Scenario

try:  # Gymnasium's functional API (experimental in 1.x)
    from gymnasium.experimental.functional import FuncEnv
except ImportError:  # pragma: no cover - a Gymnasium without it
    FuncEnv = object  # type: ignore[assignment,misc]

__all__ = [
    "EpisodeSpec",
    "GameState",
    "PursuitEvasionFunctional",
    "SpecFields",
    "advance",
    "batch_info",
    "info",
    "infos",
    "observation",
    "restart_rows",
    "reward",
    "scenario_named",
    "start",
    "terminated",
    "truncated",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def _is_real(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def scenario_named(scenario: str | Scenario) -> Scenario:
    """A :class:`pe_env.params.Scenario` from itself or its name in ``SCENARIOS``."""
    if isinstance(scenario, Scenario):
        return scenario
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}: choose one of {sorted(SCENARIOS)}")
    return SCENARIOS[scenario]


@dataclass(frozen=True)
class EpisodeSpec:
    """What is fixed for an episode: build it with :meth:`make`, which validates.

    Attributes:
        params: the game's bounds and capture radius (a scenario's bounds with the given radius
            when ``scenario`` is set).
        scenario: the scenario whose initial state starts every episode, or None (random starts).
        dt: the control period (s); max_time: the time limit (s).
        max_steps: steps after which an uncaptured episode is truncated (``ceil(max_time/dt)``);
            horizon: ``max_steps * dt``.
        initial_distance: ``(low, high)`` range of the random starts' distance.
        max_distance: the observation's bound on ``|dx|, |dy|`` (no episode can exceed it).
        capture_bonus: added to the pursuer's reward on the capture step.
        reward_shaping: a potential ``Φ`` of raw states, or None; shaping_gamma: its ``γ``.
    """

    params: GameParams
    scenario: Scenario | None
    dt: float
    max_time: float
    max_steps: int
    horizon: float
    initial_distance: tuple[float, float]
    max_distance: float
    capture_bonus: float
    reward_shaping: Callable[..., Any] | None
    shaping_gamma: float

    @classmethod
    def make(
        cls,
        params: GameParams | None = None,
        *,
        scenario: str | Scenario | None = None,
        dt: float = 0.01,
        max_time: float = 60.0,
        initial_distance: tuple[float, float] = core.DEFAULT_INITIAL_DISTANCE,
        max_distance: float | None = None,
        capture_bonus: float = 0.0,
        reward_shaping: Callable[..., Any] | None = None,
        shaping_gamma: float = 1.0,
    ) -> EpisodeSpec:
        """The spec of the environments' keywords (the same names and defaults), or
        ``ValueError`` / ``TypeError`` naming the bad one."""
        if params is None:
            params = GameParams()
        if not isinstance(params, GameParams):
            raise TypeError(f"params must be a pe_env.GameParams, got {params!r}")
        chosen = None if scenario is None else scenario_named(scenario)
        if chosen is not None:
            params = chosen.params.replace(capture_radius=params.capture_radius)
        core.check_playable(params)
        for name, value in (("dt", dt), ("max_time", max_time)):
            if not (_is_real(value) and np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        core.check_dt(dt, params)
        low, high = np.asarray(initial_distance, dtype=np.float64).reshape(2)
        if not (np.isfinite(high) and params.capture_radius < low <= high):
            raise ValueError(
                f"initial_distance must be (low, high) with capture_radius "
                f"({params.capture_radius}) < low <= high, got {initial_distance!r}"
            )
        if not (_is_real(capture_bonus) and np.isfinite(capture_bonus)):
            raise ValueError(f"capture_bonus must be finite, got {capture_bonus!r}")
        if reward_shaping is not None and not callable(reward_shaping):
            raise TypeError(
                f"reward_shaping must be a callable Φ(state) or None, got {reward_shaping!r}"
            )
        if not (_is_real(shaping_gamma) and 0.0 < shaping_gamma <= 1.0):
            raise ValueError(f"shaping_gamma must be in (0, 1], got {shaping_gamma!r}")
        max_steps = core.horizon_steps(float(dt), float(max_time))
        horizon = max_steps * float(dt)
        farthest_start = float(high)
        if chosen is not None:
            start_state = chosen.initial_state
            farthest_start = max(
                farthest_start, float(np.hypot(*(start_state[4:6] - start_state[0:2])))
            )
        default_bound = core.default_max_distance(params, horizon, farthest_start)
        if max_distance is None:
            max_distance = default_bound
        elif not (_is_real(max_distance) and default_bound <= max_distance < np.inf):
            raise ValueError(
                f"max_distance must be at least {default_bound:.6g} (the farthest the default "
                f"initial states can drift apart by the time limit), got {max_distance!r}"
            )
        return cls(
            params=params,
            scenario=chosen,
            dt=float(dt),
            max_time=float(max_time),
            max_steps=max_steps,
            horizon=horizon,
            initial_distance=(float(low), float(high)),
            max_distance=float(max_distance),
            capture_bonus=float(capture_bonus),
            reward_shaping=reward_shaping,
            shaping_gamma=float(shaping_gamma),
        )

    def observation_space(self) -> spaces.Box:
        """``Box`` of one observation ``(dx, dy, vPx, vPy)``, float32: ``|dx|, |dy| <=
        max_distance`` and ``|vPx|, |vPy| <= v̄P`` (:func:`pe_env.core.observation_bounds`)."""
        low, high = core.observation_bounds(self.params, self.max_distance)
        return spaces.Box(low, high, dtype=np.float32)

    @staticmethod
    def action_space() -> spaces.Box:
        """``Box(-1, 1, (2,), float32)``: either agent's action (longer vectors are projected
        onto the unit disk, then scaled by ``āP`` or ``v̄E``)."""
        return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)


def _spec_field(name: str) -> property:
    return property(lambda self: getattr(self.spec, name), doc=f"``spec.{name}`` (read-only).")


class SpecFields:
    """The fields of an environment's :class:`EpisodeSpec` (``self.spec``) as read-only
    attributes: ``scenario``, ``dt``, ``max_time``, ``max_steps``, ``horizon``,
    ``initial_distance``, ``max_distance``, ``capture_bonus``, ``reward_shaping`` and
    ``shaping_gamma``."""

    spec: EpisodeSpec
    scenario = _spec_field("scenario")
    dt = _spec_field("dt")
    max_time = _spec_field("max_time")
    max_steps = _spec_field("max_steps")
    horizon = _spec_field("horizon")
    initial_distance = _spec_field("initial_distance")
    max_distance = _spec_field("max_distance")
    capture_bonus = _spec_field("capture_bonus")
    reward_shaping = _spec_field("reward_shaping")
    shaping_gamma = _spec_field("shaping_gamma")


class GameState(NamedTuple):
    """One game (Python scalars, ``state`` a :data:`pe_env.core.State` tuple) or a batch
    (arrays with a leading axis ``N``, ``state`` ``(N, 6)``)."""

    state: Any
    """The raw state ``(xP, yP, vPx, vPy, xE, yE)``."""
    steps: Any
    """Steps played in the episode (int)."""
    time: Any
    """Episode time: ``steps * dt``, or the capture time once captured."""
    clock: Any
    """The running sum of the steps' charges (:func:`pe_env.core.step_cost`)."""
    charge: Any
    """The time the step into this state charged (0 at the start)."""
    potential: Any
    """``Φ`` of the state (0 without shaping and at capture)."""
    capture_time: Any
    """The capture time, NaN before capture."""
    captured: Any
    """Whether the step into this state ended in capture (False at the start)."""


def start(states: Any, potential: Any = 0.0) -> GameState:
    """The first :class:`GameState` of an episode from ``states`` (a :data:`pe_env.core.State`
    tuple, or ``(N, 6)`` for a batch) and their potentials."""
    if isinstance(states, tuple):
        return GameState(states, 0, 0.0, 0.0, 0.0, float(potential), math.nan, False)
    states = np.asarray(states, dtype=np.float64)
    n = len(states)
    return GameState(
        states.copy(),
        np.zeros(n, dtype=np.int64),
        np.zeros(n),
        np.zeros(n),
        np.zeros(n),
        np.broadcast_to(np.asarray(potential, dtype=np.float64), (n,)).copy(),
        np.full(n, np.nan),
        np.zeros(n, dtype=bool),
    )


def restart_rows(
    game: GameState, rows: npt.ArrayLike, states: FloatArray, potentials: FloatArray
) -> None:
    """Start new episodes in ``rows`` of a batch, in place (the batched :func:`start`)."""
    game.state[rows] = states
    game.steps[rows] = 0
    game.time[rows] = 0.0
    game.clock[rows] = 0.0
    game.charge[rows] = 0.0
    game.potential[rows] = potentials
    game.capture_time[rows] = np.nan
    game.captured[rows] = False


def advance(
    game: GameState,
    next_state: Any,
    captured: Any,
    elapsed: Any,
    spec: EpisodeSpec,
    next_potential: Any = 0.0,
) -> GameState:
    """The :class:`GameState` after one step whose physics gave ``(next_state, captured,
    elapsed)`` (:func:`pe_env.core.transition` or :func:`pe_env.core.transition_one`).
    ``next_potential``: ``Φ(next_state)`` with shaping (set to 0 here at capture)."""
    steps = game.steps + 1
    shaped = spec.reward_shaping is not None
    time = core.episode_time(steps, elapsed, captured, spec.dt)
    ended = captured | core.is_truncated(steps, captured, spec.max_steps)
    charge = core.step_cost(time, game.clock, elapsed, ended)
    if isinstance(captured, np.ndarray):
        capture_time = game.capture_time
        if captured.any():
            rows = captured.nonzero()[0]
            capture_time = capture_time.copy()
            capture_time[rows] = time[rows]
        potential = np.where(captured, 0.0, next_potential) if shaped else game.potential
    else:
        time = float(time)
        charge = float(charge)
        capture_time = time if captured else game.capture_time
        potential = (0.0 if captured else float(next_potential)) if shaped else 0.0
    return GameState(
        next_state, steps, time, game.clock + charge, charge, potential, capture_time, captured
    )


def reward(game: GameState, next_game: GameState, spec: EpisodeSpec) -> Any:
    """The pursuer's reward for the step from ``game`` to ``next_game`` (the evader's is its
    negation): minus the step's charge, the bonus on capture, the shaping term."""
    value = core.pursuer_reward(next_game.charge, next_game.captured, spec.capture_bonus)
    if spec.reward_shaping is not None:
        value = value + core.shaping_reward(game.potential, next_game.potential, spec.shaping_gamma)
    return value


def terminated(game: GameState) -> Any:
    """Whether the episode ended in capture at this state."""
    return game.captured


def truncated(game: GameState, spec: EpisodeSpec) -> Any:
    """Whether the episode ends by the time limit at this state."""
    return core.is_truncated(game.steps, game.captured, spec.max_steps)


def observation(game: GameState, low: Any, high: Any) -> Any:
    """The observation ``(dx, dy, vPx, vPy)`` as float32, clipped to ``[low, high]``
    (:func:`pe_env.core.observe_clipped`): (4,) for one game, (N, 4) for a batch."""
    return core.observe_clipped(game.state, low, high)


def _info(time: float, capture_time: float) -> dict[str, Any]:
    seen = capture_time == capture_time  # not NaN
    return {"time": time, "captured": seen, "capture_time": capture_time if seen else None}


def info(game: GameState) -> dict[str, Any]:
    """One game's info: ``time`` (float), ``captured`` (bool) and ``capture_time`` (the float
    once captured, else None)."""
    return _info(game.time, game.capture_time)


def infos(game: GameState, rows: npt.ArrayLike | None = None) -> list[dict[str, Any]]:
    """:func:`info` of each game of a batch (of ``rows``, all if None)."""
    index = slice(None) if rows is None else rows
    time = game.time[index].tolist()
    capture_time = game.capture_time[index].tolist()
    return [_info(t, c) for t, c in zip(time, capture_time, strict=True)]


def batch_info(game: GameState) -> dict[str, Any]:
    """A batch's infos as arrays (Gymnasium's vector convention): ``time`` (float64),
    ``captured`` (bool) and ``capture_time`` (float64, NaN before capture), copies."""
    return {
        "time": np.array(game.time, dtype=np.float64),
        "captured": ~np.isnan(game.capture_time),
        "capture_time": game.capture_time.copy(),
    }


class PursuitEvasionFunctional(FuncEnv):
    """The game of :mod:`pe_env.game` as a Gymnasium ``FuncEnv`` over batches of games.

    The state is a batched :class:`GameState` of ``num_games`` games (the constructor's option,
    default 1), the params an :class:`EpisodeSpec` (``get_default_params(**keywords)`` is
    :meth:`EpisodeSpec.make`), an action the pair ``(pursuer (N, 2), evader (N, 2))`` of
    unit-disk actions, ``rng`` a ``numpy.random.Generator`` (used by :meth:`initial` only: the
    game is deterministic). The rewards are the pursuer's. Also :meth:`truncation`, the time
    limit, which ``FuncEnv`` does not have.

    Example::

        fenv = PursuitEvasionFunctional({"num_games": 8})
        spec = fenv.get_default_params(dt=0.05)
        state = fenv.initial(np.random.default_rng(0), spec)
        act = (np.ones((8, 2)), np.zeros((8, 2)))
        next_state = fenv.transition(state, act, None, spec)
        r = fenv.reward(state, act, next_state, None, spec)
    """

    num_games: int = 1

    def __init__(self, options: dict[str, Any] | None = None) -> None:
        super().__init__(options)
        if not (isinstance(self.num_games, int) and self.num_games >= 1):
            raise ValueError(f"num_games must be a positive int, got {self.num_games!r}")
        self.observation_space = self.default_params.observation_space()
        self.action_space = EpisodeSpec.action_space()

    def get_default_params(self, **kwargs: Any) -> EpisodeSpec:
        return EpisodeSpec.make(**kwargs)

    def _spec(self, params: EpisodeSpec | None) -> EpisodeSpec:
        return self.default_params if params is None else params

    def _potentials(self, states: FloatArray, spec: EpisodeSpec) -> Any:
        if spec.reward_shaping is None:
            return 0.0
        return np.asarray(spec.reward_shaping(states), dtype=np.float64).reshape(len(states))

    def initial(self, rng: Any, params: EpisodeSpec | None = None) -> GameState:
        """``num_games`` first states: the scenario's start, else draws from ``rng``
        (:func:`pe_env.core.sample_initial_states`)."""
        spec = self._spec(params)
        if spec.scenario is not None:
            states = np.tile(spec.scenario.initial_state, (self.num_games, 1))
        else:
            states = core.sample_initial_states(
                rng, spec.params, self.num_games, spec.initial_distance
            )
        return start(states, self._potentials(states, spec))

    def transition(
        self, state: GameState, action: Any, rng: Any = None, params: EpisodeSpec | None = None
    ) -> GameState:
        spec = self._spec(params)
        n = len(state.state)
        pursuer = core.checked_actions(action[0], n, "pursuer")
        evader = core.checked_actions(action[1], n, "evader")
        step = core.transition(state.state, pursuer, evader, spec.dt, spec.params)
        potential = self._potentials(step.state, spec)
        return advance(state, step.state, step.captured, step.elapsed, spec, potential)

    def observation(
        self, state: GameState, rng: Any = None, params: EpisodeSpec | None = None
    ) -> npt.NDArray[np.float32]:
        spec = self._spec(params)
        low, high = core.observation_bounds(spec.params, spec.max_distance)
        return observation(state, low, high)

    def reward(
        self,
        state: GameState,
        action: Any,
        next_state: GameState,
        rng: Any = None,
        params: EpisodeSpec | None = None,
    ) -> FloatArray:
        return reward(state, next_state, self._spec(params))

    def terminal(
        self, state: GameState, rng: Any = None, params: EpisodeSpec | None = None
    ) -> BoolArray:
        return terminated(state)

    def truncation(self, state: GameState, params: EpisodeSpec | None = None) -> BoolArray:
        """Whether each game ends by the time limit at ``state``."""
        return truncated(state, self._spec(params))

    def state_info(self, state: GameState, params: EpisodeSpec | None = None) -> dict[str, Any]:
        return batch_info(state)
