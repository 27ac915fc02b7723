"""What training and evaluation share: the policy's input scaling, the shaping potential, PPO
checkpoints as game policies, the batched evaluation rollout, and atomic checkpoint files.

Everything here acts through the environments' own engine (:func:`pe_env.rollout.batch_rollout`,
on :func:`pe_env.core.transition`) and observation function (:func:`pe_env.core.observe_clipped`),
so a PPO policy sees in evaluation and as an opponent exactly what it saw as a learner.
"""

from __future__ import annotations

import functools
import os
import re
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
import torch
from stable_baselines3.common.distributions import (
    DiagGaussianDistribution,
    StateDependentNoiseDistribution,
)
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from pe_env import core
from pe_env.params import GameParams
from pe_env.policy import Policy, as_state_batch, make_policy
from pe_env.rollout import batch_rollout

__all__ = [
    "SHAPINGS",
    "VALUE_SOURCES",
    "CheckpointError",
    "GameFeatures",
    "NashValueTable",
    "PPOPolicy",
    "ValueTable",
    "checkpoint_paths",
    "load_ppo",
    "make_opponent",
    "play_batch",
    "save_atomic",
    "shaping_potential",
    "table_potential",
    "table_state_potential",
    "value_potential",
]

FloatArray = npt.NDArray[np.float64]
CHECKPOINT_PATTERN = re.compile(r"^ckpt_(\d{10})\.zip$")


class CheckpointError(RuntimeError):
    """A checkpoint file that cannot be read (truncated, corrupt, or not a PPO checkpoint)."""


class ScaledFeatures(BaseFeaturesExtractor):
    """A parameter-free features extractor of the observation ``(dx, dy, vPx, vPy)`` with fixed
    ``position_scale`` and ``speed_scale`` (``ValueError`` unless both are > 0), stored in the
    checkpoint with the policy; a subclass sets ``FEATURES`` (its width) and ``forward``."""

    FEATURES: int

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        position_scale: float = 5.0,
        speed_scale: float = 2.0,
    ) -> None:
        if not (position_scale > 0.0 and speed_scale > 0.0):
            raise ValueError(
                f"position_scale ({position_scale}) and speed_scale ({speed_scale}) must be > 0"
            )
        super().__init__(observation_space, features_dim=self.FEATURES)
        self.position_scale, self.speed_scale = float(position_scale), float(speed_scale)


class GameFeatures(ScaledFeatures):
    """Fixed (parameter-free) scaling of the observation ``(dx, dy, vPx, vPy)`` for the MLP.

    Features, 7 per observation: ``dx / position_scale``, ``dy / position_scale``,
    ``vPx / speed_scale``, ``vPy / speed_scale``, the line-of-sight unit vector ``(dx, dy) / r``
    and ``log(max(r, 1e-3))``. The scales are stored in the checkpoint with the policy, so a loaded
    model acts on raw env observations with no separate normalisation file.
    """

    FEATURES = 7

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        d = observations[..., 0:2]
        v = observations[..., 2:4]
        r = torch.linalg.vector_norm(d, dim=-1, keepdim=True)
        los = d / torch.clamp(r, min=1e-6)
        return torch.cat(
            [
                d / self.position_scale,
                v / self.speed_scale,
                los,
                torch.log(torch.clamp(r, min=1e-3)),
            ],
            dim=-1,
        )


VALUE_SOURCES = ("straight_line", "paper")
"""What a value potential reads: the exact straight-line value of the environment's dynamics
(:func:`baselines.straight_line.straight_line_value`) or the paper's (:func:`baselines.nash.value`,
bang-coast pursuers)."""


def _point_value(source: str, params: GameParams) -> Callable[[FloatArray], FloatArray]:
    """``V`` at point capture of ``(N, 6)`` states, from ``source`` (:data:`VALUE_SOURCES`)."""
    if source not in VALUE_SOURCES:
        raise ValueError(f"a value source must be one of {VALUE_SOURCES}, got {source!r}")
    point = params.replace(capture_radius=0.0)  # the fast solvers; any potential is exact
    if source == "paper":
        from baselines.nash import value

        return lambda states: np.asarray(value(states, point), dtype=np.float64)
    from baselines.straight_line import straight_line_value

    return lambda states: np.asarray(straight_line_value(states, point).capture_time)


