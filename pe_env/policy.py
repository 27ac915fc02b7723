"""Policies that play one role of the game, and the registry of opponents known by name.

A policy acts from *raw* states ``(xP, yP, vPx, vPy, xE, yE)`` and returns actions in the
environments' convention (a vector in the unit disk, scaled by ``pursuer_max_accel`` for the
pursuer's thrust or by ``evader_max_speed`` for the evader's velocity). A role environment's
``opponent`` is a :class:`Policy` object, a registered name or a ``"scheme:argument"`` string.

This layer defines the protocol, two opponents of its own (``"random"`` and ``"straight"``:
:class:`RandomPolicy`, :class:`StraightPolicy`) and the registry; it names no other opponent.
The packages above it register theirs through the ``pe_env.opponents`` entry point group
(``[project.entry-points."pe_env.opponents"]`` in their ``pyproject.toml``): each entry point
is a function of no arguments that calls :func:`register_opponent` and
:func:`register_opponent_scheme`. They are loaded once, the first time the registry is used.
This distribution registers the baselines' strategies (``baselines.opponents``, whose docstring
has the table of names) and the learned agents' schemes ``"ppo:<checkpoint.zip>"`` and
``"rllib:<checkpoint dir>"`` (``training.opponents``).
"""

from __future__ import annotations

import difflib
import importlib
import importlib.metadata
import inspect
import math
import warnings
from collections.abc import Callable
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from pe_env.dynamics import pursuer_motion
from pe_env.params import GameParams

__all__ = [
    "EvaderTracker",
    "Policy",
    "RandomPolicy",
    "StraightPolicy",
    "as_state_batch",
    "check_game_states",
    "import_attribute",
    "make_policy",
    "opponent_aliases",
    "register_opponent",
    "register_opponent_alias",
    "register_opponent_scheme",
    "registered_opponent_schemes",
    "registered_opponents",
    "require_dt",
]

FloatArray = npt.NDArray[np.float64]
Role = Literal["pursuer", "evader"]
Factory = Callable[..., "Policy"]
_ROLES: tuple[Role, Role] = ("pursuer", "evader")


@runtime_checkable
class Policy(Protocol):
    """What a role environment needs of an opponent (and what the baselines implement).

    ``act`` maps a raw state (6,) to an action (2,), or a batch (N, 6) to (N, 2). ``reset`` is
    called with the episode's initial state(s) before the first ``act``; ``mask`` (N,) bool says
    which rows of a batch start a new episode (None: all). Stateless policies do nothing in
    ``reset``; open-loop planners plan there.

    Optionally, a stochastic policy has a ``seed(seed)`` method: the role environments call it on
    ``reset(seed=...)`` with a seed derived from theirs, so that the whole game is reproducible.
    """

    def act(self, states: FloatArray) -> FloatArray: ...

    def reset(self, states: FloatArray, mask: npt.NDArray[np.bool_] | None = None) -> None: ...


def as_state_batch(states: npt.ArrayLike) -> tuple[FloatArray, bool]:
    """(6,) or (N, 6) -> ((N, 6) float64, whether the input was a single state)."""
    array = np.asarray(states, dtype=np.float64)
    if array.ndim not in (1, 2) or array.shape[-1] != 6:
        raise ValueError(f"states must have shape (6,) or (N, 6), got {array.shape}")
    return array.reshape(-1, 6), array.ndim == 1


def check_game_states(batch: FloatArray, params: GameParams) -> FloatArray:
    """``ValueError`` unless the ``(N, 6)`` states are finite with the pursuer at most at its top
    speed (1e-9 relative); the pursuer speeds ``(N,)`` otherwise. The check every value function
    (the solver, the HJI grids, :func:`baselines.truth.game_value`) makes of its states."""
    if not np.all(np.isfinite(batch)):
        raise ValueError("states must be finite")
    speed = np.hypot(batch[:, 2], batch[:, 3])
    over = speed > params.pursuer_max_speed * (1.0 + 1e-9)
    if np.any(over):
        raise ValueError(
            f"pursuer speed {speed[over].max():g} exceeds pursuer_max_speed "
            f"{params.pursuer_max_speed:g} in {int(over.sum())} state(s): the pursuer's speed "
            f"never exceeds its cap"
        )
    return speed


