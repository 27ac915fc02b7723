"""The parallel environment (:mod:`pe_env.parallel_env`): rewards, episode end, options, bad
input, spaces, and PettingZoo's own API, seed and state checkers.

Known answers come from the head-on game: the pursuer starts at rest and thrusts straight at an
evader standing still at distance d, so first contact (distance r) is at ``ā t²/2 = d - r`` while
the speed stays below the cap, and after the cap at ``t_cap + (d - r - ā t_cap²/2) / v̄P``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from pettingzoo.test import parallel_api_test, parallel_seed_test
from pettingzoo.test.state_test import test_parallel_env as pettingzoo_state_test

import pe_env
from pe_env import SCENARIOS, GameParams, core, parallel_env, pursuit_evasion_v1
from tests._common import RADIUS_005_GAME, strict_warnings

PARAMS = GameParams(
    pursuer_max_accel=1.0, pursuer_max_speed=2.0, evader_max_speed=0.5, capture_radius=0.01
)
STILL = np.zeros(2)
EAST = np.array([1.0, 0.0])


def same(a, b) -> bool:
    """Equal types, shapes, dtypes and values (arrays bit for bit), through dicts, tuples, lists."""
    return data_equivalence(a, b, exact=True)


def _head_on(distance: float, **kwargs) -> tuple[float, list[float], dict]:
    """Play the head-on game; (capture_time from info, pursuer rewards, last info)."""
    penv = parallel_env(params=PARAMS, **kwargs)
    penv.reset(options={"state": [0.0, 0.0, 0.0, 0.0, distance, 0.0]})
    rewards = []
    while penv.agents:
        _, reward, _, _, infos = penv.step({"pursuer": EAST, "evader": STILL})
        rewards.append(reward["pursuer"])
        assert reward["evader"] == -reward["pursuer"]
    return infos["pursuer"]["capture_time"], rewards, infos["pursuer"]


def test_head_on_capture_before_the_cap_has_the_known_time_and_return():
    capture_time, rewards, info = _head_on(1.0, dt=0.01)
    expected = math.sqrt(2.0 * (1.0 - PARAMS.capture_radius) / PARAMS.pursuer_max_accel)
    assert expected * PARAMS.pursuer_max_accel < PARAMS.pursuer_max_speed  # case 1
    assert capture_time == pytest.approx(expected, abs=1e-9)
    assert info["captured"] is True and info["time"] == capture_time
    assert sum(rewards) == -capture_time  # exactly: the last step pays the elapsed fraction
    assert len(rewards) == math.ceil(expected / 0.01)
    assert -rewards[-1] < 0.01


def test_head_on_capture_after_the_cap_has_the_known_time_and_return():
    capture_time, rewards, _ = _head_on(5.0, dt=0.03)
    t_cap = PARAMS.pursuer_max_speed / PARAMS.pursuer_max_accel
    gap = 5.0 - PARAMS.capture_radius - 0.5 * PARAMS.pursuer_max_accel * t_cap**2
    expected = t_cap + gap / PARAMS.pursuer_max_speed
    assert capture_time == pytest.approx(expected, abs=1e-9)
    assert sum(rewards) == -capture_time


def test_capture_terminates_both_agents_and_ends_the_episode():
    penv = parallel_env(params=PARAMS, dt=0.1)
    penv.reset(options={"state": [0.0, 0.0, 0.0, 0.0, 0.2, 0.0]})
    while penv.agents:
        obs, _, terms, truncs, _ = penv.step({"pursuer": EAST, "evader": STILL})
    assert terms == {"pursuer": True, "evader": True}
    assert truncs == {"pursuer": False, "evader": False}
    assert set(obs) == {"pursuer", "evader"}
    state = penv.state()
    assert math.hypot(state[4] - state[0], state[5] - state[1]) == pytest.approx(
        PARAMS.capture_radius, abs=1e-9
    )
    with pytest.raises(RuntimeError, match="reset"):
        penv.step({"pursuer": EAST, "evader": STILL})


@pytest.mark.parametrize(
    ("max_time", "dt", "steps"), [(0.5, 0.1, 5), (0.25, 0.1, 3), (0.3, 0.1, 3)]
)
def test_truncation_at_max_time(max_time, dt, steps):
    penv = parallel_env(params=PARAMS, dt=dt, max_time=max_time)
    penv.reset(options={"state": [0.0, 0.0, 0.0, 0.0, 9.0, 0.0]})
    paid = []
    for k in range(steps):
        _, rewards, terms, truncs, infos = penv.step({"pursuer": -EAST, "evader": EAST})
        assert not any(terms.values())
        assert all(truncs.values()) == (k == steps - 1)
        assert rewards["evader"] == -rewards["pursuer"]
        paid.append(rewards["evader"])
    assert paid[:-1] == [dt] * (steps - 1)  # the last step completes the sum: ~dt
    assert paid[-1] == pytest.approx(dt, rel=1e-12)
    assert penv.agents == []
    # The time is steps * dt (a product, not a running sum), and the return is exactly it.
    assert infos["evader"] == {"time": steps * dt, "captured": False, "capture_time": None}
    assert sum(paid) == steps * dt


def test_capture_bonus_is_paid_on_the_capture_step_only():
    _, plain, _ = _head_on(1.0, dt=0.05)
    _, bonus, _ = _head_on(1.0, dt=0.05, capture_bonus=3.0)
    assert bonus[:-1] == plain[:-1]
    assert bonus[-1] == pytest.approx(plain[-1] + 3.0)


def test_potential_shaping_telescopes_and_is_zero_at_capture():
    def potential(state):
        return -math.hypot(state[4] - state[0], state[5] - state[1])

    capture_time, shaped, _ = _head_on(1.0, dt=0.05, reward_shaping=potential)
    assert sum(shaped) == pytest.approx(-capture_time - potential(np.array([0, 0, 0, 0, 1.0, 0])))

    penv = parallel_env(params=PARAMS, dt=0.1, max_time=0.5, reward_shaping=potential)
    penv.reset(options={"state": [0.0, 0.0, 0.0, 0.0, 9.0, 0.0]})
    first, total = potential(penv.state()), 0.0
    while penv.agents:
        _, rewards, *_ = penv.step({"pursuer": -EAST, "evader": EAST})
        total += rewards["pursuer"]
    assert total == pytest.approx(-0.5 + potential(penv.state()) - first)


def test_multi_step_determinism_under_the_same_seed():
    """PettingZoo's seed test compares one step; here 200 steps across episode ends."""

    def run(seed: int):
        penv = parallel_env(params=PARAMS, dt=0.05, max_time=2.0)
        for i, agent in enumerate(penv.possible_agents):
            penv.action_space(agent).seed(seed + i)
        record = [penv.reset(seed=seed)]
        for _ in range(200):
            if not penv.agents:
                record.append(penv.reset())
            actions = {agent: penv.action_space(agent).sample() for agent in penv.agents}
            record.append((penv.step(actions), penv.state()))
        return record

    a, b = run(7), run(7)
    assert same(a, b)  # every obs, reward, flag, info and state, bit for bit
    assert not same(run(8), a)