def value_potential(
    params: GameParams, source: str = "straight_line"
) -> Callable[[FloatArray], FloatArray]:
    """``Φ(s) = -V(s)``, a value of the game (point capture) as a shaping potential on ``(N, 6)``
    states, solved at every call (:class:`ValueTable` is the fast tabulated one).

    Added as ``γ Φ(s') - Φ(s)`` to the pursuer's reward (and negated for the evader), it makes the
    shaped return of optimal play against a committed evader about zero from every state and
    leaves the optimal policies of the game unchanged (Ng, Harada and Russell, 1999). Scores
    never include it. ``source``: :data:`VALUE_SOURCES`.
    """
    solve = _point_value(source, params)

    def potential(states: FloatArray) -> FloatArray:
        return -solve(np.asarray(states, dtype=np.float64).reshape(-1, 6))

    return potential


class ValueTable:
    """``V`` (point capture) tabulated once, interpolated in microseconds: by default the exact
    straight-line value of the environment's dynamics, or the paper's (``source="paper"``).

    The game is invariant under rotations and reflections, so ``V`` depends on the distance
    ``r``, the pursuer's speed ``|vP|`` and the angle between ``vP`` and the line of sight only.
    The table holds ``V`` on a grid of these three (``r`` in ``[0, r_max]``, denser near 0;
    ``|vP|`` in ``[0, v̄P]``; the angle in ``[0, π]``) and interpolates it trilinearly; beyond
    ``r_max`` it extrapolates at the closing speed ``v̄P - v̄E``. As a shaping potential this is
    exactly potential-based (any ``Φ`` of the state is), and only the guidance is approximate.
    Building the default grid takes about a second.

    Args:
        params: the game's bounds.
        source: :data:`VALUE_SOURCES`.
        r_max, n_distance, n_speed, n_angle: the grid.
    """

    def __init__(
        self,
        params: GameParams,
        source: str = "straight_line",
        r_max: float = 24.0,
        n_distance: int = 64,
        n_speed: int = 17,
        n_angle: int = 33,
    ) -> None:
        from scipy.interpolate import RegularGridInterpolator

        solve = _point_value(source, params)
        self.params = params
        self.source = source
        self.r_max = float(r_max)
        self.distance = self.r_max * np.linspace(0.0, 1.0, n_distance) ** 2
        self.speed = np.linspace(0.0, params.pursuer_max_speed, n_speed)
        self.angle = np.linspace(0.0, np.pi, n_angle)
        r, s, a = np.meshgrid(self.distance, self.speed, self.angle, indexing="ij")
        states = np.zeros((r.size, 6))
        states[:, 2] = (s * np.cos(a)).ravel()
        states[:, 3] = (s * np.sin(a)).ravel()
        states[:, 4] = r.ravel()  # the evader on the +x axis
        # Point capture (the radius paths are slower); a potential need not be the value of the
        # game played, it only guides.
        self.values = solve(states).reshape(r.shape)
        self._interp = RegularGridInterpolator((self.distance, self.speed, self.angle), self.values)

    def __call__(self, states: npt.ArrayLike) -> FloatArray:
        """``V`` of (N, 6) states (or (6,)), (N,) float64."""
        batch = np.asarray(states, dtype=np.float64).reshape(-1, 6)
        d = batch[:, 4:6] - batch[:, 0:2]
        v = batch[:, 2:4]
        r = np.hypot(d[:, 0], d[:, 1])
        speed = np.minimum(np.hypot(v[:, 0], v[:, 1]), self.params.pursuer_max_speed)
        cos = np.einsum("ij,ij->i", d, v) / np.maximum(r * speed, 1e-300)
        angle = np.arccos(np.clip(np.where(r * speed > 0.0, cos, 1.0), -1.0, 1.0))
        beyond = np.maximum(r - self.r_max, 0.0)
        points = np.stack([np.minimum(r, self.r_max), speed, angle], axis=-1)
        closing = self.params.pursuer_max_speed - self.params.evader_max_speed
        out = self._interp(points) + beyond / closing
        out[r <= self.params.capture_radius] = 0.0
        return out


class NashValueTable(ValueTable):
    """:class:`ValueTable` of the paper's value (``source="paper"``)."""

    def __init__(self, params: GameParams, **grid: Any) -> None:
        super().__init__(params, "paper", **grid)


def table_potential(
    params: GameParams, source: str = "straight_line"
) -> Callable[[FloatArray], FloatArray]:
    """``Φ(s) = -V(s)`` on ``(N, 6)`` states from a :class:`ValueTable` (the default shaping)."""
    table = ValueTable(params, source)

    def potential(states: FloatArray) -> FloatArray:
        return -table(states)

    return potential


