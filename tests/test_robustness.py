"""Bad input gets a clear error and changes nothing; extreme but valid input gets right answers.

Each test here checks one way a user's mistake or an extreme setting could go wrong silently
(an AEC turn wedged by a NaN, numbers returned outside the solver's domain, physics lost at
extreme magnitudes, a misspelt reset option, a masked reset re-seeding other envs), and a
property-based test drives the envs and the solver with random, extreme and malformed inputs.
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
from baselines.nash import solve
from pe_env import GameParams
from pe_env.role_env import RoleEnv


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


def test_parallel_step_refuses_what_is_not_a_dict_of_real_actions():
    penv = pe_env.parallel_env()
    penv.reset(seed=0)
    state = penv.state().copy()
    for bad in ([np.zeros(2), np.zeros(2)], None, (np.zeros(2),)):
        with pytest.raises(TypeError, match="dict of actions"):
            penv.step(bad)
    with pytest.raises(ValueError, match="pursuer action"):
        penv.step({"pursuer": np.array([0.3 + 1j, 0.0]), "evader": np.zeros(2)})
    np.testing.assert_array_equal(penv.state(), state)


def test_solve_outside_its_domain_is_a_clear_error():
    p = GameParams()
    with pytest.raises(ValueError, match="exceeds pursuer_max_speed"):
        solve([0, 0, 2.01, 0, 5, 0], p)
    with pytest.raises(ValueError, match="exceeds pursuer_max_speed"):
        solve([[0, 0, 10.0, 0, 5, 0]], p.replace(capture_radius=0.1 + 0.2))
    assert solve([0, 0, 2.0, 0, 5, 0], p).capture_time == pytest.approx(3.2)  # on the cap: fine
    with pytest.raises(ValueError, match="evader_max_speed / pursuer_max_speed"):
        solve([0, 0, 0, 1, 5, 5], GameParams(1.0, 2.0, 1e-8, 0.0))
    with pytest.raises(ValueError, match="natural lengths"):
        solve([0, 0, 0, 1, 1e155, 0], p)
    with pytest.raises(TypeError, match="GameParams"):
        solve([0, 0, 0, 1, 5, 5], None)
    # the edges of the domain give finite values
    assert math.isfinite(solve([0, 0, 0, 1, 5, 5], GameParams(1.0, 2.0, 2e-6, 0.0)).capture_time)
    assert math.isfinite(solve([0, 0, 0, 1, 1e100, 0], p).capture_time)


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


def test_a_masked_seeded_reset_reseeds_only_the_masked_envs():
    """The batch stays equal to N role envs of which only the masked ones were reset with their
    seed; the others go on with their own generators."""
    n = 4
    vec = pe_env.PursuitEvasionVectorEnv(
        n, "pursuer", "straight", autoreset_mode=gym.vector.AutoresetMode.DISABLED
    )
    singles = [RoleEnv("pursuer", "straight") for _ in range(n)]
    vec.reset(seed=10)
    for i, env in enumerate(singles):
        env.reset(seed=10 + i)
    mask = np.array([False, True, False, True])
    obs, _ = vec.reset(seed=50, options={"reset_mask": mask})
    # envs 1 and 3 restart seeded 50 + i; envs 0 and 2 draw their next start from their own
    for i in (1, 3):
        expected, _ = singles[i].reset(seed=50 + i)
        np.testing.assert_array_equal(obs[i], expected)
    obs, _ = vec.reset(options={"reset_mask": np.array([True, False, True, False])})
    for i in (0, 2):
        expected, _ = singles[i].reset()
        np.testing.assert_array_equal(obs[i], expected)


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


_states = st.lists(
    st.one_of(st.floats(-1e12, 1e12), st.floats(allow_nan=True, allow_infinity=True)),
    min_size=6,
    max_size=6,
)


@settings(max_examples=150, deadline=None)
@given(
    state=_states,
    accel=st.floats(1e-3, 1e3),
    vmax=st.floats(1e-3, 1e3),
    ratio=st.floats(1e-7, 0.999),
    radius=st.one_of(st.just(0.0), st.floats(1e-6, 10.0)),
)
def test_solve_returns_a_valid_value_or_refuses(state, accel, vmax, ratio, radius):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # games below their side-step radius
        params = GameParams(accel, vmax, max(vmax * ratio, 1e-9), radius)
    x = np.array(state)
    x[2:4] = np.clip(x[2:4], -vmax, vmax) * (0.7 if np.all(np.isfinite(x[2:4])) else 1.0)
    try:
        sol = solve(x, params)
    except (ValueError, TypeError):
        return
    assert math.isfinite(sol.capture_time) and sol.capture_time >= 0.0
    assert math.isfinite(sol.pursuer_heading) and math.isfinite(sol.evader_heading)
    assert np.all(np.isfinite(sol.capture_point))