def test_default_initial_states_follow_the_documented_distribution():
    penv = parallel_env(params=PARAMS)
    states = []
    for seed in range(200):
        penv.reset(seed=seed)
        states.append(penv.state())
    states = np.array(states)
    np.testing.assert_array_equal(states[:, 0:2], 0.0)
    speed = np.hypot(states[:, 2], states[:, 3])
    distance = np.hypot(states[:, 4], states[:, 5])
    assert speed.max() <= PARAMS.pursuer_max_speed and speed.min() >= 0.0
    assert distance.min() >= 1.0 and distance.max() <= 10.0
    assert distance.max() - distance.min() > 8.0 and speed.max() - speed.min() > 1.5
    penv.reset(seed=3)
    first = penv.state()
    penv.reset(seed=3)
    np.testing.assert_array_equal(penv.state(), first)
    rng = np.random.default_rng(0)
    np.testing.assert_array_equal(
        core.sample_initial_states(rng, PARAMS, 5), core.sample_initial_states(
            np.random.default_rng(0), PARAMS, 5))  # fmt: skip


def test_observation_is_relative_position_and_pursuer_velocity():
    penv = parallel_env(params=PARAMS)
    obs, _ = penv.reset(options={"state": [1.0, 2.0, 0.5, -1.0, 4.0, -2.0]})
    for agent in penv.possible_agents:
        assert obs[agent].dtype == np.float32
        np.testing.assert_array_equal(obs[agent], [3.0, -4.0, 0.5, -1.0])
    assert obs["pursuer"] is not obs["evader"]
    canonical = core.state_from_observation(obs["pursuer"])
    np.testing.assert_array_equal(canonical, [0.0, 0.0, 0.5, -1.0, 3.0, -4.0])
    states = np.random.default_rng(1).normal(size=(10, 6))
    shifted = states + np.array([5.0, -3.0, 0.0, 0.0, 5.0, -3.0])
    np.testing.assert_allclose(core.observe(shifted), core.observe(states), atol=1e-12)
    np.testing.assert_allclose(core.observe(core.state_from_observation(core.observe(states))),
                               core.observe(states))  # fmt: skip