class RandomPolicy:
    """Actions uniform in the unit disk, for either role.

    Args:
        params: the game (unused; accepted like every policy's).
        dt: the env's control period (unused).
        seed: seed of the policy's own generator; or
        np_random: a generator to draw from (takes precedence over ``seed``).

    ``seed(seed)`` replaces the generator; the role environments call it on ``reset(seed=...)``.
    """

    def __init__(
        self,
        params: GameParams | None = None,
        dt: float | None = None,
        seed: int | np.random.SeedSequence | None = None,
        np_random: np.random.Generator | None = None,
    ) -> None:
        self.params = params
        self.np_random = np_random if np_random is not None else np.random.default_rng(seed)

    def seed(self, seed: int | np.random.SeedSequence | None = None) -> None:
        """Restart the policy's generator from ``seed``."""
        self.np_random = np.random.default_rng(seed)

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        """Nothing to plan."""

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        u = self.np_random.random((len(batch), 2))
        radius = np.sqrt(u[:, 0])
        angle = 2.0 * np.pi * u[:, 1]
        actions = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=-1)
        return actions[0] if single else actions


def _line_of_sight(batch: FloatArray) -> FloatArray:
    """Unit vectors from P to E of (N, 6) states; +x where the agents coincide."""
    line_of_sight = batch[:, 4:6] - batch[:, 0:2]
    norm = np.linalg.norm(line_of_sight, axis=1, keepdims=True)
    return np.where(norm > 0.0, line_of_sight / np.where(norm > 0.0, norm, 1.0), [1.0, 0.0])


class StraightPolicy:
    """Full effort along a heading fixed at :meth:`reset`: the line of sight from P to E then.

    As a pursuer it thrusts at full ``pursuer_max_accel`` towards where the evader was at reset; as
    an evader it runs at full ``evader_max_speed`` straight away from where the pursuer was at
    reset. If the agents coincide the heading is +x. Calling :meth:`act` before :meth:`reset`, or
    with a batch of another size, fixes the heading from the states it is given.
    """

    def __init__(self, params: GameParams | None = None, dt: float | None = None) -> None:
        self.params = params
        self._heading: FloatArray | None = None

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        batch, _ = as_state_batch(states)
        if mask is None or self._heading is None or len(self._heading) != len(batch):
            self._heading = _line_of_sight(batch)
        else:
            rows = np.flatnonzero(np.asarray(mask, dtype=bool).reshape(-1))
            self._heading[rows] = _line_of_sight(batch[rows])

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        if self._heading is None or len(self._heading) != len(batch):
            self.reset(batch)
        assert self._heading is not None
        actions = self._heading.copy()
        return actions[0] if single else actions


def require_dt(dt: float | None, who: str) -> float:
    """``dt`` as a positive float, or ``TypeError``: a policy that estimates the evader's motion
    from states one step apart is another policy without it (the envs and the rollouts pass
    theirs: ``make_policy(..., dt=...)``)."""
    if dt is None:
        raise TypeError(
            f"{who} needs dt, the control period of the game it plays (it estimates the "
            f"evader's velocity from states one step apart): {who}(params, dt=0.01); the envs and "
            f"rollouts pass theirs when built from a name"
        )
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"{who}: dt must be a positive number of seconds, got {dt!r}")
    return float(dt)


