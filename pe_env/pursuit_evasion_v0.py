"""``pursuit_evasion_v0``: the versioned entry point, as in PettingZoo/MPE2.

``from pe_env import pursuit_evasion_v0`` then ``pursuit_evasion_v0.parallel_env(...)`` (parallel),
``pursuit_evasion_v0.env(...)`` (AEC) or ``pursuit_evasion_v0.raw_env(...)`` (AEC, unwrapped).
"""

from pe_env.aec_env import env, raw_env
from pe_env.parallel_env import parallel_env

__all__ = ["env", "parallel_env", "raw_env"]
