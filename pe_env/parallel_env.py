"""The pursuit-evasion game as a PettingZoo parallel environment (``pursuit_evasion_v1``)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from gymnasium import logger, spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from pe_env import core, game
from pe_env.params import GameParams, Scenario

__all__ = ["RESET_OPTIONS", "PursuitEvasionParallelEnv", "parallel_env"]

# The keys ``reset(options=...)`` knows.
RESET_OPTIONS = ("state", "scenario")

FloatArray = npt.NDArray[np.float64]


class PursuitEvasionParallelEnv(game.SpecFields, ParallelEnv):
    """Pursuit-evasion between a velocity-capped double-integrator pursuer and a single-integrator
    evader in the plane, both acting at once.

    ## Description

    The game of Zhao et al., "Pursuit-Evasion Between a Velocity-Constrained Double-Integrator
    Pursuer and a Single-Integrator Evader" (arXiv 2508.01570). The pursuer ``P`` controls its
    acceleration (norm at most ``ā_P``) and its speed never exceeds ``v̄_P``; the evader ``E``
    controls its velocity (norm at most ``v̄_E < v̄_P``). The payoff is the capture time: ``P``
    wants it short, ``E`` long. The state is ``x = (xP, yP, vPx, vPy, xE, yE)`` (:meth:`state`).

    Each step holds both actions constant for ``dt`` and integrates the game exactly
    (:func:`pe_env.dynamics.step`), including the speed cap and the continuous time of first
    contact, the first instant the distance is at most ``capture_radius``. The paper's point
    capture (radius 0) is unobservable in discrete time, hence a positive radius: 0.2 by default,
    above the side-step radius ``v̄E²/(2 āP)`` (0.125 for the default bounds) below which an
    evader avoids capture for ever (:attr:`pe_env.GameParams.side_step_radius`).

    ## Action Space

    Both agents: ``Box(-1, 1, (2,), float32)``. An action ``a`` is projected onto the unit disk
    when ``|a| > 1`` (so any finite 2-vector is accepted), then scaled:

    | agent     | action ``a``     | effect                                  |
    |-----------|------------------|-----------------------------------------|
    | pursuer   | ``(ax, ay)``     | thrust ``pursuer_max_accel * a``        |
    | evader    | ``(ax, ay)``     | velocity ``evader_max_speed * a``       |

    A NaN, an inf or a shape other than (2,) raises ``ValueError`` naming the agent; the
    environment is then unchanged.

    ## Observation Space

    Both agents observe the same ``Box(-high, high, (4,), float32)``, in physical units:

    | index | observation                       | bound ``high``        |
    |-------|-----------------------------------|-----------------------|
    | 0     | ``xE - xP`` (relative position)   | ``max_distance``      |
    | 1     | ``yE - yP``                       | ``max_distance``      |
    | 2     | ``vPx`` (pursuer velocity)        | ``pursuer_max_speed`` |
    | 3     | ``vPy``                           | ``pursuer_max_speed`` |

    It is translation-invariant and sufficient for the Nash strategies;
    :func:`pe_env.core.state_from_observation` maps it back to the canonical state
    ``(0, 0, vPx, vPy, dx, dy)`` for policies that act on states. ``max_distance`` defaults to the
    largest distance an episode can reach: ``initial_distance[1] + (v̄_P + v̄_E) * T`` with ``T``
    the time limit (``horizon_steps * dt``), so returned observations always lie in the space.

    ## Rewards

    Zero-sum. Each step the pursuer gets ``-dt`` and the evader ``+dt``; on the capture step, the
    time from the start of the step to first contact instead. So the pursuer's return is exactly
    ``-capture_time`` (the sum of the rewards, in order, equals ``-infos[agent]["capture_time"]``).
    Options:

    * ``capture_bonus``: added to the pursuer's reward (subtracted from the evader's) on capture.
    * ``reward_shaping``: a potential ``Φ(state) -> float`` on raw (6,) states; the pursuer gets
      ``shaping_gamma * Φ(s') - Φ(s)`` more each step (the evader as much less), with ``Φ = 0``
      at capture (Ng et al.'s potential-based shaping, which leaves optimal policies unchanged).
      Off by default; scores should use the unshaped ``capture_time`` from the infos.

    ## Starting State

    By default (``reset()`` without options) the pursuer is at the origin with speed uniform in
    ``[0, v̄_P]`` along a uniform direction, and the evader at a distance uniform in
    ``initial_distance`` (default ``[1, 10]``) along an independent uniform bearing
    (:func:`pe_env.core.sample_initial_states`, drawing from ``self.np_random`` only). Options:

    * ``reset(options={"state": x0})``: start at the raw state ``x0`` (6 numbers). It must be
      finite, have ``|vP| <= v̄_P``, the agents farther apart than the capture radius, and fit the
      observation bound (``|d0| + (v̄_P + v̄_E) T <= max_distance``), else ``ValueError``.
    * ``reset(options={"scenario": "II"})``: start at the paper's scenario (``SCENARIOS``), with
      its bounds ``ā_P, v̄_P, v̄_E`` but *this env's* capture radius (the paper's point capture
      cannot be detected in discrete time), for this episode; later resets without the option
      return to the env's own parameters. The scenario must fit the observation space
      (``v̄_P`` at most the env's); otherwise build the env with ``scenario="I"``. With both
      options, the given state is played under the scenario's bounds.

    A key that misspells one of these (``"State"``, ``"scenarios"``) is a ``ValueError`` listing
    the known ones; other keys are ignored (PettingZoo's API test passes arbitrary ones).

    ## Episode End

    * Termination (both agents): capture, the first contact within a step.
    * Truncation (both agents): ``max_time`` reached without capture, after
      ``ceil(max_time / dt)`` steps.

    Then ``agents`` is empty and :meth:`step` raises until :meth:`reset`.

    ## Infos

    Every agent's info, after reset and after each step: ``"time"`` (float, episode time so far:
    the capture time once captured), ``"captured"`` (bool) and ``"capture_time"`` (float, the
    continuous time of first contact; ``None`` before capture).

    ## Arguments

    ```python
    from pe_env import GameParams, parallel_env
    penv = parallel_env(params=GameParams(), dt=0.01, max_time=60.0)
    ```

    * ``params``: :class:`pe_env.GameParams` (default ``GameParams()``: Scenario II's bounds,
      capture radius 0.2).
    * ``scenario``: ``"I"``, ``"II"`` or a :class:`pe_env.Scenario`: use its bounds (with
      ``params``' capture radius) and start every episode at its initial state by default.
    * ``dt``: the control period (default 0.01).
    * ``max_time``: the time limit (default 60).
    * ``initial_distance``: range ``(low, high)`` of the default initial distance (default (1, 10));
      ``low`` must exceed the capture radius.
    * ``max_distance``: the observation bound on ``|dx|, |dy|`` (default: derived, see above).
    * ``capture_bonus``, ``reward_shaping``, ``shaping_gamma``: see Rewards (defaults 0, None, 1).
    * ``render_mode``: None, ``"rgb_array"`` or ``"human"`` (see :mod:`pe_env.render`).

    ## Version History

    * v1: the default capture radius is 0.2 (was 0.1, below the default bounds' side-step
      radius 0.125, where the feedback game has no finite value). ``pursuit_evasion_v0`` keeps
      0.1 for one release.
    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "pursuit_evasion_v1",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 100,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        params: GameParams | None = None,
        *,
        scenario: str | Scenario | None = None,
        dt: float = 0.01,
        max_time: float = 60.0,
        initial_distance: tuple[float, float] = core.DEFAULT_INITIAL_DISTANCE,
        max_distance: float | None = None,
        capture_bonus: float = 0.0,
        reward_shaping: Callable[[FloatArray], float] | None = None,
        shaping_gamma: float = 1.0,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got "
                f"{render_mode!r}"
            )
        spec = game.EpisodeSpec.make(
            params,
            scenario=scenario,
            dt=dt,
            max_time=max_time,
            initial_distance=initial_distance,
            max_distance=max_distance,
            capture_bonus=capture_bonus,
            reward_shaping=reward_shaping,
            shaping_gamma=shaping_gamma,
        )
        self.spec = spec
        self.params = spec.params  # the episode's bounds (a scenario option may change them)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / self.dt))}

        self.possible_agents = list(core.AGENTS)
        self.agents: list[str] = []
        observation_space = spec.observation_space()
        self._observation_spaces = {agent: observation_space for agent in core.AGENTS}
        self._action_spaces = {agent: spec.action_space() for agent in core.AGENTS}
        speed = spec.params.pursuer_max_speed
        self.state_space = spaces.Box(
            np.array([-np.inf, -np.inf, -speed, -speed, -np.inf, -np.inf]),
            np.array([np.inf, np.inf, speed, speed, np.inf, np.inf]),
            dtype=np.float64,
        )

        self._obs_low = observation_space.low.tolist()
        self._obs_high = observation_space.high.tolist()
        self._np_random: np.random.Generator | None = None
        self._game: game.GameState | None = None
        self._renderer: Any = None
        if render_mode is not None:
            from pe_env.render import Renderer

            self._renderer = Renderer(render_mode, self.metadata["render_fps"])

    # ---- spaces and randomness ---------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Box:
        """The (cached) observation space of ``agent``; see the class docstring."""
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        """The (cached) action space of ``agent``: ``Box(-1, 1, (2,), float32)``."""
        return self._action_spaces[agent]

    @property
    def np_random(self) -> np.random.Generator:
        """The generator of every random draw of the env (seeded by ``reset(seed=...)``)."""
        if self._np_random is None:
            self._np_random, _ = seeding.np_random()
        return self._np_random

    @np_random.setter
    def np_random(self, value: np.random.Generator) -> None:
        self._np_random = value

    # ---- the game ----------------------------------------------------------------------------

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, npt.NDArray[np.float32]], dict[str, dict[str, Any]]]:
        """Start an episode; see "Starting State" in the class docstring for the options."""
        options = core.check_options(options, RESET_OPTIONS)
        if seed is not None:
            self._np_random, _ = seeding.np_random(seed)
        params = self.spec.params
        state: npt.ArrayLike | None = None
        if self.scenario is not None:
            state = self.scenario.initial_state
        if options.get("scenario") is not None:
            scenario = game.scenario_named(options["scenario"])
            params = scenario.params.replace(capture_radius=self.spec.params.capture_radius)
            if params.pursuer_max_speed > self.spec.params.pursuer_max_speed:
                raise ValueError(
                    f"scenario {scenario.name!r} has pursuer_max_speed "
                    f"{params.pursuer_max_speed:g}, beyond this env's observation bound "
                    f"({self.spec.params.pursuer_max_speed:g}): build the env with "
                    f"scenario={scenario.name!r} (or params with that speed)"
                )
            state = scenario.initial_state
        if options.get("state") is not None:
            state = options["state"]
        if state is None:
            state = core.sample_initial_states(self.np_random, params, 1, self.initial_distance)[0]
        state = core.validate_state(state, params, self.max_distance, self.horizon)
        potential = self._phi(state)

        self.params = params
        self._game = game.start(tuple(state.tolist()), potential)
        self.agents = list(core.AGENTS)
        if self._renderer is not None:
            self._renderer.reset(state)
            if self.render_mode == "human":
                self.render()
        return self._observations(), self._infos()

    def step(
        self, actions: Mapping[str, npt.ArrayLike]
    ) -> tuple[
        dict[str, npt.NDArray[np.float32]],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Play one step of ``dt``; ``actions`` maps each agent to its action."""
        # The state is a tuple of Python floats and every check and formula runs on floats
        # (pe_env.core's scalar path): NumPy's per-call overhead would dominate a single game.
        if not self.agents:
            if self._game is None:
                raise RuntimeError("call reset() before step()")
            raise RuntimeError("the episode is over (capture or time limit): call reset()")
        if type(actions) is not dict or len(actions) != 2:
            _check_agents(actions)
        elif "pursuer" not in actions or "evader" not in actions:
            _check_agents(actions)
        pursuer_action = core.action_components(actions["pursuer"], "pursuer")
        evader_action = core.action_components(actions["evader"], "evader")

        before, spec = self._game, self.spec
        next_state, captured, elapsed = core.transition_one(
            before.state, pursuer_action, evader_action, spec.dt, self.params
        )
        potential = 0.0
        if spec.reward_shaping is not None and not captured:
            potential = self._phi(next_state)
        after = self._game = game.advance(before, next_state, captured, elapsed, spec, potential)
        reward = game.reward(before, after, spec)
        truncated = game.truncated(after, spec)
        if captured or truncated:
            self.agents = []
        if self._renderer is not None:
            self._renderer.record(np.array(next_state))
            if self.render_mode == "human":
                self.render()
        return (
            self._observations(),
            {"pursuer": reward, "evader": -reward},
            {"pursuer": captured, "evader": captured},
            {"pursuer": truncated, "evader": truncated},
            self._infos(),
        )

    def state(self) -> FloatArray:
        """The raw state ``(xP, yP, vPx, vPy, xE, yE)``, a float64 (6,) copy."""
        if self._game is None:
            raise RuntimeError("call reset() before state()")
        return np.array(self._game.state)

    def render(self) -> npt.NDArray[np.uint8] | None:
        """An RGB frame (H, W, 3) uint8 in ``"rgb_array"`` mode; draws the window in ``"human"``."""
        if self._renderer is None:
            logger.warn(
                "render() was called without a render_mode: pass render_mode='rgb_array' or "
                "'human' to the constructor"
            )
            return None
        if self._game is None:
            raise RuntimeError("call reset() before render()")
        return self._renderer.render(
            np.array(self._game.state),
            self.params,
            self._game.time,
            game.info(self._game)["capture_time"],
        )

    def close(self) -> None:
        """Close the render window, if any."""
        if self._renderer is not None:
            self._renderer.close()

    # ---- helpers -----------------------------------------------------------------------------

    def _phi(self, state: FloatArray | core.State) -> float:
        if self.reward_shaping is None:
            return 0.0
        value = float(self.reward_shaping(np.array(state, dtype=np.float64)))
        if not math.isfinite(value):
            raise ValueError(f"reward_shaping returned {value} (must be finite) at state {state}")
        return value

    def _observations(self) -> dict[str, npt.NDArray[np.float32]]:
        assert self._game is not None
        obs = game.observation(self._game, self._obs_low, self._obs_high)
        return {"pursuer": obs, "evader": obs.copy()}

    def _infos(self) -> dict[str, dict[str, Any]]:
        assert self._game is not None
        info = game.info(self._game)
        return {"pursuer": info, "evader": dict(info)}


def _check_agents(actions: Mapping[str, npt.ArrayLike]) -> None:
    """``TypeError`` unless ``actions`` is a mapping, ``ValueError`` unless it has exactly one
    action for each agent."""
    if not isinstance(actions, Mapping):
        raise TypeError(
            f"step() takes a dict of actions keyed by agent ({', '.join(core.AGENTS)}), got "
            f"{type(actions).__name__}: {actions!r}"
        )
    unknown = set(actions) - set(core.AGENTS)
    if unknown:
        raise ValueError(f"actions for unknown agents {sorted(unknown)}: agents are {core.AGENTS}")
    for agent in core.AGENTS:
        if agent not in actions:
            raise ValueError(f"no action for {agent}: step() needs one for each of {core.AGENTS}")


parallel_env = PursuitEvasionParallelEnv
"""``parallel_env(**kwargs)``: the PettingZoo parallel environment (PettingZoo naming)."""
