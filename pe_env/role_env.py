"""Gymnasium single-agent views of the game: one role learns, the other is a fixed policy.

``pe_env/Pursuer-v1`` (:class:`PursuerEnv`) and ``pe_env/Evader-v1`` (:class:`EvaderEnv`) are
registered on ``import pe_env``; ``-v0`` (:class:`PursuerEnvV0`, :class:`EvaderEnvV0`) keeps the
previous default game for one release.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from pe_env.core import action_components
from pe_env.parallel_env import PursuitEvasionParallelEnv
from pe_env.params import GameParams, env_default_params
from pe_env.policy import Policy, make_policy

__all__ = [
    "OTHER_ROLE",
    "EvaderEnv",
    "EvaderEnvV0",
    "PursuerEnv",
    "PursuerEnvV0",
    "Role",
    "RoleEnv",
]

FloatArray = npt.NDArray[np.float64]
Role = Literal["pursuer", "evader"]
OTHER_ROLE: dict[str, Role] = {"pursuer": "evader", "evader": "pursuer"}
"""The other role of each role."""


class RoleEnv(gym.Env):
    """One role of ``pursuit_evasion_v1`` against a fixed ``opponent``, as a Gymnasium env.

    ## Description

    The learning agent plays ``role`` ("pursuer" or "evader") of the parallel environment
    :class:`pe_env.parallel_env.PursuitEvasionParallelEnv` (see its docstring for the game), which
    this env holds and steps; the opponent acts each step from the raw state
    (:meth:`state`). ``PursuerEnv`` and ``EvaderEnv`` fix the role.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``, projected onto the unit disk when ``|a| > 1``: the pursuer's
    thrust is ``pursuer_max_accel * a``, the evader's velocity ``evader_max_speed * a``. NaN, inf
    or a wrong shape raises ``ValueError`` naming the role, and nothing changes.

    ## Observation Space

    The parallel env's: ``Box(-high, high, (4,), float32)`` holding
    ``(xE - xP, yE - yP, vPx, vPy)``, with ``high = (max_distance, max_distance, v̄_P, v̄_P)``.

    ## Rewards

    The role's reward in the parallel env: the pursuer gets ``-dt`` per step (on the capture step,
    minus the time to contact), the evader ``+dt``; so the pursuer's return is ``-capture_time``.
    ``capture_bonus`` and ``reward_shaping`` apply as there.

    ## Starting State

    As the parallel env: random by default, ``options={"state": x0}`` or
    ``options={"scenario": "II"}``. The opponent is ``reset`` with the initial raw state; a
    stochastic opponent with a ``seed`` method is seeded from ``reset(seed=...)`` (a child of that
    seed, so env and opponent draws are independent and reproducible).

    ## Episode End

    Termination at capture; truncation at ``max_time`` (``ceil(max_time / dt)`` steps), handled
    here (the registration has ``max_episode_steps=None``).

    ## Infos

    ``"time"``, ``"captured"`` and ``"capture_time"`` (None before capture), as the parallel env.

    ## Arguments

    ```python
    import gymnasium as gym
    import pe_env
    env = gym.make("pe_env/Pursuer-v1", opponent="paper_replanned", params=pe_env.GameParams())
    ```

    * ``role``: "pursuer" or "evader" (fixed by ``PursuerEnv``/``EvaderEnv``).
    * ``opponent``: a registered name (:func:`pe_env.policy.registered_opponents`; "straight" by
      default, "paper_replanned" for the benchmark) or a :class:`pe_env.policy.Policy` object.
      Named opponents are built with ``(params, dt=dt, **opponent_kwargs)``, again for a
      scenario's bounds when ``options["scenario"]`` changes them; an object is used as given.
    * ``opponent_kwargs``: extra keyword arguments for a named opponent's factory.
    * every other keyword (``params``, ``scenario``, ``dt``, ``max_time``, ``initial_distance``,
      ``max_distance``, ``capture_bonus``, ``reward_shaping``, ``shaping_gamma``,
      ``render_mode``) goes to the parallel env.

    ## Version History

    * v1: the default capture radius is 0.2 (was 0.1, below the default bounds' side-step
      radius 0.125: an evader can avoid capture for ever there, so the feedback game has no
      finite value). ``-v0`` keeps 0.1 for one release.
    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 100}

    def __init__(
        self,
        role: Role = "pursuer",
        opponent: str | Policy = "straight",
        *,
        opponent_kwargs: Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        **env_kwargs: Any,
    ) -> None:
        if role not in OTHER_ROLE:
            raise ValueError(f"role must be 'pursuer' or 'evader', got {role!r}")
        self.role: Role = role
        self.opponent_role: Role = OTHER_ROLE[role]
        self.parallel_env = PursuitEvasionParallelEnv(render_mode=render_mode, **env_kwargs)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": self.parallel_env.metadata["render_fps"]}
        self.observation_space = self.parallel_env.observation_space(role)
        self.action_space = self.parallel_env.action_space(role)
        self._opponent_spec = opponent
        self._opponent_kwargs = dict(opponent_kwargs or {})
        self._opponents: dict[GameParams, Policy] = {}
        self.opponent = self._opponent_for(self.parallel_env.params)

    @property
    def params(self) -> GameParams:
        """The bounds of the current episode (the parallel env's)."""
        return self.parallel_env.params

    def state(self) -> FloatArray:
        """The raw state ``(xP, yP, vPx, vPy, xE, yE)``, a float64 (6,) copy."""
        return self.parallel_env.state()

    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        # One generator for the episode's randomness: the env's own, seeded above.
        self.parallel_env.np_random = self.np_random
        observations, infos = self.parallel_env.reset(options=options)
        self.opponent = self._opponent_for(self.parallel_env.params)
        if seed is not None and callable(getattr(self.opponent, "seed", None)):
            self.opponent.seed(np.random.SeedSequence(seed).spawn(1)[0])
        self.opponent.reset(self.parallel_env.state())
        return observations[self.role], infos[self.role]

    def step(
        self, action: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        if not self.parallel_env.agents:
            raise RuntimeError("call reset() before step(), and again once an episode has ended")
        # Checked before the opponent acts, so that a bad action leaves the opponent untouched too.
        action = action_components(action, self.role)
        opponent_action = action_components(
            self.opponent.act(self.parallel_env.state()), f"{self.opponent_role} (opponent policy)"
        )
        observations, rewards, terminations, truncations, infos = self.parallel_env.step(
            {self.role: action, self.opponent_role: opponent_action}
        )
        role = self.role
        return observations[role], rewards[role], terminations[role], truncations[role], infos[role]

    def render(self) -> npt.NDArray[np.uint8] | None:
        return self.parallel_env.render()

    def close(self) -> None:
        self.parallel_env.close()

    def _opponent_for(self, params: GameParams) -> Policy:
        if not isinstance(self._opponent_spec, str):
            return make_policy(self._opponent_spec, self.opponent_role, params)
        if params not in self._opponents:
            self._opponents[params] = make_policy(
                self._opponent_spec,
                self.opponent_role,
                params,
                dt=self.parallel_env.dt,
                **self._opponent_kwargs,
            )
        return self._opponents[params]


class PursuerEnv(RoleEnv):
    """``pe_env/Pursuer-v1``: learn the pursuer against ``opponent`` (an evader policy); see
    :class:`RoleEnv`."""

    def __init__(self, opponent: str | Policy = "straight", **kwargs: Any) -> None:
        super().__init__("pursuer", opponent, **kwargs)


class EvaderEnv(RoleEnv):
    """``pe_env/Evader-v1``: learn the evader against ``opponent`` (a pursuer policy); see
    :class:`RoleEnv`."""

    def __init__(self, opponent: str | Policy = "straight", **kwargs: Any) -> None:
        super().__init__("evader", opponent, **kwargs)


def _v0(kwargs: dict[str, Any]) -> dict[str, Any]:
    if kwargs.get("params") is None:
        kwargs["params"] = env_default_params("v0")
    return kwargs


class PursuerEnvV0(PursuerEnv):
    """``pe_env/Pursuer-v0``: :class:`PursuerEnv` with the v0 default game (capture radius 0.1,
    below the side-step radius), kept for one release."""

    def __init__(self, opponent: str | Policy = "straight", **kwargs: Any) -> None:
        super().__init__(opponent, **_v0(kwargs))


class EvaderEnvV0(EvaderEnv):
    """``pe_env/Evader-v0``: :class:`EvaderEnv` with the v0 default game, kept for one release."""

    def __init__(self, opponent: str | Policy = "straight", **kwargs: Any) -> None:
        super().__init__(opponent, **_v0(kwargs))
