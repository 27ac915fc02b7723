"""Play one game between two policies in the parallel environment and record it.

This is the one rollout loop that the Table I command, the figures and the evaluation scripts use:
both policies act from the environment's raw state (``penv.state()``), the environment integrates
the game exactly and reports the continuous capture time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pe_env.params import GameParams

__all__ = ["Episode", "rollout"]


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
