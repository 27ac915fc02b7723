"""PettingZoo's AEC wrapper (:mod:`pe_env.aec_env`): the ecosystem's API and seed checkers, and a
bad action refused at the turn that gives it."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, seed_test

import pe_env
from pe_env import pursuit_evasion_v1
from tests._common import RADIUS_005_GAME, strict_warnings


def test_aec_api_test_and_seed_test():
    with warnings.catch_warnings():
        strict_warnings()
        api_test(pursuit_evasion_v1.env(params=RADIUS_005_GAME), num_cycles=1000)
        api_test(pe_env.env(params=RADIUS_005_GAME, dt=0.1, max_time=1.0), num_cycles=100)
        seed_test(lambda: pe_env.env(params=RADIUS_005_GAME), num_cycles=200)
        raw = pursuit_evasion_v1.raw_env(params=RADIUS_005_GAME)
        assert raw.metadata["name"] == "pursuit_evasion_v1"


def test_aec_refuses_a_bad_action_at_the_step_that_gives_it():
    env = pe_env.env()
    env.reset(seed=0)
    for bad in (np.array([np.nan, 0.0]), np.array([1j, 0.0]), np.zeros(3)):
        with pytest.raises(ValueError, match="pursuer action"):
            env.step(bad)
        assert env.agent_selection == "pursuer"  # nothing stored: the pursuer's turn again
    env.step(np.array([0.5, 0.0]))
    env.step(np.array([0.0, 0.5]))  # the evader's turn is not wedged
    assert env.agent_selection == "pursuer"
