"""The learned agents as opponents: ``"ppo:<checkpoint.zip>"`` (a stable-baselines3 checkpoint
of :mod:`training.train`) and ``"rllib:<checkpoint dir>"`` (an RLlib checkpoint of
:mod:`training.rllib`; needs the ``rllib`` extra), registered with :mod:`pe_env.policy` through
the ``pe_env.opponents`` entry point. So ``gymnasium.make("pe_env/Pursuer-v1",
opponent="ppo:runs/evader_s0/best.zip")`` plays a trained evader."""

from __future__ import annotations

from typing import Any

from pe_env.params import GameParams
from pe_env.policy import Policy, register_opponent_scheme

__all__ = ["ppo_opponent", "register", "rllib_opponent"]


def ppo_opponent(path: str, role: str, params: GameParams, **_: Any) -> Policy:
    """The ``"ppo:<path>"`` scheme: :class:`training.common.PPOPolicy` (torch is imported
    here, on first use)."""
    from training.common import PPOPolicy

    return PPOPolicy(path, role)


def rllib_opponent(path: str, role: str, params: GameParams, **_: Any) -> Policy:
    """The ``"rllib:<dir>"`` scheme: :class:`training.rllib_policy.RLlibPolicy`."""
    from training.rllib_policy import RLlibPolicy

    return RLlibPolicy(f"rllib:{path}", role)


def register() -> None:
    """Register the schemes (the ``pe_env.opponents`` entry point)."""
    register_opponent_scheme("ppo", ppo_opponent)
    register_opponent_scheme("rllib", rllib_opponent)
