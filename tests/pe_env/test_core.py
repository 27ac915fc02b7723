"""pe_env.core: the scalar (Python floats) and batched (arrays) paths give the same bits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pe_env import GameParams, core, dynamics

PARAMS = GameParams(pursuer_max_accel=1.5, pursuer_max_speed=2.0, evader_max_speed=0.5)
LOW, HIGH = core.observation_bounds(PARAMS, 12.0)


def _random_games(n: int, seed: int, dt: float):
    """States (some on the speed cap, some within a step of capture), and actions (some beyond
    the disk)."""
    rng = np.random.default_rng(seed)
    states = core.sample_initial_states(rng, PARAMS, n, (0.05, 8.0))
    on_cap = rng.random(n) < 0.5
    speed = np.hypot(states[:, 2], states[:, 3])
    states[on_cap, 2:4] *= (PARAMS.pursuer_max_speed / np.maximum(speed[on_cap], 1e-9))[:, None]
    close = rng.random(n) < 0.3
    reach = PARAMS.capture_radius + rng.uniform(0.0, 2.0, n) * 2.5 * dt
    states[close, 4:6] *= (reach[close] / np.hypot(states[close, 4], states[close, 5]))[:, None]
    pursuer = rng.uniform(-1.5, 1.5, (n, 2))
    evader = rng.uniform(-1.5, 1.5, (n, 2))
    pursuer[rng.random(n) < 0.1] = 0.0
    return states, pursuer, evader


@pytest.mark.parametrize("dt", [0.01, 0.1, 0.7])
def test_transition_one_is_the_batched_transition_bit_for_bit(dt):
    states, pursuer, evader = _random_games(400, int(dt * 100), dt)
    batch = core.transition(states, pursuer, evader, dt, PARAMS)
    assert 5 < batch.captured.sum() < 395
    for i in range(len(states)):
        state, captured, elapsed = core.transition_one(
            tuple(states[i].tolist()),
            tuple(pursuer[i].tolist()),
            tuple(evader[i].tolist()),
            dt,
            PARAMS,
        )
        assert isinstance(state, tuple) and all(type(c) is float for c in state)
        assert type(captured) is bool and type(elapsed) is float
        assert np.array(state).view(np.int64).tolist() == batch.state[i].view(np.int64).tolist()
        assert captured == batch.captured[i] and elapsed == batch.elapsed[i]


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-20.0, 20.0, allow_nan=False, allow_subnormal=False), min_size=6, max_size=6)
)
def test_observe_clipped_gives_the_same_bits_for_a_tuple_and_an_array(state):
    state = tuple(state)
    one = core.observe_clipped(state, LOW, HIGH)
    batch = core.observe_clipped(np.array([state, state]), LOW, HIGH)
    assert one.dtype == batch.dtype == np.float32 and one.shape == (4,)
    np.testing.assert_array_equal(batch[0], one)
    np.testing.assert_array_equal(
        one, np.clip(core.observe(np.array(state)), LOW, HIGH).astype(np.float32)
    )
    assert core.observe(state) == tuple(core.observe(np.array(state)).tolist())


def test_rewards_and_truncation_work_on_scalars_and_arrays_alike():
    elapsed = np.array([0.1, 0.03, 0.1, 0.1])
    captured = np.array([False, True, False, False])
    steps = np.array([3, 3, 5, 6])
    rewards = core.pursuer_reward(elapsed, captured, 2.0)
    truncated = core.is_truncated(steps, captured, 5)
    shaping = core.shaping_reward(np.full(4, -1.0), np.array([-0.5, 0.0, -2.0, -1.0]), 0.9)
    assert truncated.tolist() == [False, False, True, True]
    for i in range(4):
        reward = core.pursuer_reward(float(elapsed[i]), bool(captured[i]), 2.0)
        assert type(reward) is float and reward == rewards[i]
        limit = core.is_truncated(int(steps[i]), bool(captured[i]), 5)
        assert type(limit) is bool and limit == truncated[i]
        term = core.shaping_reward(-1.0, [-0.5, 0.0, -2.0, -1.0][i], 0.9)
        assert term == shaping[i]
    assert core.is_truncated(5, True, 5) is False
    assert rewards.tolist() == [-0.1, 2.0 - 0.03, -0.1, -0.1]


def test_action_components_match_validate_action():
    for action in (np.array([0.25, -3.0], np.float32), np.array([1.0, 2.0]), [0.5, 0.5], (1, 2)):
        x, y = core.action_components(action, "pursuer")
        assert type(x) is float and [x, y] == core.validate_action(action, "pursuer").tolist()
    for bad, match in (
        (np.array([np.nan, 0.0]), "finite"),
        (np.zeros(3), "shape"),
        ("up", "2-vec"),
    ):
        with pytest.raises(ValueError, match=f"evader action must [a-z ]*{match}"):
            core.action_components(bad, "evader")
    with pytest.raises(ValueError, match=r"evader.*finite"):
        core.action_components(np.array([np.inf, 0.0], np.float32), "evader")


def test_batched_validation_names_the_row_and_repeats_one_state():
    good = [0.0, 0.0, 0.0, 1.0, 3.0, 0.0]
    np.testing.assert_array_equal(core.validate_states(good, 3, PARAMS, 100.0, 10.0), [good] * 3)
    bad = [good, [0.0, 0.0, 0.0, 0.0, 0.01, 0.0]]
    with pytest.raises(ValueError, match=r"states\[1\]: the agents start captured"):
        core.validate_states(bad, 2, PARAMS, 100.0, 10.0)
    with pytest.raises(ValueError, match="shape"):
        core.validate_states(np.zeros((2, 5)), 2, PARAMS, 100.0, 10.0)
    with pytest.raises(ValueError, match="action of env 1 must be finite"):
        core.validate_actions([[0.0, 0.0], [0.0, math.nan]], 2, "pursuer")


def test_initial_states_are_row_independent_and_match_one_draw_per_generator():
    rngs = [np.random.default_rng(seed) for seed in range(5)]
    one_by_one = np.concatenate([core.sample_initial_states(r, PARAMS, 1) for r in rngs])
    draws = np.concatenate([np.random.default_rng(seed).random((1, 4)) for seed in range(5)])
    np.testing.assert_array_equal(core.initial_states(draws, PARAMS), one_by_one)


def _large_batch(seed: int, dt: float):
    """More rows than one block of the kernels (pe_env.dynamics._CHUNK), with float32 actions:
    pursuers on the cap (sliding, or crossing it within the step), evaders within a step of
    capture, actions beyond the disk and zero thrust."""
    n = 2 * dynamics._CHUNK + 77
    states, pursuer, evader = _random_games(n, seed, dt)
    return states, pursuer.astype(np.float32), evader.astype(np.float32)


@pytest.mark.parametrize("dt", [0.01, 0.3])
def test_transition_of_a_large_batch_is_row_by_row_and_the_two_step_paths_agree(dt):
    """The projection runs block by block inside the step and the capped rows of all blocks are
    finished together: the result is still that of each game alone (transition_one), bit for bit,
    and that of dynamics.step on the projected controls."""
    states, pursuer, evader = _large_batch(3, dt)
    batch = core.transition(states, pursuer, evader, dt, PARAMS)
    accel, speed = PARAMS.pursuer_max_accel, PARAMS.evader_max_speed
    thrust = accel * dynamics.project_to_unit_disk(pursuer.astype(np.float64))
    velocity = speed * dynamics.project_to_unit_disk(evader.astype(np.float64))
    reference = dynamics.step(states, thrust, velocity, dt, PARAMS)
    np.testing.assert_array_equal(batch.state, reference.state)
    np.testing.assert_array_equal(batch.captured, reference.captured)
    np.testing.assert_array_equal(batch.elapsed, np.where(reference.captured,
                                                          reference.capture_time, dt))  # fmt: skip
    speed_now = np.hypot(states[:, 2], states[:, 3])
    assert (speed_now >= PARAMS.pursuer_max_speed * (1 - 1e-12)).mean() > 0.3
    assert 50 < batch.captured.sum() < len(states) - 50
    rng = np.random.default_rng(0)
    rows = np.union1d(rng.choice(len(states), 300, replace=False), np.flatnonzero(batch.captured))
    rows = np.union1d(rows, np.arange(dynamics._CHUNK - 3, dynamics._CHUNK + 3))
    for i in rows[:: max(1, len(rows) // 600)]:
        state, captured, elapsed = core.transition_one(
            tuple(states[i].tolist()),
            tuple(pursuer[i].tolist()),
            tuple(evader[i].tolist()),
            dt,
            PARAMS,
        )
        assert np.array(state).view(np.int64).tolist() == batch.state[i].view(np.int64).tolist()
        assert captured == batch.captured[i] and elapsed == batch.elapsed[i]


def test_checked_actions_pass_arrays_through_and_reject_what_validate_actions_rejects():
    for dtype in (np.float32, np.float64):
        actions = np.random.default_rng(0).uniform(-2, 2, (5, 2)).astype(dtype)
        assert core.checked_actions(actions, 5, "pursuer") is actions
    # A finite batch whose sum overflows still passes (through the full check).
    huge = np.full((4, 2), 3e38, np.float32)
    np.testing.assert_array_equal(core.checked_actions(huge, 4, "pursuer"), huge)
    np.testing.assert_array_equal(core.checked_actions([[1, 2]], 1, "pursuer"), [[1.0, 2.0]])
    for bad, match in (
        (np.array([[0.0, 1.0], [np.nan, 0.0]], np.float32), "action of env 1 must be finite"),
        (np.array([[np.inf, 0.0], [0.0, -np.inf]]), "action of env 0 must be finite"),
        (np.zeros((2, 3)), r"shape \(2, 2\)"),
        (np.zeros((3, 2)), r"shape \(2, 2\)"),
    ):
        with pytest.raises(ValueError, match=f"evader.*{match}"):
            core.checked_actions(bad, 2, "evader")


def test_observe_clipped_of_a_batch_clips_exactly_the_columns_out_of_bounds():
    """The batched observation skips the clip where a min/max shows it is the identity: it
    equals clipping in float64 and rounding, bit for bit, with values in and out of bounds."""
    rng = np.random.default_rng(1)
    states = rng.uniform(-5.0, 5.0, (3000, 6))
    states[:, 2:4] = rng.uniform(-1.4, 1.4, (3000, 2))
    high = np.float32(HIGH[2])
    cases = {
        "inside": states,
        "dx beyond": states.copy(),
        "v a hair above": states.copy(),
        "v at float32 bound": states.copy(),
        "nan": states.copy(),
    }
    cases["dx beyond"][7, 4] = 40.0
    cases["v a hair above"][11, 3] = -np.nextafter(float(high), np.inf) * (1 + 1e-7)
    cases["v at float32 bound"][13, 2] = float(high)
    cases["nan"][17, 5] = np.nan
    for name, s in cases.items():
        for layout in (s, np.asfortranarray(s)):
            got = core.observe_clipped(layout, LOW, HIGH)
            want = np.clip(core.observe(s), LOW, HIGH).astype(np.float32)
            np.testing.assert_array_equal(got, want, err_msg=name)
    assert core.observe_clipped(np.zeros((0, 6)), LOW, HIGH).shape == (0, 4)
