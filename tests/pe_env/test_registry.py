"""The opponent registry of ``pe_env.policy``: names, ``"scheme:argument"`` strings and the
``pe_env.opponents`` entry points through which the upper layers register theirs."""

from __future__ import annotations

import importlib.metadata
import subprocess
import sys

import numpy as np
import pytest

import pe_env
from pe_env import GameParams
from pe_env.policy import make_policy, register_opponent_scheme, registered_opponent_schemes
from tests._common import ROOT

PRETRAINED = ROOT / "training" / "pretrained"


def test_import_pe_env_loads_no_plugin():
    """The env layer imports no upper layer until a registry is read."""
    code = (
        "import sys, pe_env\n"
        "assert not any(m.split('.')[0] in ('baselines', 'training') for m in sys.modules)\n"
        "assert 'paper_replanned' in pe_env.registered_opponents()\n"
        "assert 'baselines.opponents' in sys.modules and 'baselines.nash' not in sys.modules\n"
        "assert 'torch' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd="/")


def test_a_ppo_checkpoint_is_an_opponent_by_its_scheme():
    import gymnasium as gym

    path = PRETRAINED / "evader_ppo.zip"
    evader = make_policy(f"ppo:{path}", "evader", GameParams(), dt=0.01)
    assert evader.role == "evader"
    env = gym.make("pe_env/Pursuer-v1", opponent=f"ppo:{path}", max_time=1.0)
    obs, _ = env.reset(seed=3)
    obs, *_ = env.step(np.zeros(2, dtype=np.float32))
    assert np.all(np.isfinite(obs))
    env.close()


def test_unknown_schemes_and_names_are_clear_errors():
    with pytest.raises(ValueError, match=r"unknown opponent scheme 'torch'.*ppo"):
        make_policy("torch:model.pt", "evader", GameParams())
    with pytest.raises(ValueError, match="unknown opponent 'nashh'"):
        make_policy("nashh", "evader", GameParams())
    with pytest.raises(ValueError, match="identifier"):
        register_opponent_scheme("my scheme", lambda *a, **k: None)
    with pytest.raises(ValueError, match="without ':'"):
        pe_env.register_opponent("a:b", "x:y", None)


def test_a_registered_scheme_gets_the_argument_role_params_and_dt():
    calls = []

    def factory(argument, role, params, dt=None):
        calls.append((argument, role, params, dt))
        return pe_env.policy.StraightPolicy(params)

    register_opponent_scheme("test_scheme", factory)
    try:
        policy = make_policy("test_scheme:a:b", "pursuer", GameParams(), dt=0.02)
        assert isinstance(policy, pe_env.policy.StraightPolicy)
        assert calls == [("a:b", "pursuer", GameParams(), 0.02)]
        assert "test_scheme" in registered_opponent_schemes()
    finally:
        pe_env.policy._SCHEMES.pop("test_scheme")


def test_a_broken_plugin_warns_and_the_rest_load(monkeypatch):
    """A plugin that fails to import must not break the env layer: a RuntimeWarning names it and
    the env layer's own opponents stay."""
    import pe_env.policy as registry

    broken = importlib.metadata.EntryPoint(
        name="aaa_broken", value="no_such_module_xyz:register", group=registry.PLUGIN_GROUP
    )
    real = importlib.metadata.entry_points(group=registry.PLUGIN_GROUP)
    monkeypatch.setattr(registry, "_plugins_loaded", False)
    monkeypatch.setattr(registry, "_REGISTRY", {k: dict(v) for k, v in registry._REGISTRY.items()})
    monkeypatch.setattr(registry, "_SCHEMES", dict(registry._SCHEMES))
    monkeypatch.setattr(importlib.metadata, "entry_points", lambda group=None: [broken, *real])
    with pytest.warns(RuntimeWarning, match=r"aaa_broken.*no_such_module_xyz"):
        names = registry.registered_opponents()
    assert {"random", "straight", "expert"} <= set(names)


def test_a_users_registration_replaces_a_plugins(monkeypatch):
    """Plugins load before the first registration, so a user's name wins over theirs."""
    import pe_env.policy as registry

    monkeypatch.setattr(registry, "_plugins_loaded", False)
    monkeypatch.setattr(registry, "_REGISTRY", {k: dict(v) for k, v in registry._REGISTRY.items()})
    monkeypatch.setattr(registry, "_SCHEMES", dict(registry._SCHEMES))
    registry.register_opponent("paper_replanned", pe_env.policy.StraightPolicy, None)
    policy = registry.make_policy("paper_replanned", "pursuer", GameParams())
    assert isinstance(policy, pe_env.policy.StraightPolicy)


def test_an_old_name_plays_the_new_one_with_a_deprecation_warning():
    from baselines.policies import NashPursuer

    assert pe_env.policy.opponent_aliases()["nash"] == "paper_replanned"
    assert "nash" not in pe_env.registered_opponents()
    with pytest.warns(DeprecationWarning, match="'nash' is now 'paper_replanned'"):
        policy = make_policy("nash", "pursuer", GameParams(), dt=0.01)
    assert type(policy) is NashPursuer
