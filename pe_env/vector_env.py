"""The game for ``N`` envs at once: one role against a batched opponent, stepped in one NumPy pass.

Two front ends over one engine, :class:`GameBatch`:

* :class:`PursuitEvasionVectorEnv`, a :class:`gymnasium.vector.VectorEnv`, what
  ``gymnasium.make_vec("pe_env/Pursuer-v0", num_envs=N)`` (or ``"pe_env/Evader-v0"``) returns;
* :class:`PursuitEvasionVecEnv`, a stable-baselines3 ``VecEnv`` (:func:`make_sb3_vec_env`).

Both play exactly the games of ``N`` :class:`pe_env.role_env.RoleEnv` (same arguments, same
spaces, rewards, options, truncation and infos), through the same functions
(:func:`pe_env.core.transition` and :func:`pe_env.dynamics.step` for the physics and the
capture test, :mod:`pe_env.core` for observations, rewards, shaping and truncation). Env ``i``
seeded with ``seed + i`` draws its initial states from its own generator, exactly as a role env
reset with ``seed + i``, so the batch equals ``N`` role envs step for step, bit for bit, across
automatic resets (``tests/pe_env/test_vector_env.py``), for any deterministic opponent.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from pe_env import core, game
from pe_env.params import GameParams, env_default_params
from pe_env.policy import Policy, make_policy
from pe_env.role_env import OTHER_ROLE, Role

# PursuitEvasionVecEnv (stable-baselines3) is made on first access (SB3 is an optional dependency).
__all__ = [
    "GameBatch",
    "PursuitEvasionVectorEnv",
    "make_evader_vector_env",
    "make_pursuer_vector_env",
    "make_sb3_vec_env",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


class GameBatch(game.SpecFields):
    """``num_envs`` independent games of one role against one batched opponent, in arrays.

    The engine of both vector envs; it knows nothing of their auto-reset conventions. Arguments
    are those of :class:`pe_env.role_env.RoleEnv` (validated by
    :meth:`pe_env.game.EpisodeSpec.make`; the episode's rules are :mod:`pe_env.game`'s), except:

    * ``opponent``: a registered name, built once for the batch, or a :class:`pe_env.Policy`
      object whose ``act`` maps ``(N, 6)`` raw states to ``(N, 2)`` actions and whose
      ``reset(states, mask)`` re-plans the rows of ``mask`` (called on every automatic reset).
      A stochastic opponent (with ``seed``) draws for the whole batch from one generator, so its
      draws differ from those of ``N`` separate role envs.
    * ``reward_shaping``: a potential ``Φ`` of a batch, ``(N, 6) -> (N,)``. A potential written
      on the last axis (``s[..., 4] - s[..., 0]``) serves the scalar and the batched envs alike.
    * no ``render_mode``; and ``reset(options={"scenario": ...})`` is not supported (build the
      batch with ``scenario=`` instead: one set of bounds for every env).

    Attributes:
        spec: the :class:`pe_env.game.EpisodeSpec`.
        game: the batched :class:`pe_env.game.GameState`, whose fields the following read.
        states: (N, 6) float64 raw states (read-only views are handed to the opponent).
        steps: (N,) int64 steps played in each env's episode.
        time: (N,) float64 episode time (the capture time once captured).
        capture_time: (N,) float64 capture time, NaN before capture.
        potentials: (N,) float64 ``Φ`` of the current states (0 without shaping).
    """

    def __init__(
        self,
        num_envs: int,
        role: Role = "pursuer",
        opponent: str | Policy = "straight",
        *,
        opponent_kwargs: Mapping[str, Any] | None = None,
        **env_kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs must be a positive int, got {num_envs!r}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be a positive int, got {num_envs!r}")
        if env_kwargs.get("render_mode") is not None:
            raise ValueError(
                "the vector envs do not render: build a pe_env.RoleEnv with render_mode to "
                "watch a game"
            )
        if role not in OTHER_ROLE:
            raise ValueError(f"role must be 'pursuer' or 'evader', got {role!r}")
        spec = game.EpisodeSpec.make(**env_kwargs)
        self.spec = spec
        self.num_envs = int(num_envs)
        self.role: Role = role
        self.opponent_role: Role = OTHER_ROLE[role]
        self.opponent: Policy = make_policy(
            opponent, self.opponent_role, spec.params, dt=spec.dt, **dict(opponent_kwargs or {})
        )
        self.params = spec.params
        if self.reward_shaping is not None:
            self._probe_potential()
        self.render_mode = None
        self.observation_space = spec.observation_space()
        self.action_space = spec.action_space()
        self._obs_low = self.observation_space.low
        self._obs_high = self.observation_space.high
        self.game: game.GameState = game.start(np.zeros((self.num_envs, 6)))
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs

    @property
    def states(self) -> FloatArray:
        """(N, 6) float64 raw states."""
        return self.game.state

    @property
    def steps(self) -> npt.NDArray[np.int64]:
        """(N,) int64 steps played in each env's episode."""
        return self.game.steps

    @property
    def time(self) -> FloatArray:
        """(N,) float64 episode time (the capture time once captured)."""
        return self.game.time

    @property
    def clock(self) -> FloatArray:
        """(N,) float64 running sum of the steps' charges."""
        return self.game.clock

    @property
    def capture_time(self) -> FloatArray:
        """(N,) float64 capture time, NaN before capture."""
        return self.game.capture_time

    @property
    def potentials(self) -> FloatArray:
        """(N,) float64 ``Φ`` of the current states (0 without shaping)."""
        return self.game.potential

    # ---- randomness ---------------------------------------------------------------------------

    def seed(self, seeds: Sequence[int | None]) -> None:
        """Restart env ``i``'s generator from ``seeds[i]`` where it is not None (as
        ``RoleEnv.reset(seed=seeds[i])`` does), and a seedable opponent from ``seeds[0]``."""
        if len(seeds) != self.num_envs:
            raise ValueError(f"need {self.num_envs} seeds (one per env), got {len(seeds)}")
        self.seed_envs(seeds)
        if seeds[0] is not None:
            self.seed_opponent(seeds[0])

    def seed_envs(self, seeds: Sequence[int | None]) -> None:
        """Restart env ``i``'s generator from ``seeds[i]`` where it is not None."""
        if len(seeds) != self.num_envs:
            raise ValueError(f"need {self.num_envs} seeds (one per env), got {len(seeds)}")
        for i, seed in enumerate(seeds):
            if seed is not None:
                self._rngs[i], _ = seeding.np_random(int(seed))

    def seed_opponent(self, seed: int) -> None:
        """Seed a seedable opponent (a child of ``seed``, as a role env does)."""
        if callable(getattr(self.opponent, "seed", None)):
            self.opponent.seed(np.random.SeedSequence(int(seed)).spawn(1)[0])

    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        """Each env's generator (made from fresh entropy where never seeded)."""
        return tuple(self._rng(i) for i in range(self.num_envs))

    def _rng(self, i: int) -> np.random.Generator:
        rng = self._rngs[i]
        if rng is None:
            rng, _ = seeding.np_random()
            self._rngs[i] = rng
        return rng

    # ---- the games ----------------------------------------------------------------------------

    def initial_states(self, rows: npt.NDArray[np.intp] | None = None) -> FloatArray:
        """Default initial states, (len(rows), 6), of ``rows`` (all envs if None): the
        constructor's scenario start, else one draw per env from its own generator
        (:func:`pe_env.core.sample_initial_states`, as the role env draws)."""
        index = range(self.num_envs) if rows is None else np.asarray(rows).tolist()
        if self.scenario is not None:
            return np.tile(self.scenario.initial_state, (len(index), 1))
        if not len(index):
            return np.zeros((0, 6))
        draws = np.concatenate([self._rng(i).random((1, core.INITIAL_STATE_DRAWS)) for i in index])
        return core.initial_states(draws, self.params, self.initial_distance)

    def reset_rows(self, rows: npt.NDArray[np.intp] | None = None, states: Any = None) -> None:
        """Start new episodes in ``rows`` (all envs if None) and reset the opponent on them.

        ``states``: their initial raw states, ``(len(rows), 6)`` or one ``(6,)`` for all,
        validated as the role env's ``options["state"]``; by default :meth:`initial_states`.
        """
        index = np.arange(self.num_envs) if rows is None else np.asarray(rows, dtype=np.intp)
        if index.size == 0:
            return
        if states is None:
            states = self.initial_states(rows)
        states = core.validate_states(
            states, index.size, self.params, self.max_distance, self.horizon
        )
        game.restart_rows(self.game, index, states, self._phi(states))
        if rows is None:
            self.opponent.reset(self._read_only(self.states))
        else:
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[index] = True
            self.opponent.reset(self._read_only(self.states), mask)

    def play(self, actions: npt.ArrayLike) -> tuple[FloatArray, BoolArray, BoolArray]:
        """One step of every env: the learner's ``actions`` (N, 2), the opponent's from the states.

        Returns ``(rewards, terminated, truncated)`` for the learner's role, each (N,). Rows whose
        episode had ended are played on as well (a caller resets them before or after). A bad
        action raises ``ValueError`` and changes nothing.
        """
        n = self.num_envs
        actions = core.checked_actions(actions, n, self.role)
        opponent_actions = core.checked_actions(
            self.opponent.act(self._read_only(self.states)),
            n,
            f"{self.opponent_role} (opponent policy)",
        )
        if self.role == "pursuer":
            result = core.transition(self.states, actions, opponent_actions, self.dt, self.params)
        else:
            result = core.transition(self.states, opponent_actions, actions, self.dt, self.params)
        potentials = 0.0
        if self.reward_shaping is not None:
            potentials = self._phi(result.state)
        before = self.game
        after = self.game = game.advance(
            before, result.state, result.captured, result.elapsed, self.spec, potentials
        )
        reward = game.reward(before, after, self.spec)
        truncated = game.truncated(after, self.spec)
        # a copy: a reset of the ended rows restarts the game's arrays in place
        terminated = after.captured.copy()
        return (reward if self.role == "pursuer" else -reward), terminated, truncated

    def observations(self) -> npt.NDArray[np.float32]:
        """(N, 4) float32 observations of the current states, as the role envs return them."""
        return game.observation(self.game, self._obs_low, self._obs_high)

    def infos(self, rows: npt.NDArray[np.intp] | None = None) -> list[dict[str, Any]]:
        """The role envs' info dicts (``time``, ``captured``, ``capture_time``) of ``rows``."""
        return game.infos(self.game, rows)

    def _phi(self, states: FloatArray) -> FloatArray:
        if self.reward_shaping is None:
            return np.zeros(len(states))
        values = np.asarray(self.reward_shaping(self._read_only(states)), dtype=np.float64)
        if values.shape != (len(states),):
            raise ValueError(
                f"reward_shaping must map a batch of states (n, 6) to potentials (n,) in the "
                f"vector envs, got shape {values.shape} for n={len(states)}: write it on the "
                f"last axis, e.g. lambda s: -np.hypot(s[..., 4] - s[..., 0], s[..., 5] - s[..., 1])"
            )
        if not np.isfinite(values).all():
            row = int(np.argmin(np.isfinite(values)))
            raise ValueError(
                f"reward_shaping returned {values[row]} (must be finite) at state "
                f"{states[row].tolist()}"
            )
        return values

    # A batch size that cannot be mistaken for the state's length (6) or the position's (2).
    PROBE_SIZE = 7

    def _probe_potential(self) -> None:
        """Check the potential on a probe batch, whole and row by row: a potential written for
        one (6,) state indexes rows (``s[4]`` is the fifth state, not ``xE``) and gives other
        numbers for the batch than for its rows, even where the shape happens to fit."""
        from pe_env.core import INITIAL_STATE_DRAWS, initial_states

        rng = np.random.default_rng(0)  # its own generator: the envs' draws are not touched
        probe = initial_states(
            rng.random((self.PROBE_SIZE, INITIAL_STATE_DRAWS)), self.params, self.initial_distance
        )
        whole = self._phi(probe)
        rows = np.concatenate([self._phi(probe[i : i + 1]) for i in range(len(probe))])
        if not np.allclose(whole, rows, rtol=1e-9, atol=1e-12):
            raise ValueError(
                "reward_shaping gives a batch of states other potentials than its rows one by "
                "one: it must map (n, 6) raw states to (n,) potentials, row by row; write it on "
                "the last axis, e.g. lambda s: -np.hypot(s[..., 4] - s[..., 0], s[..., 5] - "
                "s[..., 1])"
            )

    @staticmethod
    def _read_only(array: FloatArray) -> FloatArray:
        view = array.view()
        view.flags.writeable = False
        return view


