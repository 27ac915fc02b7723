"""The opponent registry and the built-in policies of :mod:`pe_env.policy`."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import pe_env
from baselines.policies import PureEvasion
from pe_env import SCENARIOS, EvaderEnv, PursuerEnv
from pe_env.policy import (
    RandomPolicy,
    StraightPolicy,
    make_policy,
    register_opponent,
    registered_opponents,
)
from pe_env.rollout import batch_rollout
from tests._common import DEFAULT_GAME, DT, X0_II, Recorder
from tests._common import RADIUS_005_GAME as PARAMS


def test_random_policy_draws_in_the_unit_disk_in_both_shapes():
    policy = RandomPolicy(seed=0)
    batch = policy.act(np.zeros((1000, 6)))
    assert batch.shape == (1000, 2)
    assert np.linalg.norm(batch, axis=1).max() <= 1.0
    assert np.linalg.norm(batch, axis=1).mean() == pytest.approx(2 / 3, abs=0.03)
    assert policy.act(np.zeros(6)).shape == (2,)
    policy.seed(1)
    first = policy.act(np.zeros(6))
    policy.seed(1)
    np.testing.assert_array_equal(policy.act(np.zeros(6)), first)


def test_registry_names_errors_and_lazy_imports():
    assert {
        "random",
        "straight",
        "paper_replanned",
        "paper_open_loop",
        "pure_pursuit",
        "pure_evasion",
    } <= set(registered_opponents())
    with pytest.raises(ValueError, match=r"'nashh' \(did you mean 'paper_replanned'\?\)"):
        PursuerEnv(opponent="nashh")
    with pytest.raises(ValueError, match="no evader policy"):
        make_policy("pure_pursuit", "evader", PARAMS)
    with pytest.raises(ValueError, match="no pursuer policy"):
        make_policy("pure_evasion", "pursuer", PARAMS)
    with pytest.raises(TypeError, match="act"):
        PursuerEnv(opponent=object())
    with pytest.raises(TypeError, match=r"instance, e.g. StraightPolicy\(params\)"):
        PursuerEnv(opponent=StraightPolicy)
    with pytest.raises(ValueError, match="role"):
        make_policy("random", "referee", PARAMS)

    register_opponent("ghost", "pe_env_no_such_module:Ghost", None)
    try:
        with pytest.raises(ImportError, match=r"'ghost'.*pe_env_no_such_module"):
            EvaderEnv(opponent="ghost")
    finally:
        pe_env.policy._REGISTRY.pop("ghost")
    with pytest.raises(ValueError, match="module:attr"):
        register_opponent("bad", "no colon here", None)


def test_registered_factory_gets_params_dt_and_kwargs():
    seen = {}

    def factory(params, **kwargs):
        seen.update(params=params, **kwargs)
        return Recorder()

    register_opponent("recorded", "pe_env.policy:StraightPolicy", factory)
    try:
        env = PursuerEnv(opponent="recorded", params=PARAMS, dt=0.02, opponent_kwargs={"k": 3})
        assert seen == {"params": PARAMS, "dt": 0.02, "k": 3}
        EvaderEnv(opponent="recorded", params=PARAMS)  # lazy "module:attr" resolution
        # A scenario switches the bounds: the named opponent is rebuilt for them.
        env.reset(options={"scenario": "II"})
        assert seen["params"] == SCENARIOS["II"].params.replace(capture_radius=0.05)
        assert env.params == seen["params"]
    finally:
        pe_env.policy._REGISTRY.pop("recorded")


def test_factories_without_dt_are_called_without_it():
    class ParamsOnly(Recorder):
        def __init__(self, params):
            super().__init__()
            self.params = params

    register_opponent("params_only", ParamsOnly, lambda params: ParamsOnly(params))
    try:
        assert PursuerEnv(opponent="params_only", params=PARAMS).opponent.params == PARAMS
        assert EvaderEnv(opponent="params_only", params=PARAMS).opponent.params == PARAMS
        with pytest.raises(TypeError):
            make_policy("params_only", "pursuer", PARAMS, seed=1)  # other kwargs are not dropped
    finally:
        pe_env.policy._REGISTRY.pop("params_only")


def test_make_policy_returns_objects_as_given():
    policy = Recorder()
    assert make_policy(policy, "evader", PARAMS, dt=0.01) is policy


def test_a_policy_object_of_the_wrong_role_is_refused():
    from baselines.policies import PurePursuit

    with pytest.raises(ValueError, match="pursuer"):
        gym.make("pe_env/Pursuer-v1", opponent=PurePursuit(DEFAULT_GAME))  # a pursuer as the evader
    with pytest.raises(ValueError, match="pursuer"):
        batch_rollout(
            DEFAULT_GAME, PureEvasion(DEFAULT_GAME), PurePursuit(DEFAULT_GAME), X0_II[None], dt=DT
        )