def table_state_potential(
    params: GameParams, source: str = "straight_line"
) -> Callable[[FloatArray], float]:
    """``Φ(s) = -V(s)`` of one (6,) state from a :class:`ValueTable` (the parallel env's and the
    RLlib adapter's ``reward_shaping``)."""
    return _one_state(table_potential(params, source))


def _one_state(batched: Callable[[FloatArray], FloatArray]) -> Callable[[FloatArray], float]:
    """The potential of one (6,) state (a float) from a batched one."""

    def potential(state: FloatArray) -> float:
        return float(batched(state)[0])

    return potential


def paper_table_state_potential(params: GameParams) -> Callable[[FloatArray], float]:
    """:func:`table_state_potential` of the paper's value."""
    return table_state_potential(params, "paper")


def feedback_potential(params: GameParams) -> Callable[[FloatArray], FloatArray]:
    """``Φ(s) = -W(s)``: the feedback game's value (the midpoint of the HJI grid's bracket,
    :func:`baselines.hji.feedback_value`) of ``(N, 6)`` states as a shaping potential; beyond the
    grid's reach it extrapolates at the closing speed ``v̄P - v̄E``, as :class:`ValueTable` does.

    Unlike the straight-line value, ``W`` knows that a pursuer coming in too fast is dodged: a
    pass that will miss costs the pursuer (and pays the evader) at once in the shaped reward,
    which is what a learner from scratch is slowest to find. Raises ``ValueError`` when none of
    the shipped grids (``baselines/data/hji_*.npz``) serves ``params``."""
    from baselines.hji.grid import Scale, resolve_grid
    from baselines.hji.value import feedback_value

    grid = resolve_grid(params, None)
    reach = grid.rho_max / Scale.between(params, grid).length * (1.0 - 1e-9)
    closing = params.pursuer_max_speed - params.evader_max_speed

    def potential(states: FloatArray) -> FloatArray:
        batch = np.array(states, dtype=np.float64).reshape(-1, 6)
        d = batch[:, 4:6] - batch[:, 0:2]
        r = np.hypot(d[:, 0], d[:, 1])
        beyond = np.maximum(r - reach, 0.0)
        far = beyond > 0.0
        batch[far, 4:6] = batch[far, 0:2] + d[far] * (reach / r[far])[:, None]
        speed = np.hypot(batch[:, 2], batch[:, 3])
        over = speed > params.pursuer_max_speed
        batch[over, 2:4] *= (params.pursuer_max_speed / speed[over])[:, None]
        w = feedback_value(batch, params, grid)
        return -(0.5 * (w.lower + w.upper) + beyond / closing)

    return potential


def feedback_state_potential(params: GameParams) -> Callable[[FloatArray], float]:
    """:func:`feedback_potential` of one (6,) state (the parallel env's and the RLlib adapter's
    ``reward_shaping``)."""
    return _one_state(feedback_potential(params))


SHAPINGS: dict[str, Callable[[GameParams], Callable[[FloatArray], FloatArray]] | None] = {
    "none": None,
    "line_table": functools.partial(table_potential, source="straight_line"),
    "line_value": functools.partial(value_potential, source="straight_line"),
    "nash_table": functools.partial(table_potential, source="paper"),
    "nash_value": functools.partial(value_potential, source="paper"),
    "hji_table": feedback_potential,
}
"""The trainers' ``shaping`` settings, each the factory of its batched potential (of the game's
parameters). ``line_*``: the exact straight-line value of the environment's dynamics (the
default, ``line_table``), tabulated or solved at every call; ``nash_*``: the paper's value,
bang-coast pursuers; ``hji_table``: the feedback game's value ``W`` from the shipped HJI grid
(:func:`feedback_potential`)."""


def shaping_potential(name: str, params: GameParams) -> Callable[[FloatArray], FloatArray] | None:
    """The batched potential of a :data:`SHAPINGS` setting (None for ``"none"``)."""
    if name not in SHAPINGS:
        raise ValueError(f"shaping must be one of {tuple(SHAPINGS)}, got {name!r}")
    factory = SHAPINGS[name]
    return None if factory is None else factory(params)


# ---- checkpoints ------------------------------------------------------------------------------


