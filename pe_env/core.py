"""The game as the environments see it: pure, batched functions over raw states.

Every environment (the PettingZoo parallel env, its AEC view, the Gymnasium role envs) is a thin
layer over these functions and over :func:`pe_env.dynamics.step`, the one implementation of the
physics. Nothing here knows of Gymnasium or PettingZoo.

Conventions:

* A raw state is ``(xP, yP, vPx, vPy, xE, yE)``, float64, shape ``(6,)`` or ``(N, 6)``.
* An action is a 2-vector in the env's convention: any finite vector, projected onto the unit disk
  when its norm exceeds 1, then scaled by ``pursuer_max_accel`` (pursuer thrust) or by
  ``evader_max_speed`` (evader velocity).
* An observation is ``(xE - xP, yE - yP, vPx, vPy)`` in physical units: the relative position of the
  evader and the pursuer's velocity. It is translation-invariant and holds everything the Nash
  strategies depend on; :func:`state_from_observation` maps it back to a canonical state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pe_env.dynamics import project_to_unit_disk
from pe_env.dynamics import step as dynamics_step
from pe_env.params import GameParams

__all__ = [
    "AGENTS",
    "DEFAULT_INITIAL_DISTANCE",
    "OBSERVATION_SIZE",
    "Transition",
    "default_max_distance",
    "horizon_steps",
    "observation_bounds",
    "observe",
    "pursuer_reward",
    "sample_initial_states",
    "state_from_observation",
    "transition",
    "validate_action",
    "validate_state",
]

FloatArray = npt.NDArray[np.float64]

AGENTS: tuple[str, str] = ("pursuer", "evader")
"""The two agents, in the order of the AEC turn."""

OBSERVATION_SIZE = 4
"""Length of an observation ``(dx, dy, vPx, vPy)``."""

DEFAULT_INITIAL_DISTANCE: tuple[float, float] = (1.0, 10.0)
"""Range of the initial distance between the agents in the default initial-state distribution."""

# A given pursuer speed may exceed the cap by this relative amount (rounding in a caller's maths).
_SPEED_TOLERANCE = 1e-9


def horizon_steps(dt: float, max_time: float) -> int:
    """Number of steps after which an uncaptured episode is truncated: ``ceil(max_time / dt)``.

    The quotient is rounded to 9 digits first, so ``max_time=0.3, dt=0.1`` gives 3 steps, not 4.
    """
    return max(1, math.ceil(round(max_time / dt, 9)))


def default_max_distance(params: GameParams, horizon: float, initial_distance: float) -> float:
    """The smallest bound on the distance that no episode starting within ``initial_distance``
    can exceed: the relative velocity ``vE - vP`` has norm at most ``v̄P + v̄E``, so
    ``|d(t)| <= |d(0)| + (v̄P + v̄E) t`` for ``t <= horizon``."""
    return float(initial_distance + (params.pursuer_max_speed + params.evader_max_speed) * horizon)


def observation_bounds(
    params: GameParams, max_distance: float
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """``(low, high)``, float32 (4,), of the observation ``(dx, dy, vPx, vPy)``.

    ``|dx|, |dy| <= max_distance`` and ``|vPx|, |vPy| <= pursuer_max_speed``.
    """
    high = np.array(
        [max_distance, max_distance, params.pursuer_max_speed, params.pursuer_max_speed],
        dtype=np.float32,
    )
    return -high, high


def observe(states: npt.ArrayLike) -> FloatArray:
    """Observation ``(xE - xP, yE - yP, vPx, vPy)``, float64, of shape ``(..., 4)``, of raw states
    of shape ``(..., 6)``."""
    states = np.asarray(states, dtype=np.float64)
    return np.concatenate([states[..., 4:6] - states[..., 0:2], states[..., 2:4]], axis=-1)


def state_from_observation(observations: npt.ArrayLike) -> FloatArray:
    """The canonical raw state ``(0, 0, vPx, vPy, dx, dy)`` (pursuer at the origin), float64 of
    shape ``(..., 6)``, of observations ``(dx, dy, vPx, vPy)`` of shape ``(..., 4)``.

    The game is translation-invariant, so a policy that acts on raw states acts the same on this
    state as on the state the observation came from: ``policy.act(state_from_observation(obs))``.
    """
    obs = np.asarray(observations, dtype=np.float64)
    if obs.shape[-1:] != (OBSERVATION_SIZE,):
        raise ValueError(f"observations must have shape (..., 4), got {obs.shape}")
    states = np.zeros((*obs.shape[:-1], 6))
    states[..., 2:4] = obs[..., 2:4]
    states[..., 4:6] = obs[..., 0:2]
    return states


def sample_initial_states(
    rng: np.random.Generator,
    params: GameParams,
    n: int,
    initial_distance: tuple[float, float] = DEFAULT_INITIAL_DISTANCE,
) -> FloatArray:
    """``n`` raw states, (n, 6) float64, from the default initial-state distribution.

    The pursuer is at the origin with speed uniform in ``[0, pursuer_max_speed]`` along a uniform
    direction; the evader is at a distance uniform in ``initial_distance`` along an independent
    uniform bearing. All randomness is one draw ``rng.random((n, 4))``.
    """
    u = rng.random((n, 4))
    speed = params.pursuer_max_speed * u[:, 0]
    heading = 2.0 * np.pi * u[:, 1]
    low, high = initial_distance
    distance = low + (high - low) * u[:, 2]
    bearing = 2.0 * np.pi * u[:, 3]
    states = np.zeros((n, 6))
    states[:, 2] = speed * np.cos(heading)
    states[:, 3] = speed * np.sin(heading)
    states[:, 4] = distance * np.cos(bearing)
    states[:, 5] = distance * np.sin(bearing)
    return states


def validate_action(action: npt.ArrayLike, agent: str) -> FloatArray:
    """The action as a float64 (2,) array; ``ValueError`` naming ``agent`` if it is not a finite
    2-vector."""
    try:
        array = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(
            f"{agent} action must be a finite 2-vector of numbers, got {action!r}"
        ) from error
    if array.shape != (2,):
        raise ValueError(f"{agent} action must have shape (2,), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{agent} action must be finite (no NaN or inf), got {array.tolist()}")
    return array


def validate_state(
    state: npt.ArrayLike, params: GameParams, max_distance: float, horizon: float
) -> FloatArray:
    """A copy of ``state`` as a float64 (6,) array, or ``ValueError`` saying what is wrong.

    A valid initial state is finite, has the pursuer at most at its top speed, the agents farther
    apart than the capture radius, and leaves the observation within its bounds for the whole
    episode: ``|d(0)| + (v̄P + v̄E) * horizon <= max_distance``.
    """
    try:
        array = np.array(state, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(
            f"state must be 6 numbers (xP, yP, vPx, vPy, xE, yE), got {state!r}"
        ) from error
    if array.shape != (6,):
        raise ValueError(
            f"state must have shape (6,) (xP, yP, vPx, vPy, xE, yE), got shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise ValueError(f"state must be finite (no NaN or inf), got {array.tolist()}")
    speed = math.hypot(array[2], array[3])
    if speed > params.pursuer_max_speed * (1.0 + _SPEED_TOLERANCE):
        raise ValueError(
            f"the pursuer's speed |(vPx, vPy)| = {speed:.6g} exceeds pursuer_max_speed "
            f"({params.pursuer_max_speed:.6g})"
        )
    distance = math.hypot(array[4] - array[0], array[5] - array[1])
    if distance <= params.capture_radius:
        raise ValueError(
            f"the agents start captured: their distance {distance:.6g} is within the capture "
            f"radius ({params.capture_radius:.6g})"
        )
    reach = distance + (params.pursuer_max_speed + params.evader_max_speed) * horizon
    if reach > max_distance:
        raise ValueError(
            f"the agents start {distance:.6g} apart and may be {reach:.6g} apart by the time "
            f"limit, beyond the observation bound max_distance={max_distance:.6g}: build the env "
            f"with max_distance >= {reach:.6g}"
        )
    return array


@dataclass(frozen=True)
class Transition:
    """One control step of a batch of games.

    Attributes:
        state: (N, 6) float64, the state at the end of the step, or at the capture instant for the
            rows that were captured.
        captured: (N,) bool, whether first contact happened during the step.
        elapsed: (N,) float64, the game time the step lasted: ``dt``, or the time from the start of
            the step to the capture instant.
    """

    state: FloatArray
    captured: npt.NDArray[np.bool_]
    elapsed: FloatArray


def transition(
    states: npt.ArrayLike,
    pursuer_actions: npt.ArrayLike,
    evader_actions: npt.ArrayLike,
    dt: float,
    params: GameParams,
) -> Transition:
    """Play one step of ``dt`` with actions held constant, for (N, 6) states and (N, 2) actions
    in the env's unit-disk convention (see the module docstring)."""
    thrust = params.pursuer_max_accel * project_to_unit_disk(
        np.asarray(pursuer_actions, dtype=np.float64)
    )
    velocity = params.evader_max_speed * project_to_unit_disk(
        np.asarray(evader_actions, dtype=np.float64)
    )
    result = dynamics_step(np.asarray(states, dtype=np.float64), thrust, velocity, dt, params)
    captured = np.asarray(result.captured, dtype=bool)
    elapsed = np.where(captured, result.capture_time, dt)
    return Transition(state=np.asarray(result.state), captured=captured, elapsed=elapsed)


def pursuer_reward(
    elapsed: npt.ArrayLike, captured: npt.ArrayLike, capture_bonus: float = 0.0
) -> FloatArray:
    """The pursuer's unshaped reward for a step: ``-elapsed``, plus ``capture_bonus`` on the
    capture step. The evader's reward is its negation (the game is zero-sum)."""
    return -np.asarray(elapsed, dtype=np.float64) + capture_bonus * np.asarray(captured, dtype=bool)
