"""``pursuit_evasion_v1``: the versioned entry point, as in PettingZoo/MPE2.

``from pe_env import pursuit_evasion_v1`` then ``pursuit_evasion_v1.parallel_env(...)``
(parallel), ``pursuit_evasion_v1.env(...)`` (AEC) or ``pursuit_evasion_v1.raw_env(...)`` (AEC,
unwrapped). The default game: Scenario II's bounds, capture radius 0.2.
"""

from pe_env.aec_env import env, raw_env
from pe_env.parallel_env import parallel_env

__all__ = ["env", "parallel_env", "raw_env"]