def test_declared_spaces_contain_what_is_returned_even_at_the_bounds():
    """The agents fly apart at full speed from the farthest allowed start for the whole horizon."""
    dt, max_time = 0.1, 1.0
    penv = parallel_env(params=PARAMS, dt=dt, max_time=max_time)
    reach = (PARAMS.pursuer_max_speed + PARAMS.evader_max_speed) * penv.horizon
    start = penv.max_distance - reach
    obs, _ = penv.reset(options={"state": [0.0, 0.0, -PARAMS.pursuer_max_speed, 0.0, start, 0.0]})
    while penv.agents:
        for agent in penv.possible_agents:
            assert penv.observation_space(agent).contains(obs[agent])
        obs, *_ = penv.step({"pursuer": -EAST, "evader": EAST})
    for agent in penv.possible_agents:
        assert penv.observation_space(agent).contains(obs[agent])
        assert penv.observation_space(agent) is penv.observation_space(agent)
        assert penv.action_space(agent) is penv.action_space(agent)
    assert obs["pursuer"][0] == pytest.approx(penv.max_distance, rel=1e-6)
    high = penv.observation_space("pursuer").high
    np.testing.assert_allclose(high, [penv.max_distance] * 2 + [PARAMS.pursuer_max_speed] * 2)
    assert penv.max_distance == pytest.approx(10.0 + 2.5 * max_time)


def test_random_episodes_stay_in_the_declared_spaces():
    penv = parallel_env(params=PARAMS, dt=0.1, max_time=5.0)
    for agent in penv.possible_agents:
        penv.action_space(agent).seed(0)
    obs, _ = penv.reset(seed=0)
    for _ in range(300):
        if not penv.agents:
            obs, _ = penv.reset()
        for agent in penv.possible_agents:
            assert penv.observation_space(agent).contains(obs[agent])
        actions = {a: 1.5 * penv.action_space(a).sample() for a in penv.agents}  # some |a| > 1
        obs, *_ = penv.step(actions)
        assert np.hypot(*penv.state()[2:4]) <= PARAMS.pursuer_max_speed


def test_actions_are_projected_onto_the_unit_disk():
    def moved(action):
        penv = parallel_env(params=PARAMS, dt=0.1)
        penv.reset(options={"state": [0.0, 0.0, 0.0, 0.0, 9.0, 0.0]})
        penv.step({"pursuer": action, "evader": action})
        return penv.state()

    np.testing.assert_allclose(moved([3.0, 4.0]), moved([0.6, 0.8]), atol=1e-15)
    state = moved([0.3, 0.0])
    assert state[4] == pytest.approx(9.0 + 0.3 * PARAMS.evader_max_speed * 0.1)
    assert state[2] == pytest.approx(0.3 * PARAMS.pursuer_max_accel * 0.1)