_NO_ROWS = np.zeros(0, dtype=np.intp)


def _seeds(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """Gymnasium's convention: None for all, ``seed + i`` for an int, else one per env."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"a list of seeds must have one per env ({n}), got {len(seeds)}")
    return seeds


def _reject_scenario(options: Mapping[str, Any]) -> None:
    if options.get("scenario") is not None:
        raise ValueError(
            "the vector envs play one set of bounds: build them with scenario=... instead of "
            "reset(options={'scenario': ...})"
        )


class PursuitEvasionVectorEnv(gym.vector.VectorEnv):
    """``N`` games of one role (``pe_env/Pursuer-v0`` or ``pe_env/Evader-v0``) as one Gymnasium
    vector env, stepped in one NumPy pass.

    ## Description

    The role env (:class:`pe_env.role_env.RoleEnv`) for ``num_envs`` games at once; see its
    docstring and :class:`GameBatch` for the game, the arguments and what differs for a batch
    (a batched opponent and shaping potential, no rendering, no per-episode scenario option).
    ``gymnasium.make_vec("pe_env/Pursuer-v1", num_envs=N, opponent="paper_replanned")`` returns this
    class.

    ## Spaces

    ``single_observation_space`` and ``single_action_space`` are the role env's;
    ``observation_space`` is ``Box(-high, high, (N, 4), float32)`` and ``action_space``
    ``Box(-1, 1, (N, 2), float32)`` (:func:`gymnasium.vector.utils.batch_space`). Rewards are
    float64 (N,), terminations and truncations bool (N,).

    ## Auto-reset

    ``autoreset_mode`` (``metadata["autoreset_mode"]``), as :class:`gymnasium.vector.SyncVectorEnv`:

    * ``NEXT_STEP`` (the default, Gymnasium's): the step that ends an episode returns its last
      observation; the next ``step`` resets those envs (their actions are ignored) and returns
      the first observation of the new episode with reward 0 and no termination or truncation.
    * ``SAME_STEP`` (what stable-baselines3 expects): the step that ends an episode resets at once
      and returns the new episode's first observation; the last one is in
      ``infos["final_obs"]`` (an object array, None for the other envs, mask
      ``infos["_final_obs"]``) and the last infos in ``infos["final_info"]`` (masks: the envs
      that ended).
    * ``DISABLED``: nothing is reset; reset ended envs with
      ``reset(options={"reset_mask": mask})``. Stepping an ended env raises.

    ## Seeding

    ``reset(seed=s)`` seeds env ``i`` with ``s + i`` (a list gives one seed per env), exactly as
    ``RoleEnv.reset(seed=s + i)``: each env has its own generator, continued by its automatic
    resets. With ``options={"reset_mask": mask}`` only the masked envs are re-seeded (env ``i``
    still with ``s + i``); the others keep their generators, so the batch still equals ``N`` role
    envs of which only those were reset with a seed. Seeding costs about 20 µs per env.

    ## Infos

    Vectorised, as Gymnasium's: ``infos["time"]`` (float64), ``infos["captured"]`` (bool) and
    ``infos["capture_time"]`` (float64, NaN before capture, where a role env says None), each with
    its all-true mask ``infos["_time"]``, ... .

    ## Options

    ``reset(options={"state": x0})`` with ``x0`` of shape (6,) (every env) or (N, 6);
    ``options={"reset_mask": mask}`` (bool (N,)) resets only those envs.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }

    def __init__(
        self,
        num_envs: int = 1,
        role: Role = "pursuer",
        opponent: str | Policy = "straight",
        *,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        opponent_kwargs: Mapping[str, Any] | None = None,
        **env_kwargs: Any,
    ) -> None:
        self.games = GameBatch(
            num_envs, role, opponent, opponent_kwargs=opponent_kwargs, **env_kwargs
        )
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.num_envs = self.games.num_envs
        self.render_mode = None
        self.single_observation_space = self.games.observation_space
        self.single_action_space = self.games.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._ended = np.zeros(self.num_envs, dtype=bool)
        self._started = False

    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        """Each env's generator, as :class:`gymnasium.vector.SyncVectorEnv` gives its envs'."""
        return self.games.np_random

    @property
    def params(self) -> GameParams:
        """The game's bounds (:class:`pe_env.GameParams`)."""
        return self.games.params

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: Mapping[str, Any] | None = None,
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        options = core.check_options(options, ("state", "reset_mask", "scenario"))
        _reject_scenario(options)
        rows = None
        mask = options.pop("reset_mask", None)
        if mask is not None:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(
                    f"options['reset_mask'] must be a bool array of shape ({self.num_envs},) "
                    f"with at least one True, got {mask!r}"
                )
            rows = np.flatnonzero(mask)
        if not self._started and rows is not None:
            raise RuntimeError("the first reset must reset every env (no reset_mask)")
        seeds = _seeds(seed, self.num_envs)
        if rows is None:
            self.games.seed(seeds)
        else:
            # Only the masked envs restart, so only they are re-seeded (env i with seed + i, as a
            # role env reset with that seed); the others keep their generators. A seedable
            # opponent is re-seeded from the first masked env's seed.
            masked = [None] * self.num_envs
            for i in rows:
                masked[i] = seeds[i]
            self.games.seed_envs(masked)
            if masked[rows[0]] is not None:
                self.games.seed_opponent(masked[rows[0]])
        self.games.reset_rows(rows, options.get("state"))
        if rows is None:
            self._ended[:] = False
        else:
            self._ended[rows] = False
        self._started = True
        return self.games.observations(), self._infos()

    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float32], FloatArray, BoolArray, BoolArray, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self.autoreset_mode is AutoresetMode.DISABLED and self._ended.any():
            raise RuntimeError(
                f"envs {np.flatnonzero(self._ended)[:10].tolist()} have ended: reset them with "
                "reset(options={'reset_mask': mask}) (autoreset_mode is DISABLED)"
            )
        games = self.games
        restart = self._ended.nonzero()[0] if self._ended.any() else _NO_ROWS
        rewards, terminated, truncated = games.play(actions)
        if self.autoreset_mode is AutoresetMode.NEXT_STEP and restart.size:
            games.reset_rows(restart)
            rewards[restart] = 0.0
            terminated[restart] = False
            truncated[restart] = False
        ended = terminated | truncated
        self._ended = ended
        if self.autoreset_mode is not AutoresetMode.SAME_STEP or not ended.any():
            return games.observations(), rewards, terminated, truncated, self._infos()
        final_obs = np.full(self.num_envs, None, dtype=object)
        rows = np.flatnonzero(ended)
        final_obs[rows] = list(games.observations()[rows])
        final_info = self._infos(mask=ended)
        games.reset_rows(rows)
        self._ended = np.zeros(self.num_envs, dtype=bool)
        infos = self._infos()
        infos.update(
            final_obs=final_obs, _final_obs=ended, final_info=final_info, _final_info=ended
        )
        return games.observations(), rewards, terminated, truncated, infos

    def _infos(self, mask: BoolArray | None = None) -> dict[str, Any]:
        if mask is None:
            mask = np.ones(self.num_envs, dtype=bool)
        infos = game.batch_info(self.games.game)
        for key in list(infos):
            infos[f"_{key}"] = mask
        return infos

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to release."""


def make_pursuer_vector_env(num_envs: int = 1, **kwargs: Any) -> PursuitEvasionVectorEnv:
    """``gymnasium.make_vec("pe_env/Pursuer-v1", num_envs)``: the pursuer's vector env."""
    return PursuitEvasionVectorEnv(num_envs, "pursuer", **kwargs)


