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

One implementation, two containers. The batched envs call these functions on arrays with a
leading batch axis. A single game (the PettingZoo and Gymnasium envs) would pay NumPy's per-call
overhead (about a microsecond per operation on tiny arrays) dozens of times per step, so the
scalar envs hold their state as a :data:`State` tuple of Python floats and call the same
functions on it: :func:`observe`, :func:`observe_clipped`, :func:`pursuer_reward`,
:func:`shaping_reward` and :func:`is_truncated` work elementwise on both, and
:func:`transition_one` is :func:`transition` of one game. Every such pair gives the same bits for
the same game, which ``tests/pe_env/test_vector_env.py`` checks.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from pe_env.dynamics import step_actions as dynamics_step_actions
from pe_env.dynamics import step_one_actions as dynamics_step_one_actions
from pe_env.params import GameParams

__all__ = [
    "AGENTS",
    "DEFAULT_INITIAL_DISTANCE",
    "INITIAL_STATE_DRAWS",
    "OBSERVATION_SIZE",
    "Transition",
    "action_components",
    "checked_actions",
    "default_max_distance",
    "episode_time",
    "horizon_steps",
    "initial_states",
    "is_truncated",
    "observation_bounds",
    "observe",
    "observe_clipped",
    "pursuer_reward",
    "sample_initial_states",
    "shaping_reward",
    "state_from_observation",
    "step_cost",
    "transition",
    "transition_one",
    "validate_action",
    "validate_actions",
    "validate_state",
    "validate_states",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

AGENTS: tuple[str, str] = ("pursuer", "evader")
"""The two agents, in the order of the AEC turn."""

OBSERVATION_SIZE = 4
"""Length of an observation ``(dx, dy, vPx, vPy)``."""

DEFAULT_INITIAL_DISTANCE: tuple[float, float] = (1.0, 10.0)
"""Range of the initial distance between the agents in the default initial-state distribution."""

INITIAL_STATE_DRAWS = 4
"""Uniform numbers drawn per initial state by :func:`sample_initial_states`."""

State = tuple[float, float, float, float, float, float]
"""One game's raw state as six Python floats: the scalar envs' fast path (see the module
docstring)."""

# A given pursuer speed may exceed the cap by this relative amount (rounding in a caller's maths).
_SPEED_TOLERANCE = 1e-9
# Batches below this size take the plain paths of `observe_clipped` and `checked_actions` (their
# fast paths for large batches cost a few extra NumPy calls).
_SMALL_BATCH = 1024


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


def _relative(px, py, vx, vy, ex, ey):
    """The observation's components from the state's: the one formula for every container."""
    return ex - px, ey - py, vx, vy


def observe(states: npt.ArrayLike | State) -> FloatArray | tuple[float, float, float, float]:
    """Observation ``(xE - xP, yE - yP, vPx, vPy)`` of raw states.

    Args:
        states: raw states, an array of shape ``(..., 6)``; or one game as a :data:`State` tuple of
            six Python floats (the scalar envs' path).

    Returns:
        float64 of shape ``(..., 4)`` for an array; a tuple of four floats for a tuple.
    """
    if isinstance(states, tuple):
        return _relative(*states)
    states = np.asarray(states, dtype=np.float64)
    return np.stack(_relative(*np.moveaxis(states, -1, 0)), axis=-1)


def observe_clipped(
    states: npt.ArrayLike | State,
    low: npt.NDArray[np.float32] | Sequence[float],
    high: npt.NDArray[np.float32] | Sequence[float],
) -> npt.NDArray[np.float32]:
    """The observation as every env returns it: :func:`observe`, cast to float32 and clipped to
    the space's bounds ``[low, high]`` (:func:`observation_bounds`).

    ``low`` and ``high`` are the float32 bounds, as arrays or (faster for a tuple ``states``) as
    lists of their values. The clip only absorbs rounding: the bounds hold for every reachable
    state. ``states`` is an
    ``(..., 6)`` array (result ``(..., 4)``) or a :data:`State` tuple (result ``(4,)``); both clip
    in float64 and then round to float32, so they give the same bits for the same game (and the
    same as rounding first and clipping after: the bounds are float32 numbers and rounding is
    monotone).
    """
    if isinstance(states, tuple):
        dx, dy, vx, vy = _relative(*states)
        lo = low.tolist() if isinstance(low, np.ndarray) else low
        hi = high.tolist() if isinstance(high, np.ndarray) else high
        return np.array(
            (
                min(max(dx, lo[0]), hi[0]),
                min(max(dy, lo[1]), hi[1]),
                min(max(vx, lo[2]), hi[2]),
                min(max(vy, lo[3]), hi[3]),
            ),
            dtype=np.float32,
        )
    states = np.asarray(states, dtype=np.float64)
    obs = np.empty((*states.shape[:-1], OBSERVATION_SIZE), dtype=np.float32)
    components = np.moveaxis(states, -1, 0)  # contiguous for the column-major states of dynamics
    if obs.size < _SMALL_BATCH:  # a clip per column is cheaper than the checks below
        for j, component in enumerate(_relative(*components)):
            obs[..., j] = np.clip(component, float(low[j]), float(high[j]))
        return obs
    # The components of `_relative`, each rounded to float32 as it is written (a float64 clip
    # followed by rounding equals rounding followed by a float32 clip: the bounds are float32
    # numbers and rounding is monotone). The clip is the identity on a column within its bounds,
    # which one min/max over the whole array (or, for a column with other bounds, a min/max of
    # its float64 component) shows at a fraction of the cost of clipping; else it is applied.
    px, py, vx, vy, ex, ey = components
    np.subtract(ex, px, out=obs[..., 0], casting="same_kind")
    np.subtract(ey, py, out=obs[..., 1], casting="same_kind")
    np.copyto(obs[..., 2], vx, casting="same_kind")
    np.copyto(obs[..., 3], vy, casting="same_kind")
    flat = obs.reshape(-1)
    lowest, highest = flat.min(), flat.max()
    low32 = np.asarray(low, dtype=np.float32)
    high32 = np.asarray(high, dtype=np.float32)
    relative = None
    for j in range(OBSERVATION_SIZE):
        if lowest >= low32[j] and highest <= high32[j]:
            continue
        if relative is None:
            relative = _relative(*components)
        component = relative[j]
        if component.min() >= low32[j] and component.max() <= high32[j]:
            continue
        obs[..., j] = np.clip(component, float(low[j]), float(high[j]))
    return obs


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


def initial_states(
    uniforms: npt.ArrayLike,
    params: GameParams,
    initial_distance: tuple[float, float] = DEFAULT_INITIAL_DISTANCE,
) -> FloatArray:
    """Raw states, (n, 6) float64, of the default initial-state distribution from ``uniforms``,
    (n, :data:`INITIAL_STATE_DRAWS`) numbers uniform in ``[0, 1)`` (one row per state).

    The pursuer is at the origin with speed uniform in ``[0, pursuer_max_speed]`` along a uniform
    direction; the evader is at a distance uniform in ``initial_distance`` along an independent
    uniform bearing. Row ``i`` of the result depends on row ``i`` of ``uniforms`` only.
    """
    u = np.asarray(uniforms, dtype=np.float64).reshape(-1, INITIAL_STATE_DRAWS)
    speed = params.pursuer_max_speed * u[:, 0]
    heading = 2.0 * np.pi * u[:, 1]
    low, high = initial_distance
    distance = low + (high - low) * u[:, 2]
    bearing = 2.0 * np.pi * u[:, 3]
    states = np.zeros((len(u), 6))
    states[:, 2] = speed * np.cos(heading)
    states[:, 3] = speed * np.sin(heading)
    states[:, 4] = distance * np.cos(bearing)
    states[:, 5] = distance * np.sin(bearing)
    return states


def sample_initial_states(
    rng: np.random.Generator,
    params: GameParams,
    n: int,
    initial_distance: tuple[float, float] = DEFAULT_INITIAL_DISTANCE,
) -> FloatArray:
    """``n`` raw states, (n, 6) float64, from the default initial-state distribution
    (:func:`initial_states`). All randomness is one draw ``rng.random((n, 4))``, so ``n`` games
    drawn one at a time from ``n`` generators equal one batch from those generators' draws."""
    return initial_states(rng.random((n, INITIAL_STATE_DRAWS)), params, initial_distance)


def _real_array(value: npt.ArrayLike, what: str) -> FloatArray:
    """``value`` as float64, or ``ValueError(what, got ...)`` if it is not an array of real numbers
    (strings, objects, ragged lists, complex numbers, None)."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{what}, got {value!r}") from error
    if raw.dtype.kind not in "biuf":
        raise ValueError(f"{what}, got {value!r} (dtype {raw.dtype})")
    return raw.astype(np.float64, copy=False)


def validate_action(action: npt.ArrayLike, agent: str) -> FloatArray:
    """The action as a float64 (2,) array; ``ValueError`` naming ``agent`` if it is not a finite
    2-vector of real numbers (a complex one is refused, not cast)."""
    array = _real_array(action, f"{agent} action must be a finite 2-vector of numbers")
    if array.shape != (2,):
        raise ValueError(f"{agent} action must have shape (2,), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{agent} action must be finite (no NaN or inf), got {array.tolist()}")
    return array


def action_components(action: npt.ArrayLike, agent: str) -> tuple[float, float]:
    """:func:`validate_action` for the scalar envs' fast path: the same checks and errors, the
    action as two Python floats (exactly the float64 values ``validate_action`` gives)."""
    if type(action) is np.ndarray and action.shape == (2,) and action.dtype.kind == "f":
        x, y = action.tolist()
        if math.isfinite(x) and math.isfinite(y):
            return x, y
    elif type(action) is tuple and len(action) == 2:  # what this function returns
        x, y = action
        if type(x) is float and type(y) is float and math.isfinite(x) and math.isfinite(y):
            return action
    x, y = validate_action(action, agent).tolist()
    return x, y


def validate_actions(actions: npt.ArrayLike, n: int, agent: str) -> FloatArray:
    """A batch of actions as a float64 (n, 2) array; ``ValueError`` naming ``agent`` and the first
    bad row if it is not ``n`` finite 2-vectors."""
    array = _real_array(actions, f"{agent} actions must be an ({n}, 2) array of finite numbers")
    if array.shape != (n, 2):
        raise ValueError(f"{agent} actions must have shape ({n}, 2), got shape {array.shape}")
    if not np.isfinite(array).all():
        row = int(np.argmin(np.isfinite(array).all(axis=1)))
        raise ValueError(
            f"{agent} action of env {row} must be finite (no NaN or inf), got {array[row].tolist()}"
        )
    return array


def checked_actions(actions: npt.ArrayLike, n: int, agent: str) -> npt.NDArray[np.floating]:
    """:func:`validate_actions` for the batched envs' hot path: the same checks and errors, but a
    float32 or float64 ``(n, 2)`` array is returned as it is (no float64 copy; the step converts
    it exactly as it projects it), after one summation shows that it is finite (a sum is finite
    only if every term is; an overflowing sum of finite terms falls back to the full check)."""
    if (
        type(actions) is np.ndarray
        and actions.shape == (n, 2)
        and (actions.dtype == np.float32 or actions.dtype == np.float64)
    ):
        if n < _SMALL_BATCH:
            if np.isfinite(actions).all():
                return actions
        else:
            with np.errstate(all="ignore"):
                total = float(np.add.reduce(actions, axis=None))
            if math.isfinite(total):
                return actions
    return validate_actions(actions, n, agent)


def _first_invalid(
    states: FloatArray, params: GameParams, max_distance: float, horizon: float
) -> tuple[int, str] | None:
    """``(row, message)`` of the first row of (n, 6) ``states`` that is not a valid initial state
    (see :func:`validate_state`), or None."""
    finite = np.isfinite(states).all(axis=1)
    speed = np.hypot(states[:, 2], states[:, 3])
    distance = np.hypot(states[:, 4] - states[:, 0], states[:, 5] - states[:, 1])
    reach = distance + (params.pursuer_max_speed + params.evader_max_speed) * horizon
    problems = (
        ~finite,
        speed > params.pursuer_max_speed * (1.0 + _SPEED_TOLERANCE),
        distance <= params.capture_radius,
        reach > max_distance,
    )
    bad = np.logical_or.reduce(problems)
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    if problems[0][i]:
        return i, f"state must be finite (no NaN or inf), got {states[i].tolist()}"
    if problems[1][i]:
        return i, (
            f"the pursuer's speed |(vPx, vPy)| = {speed[i]:.6g} exceeds pursuer_max_speed "
            f"({params.pursuer_max_speed:.6g})"
        )
    if problems[2][i]:
        return i, (
            f"the agents start captured: their distance {distance[i]:.6g} is within the capture "
            f"radius ({params.capture_radius:.6g})"
        )
    return i, (
        f"the agents start {distance[i]:.6g} apart and may be {reach[i]:.6g} apart by the time "
        f"limit, beyond the observation bound max_distance={max_distance:.6g}: build the env "
        f"with max_distance >= {reach[i]:.6g}"
    )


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
    invalid = _first_invalid(array[None], params, max_distance, horizon)
    if invalid is not None:
        raise ValueError(invalid[1])
    return array


def validate_states(
    states: npt.ArrayLike, n: int, params: GameParams, max_distance: float, horizon: float
) -> FloatArray:
    """:func:`validate_state` for a batch: a float64 (n, 6) copy of ``states`` (one (6,) state is
    repeated ``n`` times), or ``ValueError`` naming the first bad row."""
    try:
        array = np.array(states, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(
            f"states must be ({n}, 6) or (6,) numbers (xP, yP, vPx, vPy, xE, yE), got {states!r}"
        ) from error
    if array.shape == (6,):
        array = np.tile(array, (n, 1))
    if array.shape != (n, 6):
        raise ValueError(
            f"states must have shape ({n}, 6) or (6,) (xP, yP, vPx, vPy, xE, yE), got shape "
            f"{array.shape}"
        )
    invalid = _first_invalid(array, params, max_distance, horizon)
    if invalid is not None:
        raise ValueError(f"states[{invalid[0]}]: {invalid[1]}")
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
    # The projection (pe_env.dynamics.scaled_unit_disk) runs inside the step, block by block.
    result = dynamics_step_actions(states, pursuer_actions, evader_actions, dt, params)
    captured = np.asarray(result.captured, dtype=bool)
    elapsed = np.full(captured.shape, float(dt))
    rows = captured.nonzero()[0] if captured.any() else None
    if rows is not None:
        elapsed[rows] = result.capture_time[rows]
    return Transition(state=np.asarray(result.state), captured=captured, elapsed=elapsed)


def transition_one(
    state: State,
    pursuer_action: tuple[float, float],
    evader_action: tuple[float, float],
    dt: float,
    params: GameParams,
) -> tuple[State, bool, float]:
    """:func:`transition` of one game in Python floats, the scalar envs' fast path.

    Args:
        state: the raw state as a :data:`State` tuple.
        pursuer_action, evader_action: ``(x, y)`` finite floats in the env's unit-disk convention.
        dt: the step length.
        params: the game.

    Returns:
        ``(next_state, captured, elapsed)``: exactly (bit for bit) row 0 of :func:`transition` of
        the 1-row batch.
    """
    next_state, captured, capture_time = dynamics_step_one_actions(
        state, pursuer_action, evader_action, dt, params
    )
    return next_state, captured, capture_time if captured else dt


def pursuer_reward(
    elapsed: float | FloatArray, captured: bool | BoolArray, capture_bonus: float = 0.0
) -> float | FloatArray:
    """The pursuer's unshaped reward for a step: ``-elapsed``, plus ``capture_bonus`` on the
    capture step. The evader's reward is its negation (the game is zero-sum).

    Elementwise: ``elapsed`` (float) and ``captured`` (bool) are Python scalars (one game) or
    NumPy arrays of equal shapes (a batch), and the result is of the same kind.
    """
    if type(elapsed) is float or not (
        isinstance(elapsed, np.ndarray) and isinstance(captured, np.ndarray)
    ):
        return -elapsed + capture_bonus * captured
    # The same sums without the (N,) temporaries: -elapsed + capture_bonus * False is -elapsed
    # (elapsed > 0 there), and the captured rows get -elapsed + capture_bonus * True.
    reward = np.negative(elapsed, dtype=np.float64)
    if captured.any():
        rows = captured.nonzero()[0]
        reward[rows] = -elapsed[rows] + capture_bonus * captured[rows]
    return reward


def shaping_reward(
    potential: float | FloatArray, next_potential: float | FloatArray, shaping_gamma: float
) -> float | FloatArray:
    """Potential-based shaping ``γ Φ(s') - Φ(s)`` (Ng et al.) added to the pursuer's reward; the
    caller passes ``Φ(s') = 0`` at capture. Elementwise, on scalars or arrays."""
    return shaping_gamma * next_potential - potential


def episode_time(
    steps: int | npt.NDArray[np.integer],
    elapsed: float | FloatArray,
    captured: bool | BoolArray,
    dt: float,
) -> float | FloatArray:
    """The episode's time after ``steps`` steps, the last of which lasted ``elapsed``:
    ``steps * dt``, or on the capture step ``(steps - 1) * dt + elapsed``. Products, not a running
    sum of ``dt``: a truncated episode of 6000 steps of 0.01 s ends at 60.0 exactly, and the
    capture time carries two roundings whatever its length."""
    if (type(captured) is bool and type(steps) is int) or (
        np.ndim(steps) == 0 and np.ndim(elapsed) == 0 and np.ndim(captured) == 0
    ):
        return (steps - 1) * dt + elapsed if captured else steps * dt
    elapsed = np.asarray(elapsed, dtype=np.float64)
    steps = np.asarray(steps)
    if steps.shape != elapsed.shape:
        steps = np.broadcast_to(steps, elapsed.shape)
    time = steps * dt
    if np.any(captured):  # few rows: the rest is one product
        rows = np.flatnonzero(captured)
        time[rows] = (steps[rows] - 1) * dt + elapsed[rows]
    return time


def step_cost(
    time: float | FloatArray,
    clock: float | FloatArray,
    elapsed: float | FloatArray,
    final: bool | BoolArray,
) -> float | FloatArray:
    """The time a step charges (the pursuer's reward is minus it): ``elapsed``, and on the
    episode's last step (capture or truncation) ``time - clock``, where ``time`` is
    :func:`episode_time` and ``clock`` the running sum of the earlier steps' charges. So the
    rewards summed in order give exactly ``-time`` (``clock`` and ``time`` are within a step of
    each other: the difference is exact, and so is the sum it completes)."""
    if type(final) is bool or (np.ndim(time) == 0 and np.ndim(final) == 0):
        return time - clock if final else elapsed
    if not np.any(final):  # the usual step: every row charges its elapsed time
        return elapsed
    rows = np.flatnonzero(final)
    paid = np.array(elapsed, dtype=np.float64)
    paid[rows] = time[rows] - clock[rows]
    return paid


def is_truncated(
    steps: int | npt.NDArray[np.int64], captured: bool | BoolArray, max_steps: int
) -> bool | BoolArray:
    """Whether an episode ends by the time limit: ``max_steps`` steps played without capture.

    Elementwise, on Python scalars (``int``, ``bool``) or NumPy arrays.
    """
    # For booleans ``a > b`` is ``a and not b``, on Python bools and bool arrays alike.
    return (steps >= max_steps) > captured


def check_options(options: Mapping[str, Any] | None, known: tuple[str, ...]) -> dict[str, Any]:
    """``options`` as a dict; ``ValueError`` for a key that is a misspelling of a known one
    (``"State"``, ``"states"``, ``"senario"``: a typo would otherwise start a random episode
    silently), listing the known ones. Other keys pass: PettingZoo's API test resets with an
    arbitrary ``options={"options": 1}``."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
    for key in options:
        if key in known or not isinstance(key, str):
            continue
        close = difflib.get_close_matches(key.lower(), known, n=1, cutoff=0.6)
        if close:
            raise ValueError(
                f"unknown reset option {key!r} (did you mean {close[0]!r}?): the known options "
                f"are {list(known)}"
            )
    return dict(options)


# The longest step, in natural time units v̄P/āP, over which the closed form keeps its accuracy
# (a step of 1e16 s at the default bounds puts the capture inside it at time 0).
MAX_STEP = 1e6


def check_dt(dt: float, params: GameParams) -> None:
    """``ValueError`` unless ``0 < dt <= MAX_STEP v̄P/āP``."""
    limit = MAX_STEP * params.pursuer_max_speed / params.pursuer_max_accel
    if not (dt > 0.0 and dt <= limit):
        raise ValueError(
            f"dt ({dt:g}) must be in (0, {limit:g}]: {MAX_STEP:g} natural time units v̄P/āP, "
            f"beyond which one closed-form step loses its float64 accuracy"
        )


def check_playable(params: GameParams) -> None:
    """``ValueError`` for a game an environment or a rollout cannot play: point capture (radius
    0), which discrete steps never observe (an episode would never end). The solver takes it."""
    if params.capture_radius <= 0.0:
        raise ValueError(
            "capture_radius 0 is the paper's point capture, which a discrete-time game never "
            "observes (an episode would not end): give the env or rollout a positive radius, e.g. "
            "SCENARIOS['II'].params.replace(capture_radius=0.2) (baselines.nash.solve takes 0)"
        )
