"""pe-env: pursuit-evasion between a velocity-capped double integrator and a single integrator."""

from pe_env.params import SCENARIOS, GameParams, Scenario

__all__ = ["SCENARIOS", "GameParams", "Scenario"]
