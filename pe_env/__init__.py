"""pe-env: pursuit-evasion between a velocity-capped double integrator and a single integrator.

* :func:`parallel_env` (PettingZoo parallel) and :func:`env` (PettingZoo AEC): both agents.
* ``gymnasium.make("pe_env/Pursuer-v0")`` / ``"pe_env/Evader-v0"``: one role against an opponent
  policy (registered here, on import).
* :class:`GameParams` and the paper's :data:`SCENARIOS`.

Rendering libraries are imported only when a frame is drawn.
"""

from pe_env.aec_env import env, raw_env
from pe_env.parallel_env import PursuitEvasionParallelEnv, parallel_env
from pe_env.params import SCENARIOS, GameParams, Scenario
from pe_env.policy import Policy, make_policy, register_opponent, registered_opponents
from pe_env.role_env import EvaderEnv, PursuerEnv, RoleEnv

__all__ = [
    "SCENARIOS",
    "EvaderEnv",
    "GameParams",
    "Policy",
    "PursuerEnv",
    "PursuitEvasionParallelEnv",
    "RoleEnv",
    "Scenario",
    "env",
    "make_policy",
    "parallel_env",
    "raw_env",
    "register_opponent",
    "registered_opponents",
]


def _register_gymnasium_envs() -> None:
    from gymnasium.envs.registration import register, registry

    for env_id, entry_point in (
        ("pe_env/Pursuer-v0", "pe_env.role_env:PursuerEnv"),
        ("pe_env/Evader-v0", "pe_env.role_env:EvaderEnv"),
    ):
        if env_id not in registry:
            # The env truncates at max_time itself (no TimeLimit wrapper).
            register(id=env_id, entry_point=entry_point, max_episode_steps=None)


_register_gymnasium_envs()