def save_atomic(model: Any, path: str | os.PathLike[str]) -> Path:
    """Save an SB3 model to ``path`` atomically: a temporary file in the same directory, flushed
    to disk, then ``os.replace``; an interrupted save leaves the old file (if any) intact."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            model.save(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def checkpoint_paths(directory: str | os.PathLike[str]) -> list[Path]:
    """The run's periodic checkpoints ``ckpt_<timesteps>.zip`` in ``directory``, oldest first."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    found = [
        (int(m.group(1)), p) for p in directory.iterdir() if (m := CHECKPOINT_PATTERN.match(p.name))
    ]
    return [p for _, p in sorted(found)]


def load_ppo(path: str | os.PathLike[str], env: Any = None, **kwargs: Any) -> Any:
    """``stable_baselines3.PPO.load`` with a clear error for a missing, truncated or corrupt
    file."""
    from stable_baselines3 import PPO

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
            names = set(archive.namelist())
        if bad is not None:
            raise zipfile.BadZipFile(f"member {bad!r} fails its CRC check")
        if not {"data", "policy.pth"} <= names:
            raise zipfile.BadZipFile(f"no 'data'/'policy.pth' members (has {sorted(names)})")
        return PPO.load(path, env=env, device="cpu", **kwargs)
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, RuntimeError) as error:
        others = [p.name for p in checkpoint_paths(path.parent) if p != path]
        hint = f"; other checkpoints there: {', '.join(others)}" if others else ""
        raise CheckpointError(
            f"checkpoint {path} is truncated or corrupt and cannot be loaded ({error}). Nothing "
            f"else was changed: pass an earlier checkpoint to --resume{hint}"
        ) from error


class PPOPolicy:
    """A PPO checkpoint (or model) as a :class:`pe_env.Policy` on raw ``(N, 6)`` states.

    Acts deterministically (the mean action) on the observations the role env would give:
    :func:`pe_env.core.observe_clipped` with the model's observation-space bounds. A checkpoint
    trained by :mod:`training.train` records its role and game (``model.pe_env``, in
    ``trained``); playing it in the other role is a ``ValueError``.
    """

    def __init__(self, model: Any, role: str, name: str = "ppo") -> None:
        if isinstance(model, (str, os.PathLike)):
            name = Path(model).stem if name == "ppo" else name
            model = load_ppo(model)
        trained = getattr(model, "pe_env", None)
        if isinstance(trained, dict) and trained.get("role") not in (None, role):
            raise ValueError(
                f"checkpoint {name!r} was trained as the {trained['role']} "
                f"({trained.get('env_id')}, {trained.get('params')}); it cannot play the {role}"
            )
        self.model = model
        self.role = role
        self.name = name
        self.trained = trained
        space = model.observation_space
        self._low, self._high = space.low, space.high
        # A Gaussian (or unsquashed gSDE) head's deterministic action is its mean.
        dist = getattr(model.policy, "action_dist", None)
        self._plain_mean = (
            isinstance(model.policy, ActorCriticPolicy)
            and isinstance(dist, (DiagGaussianDistribution, StateDependentNoiseDistribution))
            and getattr(dist, "bijector", None) is None
        )

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        """Memoryless: nothing to plan."""

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        actions = self.act_observations(core.observe_clipped(batch, self._low, self._high))
        return actions[0] if single else actions

    def act_observations(self, obs: npt.NDArray[np.float32]) -> FloatArray:
        """Deterministic actions (N, 2) for observations (N, 4), clipped to the action box as
        ``model.predict(obs, deterministic=True)`` does (without its per-call overhead)."""
        policy = self.model.policy
        if policy.training:
            policy.set_training_mode(False)
        with torch.no_grad():
            obs_t = torch.as_tensor(obs, dtype=torch.float32)
            if self._plain_mean:
                # ``_predict``'s own computation of the mode, without building the distribution
                # (for gSDE its covariance, a third of the call): the same tensors, bit for bit.
                features = BasePolicy.extract_features(policy, obs_t, policy.pi_features_extractor)
                mean = policy.action_net(policy.mlp_extractor.forward_actor(features))
            else:
                mean = policy._predict(obs_t, deterministic=True)
        space = self.model.action_space
        return np.clip(mean.numpy().astype(np.float64), space.low, space.high).reshape(-1, 2)

    def __repr__(self) -> str:
        return f"PPOPolicy({self.name!r}, role={self.role!r})"


