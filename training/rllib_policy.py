"""An RLlib checkpoint's module as a :class:`pe_env.Policy` on raw ``(N, 6)`` states (the
``rllib`` extra).

```python
from training.rllib_policy import RLlibPolicy

pursuer = RLlibPolicy("runs/rllib_both/final", "pursuer")
pursuer.act(states)  # (N, 2): the module's mean action, clipped to the action box
```

Specs for :func:`training.common.make_opponent` (so :mod:`training.evaluate` and the
exploitability table take them): ``rllib:<checkpoint>`` or a checkpoint directory of
:mod:`training.rllib` (``<run>/final``, ``<run>/checkpoints/iter_<n>``; a run directory stands
for its ``final`` or latest checkpoint).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from pe_env import core
from pe_env.policy import as_state_batch
from training.common import CheckpointError

__all__ = ["RLlibPolicy", "is_rllib_spec", "resolve_checkpoint"]

FloatArray = npt.NDArray[np.float64]
METADATA = "pe_env.json"
PREFIX = "rllib:"


def is_rllib_spec(spec: Any) -> bool:
    """Whether ``spec`` names an RLlib checkpoint: ``rllib:<path>``, or a directory that is (or
    holds) one of :mod:`training.rllib`."""
    if not isinstance(spec, (str, os.PathLike)):
        return False
    text = os.fspath(spec)
    if text.startswith(PREFIX):
        return True
    path = Path(text)
    return path.is_dir() and ((path / METADATA).is_file() or (path / "final" / METADATA).is_file())


def resolve_checkpoint(spec: str | os.PathLike[str]) -> Path:
    """The checkpoint directory named by ``spec`` (see :func:`is_rllib_spec`); a run directory
    gives its ``final`` checkpoint, else its latest periodic one. ``CheckpointError`` if none."""
    path = Path(os.fspath(spec).removeprefix(PREFIX))
    if not path.is_dir():
        raise CheckpointError(f"RLlib checkpoint {path} does not exist (or is not a directory)")
    if (path / METADATA).is_file():
        return path
    if (path / "final" / METADATA).is_file():
        return path / "final"
    from training.rllib import checkpoint_dirs

    found = checkpoint_dirs(path)
    if found:
        return found[-1]
    raise CheckpointError(f"{path} is not an RLlib checkpoint of training.rllib (no {METADATA})")


def _read_metadata(path: Path) -> dict[str, Any]:
    try:
        meta = json.loads((path / METADATA).read_text())
        if meta.get("format") != "pe_env.rllib/1":
            raise ValueError(f"unknown format {meta.get('format')!r}")
        low = np.asarray(meta["obs_low"], dtype=np.float32).reshape(core.OBSERVATION_SIZE)
        high = np.asarray(meta["obs_high"], dtype=np.float32).reshape(core.OBSERVATION_SIZE)
        if meta["observation"] not in ("raw", "features"):
            raise ValueError(f"unknown observation {meta['observation']!r}")
        meta["obs_low"], meta["obs_high"] = low, high
        meta["roles"] = list(meta["roles"])
    except (OSError, json.JSONDecodeError, ValueError, KeyError, TypeError) as error:
        raise CheckpointError(f"{path / METADATA} is corrupt ({error})") from error
    return meta


class RLlibPolicy:
    """The ``role`` module of an RLlib checkpoint of :mod:`training.rllib`, as a memoryless
    :class:`pe_env.Policy`.

    Acts deterministically, as RLlib's env runners do with ``explore=False``: the Gaussian head's
    mean, clipped to the action box ``[-1, 1]²``, on the observations the training env gave
    (:func:`pe_env.core.observe_clipped` with the recorded bounds, then
    :func:`pe_env.rllib_env.game_features` where the run used ``observation: features``).
    Loads the module alone (``RLModule.from_checkpoint``): no Ray process is needed.

    Raises ``ValueError`` for a role the checkpoint has no module for (a one-role run has one),
    :class:`training.common.CheckpointError` for a missing or corrupt checkpoint.
    """

    def __init__(self, checkpoint: str | os.PathLike[str], role: str, name: str | None = None):
        if role not in core.AGENTS:
            raise ValueError(f"role must be one of {core.AGENTS}, got {role!r}")
        try:
            from ray.rllib.core.rl_module.rl_module import RLModule
        except ImportError as error:
            raise ImportError(
                f"{os.fspath(checkpoint)} is an RLlib checkpoint: playing it needs the rllib "
                f"extra (README, 'RLlib'), which is not installed here ({error})"
            ) from error
        path = resolve_checkpoint(checkpoint)
        meta = _read_metadata(path)
        if role not in meta["roles"]:
            raise ValueError(
                f"RLlib checkpoint {path} has modules for {meta['roles']} only (trained against "
                f"{meta.get('opponent')!r}); it cannot play the {role}"
            )
        module_dir = path / "learner_group" / "learner" / "rl_module" / role
        if not module_dir.is_dir():
            raise CheckpointError(f"RLlib checkpoint {path} has no module {role!r} ({module_dir})")

        try:
            self.module = RLModule.from_checkpoint(str(module_dir.resolve()))
        except Exception as error:  # RLlib raises whatever pickle or torch raise
            raise CheckpointError(
                f"RLlib checkpoint {path} cannot be loaded ({type(error).__name__}: {error})"
            ) from error
        self.module.eval()
        self.role = role
        self.path = path
        self.meta = meta
        self.name = name or f"rllib:{path.parent.name}/{path.name}"
        self._low, self._high = meta["obs_low"], meta["obs_high"]
        self._features = meta["observation"] == "features"

    def reset(self, states: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        """Memoryless: nothing to plan."""

    def act(self, states: npt.ArrayLike) -> FloatArray:
        batch, single = as_state_batch(states)
        actions = self.act_observations(core.observe_clipped(batch, self._low, self._high))
        return actions[0] if single else actions

    def act_observations(self, obs: npt.ArrayLike) -> FloatArray:
        """Deterministic actions ``(N, 2)`` for the env's raw observations ``(N, 4)``."""
        import torch

        from pe_env.rllib_env import game_features

        x = np.asarray(obs, dtype=np.float32).reshape(-1, core.OBSERVATION_SIZE)
        if self._features:
            x = game_features(x)
        with torch.no_grad():
            out = self.module.forward_inference({"obs": torch.from_numpy(np.ascontiguousarray(x))})
        inputs = out["action_dist_inputs"].numpy().astype(np.float64)
        mean = inputs[:, :2]  # a diagonal Gaussian's inputs: the mean, then the log-std
        return np.clip(mean, -1.0, 1.0)

    def __repr__(self) -> str:
        return f"RLlibPolicy({self.name!r}, role={self.role!r})"