def make_evader_vector_env(num_envs: int = 1, **kwargs: Any) -> PursuitEvasionVectorEnv:
    """``gymnasium.make_vec("pe_env/Evader-v1", num_envs)``: the evader's vector env."""
    return PursuitEvasionVectorEnv(num_envs, "evader", **kwargs)


def _v0(kwargs: dict[str, Any]) -> dict[str, Any]:
    if kwargs.get("params") is None:
        kwargs["params"] = env_default_params("v0")
    return kwargs


def make_pursuer_vector_env_v0(num_envs: int = 1, **kwargs: Any) -> PursuitEvasionVectorEnv:
    """``gymnasium.make_vec("pe_env/Pursuer-v0", num_envs)``: the v0 default game."""
    return PursuitEvasionVectorEnv(num_envs, "pursuer", **_v0(kwargs))


def make_evader_vector_env_v0(num_envs: int = 1, **kwargs: Any) -> PursuitEvasionVectorEnv:
    """``gymnasium.make_vec("pe_env/Evader-v0", num_envs)``: the v0 default game."""
    return PursuitEvasionVectorEnv(num_envs, "evader", **_v0(kwargs))


def _sb3_vec_env_class() -> type:
    """:class:`PursuitEvasionVecEnv`, defined on first use (stable-baselines3 is optional)."""
    from stable_baselines3.common.vec_env import VecEnv

    class PursuitEvasionVecEnv(VecEnv):
        __doc__ = _SB3_DOC
        __qualname__ = "PursuitEvasionVecEnv"

        def __init__(
            self,
            num_envs: int,
            role: Role = "pursuer",
            opponent: str | Policy = "straight",
            *,
            opponent_kwargs: Mapping[str, Any] | None = None,
            **env_kwargs: Any,
        ) -> None:
            self.games = GameBatch(
                num_envs, role, opponent, opponent_kwargs=opponent_kwargs, **env_kwargs
            )
            self._actions: npt.NDArray[np.float64] | None = None
            super().__init__(
                self.games.num_envs, self.games.observation_space, self.games.action_space
            )

        @property
        def params(self) -> GameParams:
            """The game's bounds (:class:`pe_env.GameParams`)."""
            return self.games.params

        def reset(self) -> npt.NDArray[np.float32]:
            games = self.games
            games.seed(self._seeds)
            for options in self._options:
                core.check_options(options, ("state", "scenario"))
                _reject_scenario(options)
            states = None
            given = [i for i, options in enumerate(self._options) if "state" in options]
            if given:  # the others draw, as in DummyVecEnv (a given start draws nothing)
                states = np.empty((self.num_envs, 6))
                drawn = np.setdiff1d(np.arange(self.num_envs), given)
                states[drawn] = games.initial_states(drawn)
                for i in given:
                    states[i] = core.validate_state(
                        self._options[i]["state"], games.params, games.max_distance, games.horizon
                    )
            games.reset_rows(None, states)
            self._reset_seeds()
            self._reset_options()
            self.reset_infos = games.infos()
            return games.observations()

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = actions

        def step_wait(
            self,
        ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], BoolArray, list[dict]]:
            if self._actions is None:
                raise RuntimeError("call step_async(actions) before step_wait()")
            games = self.games
            actions, self._actions = self._actions, None
            rewards, terminated, truncated = games.play(actions)
            dones = terminated | truncated
            infos = games.infos()
            for info, limit in zip(infos, (truncated & ~terminated).tolist(), strict=True):
                info["TimeLimit.truncated"] = limit
            if dones.any():
                rows = np.flatnonzero(dones)
                final = games.observations()[rows]
                for row, obs in zip(rows.tolist(), final, strict=True):
                    infos[row]["terminal_observation"] = obs
                games.reset_rows(rows)
                for row, info in zip(rows.tolist(), games.infos(rows), strict=True):
                    self.reset_infos[row] = info
            return games.observations(), rewards.astype(np.float32), dones, infos

        def close(self) -> None:
            """Nothing to release."""

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            """The batch's attribute ``attr_name`` (one value for every env)."""
            value = getattr(self.games, attr_name)
            return [value for _ in self._get_indices(indices)]

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            """Set ``attr_name`` of the batch, which all envs share (``indices`` must be all)."""
            if len(list(self._get_indices(indices))) != self.num_envs:
                raise ValueError("the envs of a batch share their attributes: set them for all")
            setattr(self.games, attr_name, value)

        def env_method(
            self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
        ) -> list[Any]:
            """Call the batch's method ``method_name`` once; its result for every env."""
            result = getattr(self.games, method_name)(*method_args, **method_kwargs)
            return [result for _ in self._get_indices(indices)]

        def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
            """No env of the batch is wrapped."""
            return [False for _ in self._get_indices(indices)]

        def get_images(self) -> list[None]:
            """The batch does not render."""
            return [None for _ in range(self.num_envs)]

    return PursuitEvasionVecEnv


