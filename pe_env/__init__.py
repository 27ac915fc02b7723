"""pe-env: pursuit-evasion between a velocity-capped double integrator and a single integrator.

* :func:`parallel_env` (PettingZoo parallel) and :func:`env` (PettingZoo AEC): both agents.
* ``gymnasium.make("pe_env/Pursuer-v1")`` / ``"pe_env/Evader-v1"``: one role against an opponent
  policy (registered here, on import); ``gymnasium.make_vec(..., num_envs=N)`` gives ``N`` of them
  batched (:class:`PursuitEvasionVectorEnv`), :func:`make_sb3_vec_env` the same for
  stable-baselines3. ``-v0`` (and :mod:`pe_env.pursuit_evasion_v0`) keep the previous default
  game, capture radius 0.1, for one release.
* :class:`GameParams` (the default game: Scenario II's bounds, capture radius 0.2) and the
  paper's :data:`SCENARIOS`.

Rendering libraries are imported only when a frame is drawn.
"""

from pe_env.aec_env import env, raw_env
from pe_env.parallel_env import PursuitEvasionParallelEnv, parallel_env
from pe_env.params import SCENARIOS, GameParams, Scenario, env_default_params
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
    "env_default_params",
    "make_policy",
    "make_sb3_vec_env",
    "parallel_env",
    "raw_env",
    "register_opponent",
    "registered_opponents",
]


def _register_gymnasium_envs() -> None:
    from gymnasium.envs.registration import register, registry

    for version, suffix in (("v1", ""), ("v0", "V0")):
        for role in ("pursuer", "evader"):
            env_id = f"pe_env/{role.capitalize()}-{version}"
            if env_id in registry:
                continue
            # The env truncates at max_time itself (no TimeLimit wrapper). make_vec builds the
            # batched env (pe_env.vector_env) rather than a SyncVectorEnv of role envs. The
            # version's default game lives in its entry points.
            register(
                id=env_id,
                entry_point=f"pe_env.role_env:{role.capitalize()}Env{suffix}",
                vector_entry_point=(
                    f"pe_env.vector_env:make_{role}_vector_env{suffix.replace('V0', '_v0')}"
                ),
                max_episode_steps=None,
            )


_register_gymnasium_envs()
