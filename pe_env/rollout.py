"""Play games between two policies and record them.

Two loops over the one physics (:func:`pe_env.core.transition` and its scalar twin):

* :func:`rollout` plays one game in the parallel environment, as a user of the env would; the
  Table I command and the figures use it.
* :func:`batch_rollout` plays ``N`` games at once on ``(N, 6)`` arrays, calling each policy once
  per step on the whole batch. Closed-loop experiments with the Nash solver (a few ms per single
  state, ~20k states/s in a batch) must be batched; the closed-loop and exploitability studies
  (``experiments.closed_loop``, ``baselines.exploit``) use it. Both give the same capture times, bit
  for bit, for the same game (``tests/experiments/test_closed_loop.py``).

Both report the continuous capture time (the env integrates the game exactly inside a step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pe_env.params import GameParams

__all__ = ["BatchEpisodes", "Episode", "batch_rollout", "rollout"]


@dataclass(frozen=True)
class Episode:
    """One recorded game.

    Attributes:
        capture_time: continuous time of first contact, ``math.inf`` if no capture by ``max_time``.
        captured: whether the pursuer captured the evader.
        times: (T + 1,) float64, episode time at each recorded state (the last one is the capture
            time for a captured episode).
        states: (T + 1, 6) float64, the raw states ``(xP, yP, vPx, vPy, xE, yE)``.
    """

    capture_time: float
    captured: bool
    times: npt.NDArray[np.float64]
    states: npt.NDArray[np.float64]


def rollout(
    params: GameParams,
    pursuer,
    evader,
    initial_state: npt.ArrayLike,
    dt: float = 0.01,
    max_time: float = 60.0,
) -> Episode:
    """Play ``pursuer`` against ``evader`` from ``initial_state`` until capture or ``max_time``.

    Args:
        params: the game's bounds (including the capture radius used to detect capture).
        pursuer, evader: :class:`pe_env.policy.Policy` objects (``reset(state)``, ``act(state)``)
            or opponent names accepted by :func:`pe_env.policy.make_policy` (built with ``dt``).
        initial_state: (6,) raw state.
        dt: control period; each action is held constant for ``dt`` (the env is exact inside it).
        max_time: episode time limit.
    """
    from pe_env import core
    from pe_env.parallel_env import parallel_env
    from pe_env.policy import make_policy

    pursuer = make_policy(pursuer, "pursuer", params, dt=dt)
    evader = make_policy(evader, "evader", params, dt=dt)
    initial_state = np.asarray(initial_state, dtype=np.float64)
    distance = float(np.hypot(*(initial_state[4:6] - initial_state[0:2])))
    horizon = core.horizon_steps(dt, max_time) * dt
    max_distance = core.default_max_distance(
        params, horizon, max(distance, core.DEFAULT_INITIAL_DISTANCE[1])
    )
    penv = parallel_env(params=params, dt=dt, max_time=max_time, max_distance=max_distance)
    penv.reset(options={"state": initial_state})
    state = penv.state()
    pursuer.reset(state)
    evader.reset(state)
    times, states = [0.0], [state]
    capture_time = math.inf
    while True:
        actions = {"pursuer": pursuer.act(state), "evader": evader.act(state)}
        _, _, terms, truncs, infos = penv.step(actions)
        state = penv.state()
        info = infos["pursuer"]
        states.append(state)
        times.append(float(info["time"]))
        if terms["pursuer"]:
            capture_time = float(info["capture_time"])
            break
        if truncs["pursuer"]:
            break
    penv.close()
    return Episode(
        capture_time=capture_time,
        captured=math.isfinite(capture_time),
        times=np.asarray(times),
        states=np.asarray(states),
    )


@dataclass(frozen=True)
class BatchEpisodes:
    """``N`` recorded games.

    Attributes:
        capture_time: (N,) float64, continuous time of first contact, ``inf`` where the evader was
            not captured by ``max_time``.
        captured: (N,) bool.
        final_state: (N, 6) float64, the state at capture (or at the time limit).
        steps: number of control steps played (the longest game's).
        states: (steps + 1, N, 6) float64 states at every step (a captured row stays at its
            capture state), or None unless ``record=True``.
    """

    capture_time: npt.NDArray[np.float64]
    captured: npt.NDArray[np.bool_]
    final_state: npt.NDArray[np.float64]
    steps: int
    states: npt.NDArray[np.float64] | None = None


def batch_rollout(
    params: GameParams,
    pursuer,
    evader,
    initial_states: npt.ArrayLike,
    dt: float = 0.01,
    max_time: float = 60.0,
    record: bool = False,
) -> BatchEpisodes:
    """Play ``N`` games at once from ``(N, 6)`` initial states until capture or ``max_time``.

    Each step calls ``pursuer.act`` and ``evader.act`` once on the whole ``(N, 6)`` batch (the
    rows already captured included, frozen at their capture state, their actions ignored), then
    :func:`pe_env.core.transition`. The policies' ``reset`` is called once with the initial
    states. Row ``i`` plays the same game as ``rollout(..., initial_states[i])`` would for
    policies that act row by row (the same floats, so the same capture time).

    Args:
        params: the game's bounds (the capture radius decides capture).
        pursuer, evader: :class:`pe_env.policy.Policy` objects acting on ``(N, 6)`` batches, or
            registered opponent names (built with ``dt``).
        initial_states: (N, 6) or (6,) raw states: finite, ``|vP| <= v̄P``, not yet captured.
        dt: control period (each action is held for ``dt``); max_time: the time limit.
        record: keep every state (``(steps + 1, N, 6)``, memory ``48 N steps`` bytes).
    """
    from pe_env import core
    from pe_env.policy import make_policy

    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a positive finite number, got {dt!r}")
    if not (np.isfinite(max_time) and max_time > 0.0):
        raise ValueError(f"max_time must be a positive finite number, got {max_time!r}")
    core.check_dt(dt, params)
    core.check_playable(params)
    batch = np.asarray(initial_states, dtype=np.float64)
    if batch.ndim == 1:
        batch = batch[None]
    if batch.ndim != 2 or batch.shape[1] != 6 or len(batch) == 0:
        raise ValueError(f"initial_states must have shape (N, 6) or (6,), got {batch.shape}")
    n = len(batch)
    states = core.validate_states(batch, n, params, np.inf, max_time)
    pursuer = make_policy(pursuer, "pursuer", params, dt=dt)
    evader = make_policy(evader, "evader", params, dt=dt)
    pursuer.reset(states.copy())
    evader.reset(states.copy())
    max_steps = core.horizon_steps(dt, max_time)
    time = np.zeros(n)
    live = np.ones(n, dtype=bool)
    capture_time = np.full(n, np.inf)
    history = [states.copy()] if record else None
    steps = 0
    while steps < max_steps and live.any():
        view = states.copy()
        view.flags.writeable = False
        u = np.asarray(pursuer.act(view), dtype=np.float64).reshape(n, 2)
        w = np.asarray(evader.act(view), dtype=np.float64).reshape(n, 2)
        rows = np.flatnonzero(live)
        step = core.transition(states[rows], u[rows], w[rows], dt, params)
        states[rows] = step.state
        time[rows] = core.episode_time(steps + 1, step.elapsed, step.captured, dt)
        caught = rows[step.captured]
        capture_time[caught] = time[caught]
        live[caught] = False
        steps += 1
        if history is not None:
            history.append(states.copy())
    return BatchEpisodes(
        capture_time=capture_time,
        captured=np.isfinite(capture_time),
        final_state=states,
        steps=steps,
        states=np.stack(history) if history is not None else None,
    )