@pytest.mark.parametrize(
    ("actions", "match"),
    [
        ({"pursuer": [np.nan, 0.0], "evader": [0.0, 0.0]}, "pursuer"),
        ({"pursuer": [0.0, 0.0], "evader": [np.inf, 0.0]}, "evader"),
        ({"pursuer": [0.0, 0.0, 0.0], "evader": [0.0, 0.0]}, "pursuer.*shape"),
        ({"pursuer": [0.0, 0.0], "evader": 0.5}, "evader.*shape"),
        ({"pursuer": "fast", "evader": [0.0, 0.0]}, "pursuer"),
        ({"pursuer": [0.0, 0.0]}, "evader"),
        ({"pursuer": [0.0, 0.0], "evader": [0.0, 0.0], "referee": [0.0, 0.0]}, "referee"),
    ],
)
def test_bad_actions_raise_naming_the_agent_and_change_nothing(actions, match):
    penv = parallel_env(params=PARAMS, dt=0.1)
    penv.reset(seed=0)
    penv.step({"pursuer": EAST, "evader": EAST})
    before = (penv.state(), penv.agents[:], penv._game.time, penv._game.steps)
    with pytest.raises(ValueError, match=match):
        penv.step(actions)
    after = (penv.state(), penv.agents[:], penv._game.time, penv._game.steps)
    assert same(after, before)

    reference = parallel_env(params=PARAMS, dt=0.1)
    reference.reset(seed=0)
    reference.step({"pursuer": EAST, "evader": EAST})
    good = {"pursuer": [0.2, -0.4], "evader": [-0.5, 0.1]}
    assert same(penv.step(good), reference.step(good))


def test_step_and_state_before_reset_raise():
    penv = parallel_env(params=PARAMS)
    with pytest.raises(RuntimeError, match="reset"):
        penv.step({"pursuer": EAST, "evader": EAST})
    with pytest.raises(RuntimeError, match="reset"):
        penv.state()


@pytest.mark.parametrize(
    ("state", "match"),
    [
        ([0.0, 0.0, 0.0, 0.0, 5.0], "shape"),
        (np.zeros((2, 6)), "shape"),
        ([0.0, 0.0, np.nan, 0.0, 5.0, 5.0], "finite"),
        ([0.0, 0.0, 0.0, 0.0, np.inf, 5.0], "finite"),
        ([0.0, 0.0, 3.0, 0.0, 5.0, 5.0], "pursuer_max_speed"),
        ([0.0, 0.0, 0.0, 0.0, 0.005, 0.0], "capture radius"),
        ([0.0, 0.0, 0.0, 0.0, 1000.0, 0.0], "max_distance"),
        ("far", "6 numbers"),
    ],
)
def test_bad_option_states_raise_and_keep_the_env_usable(state, match):
    penv = parallel_env(params=PARAMS)
    penv.reset(seed=1)
    before = penv.state()
    with pytest.raises(ValueError, match=match):
        penv.reset(options={"state": state})
    np.testing.assert_array_equal(penv.state(), before)


def test_a_far_state_fits_once_max_distance_is_raised():
    penv = parallel_env(params=PARAMS, max_distance=2000.0)
    obs, _ = penv.reset(options={"state": [0.0, 0.0, 0.0, 0.0, 1000.0, 0.0]})
    assert penv.observation_space("pursuer").contains(obs["pursuer"])


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"dt": 0.0}, ValueError, "dt"),
        ({"dt": float("nan")}, ValueError, "dt"),
        ({"max_time": -1.0}, ValueError, "max_time"),
        ({"initial_distance": (0.005, 2.0)}, ValueError, "initial_distance"),
        ({"initial_distance": (3.0, 2.0)}, ValueError, "initial_distance"),
        ({"max_distance": 1.0}, ValueError, "max_distance"),
        ({"render_mode": "ansi"}, ValueError, "render_mode"),
        ({"shaping_gamma": 0.0}, ValueError, "shaping_gamma"),
        ({"reward_shaping": 1.0}, TypeError, "reward_shaping"),
        ({"params": {"capture_radius": 0.1}}, TypeError, "GameParams"),
        ({"scenario": "III"}, ValueError, "scenario"),
    ],
)
def test_invalid_arguments_raise(kwargs, error, match):
    with pytest.raises(error, match=match):
        parallel_env(**kwargs)


