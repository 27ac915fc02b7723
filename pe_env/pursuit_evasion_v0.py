"""``pursuit_evasion_v0``: the previous version, kept for one release.

The same game with the previous default capture radius, 0.1, which lies below the default
bounds' side-step radius 0.125 (an evader can avoid capture for ever there; a ``UserWarning``
says so). Use :mod:`pe_env.pursuit_evasion_v1`. Passing ``params`` explicitly gives the same env
in both versions, but for ``metadata["name"]``.
"""

from __future__ import annotations

import warnings
from typing import Any, ClassVar

from pettingzoo import AECEnv
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from pe_env.aec_env import PursuitEvasionAECEnv
from pe_env.parallel_env import PursuitEvasionParallelEnv
from pe_env.params import GameParams, env_default_params

__all__ = ["env", "parallel_env", "raw_env"]


class PursuitEvasionParallelEnvV0(PursuitEvasionParallelEnv):
    """:class:`pe_env.parallel_env.PursuitEvasionParallelEnv` with the v0 default game."""

    metadata: ClassVar[dict[str, Any]] = {
        **PursuitEvasionParallelEnv.metadata,
        "name": "pursuit_evasion_v0",
    }

    def __init__(self, params: GameParams | None = None, **kwargs: Any) -> None:
        super().__init__(env_default_params("v0") if params is None else params, **kwargs)


def _deprecated() -> None:
    warnings.warn(
        "pursuit_evasion_v0 is deprecated (its default capture radius 0.1 is below the "
        "side-step radius); use pe_env.pursuit_evasion_v1",
        DeprecationWarning,
        stacklevel=3,
    )


def parallel_env(**kwargs: Any) -> PursuitEvasionParallelEnvV0:
    """The v0 parallel environment; ``kwargs`` are the parallel env's arguments."""
    _deprecated()
    return PursuitEvasionParallelEnvV0(**kwargs)


def raw_env(**kwargs: Any) -> AECEnv:
    """The v0 AEC environment without the order-enforcing wrapper."""
    _deprecated()
    return PursuitEvasionAECEnv(PursuitEvasionParallelEnvV0(**kwargs))


def env(**kwargs: Any) -> AECEnv:
    """The v0 AEC environment (order-enforcing)."""
    _deprecated()
    return OrderEnforcingWrapper(PursuitEvasionAECEnv(PursuitEvasionParallelEnvV0(**kwargs)))
