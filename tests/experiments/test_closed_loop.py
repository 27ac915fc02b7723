"""Closed loop: the batched rollout, the paper's open-loop pair exact, "paper_replanned" capturing
the evader suite."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.exploit import RANDOM_PARAMS, random_states
from baselines.nash import solve
from baselines.policies import PaperNashPursuer
from experiments.closed_loop import (
    LEARNED,
    LEARNED_EVADER,
    SUITE,
    main,
    save_side_step_figure,
    study_states,
    suite_capture_times,
)
from pe_env import SCENARIOS
from pe_env.rollout import batch_rollout, rollout
from tests._common import DT


def test_batch_rollout_plays_the_same_games_as_rollout():
    params = RANDOM_PARAMS.replace(capture_radius=0.05)
    states = random_states(4, seed=7)
    batch = batch_rollout(params, "pure_pursuit", "straight", states, dt=DT, max_time=15.0)
    nash = batch_rollout(params, "paper_open_loop", "paper_open_loop", states, dt=DT, max_time=15.0)
    for i, state in enumerate(states):
        one = rollout(params, "pure_pursuit", "straight", state, dt=DT, max_time=15.0)
        assert one.capture_time == batch.capture_time[i]  # same floats, same bits
        np.testing.assert_array_equal(one.states[-1], batch.final_state[i])
        one = rollout(params, "paper_open_loop", "paper_open_loop", state, dt=DT, max_time=15.0)
        assert one.capture_time == pytest.approx(nash.capture_time[i], rel=1e-9)
    assert batch.captured.any() and nash.captured.all()


def test_batch_rollout_records_and_freezes_captured_rows():
    params = RANDOM_PARAMS.replace(capture_radius=0.05)
    states = random_states(3, seed=8)
    ep = batch_rollout(params, "paper_open_loop", "paper_open_loop", states, dt=DT, record=True)
    assert ep.states.shape == (ep.steps + 1, 3, 6)
    np.testing.assert_array_equal(ep.states[0], states)
    first = int(np.argmin(ep.capture_time))
    k = int(np.ceil(ep.capture_time[first] / DT))
    np.testing.assert_array_equal(
        ep.states[k:, first], np.broadcast_to(ep.final_state[first], ep.states[k:, first].shape)
    )
    gap = np.hypot(*(ep.final_state[:, 4:6] - ep.final_state[:, 0:2]).T)
    np.testing.assert_allclose(gap, params.capture_radius, rtol=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"initial_states": np.zeros((2, 5))}, "shape"),
        ({"initial_states": np.zeros(6)}, "captured"),
        ({"dt": 0.0}, "dt"),
        ({"max_time": -1.0}, "max_time"),
        ({"params": RANDOM_PARAMS}, "point capture"),  # radius 0: an episode would never end
    ],
)
def test_batch_rollout_rejects_bad_input(kwargs, match):
    args = {
        "params": RANDOM_PARAMS.replace(capture_radius=0.2),
        "initial_states": SCENARIOS["II"].initial_state,
        "dt": DT,
        "max_time": 1.0,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        batch_rollout(pursuer="straight", evader="straight", **args)


def test_open_loop_nash_vs_nash_ends_at_the_value_from_100_random_states():
    """Planned at reset and followed, Nash vs Nash ends within 2 dt of V(x0), both cases."""
    cases = []
    for _, params, states in study_states(100, seed=0):
        sol = solve(states, params)
        cases.append(sol.case)
        ep = batch_rollout(
            params.replace(capture_radius=1e-3),
            "paper_open_loop",
            "paper_open_loop",
            states,
            dt=DT,
            max_time=30.0,
        )
        assert ep.captured.all()
        assert np.max(np.abs(ep.capture_time - sol.capture_time)) <= 2 * DT
    cases = np.concatenate(cases)
    assert len(cases) == 100 and np.sum(cases == 1) >= 30 and np.sum(cases == 2) >= 30


def _suite_states():
    yield "I", SCENARIOS["I"].params, SCENARIOS["I"].initial_state[None]
    yield "II", SCENARIOS["II"].params, SCENARIOS["II"].initial_state[None]


@pytest.mark.parametrize(("label", "params", "states"), list(_suite_states()), ids=["I", "II"])
def test_nash_pursuer_captures_every_evader_of_the_suite(label, params, states):
    """Straight lines at 16 headings, pure evasion, Nash open loop and re-planned (point capture),
    Nash with late turns and random (the suite but its side-step evader): the "paper_replanned"
    pursuer captures each of them within max_time at radius 0.01 (the random sets are in
    docs/closed_loop.md, left out here for time; so is the radius-aware re-planned Nash evader,
    which it does not capture, and the shipped PPO evader, which escapes it at this radius in
    Scenario II: see the next test)."""
    params = params.replace(capture_radius=0.01)
    # Below the side-step radius v̄E²/(2 āP) no pursuer captures the side-step evader
    # (tests/baselines/test_guarantee.py), so it is left out here.
    kinds = tuple(k for k in SUITE if k != "side-step")
    times = suite_capture_times(
        "paper_replanned", states, params, dt=DT, max_time=30.0, kinds=kinds
    )
    assert set(times) == set(kinds)
    value = solve(states, params.replace(capture_radius=0.0)).capture_time
    for kind, t in times.items():
        assert np.all(np.isfinite(t)), f"{label}: no capture of {kind}: {t}"
        # Against the committed Nash line it is as good as the value (up to the radius).
        if kind == "Nash open loop":
            np.testing.assert_array_less(t[0], value + 2 * DT)


@pytest.mark.skipif(not LEARNED_EVADER.is_file(), reason="no shipped PPO evader")
@pytest.mark.parametrize("pursuer", ["paper_replanned", "paper_governed"])
def test_nash_pursuers_capture_the_shipped_ppo_evader_at_radius_0_1(pursuer):
    """From both scenarios' x0 at radius 0.1, the game the shipped evader was trained in. (Not
    everywhere: from random states the PPO evader escapes "paper_replanned" by repeated near passes;
    "paper_governed" captured it from all 200 evaluation states measured; docs/closed_loop.md.)"""
    for name in ("I", "II"):
        sc = SCENARIOS[name]
        params = sc.params.replace(capture_radius=0.1)
        times = suite_capture_times(
            pursuer, sc.initial_state[None], params, dt=DT, max_time=30.0, kinds=(LEARNED,)
        )
        assert np.all(np.isfinite(times[LEARNED])), f"Scenario {name}: {times[LEARNED]}"


def test_paper_pursuer_re_planned_trails_pure_evasion_without_capture():
    """The failure the suite guards against (docs/paper.md, closed loop, item 2): matched
    velocity, ~2 v̄E²/āP behind, no capture; the "paper_replanned" pursuer captures the same
    evader near V(x0)."""
    sc = SCENARIOS["II"]
    params = sc.params.replace(capture_radius=0.01)
    # The paper's strategy is point capture (solve with radius 0; the radius-aware solve plays
    # the same trap ~10x slower per step).
    pursuer = PaperNashPursuer(params.replace(capture_radius=0.0), DT)
    paper = batch_rollout(params, pursuer, "pure_evasion", sc.initial_state, DT, 9.0)
    assert not paper.captured[0]
    end = paper.final_state[0]
    trail = 2 * params.evader_max_speed**2 / params.pursuer_max_accel
    assert abs(np.hypot(*(end[4:6] - end[0:2])) - trail) < 0.05
    assert abs(np.hypot(*end[2:4]) - params.evader_max_speed) < 0.02
    ours = batch_rollout(params, "paper_replanned", "pure_evasion", sc.initial_state, DT, 9.0)
    assert ours.captured[0] and ours.capture_time[0] < 1.01 * 5.4073


def test_side_step_command_and_figure(capsys, tmp_path):
    """``--only side-step`` prints one row per (states, pursuer); the figure is a PNG."""
    argv = [
        "--only",
        "side-step",
        "--suite-states",
        "1",
        "--max-time",
        "2",
        "--pursuers",
        "paper_replanned",
    ]
    argv += ["--capture-radius", "0.1"]  # below the side-step radius 0.125
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "| Scenario I | paper_replanned | 0/1 | inf |" in out and "floor = " in out
    path = save_side_step_figure(str(tmp_path / "side_step.png"), max_time=2.0)
    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