@pytest.mark.parametrize(
    "changes",
    [
        {"pursuer_max_speed": 0.4},
        {"pursuer_max_accel": 0.0},
        {"capture_radius": -0.1},
        {"evader_max_speed": float("inf")},
    ],
)
def test_invalid_game_params_raise(changes):
    with pytest.raises(ValueError):
        parallel_env(params=GameParams(**changes))


def test_scenario_option_switches_bounds_for_the_episode_and_keeps_the_capture_radius():
    penv = parallel_env(params=PARAMS)
    penv.reset(options={"scenario": "II"})
    scenario = SCENARIOS["II"]
    np.testing.assert_array_equal(penv.state(), scenario.initial_state)
    assert penv.params == scenario.params.replace(capture_radius=PARAMS.capture_radius)
    penv.reset(seed=0)
    assert penv.params == PARAMS
    with pytest.raises(ValueError, match="scenario='I'"):
        penv.reset(options={"scenario": "I"})
    with pytest.raises(ValueError, match="unknown scenario"):
        penv.reset(options={"scenario": "IV"})


def test_scenario_argument_sets_bounds_and_start():
    penv = parallel_env(params=PARAMS, scenario="I")
    assert penv.params == SCENARIOS["I"].params.replace(capture_radius=PARAMS.capture_radius)
    for seed in (0, 1):
        penv.reset(seed=seed)
        np.testing.assert_array_equal(penv.state(), SCENARIOS["I"].initial_state)
    assert penv.observation_space("pursuer").high[2] == pytest.approx(10.0)
    penv.reset(options={"scenario": "II"})
    assert penv.params.pursuer_max_speed == 2.0
    penv.reset(options={"scenario": "II", "state": [0.0, 0.0, 0.0, 0.0, 3.0, 0.0]})
    assert penv.params.pursuer_max_speed == 2.0 and penv.state()[4] == 3.0


def test_scenario_ii_start_plays_to_capture():
    """From Scenario II's start, P thrusting at E with damping captures E standing still."""
    penv = parallel_env(params=PARAMS, dt=0.05)
    penv.reset(options={"scenario": "II"})
    while penv.agents:
        state = penv.state()
        aim = state[4:6] - state[0:2]
        _, _, terms, _, infos = penv.step(
            {"pursuer": aim / np.linalg.norm(aim) - 0.5 * state[2:4], "evader": STILL}
        )
    assert terms["pursuer"] and infos["pursuer"]["captured"]
    assert 0.0 < infos["pursuer"]["capture_time"] < penv.max_time
    state = penv.state()
    assert math.hypot(*(state[4:6] - state[0:2])) == pytest.approx(PARAMS.capture_radius, abs=1e-9)


def test_metadata_and_agents():
    penv = parallel_env()
    assert penv.metadata["name"] == "pursuit_evasion_v1"
    assert penv.metadata["is_parallelizable"] is True
    assert set(penv.metadata["render_modes"]) == {"human", "rgb_array"}
    assert penv.possible_agents == ["pursuer", "evader"]
    assert penv.agents == []
    penv.reset(seed=0)
    assert penv.agents == ["pursuer", "evader"]
    assert penv.state().dtype == np.float64 and penv.state().shape == (6,)
    assert penv.state_space.contains(penv.state())
    assert penv.params == GameParams()


def test_parallel_api_test():
    with warnings.catch_warnings():
        strict_warnings()
        parallel_api_test(pursuit_evasion_v1.parallel_env(params=RADIUS_005_GAME), num_cycles=1000)
        # Short episodes so that both episode ends are exercised.
        parallel_api_test(
            pe_env.parallel_env(params=RADIUS_005_GAME, dt=0.1, max_time=2.0), num_cycles=100
        )


def test_parallel_seed_test():
    with warnings.catch_warnings():
        strict_warnings()
        parallel_seed_test(lambda: pe_env.parallel_env(params=RADIUS_005_GAME))


def test_pettingzoo_state_test():
    with warnings.catch_warnings():
        strict_warnings()
        pettingzoo_state_test(pe_env.parallel_env(params=RADIUS_005_GAME))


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