_SB3_DOC = """``N`` games of one role as a stable-baselines3 ``VecEnv``, stepped in one NumPy pass.

The arguments are :class:`GameBatch`'s (those of :class:`pe_env.role_env.RoleEnv`, with a batched
opponent). SB3's conventions, as its ``DummyVecEnv`` over ``N`` role envs: an ended episode is
reset in the same step (the new episode's first observation is returned, the last one is
``infos[i]["terminal_observation"]``), ``dones = terminated | truncated``,
``infos[i]["TimeLimit.truncated"]`` marks time limits, rewards are float32. Each info dict also has
the role env's ``time``, ``captured`` and ``capture_time`` (None before capture). ``seed(s)``
seeds env ``i`` with ``s + i`` at the next ``reset()``, ``set_options({"state": x0})`` starts
there. ``get_attr`` reads the batch's attributes (``params``, ``dt``, ...), the same for every env.
"""


def __getattr__(name: str) -> Any:
    if name == "PursuitEvasionVecEnv":
        cls = _sb3_vec_env_class()
        globals()[name] = cls
        return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def make_sb3_vec_env(
    num_envs: int,
    role: Role = "pursuer",
    opponent: str | Policy = "straight",
    *,
    seed: int | None = None,
    monitor: bool = True,
    **kwargs: Any,
) -> Any:
    """``num_envs`` games of ``role`` as a stable-baselines3 ``VecEnv``, ready for ``PPO(...)``.

    Args:
        num_envs, role, opponent: as :class:`GameBatch` (``kwargs`` are its other arguments:
            ``params``, ``dt``, ``max_time``, ``reward_shaping``, ...).
        seed: env ``i`` is seeded with ``seed + i`` at the first ``reset()`` (SB3's
            ``VecEnv.seed``); None draws fresh entropy.
        monitor: wrap the batch in SB3's ``VecMonitor`` (the default), so that SB3 logs episode
            returns and lengths (``rollout/ep_rew_mean``) and ``model.ep_info_buffer`` fills;
            ``False`` gives the bare :class:`PursuitEvasionVecEnv`.

    SB3 does not take Gymnasium's vector envs (``gymnasium.make_vec``); this is the batched env
    for it. With the defaults (dt 0.01, 60 s) an episode is up to 6000 steps: a short run ends no
    episode and logs no episode statistics; ``max_time`` shortens them.
    """
    from pe_env import vector_env

    env = vector_env.PursuitEvasionVecEnv(num_envs, role, opponent, **kwargs)
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise TypeError(f"seed must be an int or None, got {seed!r}")
        env.seed(int(seed))
    if monitor:
        from stable_baselines3.common.vec_env import VecMonitor

        env = VecMonitor(env)
    return env
