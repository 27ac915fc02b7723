"""Bad input gets a clear error and changes nothing; extreme but valid input gets right answers,
across the front ends.

Each test here checks one way a user's mistake or an extreme setting could go wrong silently
(physics lost at extreme magnitudes, a misspelt reset option in the parallel, role or vector env),
and a property-based test drives the parallel env with random, extreme and malformed actions. The
checks of one module are with that module's tests (the AEC turn, the parallel env's step, the
masked vector reset, the solver's domain).
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pe_env
from pe_env import GameParams


def test_extreme_magnitudes_are_refused_with_the_range():
    with pytest.raises(ValueError, match=r"dt \(1e\+16\) must be in"):
        pe_env.parallel_env(dt=1e16)
    with pytest.raises(ValueError, match=r"pursuer_max_accel .* must lie in \[1e-09, 1e\+09\]"):
        GameParams(1e155, 2.0, 0.5, 0.2)
    with pytest.raises(ValueError, match="pursuer_max_speed"):
        GameParams(1.0, 1e300, 0.5, 0.2)
    # the largest step allowed still captures where the game does, at the right time
    penv = pe_env.parallel_env(dt=1e6, max_time=2e6)
    penv.reset(options={"state": [0, 0, 0, 0, 7, 0]})
    *_, infos = penv.step({"pursuer": np.array([1.0, 0.0]), "evader": np.array([1.0, 0.0])})
    # full thrust along +x against an evader fleeing at 0.5: contact at d(t) = r
    t_cap = 2.0  # the pursuer's cap at t = 2 s, 2 m travelled
    t = t_cap + (7.0 - 0.2 - 2.0 + 0.5 * t_cap) / (2.0 - 0.5)
    assert infos["pursuer"]["captured"] and infos["pursuer"]["capture_time"] == pytest.approx(t)


def test_a_misspelt_reset_option_is_an_error_listing_the_known_ones():
    penv = pe_env.parallel_env()
    for typo in ("State", "states", "scenarios"):
        with pytest.raises(ValueError, match=r"known options are \['state', 'scenario'\]"):
            penv.reset(options={typo: [0, 0, 0, 0, 5, 0]})
    env = gym.make("pe_env/Evader-v1")
    with pytest.raises(ValueError, match="did you mean 'state'"):
        env.reset(options={"Stat": [0, 0, 0, 0, 5, 0]})
    vec = gym.make_vec("pe_env/Evader-v1", num_envs=2)
    with pytest.raises(ValueError, match="did you mean 'reset_mask'"):
        vec.reset(options={"reset_masks": np.array([True, False])})


# ---- property-based: random, extreme and malformed input ------------------------------------

_numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.floats(min_value=-1e6, max_value=1e6),
    st.integers(min_value=-(10**6), max_value=10**6),
    st.complex_numbers(max_magnitude=10.0),
    st.none(),
    st.text(max_size=3),
)
_actions = st.one_of(
    st.lists(_numbers, min_size=0, max_size=4),
    st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
    _numbers,
)


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)  # fmt: skip
@given(pursuer=_actions, evader=_actions, seed=st.integers(0, 2**31 - 1))
def test_env_steps_are_valid_or_refused_unchanged(pursuer, evader, seed):
    penv = pe_env.parallel_env(dt=0.05, max_time=2.0)
    penv.reset(seed=seed)
    before = penv.state().copy()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning, no RuntimeWarning
        try:
            obs, rewards, *_ = penv.step({"pursuer": pursuer, "evader": evader})
        except (ValueError, TypeError):
            np.testing.assert_array_equal(penv.state(), before)
            return
    for agent in ("pursuer", "evader"):
        assert np.all(np.isfinite(obs[agent]))
        assert penv.observation_space(agent).contains(obs[agent])
        assert math.isfinite(rewards[agent])
    state = penv.state()
    assert np.all(np.isfinite(state))
    assert math.hypot(state[2], state[3]) <= penv.params.pursuer_max_speed * (1 + 1e-12)