def make_opponent(spec: str | Policy, role: str, params: GameParams, dt: float) -> Policy:
    """A policy for ``role`` from a registered name, a ``.zip`` PPO checkpoint path (or
    ``ppo:<path>``), an RLlib checkpoint of :mod:`training.rllib` (``rllib:<dir>``, or the
    directory; needs the ``rllib`` extra), or a policy object (returned as is). The schemes are
    the registry's (:mod:`training.opponents`); a bare path is given its scheme here."""
    if isinstance(spec, str) and ":" not in spec:
        if spec.endswith(".zip"):
            spec = f"ppo:{spec}"
        elif _is_rllib_spec(spec):
            spec = f"rllib:{spec}"
    return make_policy(spec, role, params, dt=dt)  # type: ignore[arg-type]


def _is_rllib_spec(spec: str) -> bool:
    """``rllib:<path>``, or a directory holding an RLlib checkpoint of :mod:`training.rllib`
    (``pe_env.json``; the same test as :func:`training.rllib_policy.is_rllib_spec`, without
    importing Ray)."""
    if spec.startswith("rllib:"):
        return True
    path = Path(spec)
    return path.is_dir() and any((p / "pe_env.json").is_file() for p in (path, path / "final"))


def policy_name(spec: str | Policy) -> str:
    """A short label: the name, ``<run>/<file>`` for a run's checkpoint, the stem for others."""
    if isinstance(spec, str):
        if _is_rllib_spec(spec):
            path = Path(spec.removeprefix("rllib:"))
            return f"rllib:{path.parent.name}/{path.name}"
        if not spec.endswith(".zip"):
            return spec
        path = Path(spec.removeprefix("ppo:"))
        return (
            path.stem
            if path.parent.name in ("pretrained", "")
            else f"{path.parent.name}/{path.stem}"
        )
    return getattr(spec, "name", type(spec).__name__)


# ---- evaluation rollouts ----------------------------------------------------------------------


@dataclass(frozen=True)
class BatchResult:
    """Games played from ``N`` initial states.

    Attributes:
        initial_states: (N, 6) raw states.
        capture_time: (N,) seconds, ``inf`` where not captured within ``max_time``.
        trajectories: (T + 1, K, 6) states of the first ``K`` games (``record``), frozen after
            their end; None if not recorded.
    """

    initial_states: FloatArray
    capture_time: FloatArray
    trajectories: FloatArray | None = None

    @property
    def captured(self) -> npt.NDArray[np.bool_]:
        return np.isfinite(self.capture_time)


def play_batch(
    pursuer: str | Policy,
    evader: str | Policy,
    initial_states: npt.ArrayLike,
    params: GameParams,
    dt: float = 0.01,
    max_time: float = 60.0,
    record: int = 0,
) -> BatchResult:
    """Play ``N`` games at once, one from each initial state, until capture or ``max_time``.

    A thin layer over :func:`pe_env.rollout.batch_rollout` (the one batched game engine: the
    env's physics and capture test, one policy call per step for the whole batch) that also
    accepts PPO checkpoints as players (:func:`make_opponent`). ``record`` keeps the states of the
    first ``record`` games. ``tests/training/test_common.py`` checks the capture times against
    :func:`pe_env.rollout.rollout`.
    """
    states = np.asarray(initial_states, dtype=np.float64).reshape(-1, 6)
    episodes = batch_rollout(
        params,
        make_opponent(pursuer, "pursuer", params, dt),
        make_opponent(evader, "evader", params, dt),
        states,
        dt,
        max_time,
        record=bool(record),
    )
    frames = None if episodes.states is None else episodes.states[:, :record].copy()
    return BatchResult(states, episodes.capture_time, frames)


def parse_overrides(pairs: Sequence[str]) -> dict[str, Any]:
    """``--set`` pairs, ``["ppo.gamma=0.99", "opponent=[a, b]"]`` -> ``{"ppo.gamma": 0.99,
    "opponent": [...]}`` (YAML values; a pair without ``=`` is a one-line ``SystemExit``)."""
    import yaml

    overrides = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"--set expects key=value (e.g. ppo.gamma=0.99), got {pair!r}")
        overrides[key.strip()] = yaml.safe_load(value)
    return overrides


def nested_update(config: dict[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``config`` with dotted ``overrides`` (``"env_kwargs.max_time": 20``) applied, in place."""
    for key, value in overrides.items():
        node = config
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ValueError(f"cannot set {key!r}: {part!r} is not a mapping")
        node[parts[-1]] = value
    return config