class EvaderTracker:
    """The evader's velocity, seen from consecutive states, the same in any frame.

    A pursuer policy that calls :meth:`observe` with each state batch it acts on, and
    :meth:`commanded` with the thrust it returns, gets per row the evader's velocity over the
    last step: the change of the relative position ``xE - xP`` plus the pursuer's own
    displacement under that thrust (the closed form of :func:`pe_env.dynamics.pursuer_motion`),
    over ``dt``. Only the relative position and the pursuer's velocity enter, so raw states and
    the canonical states of :func:`pe_env.core.state_from_observation` (the pursuer at the
    origin) give the same velocities. A row whose evader would have moved faster than ``v̄E``
    (1e-6 relative) has started a new episode or been moved: its memory is forgotten (NaN), as
    by :meth:`forget`.
    """

    def __init__(self, params: GameParams, dt: float) -> None:
        self.params = params
        self.dt = dt
        self._rel: FloatArray | None = None
        self._vel: FloatArray | None = None
        self._thrust: FloatArray | None = None

    def forget(self, n: int, rows: npt.ArrayLike | None = None) -> None:
        """Forget rows (a bool mask, or all with None) of a batch of ``n``."""
        if rows is None or self._rel is None or len(self._rel) != n:
            self._rel = np.full((n, 2), np.nan)
            self._vel = np.full((n, 2), np.nan)
            self._thrust = np.full((n, 2), np.nan)
        else:
            rows = np.asarray(rows, dtype=bool).reshape(-1)
            for memory in (self._rel, self._vel, self._thrust):
                memory[rows] = np.nan

    def observe(self, batch: FloatArray) -> FloatArray:
        """The evader's velocity over the last step per row, ``(N, 2)``; NaN where unknown (the
        first state of an episode, or after a jump)."""
        n = len(batch)
        if self._rel is None or len(self._rel) != n:
            self.forget(n)
        assert self._rel is not None and self._vel is not None and self._thrust is not None
        rel = batch[:, 4:6] - batch[:, 0:2]
        seen = np.isfinite(self._thrust[:, 0])
        w = np.full((n, 2), np.nan)
        if np.any(seen):
            moved, _ = pursuer_motion(
                np.zeros((int(seen.sum()), 2)), self._vel[seen], self._thrust[seen], self.dt,
                self.params.pursuer_max_speed,
            )  # fmt: skip
            w[seen] = (rel[seen] - self._rel[seen] + moved) / self.dt
            fast = np.hypot(w[:, 0], w[:, 1]) > self.params.evader_max_speed * (1.0 + 1e-6)
            w[fast] = np.nan
        self._rel = rel
        self._vel = batch[:, 2:4].copy()
        self._thrust = np.full((n, 2), np.nan)
        return w

    def commanded(self, thrust: FloatArray) -> None:
        """The unit-disk thrust returned for the batch last observed (scaled by ``āP`` here)."""
        self._thrust = np.asarray(thrust, dtype=np.float64).reshape(-1, 2) * (
            self.params.pursuer_max_accel
        )


# name -> {role: factory or "module:attr" or None}
_REGISTRY: dict[str, dict[Role, Factory | str | None]] = {}
# scheme -> factory(argument, role, params, **kwargs) or "module:attr"
_SCHEMES: dict[str, Factory | str] = {}
# old name -> name (a renamed opponent, kept for one release)
_ALIASES: dict[str, str] = {}
PLUGIN_GROUP = "pe_env.opponents"
"""The entry point group through which installed packages register their opponents."""
_plugins_loaded = False


