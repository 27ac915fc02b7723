"""The AEC (turn-based) view of ``pursuit_evasion_v1``, for PettingZoo's AEC API.

The game is simultaneous: in each cycle the pursuer, then the evader, gives its action, and the
step is played once both are in (PettingZoo's :func:`~pettingzoo.utils.conversions.parallel_to_aec`
over :class:`pe_env.parallel_env.PursuitEvasionParallelEnv`). Spaces, rewards, options and infos
are the parallel env's; see its docstring.
"""

from __future__ import annotations

from typing import Any

from pettingzoo import AECEnv
from pettingzoo.utils.conversions import parallel_to_aec_wrapper
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from pe_env import core
from pe_env.parallel_env import PursuitEvasionParallelEnv

__all__ = ["PursuitEvasionAECEnv", "env", "raw_env"]


class PursuitEvasionAECEnv(parallel_to_aec_wrapper):
    """PettingZoo's parallel-to-AEC conversion that checks each action at the step that gives it:
    a NaN, an inf, a complex number or a wrong shape raises ``ValueError`` naming the agent, and
    nothing is stored (the other agent's turn is not wedged by it)."""

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if not (self.terminations.get(agent) or self.truncations.get(agent)):
            core.validate_action(action, agent)
        super().step(action)


def raw_env(**kwargs: Any) -> AECEnv:
    """The AEC environment without PettingZoo's order-enforcing wrapper; ``kwargs`` are the
    parallel env's arguments."""
    return PursuitEvasionAECEnv(PursuitEvasionParallelEnv(**kwargs))


def env(**kwargs: Any) -> AECEnv:
    """The AEC environment (order-enforcing, as PettingZoo's ``env()`` functions are);
    ``kwargs`` are the parallel env's arguments: ``env(params=GameParams(), dt=0.01)``."""
    return OrderEnforcingWrapper(raw_env(**kwargs))
