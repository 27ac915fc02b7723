"""pe-env: pursuit-evasion between a velocity-capped double integrator and a single integrator.

* :func:`parallel_env` (PettingZoo parallel) and :func:`env` (PettingZoo AEC): both agents.
* ``gymnasium.make("pe_env/Pursuer-v0")`` / ``"pe_env/Evader-v0"``: one role against an opponent
  policy (registered here, on import); ``gymnasium.make_vec(..., num_envs=N)`` gives ``N`` of them
  batched (:class:`PursuitEvasionVectorEnv`), :func:`make_sb3_vec_env` the same for
  stable-baselines3.
* :class:`GameParams` and the paper's :data:`SCENARIOS`.

Rendering libraries are imported only when a frame is drawn.
"""

from pe_env.aec_env import env, raw_env
from pe_env.parallel_env import PursuitEvasionParallelEnv, parallel_env
from pe_env.params import SCENARIOS, GameParams, Scenario
from pe_env.policy import Policy, make_policy, register_opponent, registered_opponents
from pe_env.role_env import EvaderEnv, PursuerEnv, RoleEnv
from pe_env.vector_env import GameBatch, PursuitEvasionVectorEnv, make_sb3_vec_env

__all__ = [
    "SCENARIOS",
    "EvaderEnv",
    "GameBatch",
    "GameParams",
    "Policy",
    "PursuerEnv",
    "PursuitEvasionParallelEnv",
    "PursuitEvasionVectorEnv",
    "RoleEnv",
    "Scenario",
    "env",
    "make_policy",
    "make_sb3_vec_env",
    "parallel_env",
    "raw_env",
    "register_opponent",
    "registered_opponents",
]


def _register_gymnasium_envs() -> None:
    from gymnasium.envs.registration import register, registry

    for env_id, role in (("pe_env/Pursuer-v0", "pursuer"), ("pe_env/Evader-v0", "evader")):
        if env_id not in registry:
            # The env truncates at max_time itself (no TimeLimit wrapper). make_vec builds the
            # batched env (pe_env.vector_env) rather than a SyncVectorEnv of role envs.
            register(
                id=env_id,
                entry_point=f"pe_env.role_env:{role.capitalize()}Env",
                vector_entry_point=f"pe_env.vector_env:make_{role}_vector_env",
                max_episode_steps=None,
            )


_register_gymnasium_envs()
