"""The game as an RLlib ``MultiAgentEnv`` (the ``rllib`` extra; nothing else in ``pe_env`` imports
this module).

:class:`PursuitEvasionMultiAgentEnv` is a thin layer over the PettingZoo parallel env
(:class:`pe_env.parallel_env.PursuitEvasionParallelEnv`): the same game, step for step and bit
for bit (``tests/training/test_rllib.py`` checks it), with what RLlib's new API stack needs and
its own ``ParallelPettingZooEnv`` wrapper gets wrong:

* ``possible_agents``, ``observation_spaces`` and ``action_spaces`` (dicts keyed by agent) are
  set at construction (RLlib's wrapper leaves ``possible_agents`` empty until the first reset);
* ``reset(seed=...)`` passes the seed to the game (the wrapper drops it), so that a runner's
  episodes are reproducible;
* ``step`` returns the ``"__all__"`` keys of terminations and truncations, and the game's infos
  (``time``, ``captured``, ``capture_time``) unchanged;
* ``render()`` takes no arguments, as Gymnasium's and the game's (the wrapper passes a mode).

Options beyond the parallel env's arguments (all in the one ``config`` dict, which is what RLlib
passes as ``EnvContext``):

* ``opponents``: ``{role: spec}``, a registered opponent (``pe_env.registered_opponents()``) or a
  :class:`pe_env.Policy` object playing that role inside the env, on the raw state; that role is
  then not an agent of the env (one role learning against a fixed opponent). Default: none, both
  roles are agents.
* ``observation``: ``"raw"`` (default; the parallel env's ``(dx, dy, vPx, vPy)``) or
  ``"features"``: :func:`game_features` of it, the fixed scaling the SB3 agents use
  (``training.common.GameFeatures``), 7 floats.
* ``params``: a :class:`pe_env.GameParams` or a dict of its fields.
* ``shaping``: None, a potential ``Φ(state) -> float`` passed to the parallel env as
  ``reward_shaping``, or a ``"module:attr"`` string naming a factory ``(params) -> Φ``, imported
  and called once per game and process (a JSON-able config for remote runners;
  :mod:`training.rllib` passes ``"training.common:table_state_potential"`` for its default
  ``line_table`` setting).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from ray.rllib.env.multi_agent_env import MultiAgentEnv

from pe_env import core
from pe_env.parallel_env import PursuitEvasionParallelEnv
from pe_env.params import GameParams
from pe_env.policy import import_attribute, make_policy

__all__ = [
    "FEATURE_SIZE",
    "OBSERVATIONS",
    "PursuitEvasionMultiAgentEnv",
    "feature_space",
    "game_features",
]

OBSERVATIONS = ("raw", "features")
FEATURE_SIZE = 7
POSITION_SCALE = 5.0
SPEED_SCALE = 2.0
_MIN_RANGE = 1e-3


def game_features(
    obs: npt.ArrayLike, position_scale: float = POSITION_SCALE, speed_scale: float = SPEED_SCALE
) -> npt.NDArray[np.float32]:
    """``(dx, dy, vPx, vPy)`` observations ``(..., 4)`` -> features ``(..., 7)``, float32:
    ``dx / position_scale``, ``dy / position_scale``, ``vPx / speed_scale``, ``vPy / speed_scale``,
    the line-of-sight unit vector ``(dx, dy) / r`` and ``log(max(r, 1e-3))``, as
    ``training.common.GameFeatures`` computes them inside the SB3 policies."""
    x = np.asarray(obs, dtype=np.float32)
    if x.shape[-1:] != (core.OBSERVATION_SIZE,):
        raise ValueError(f"observations must have shape (..., 4), got {x.shape}")
    d = x[..., 0:2]
    r = np.sqrt(np.sum(d * d, axis=-1, keepdims=True))
    los = d / np.maximum(r, np.float32(1e-6))
    out = np.concatenate(
        [
            d / np.float32(position_scale),
            x[..., 2:4] / np.float32(speed_scale),
            los,
            np.log(np.maximum(r, np.float32(_MIN_RANGE))),
        ],
        axis=-1,
    )
    return out.astype(np.float32, copy=False)


def feature_space(raw: gym.spaces.Box) -> gym.spaces.Box:
    """The space of :func:`game_features` of observations in ``raw`` (with float32 slack)."""
    high = raw.high.astype(np.float64)
    far = math.hypot(high[0], high[1])
    upper = np.array(
        [
            high[0] / POSITION_SCALE,
            high[1] / POSITION_SCALE,
            high[2] / SPEED_SCALE,
            high[3] / SPEED_SCALE,
            1.0,
            1.0,
            math.log(far),
        ]
    )
    lower = -upper
    lower[6] = math.log(_MIN_RANGE)
    return gym.spaces.Box(
        (lower * (1 + 1e-5)).astype(np.float32),
        (upper * (1 + 1e-5) + 1e-6).astype(np.float32),
        dtype=np.float32,
    )


@functools.lru_cache(maxsize=8)
def _named_potential(spec: str, params: GameParams) -> Any:
    """A ``"module:attr"`` potential factory's potential, one per game and process (a runner's
    envs share it)."""
    try:
        factory = import_attribute(f"shaping {spec!r}", spec)
    except ImportError as error:
        raise ValueError(
            f"shaping {spec!r} names no importable potential factory: {error}"
        ) from error
    return factory(params)


def _shaping(spec: Any, params: GameParams) -> Any:
    if spec is None or spec == "none":
        return None
    if callable(spec):
        return spec
    if isinstance(spec, str) and spec.count(":") == 1:
        return _named_potential(spec, params)
    raise ValueError(
        f"shaping must be None, 'none', a callable potential or a 'module:attr' factory "
        f"(params) -> potential, got {spec!r}"
    )


class PursuitEvasionMultiAgentEnv(MultiAgentEnv):
    """The pursuit-evasion game for RLlib's new API stack (see the module docstring).

    ``PursuitEvasionMultiAgentEnv(config)`` or ``PursuitEvasionMultiAgentEnv(**config)``: the
    parallel env's arguments plus ``opponents``, ``observation`` and ``shaping``. Agents are
    ``"pursuer"`` and ``"evader"`` (those without an opponent); rewards, terminations,
    truncations and infos are the parallel env's, for those agents.
    """

    metadata = PursuitEvasionParallelEnv.metadata

    def __init__(self, config: Mapping[str, Any] | None = None, **kwargs: Any) -> None:
        options = dict(config or {})
        options.update(kwargs)
        opponents = dict(options.pop("opponents", None) or {})
        observation = options.pop("observation", "raw")
        shaping = options.pop("shaping", None)
        unknown_roles = set(opponents) - set(core.AGENTS)
        if unknown_roles:
            raise ValueError(
                f"opponents has unknown roles {sorted(unknown_roles)}: roles are {core.AGENTS}"
            )
        if len(opponents) == len(core.AGENTS):
            raise ValueError("opponents plays every role: at least one role must be an agent")
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {observation!r}")
        params = options.pop("params", None)
        if isinstance(params, Mapping):
            params = GameParams(**params)
        if "initial_distance" in options:
            options["initial_distance"] = tuple(options["initial_distance"])
        base = params if params is not None else GameParams()
        options["reward_shaping"] = _shaping(shaping or options.pop("reward_shaping", None), base)
        self.game = PursuitEvasionParallelEnv(params, **options)
        self.params = self.game.params
        self.observation = observation
        self.opponents = {
            role: make_policy(spec, role, self.game.params, dt=self.game.dt)
            for role, spec in opponents.items()
        }
        self.possible_agents = [a for a in core.AGENTS if a not in self.opponents]
        self.agents = []
        raw = self.game.observation_space("pursuer")
        space = raw if observation == "raw" else feature_space(raw)
        self.observation_spaces = {a: space for a in self.possible_agents}
        self.action_spaces = {a: self.game.action_space(a) for a in self.possible_agents}
        self.render_mode = self.game.render_mode
        super().__init__()

    # ---- the game ----------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """The parallel env's reset (seed and options passed through); the opponents are reset
        on the initial state (and seeded from ``seed``, as the role envs seed theirs)."""
        obs, infos = self.game.reset(seed=seed, options=options)
        state = self.game.state()[None]
        for i, opponent in enumerate(self.opponents.values()):
            if seed is not None and callable(getattr(opponent, "seed", None)):
                opponent.seed(np.random.SeedSequence(seed).spawn(i + 1)[i])
            opponent.reset(state)
        self.agents = list(self.possible_agents)
        return self._obs(obs), {a: infos[a] for a in self.agents}

    def step(
        self, action_dict: Mapping[str, Any]
    ) -> tuple[dict[str, Any], dict[str, float], dict[str, bool], dict[str, bool], dict[str, Any]]:
        """One step of the parallel env; the opponents act on the raw state first."""
        if self.opponents:
            extra = set(action_dict) - set(self.possible_agents)
            if extra:
                raise ValueError(
                    f"actions for {sorted(extra)}, played by the env's opponents: the agents "
                    f"are {self.possible_agents}"
                )
            state = self.game.state()[None]
            actions = dict(action_dict)
            for role, opponent in self.opponents.items():
                actions[role] = np.asarray(opponent.act(state), dtype=np.float64).reshape(2)
        else:
            actions = action_dict
        obs, rewards, terms, truncs, infos = self.game.step(actions)
        agents = self.possible_agents
        terminated = {a: terms[a] for a in agents}
        truncated = {a: truncs[a] for a in agents}
        terminated["__all__"] = any(terms.values())
        truncated["__all__"] = any(truncs.values())
        if terminated["__all__"] or truncated["__all__"]:
            self.agents = []
        return (
            self._obs(obs),
            {a: float(rewards[a]) for a in agents},
            terminated,
            truncated,
            {a: infos[a] for a in agents},
        )

    def state(self) -> npt.NDArray[np.float64]:
        """The raw state ``(xP, yP, vPx, vPy, xE, yE)`` (the parallel env's)."""
        return self.game.state()

    def render(self) -> Any:
        """The parallel env's frame (``render_mode`` set at construction)."""
        return self.game.render()

    def close(self) -> None:
        self.game.close()

    def _obs(self, obs: dict[str, npt.NDArray[np.float32]]) -> dict[str, Any]:
        if self.observation == "raw":
            return {a: obs[a] for a in self.possible_agents}
        return {a: game_features(obs[a]) for a in self.possible_agents}