def _load_plugins() -> None:
    """Run every ``pe_env.opponents`` entry point once (sorted by name), before the registry is
    first read or written, so that a user's registration comes after the plugins' and wins."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for entry in sorted(importlib.metadata.entry_points(group=PLUGIN_GROUP), key=lambda e: e.name):
        try:
            entry.load()()
        except Exception as error:  # a broken plugin must not break the env layer
            warnings.warn(
                f"the pe_env opponents plugin {entry.name!r} ({entry.value}) failed to load: "
                f"{type(error).__name__}: {error}; its opponents are not registered",
                RuntimeWarning,
                stacklevel=3,
            )


def _check_name(name: object, what: str) -> None:
    if not isinstance(name, str) or not name or ":" in name:
        raise ValueError(f"{what} must be a non-empty string without ':', got {name!r}")


def _check_factory(factory: Factory | str | None, what: str) -> None:
    if factory is None or callable(factory):
        return
    if not isinstance(factory, str) or factory.count(":") != 1:
        raise ValueError(
            f"{what} must be a callable, a 'module:attr' string or None, got {factory!r}"
        )


def register_opponent(
    name: str,
    pursuer_factory: Factory | str | None,
    evader_factory: Factory | str | None,
) -> None:
    """Make ``name`` usable as ``opponent=name`` in the role envs and in :func:`make_policy`.

    Args:
        name: the opponent's name; registering a name again replaces it.
        pursuer_factory, evader_factory: the policy for each role: a callable
            ``(params, **kwargs) -> Policy`` (a class works), a ``"module:attr"`` string naming one
            (imported on first use, so registering costs nothing), or None if the name has no
            policy for that role.
    """
    _load_plugins()
    _register(name, pursuer_factory, evader_factory)


def _register(
    name: str, pursuer_factory: Factory | str | None, evader_factory: Factory | str | None
) -> None:
    _check_name(name, "an opponent name")
    factories = {"pursuer": pursuer_factory, "evader": evader_factory}
    for role, factory in factories.items():
        _check_factory(factory, f"the {role} factory of opponent {name!r}")
    if pursuer_factory is None and evader_factory is None:
        raise ValueError(f"opponent {name!r} needs a policy for at least one role")
    _REGISTRY[name] = factories  # type: ignore[assignment]


def register_opponent_scheme(scheme: str, factory: Factory | str) -> None:
    """Make ``"scheme:argument"`` usable as an opponent: :func:`make_policy` calls
    ``factory(argument, role, params, **kwargs)`` (a ``"module:attr"`` string is imported on
    first use). ``training`` registers ``"ppo"`` (a stable-baselines3 checkpoint) and
    ``"rllib"`` this way."""
    _load_plugins()
    if not isinstance(scheme, str) or not scheme.isidentifier():
        raise ValueError(f"an opponent scheme must be an identifier, got {scheme!r}")
    if factory is None:
        raise ValueError(f"opponent scheme {scheme!r} needs a factory")
    _check_factory(factory, f"the factory of opponent scheme {scheme!r}")
    _SCHEMES[scheme] = factory


def register_opponent_alias(alias: str, name: str) -> None:
    """Make ``alias`` (an opponent's old name) play ``name``, with a ``DeprecationWarning`` at
    each use: how a renamed opponent stays usable for one release."""
    _load_plugins()
    _check_name(alias, "an opponent alias")
    _ALIASES[alias] = name


def opponent_aliases() -> dict[str, str]:
    """The deprecated opponent names and the names they play."""
    _load_plugins()
    return dict(_ALIASES)


def registered_opponents() -> list[str]:
    """The registered opponent names, sorted (without the deprecated aliases:
    :func:`opponent_aliases`)."""
    _load_plugins()
    return sorted(_REGISTRY)


def registered_opponent_schemes() -> list[str]:
    """The registered ``"scheme:argument"`` schemes, sorted."""
    _load_plugins()
    return sorted(_SCHEMES)


def import_attribute(what: str, factory: str) -> Any:
    """The object a ``"module:attr"`` string names, imported now; ``ImportError`` naming
    ``what`` if the module or the attribute is missing."""
    module_name, attr = factory.split(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise ImportError(
            f"{what} is {factory!r}, but module {module_name!r} could not be imported: {error}. "
            f"Install or add that module, or pass a policy object instead."
        ) from error
    try:
        return getattr(module, attr)
    except AttributeError as error:
        raise ImportError(f"{what} is {factory!r}, but {module_name!r} has no {attr!r}") from error


def _resolve(name: str, role: Role, factory: Factory | str) -> Factory:
    if callable(factory):
        return factory
    resolved = import_attribute(f"opponent {name!r} ({role})", factory)
    _REGISTRY[name][role] = resolved
    return resolved


def make_policy(
    name_or_policy: str | Policy, role: Role, params: GameParams, **kwargs: Any
) -> Policy:
    """The policy for ``role``: ``name_or_policy`` itself if it is a policy object, else the
    registered name's factory called as ``factory(params, **kwargs)``.

    The keyword arguments (e.g. ``seed`` for "random") are for the factory; a policy object is
    returned as is and they are ignored, after a check that a ``role`` attribute it has (the
    baselines' policies have one) is ``role``. ``dt`` (the env's control period, which the envs and
    :func:`pe_env.rollout.rollout` pass) is only an offer: a factory whose signature takes no
    ``dt`` is called without it.
    """
    if role not in _ROLES:
        raise ValueError(f"role must be 'pursuer' or 'evader', got {role!r}")
    if isinstance(name_or_policy, type):
        raise TypeError(
            f"{name_or_policy.__name__} is a class: pass an instance, e.g. "
            f"{name_or_policy.__name__}(params), or a registered name"
        )
    if not isinstance(name_or_policy, str):
        if not isinstance(name_or_policy, Policy):
            raise TypeError(
                f"a {role} policy must be a registered name ({', '.join(registered_opponents())}) "
                f"or an object with act(states) and reset(states, mask=None) methods, got "
                f"{name_or_policy!r}"
            )
        plays = getattr(name_or_policy, "role", None)
        if plays in _ROLES and plays != role:
            raise ValueError(
                f"{name_or_policy!r} is a {plays} policy (its role attribute), so it cannot play "
                f"the {role}"
            )
        return name_or_policy
    _load_plugins()
    if name_or_policy in _ALIASES and name_or_policy not in _REGISTRY:
        warnings.warn(
            f"opponent {name_or_policy!r} is now {_ALIASES[name_or_policy]!r}; the old name goes "
            f"in the next release",
            DeprecationWarning,
            stacklevel=2,
        )
        name_or_policy = _ALIASES[name_or_policy]
    scheme, colon, argument = name_or_policy.partition(":")
    if colon and name_or_policy not in _REGISTRY:
        if scheme not in _SCHEMES:
            raise ValueError(
                f"unknown opponent scheme {scheme!r} in {name_or_policy!r}: registered schemes are "
                f"{', '.join(registered_opponent_schemes()) or 'none'} (add one with "
                f"pe_env.register_opponent_scheme)"
            )
        make = _SCHEMES[scheme]
        if not callable(make):
            make = _SCHEMES[scheme] = import_attribute(f"opponent scheme {scheme!r}", make)
        return make(argument, role, params, **_offered(make, kwargs))
    if name_or_policy not in _REGISTRY:
        known = [*_REGISTRY, *_ALIASES]
        close = difflib.get_close_matches(name_or_policy, known, n=1, cutoff=0.7)
        hint = ""
        if close:
            hint = f" (did you mean {_ALIASES.get(close[0], close[0])!r}?)"
        raise ValueError(
            f"unknown opponent {name_or_policy!r}{hint}: registered names are "
            f"{', '.join(registered_opponents())} (add one with pe_env.register_opponent)"
        )
    factory = _REGISTRY[name_or_policy][role]
    if factory is None:
        other = [r for r in _ROLES if _REGISTRY[name_or_policy][r] is not None]
        raise ValueError(
            f"opponent {name_or_policy!r} has no {role} policy (it is {' and '.join(other)} only)"
        )
    resolved = _resolve(name_or_policy, role, factory)
    return resolved(params, **_offered(resolved, kwargs))


def _offered(factory: Factory, kwargs: dict[str, Any]) -> dict[str, Any]:
    """``kwargs`` without ``dt`` where ``factory`` takes none (``dt`` is only an offer)."""
    if "dt" in kwargs and not _accepts(factory, "dt"):
        return {key: value for key, value in kwargs.items() if key != "dt"}
    return kwargs


def _accepts(factory: Factory, keyword: str) -> bool:
    """Whether ``factory`` can be called with ``keyword=...`` (True if its signature is unknown)."""
    try:
        parameters = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):
        return True
    return any(
        p.kind is inspect.Parameter.VAR_KEYWORD
        or (p.name == keyword and p.kind is not inspect.Parameter.POSITIONAL_ONLY)
        for p in parameters
    )


_register("random", RandomPolicy, RandomPolicy)
_register("straight", StraightPolicy, StraightPolicy)
