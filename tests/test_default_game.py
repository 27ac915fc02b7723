"""The default game is well posed: radius above the side-step radius, v1 envs, v0 kept with its
old default; one ground-truth call; the "expert" opponents."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import pe_env
from baselines.truth import game_value, serving_grid
from pe_env import SCENARIOS, GameParams, pursuit_evasion_v1
from pe_env.params import env_default_params


def test_default_radius_is_above_the_side_step_radius():
    p = GameParams()
    assert p.capture_radius == 0.2
    assert (p.pursuer_max_accel, p.pursuer_max_speed, p.evader_max_speed) == (1.0, 2.0, 0.5)
    assert p.side_step_radius == pytest.approx(0.5**2 / 2.0)
    assert p.capture_radius > p.side_step_radius
    assert GameParams(2.0, 3.0, 1.2, 0.5).side_step_radius == pytest.approx(1.2**2 / 4.0)


def test_a_game_below_the_side_step_radius_warns_once():
    odd = GameParams(1.0, 2.0, 0.5, 0.2).replace(capture_radius=0.1 + 1e-3)  # a fresh key
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        GameParams(1.0, 2.0, 0.5, 0.1 + 2e-3)
        GameParams(1.0, 2.0, 0.5, 0.1 + 2e-3)  # the same game again: no second warning
        GameParams(1.0, 2.0, 0.5, 0.0)  # point capture: the paper's game, no warning
        GameParams(1.0, 2.0, 0.5, 0.125)  # at the side-step radius: fine
    mine = [w for w in caught if issubclass(w.category, UserWarning)]
    assert len(mine) == 1
    assert "side-step radius" in str(mine[0].message) and "0.125" in str(mine[0].message)
    assert mine[0].filename == __file__  # it names the line that built the game
    assert odd.capture_radius == pytest.approx(0.101)


def test_v1_envs_default_to_the_well_posed_game_and_v0_keeps_its_radius():
    for role in ("Pursuer", "Evader"):
        env = gym.make(f"pe_env/{role}-v1")
        assert env.unwrapped.params == GameParams()
        vec = gym.make_vec(f"pe_env/{role}-v1", num_envs=2)
        assert vec.games.params == GameParams()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            old = gym.make(f"pe_env/{role}-v0")
            old_vec = gym.make_vec(f"pe_env/{role}-v0", num_envs=2)
        assert old.unwrapped.params == env_default_params("v0")
        assert old.unwrapped.params.capture_radius == 0.1
        assert old_vec.games.params.capture_radius == 0.1
        # explicit params are the same game in both versions
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            same = gym.make(f"pe_env/{role}-v0", params=GameParams())
        assert same.unwrapped.params == GameParams()
    penv = pursuit_evasion_v1.parallel_env()
    assert penv.metadata["name"] == "pursuit_evasion_v1" and penv.params == GameParams()
    with pytest.warns(DeprecationWarning, match="pursuit_evasion_v1"):
        from pe_env import pursuit_evasion_v0

        old_penv = pursuit_evasion_v0.parallel_env()
    assert old_penv.metadata["name"] == "pursuit_evasion_v0"
    assert old_penv.params.capture_radius == 0.1


def test_game_value_known_answers():
    """Scenario I's state at radius 0.2 is in the capture guarantee's set with T = V_r: the
    feedback value is exact, 2.2443 s (the paper's solution agrees: the cap is out of reach);
    Scenario II's at 0.2 lies in the shipped grid's bracket 5.228-5.279 s, above the exact
    straight-line value 5.2026 s, itself below the paper's 5.2734 (the cap binds)."""
    sc1 = SCENARIOS["I"]
    g1 = game_value(sc1.initial_state, sc1.params.replace(capture_radius=0.2))
    assert g1.source == "exact" and g1.proved
    assert g1.lower == g1.upper == g1.value == pytest.approx(2.2443, abs=5e-5)
    assert g1.straight_line == pytest.approx(g1.value, rel=1e-9)
    assert g1.paper == pytest.approx(g1.straight_line, rel=1e-9)
    sc2 = SCENARIOS["II"]
    g2 = game_value(sc2.initial_state, GameParams())
    assert g2.source == "grid" and not g2.proved
    assert 5.2280 <= g2.lower < g2.value < g2.upper <= 5.2790
    assert g2.straight_line == pytest.approx(5.2026, abs=1e-4)
    assert g2.paper == pytest.approx(5.2734, abs=1e-4)
    assert g2.straight_line < g2.lower  # W >= V_r: the grid agrees


def test_game_value_falls_back_to_the_proved_bounds_without_a_grid():
    """No grid serves these bounds (nor any game below the side-step radius): the proved bounds,
    the value NaN, no exception; a batch mixes sources row by row."""
    p = GameParams(1.0, 3.0, 0.5, 0.3)
    assert serving_grid(p) is None
    g = game_value(SCENARIOS["II"].initial_state, p)
    assert g.source == "bounds" and g.proved and math.isnan(g.value)
    assert 0.0 < g.lower <= g.straight_line and g.upper == math.inf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        below = GameParams(capture_radius=0.1)
    assert serving_grid(below) is None  # a grid exists for 0.1, but reads an artifact there
    assert game_value(SCENARIOS["II"].initial_state, below).source == "bounds"
    x = np.stack([SCENARIOS["II"].initial_state, [0.0, 0.0, 0.0, 0.0, 0.0, 0.25]])
    gb = game_value(x, GameParams())
    assert list(gb.source) == ["grid", "exact"]  # the second: 0.05 m from the disk, at rest
    assert gb.value[1] == gb.lower[1] == gb.upper[1] > 0.0


def test_game_value_rejects_bad_states():
    with pytest.raises(ValueError, match="finite"):
        game_value([0, 0, 0, np.nan, 1, 1], GameParams())
    with pytest.raises(ValueError, match="exceeds pursuer_max_speed"):
        game_value([0, 0, 2.5, 0, 1, 1], GameParams())


def test_expert_opponents_are_registered_and_say_what_they_play():
    from pe_env.policy import make_policy

    assert "expert" in pe_env.registered_opponents()
    p = make_policy("expert", "pursuer", GameParams(), dt=0.01)
    e = make_policy("expert", "evader", GameParams(), dt=0.01)
    assert p.source.startswith("hji") and e.source.startswith("hji")
    other = SCENARIOS["I"].params.replace(capture_radius=0.2)  # no grid serves it
    fallback = make_policy("expert", "pursuer", other, dt=0.01)
    assert fallback.source.startswith("paper_replanned")
    with pytest.raises(TypeError, match="needs dt"):  # the fallback estimates the evader's motion
        make_policy("expert", "pursuer", other)
    x = SCENARIOS["II"].initial_state
    from pe_env.rollout import batch_rollout

    ep = batch_rollout(GameParams(), "expert", "expert", x[None], 0.01, 20.0)
    w = game_value(x, GameParams())
    assert ep.captured[0] and 0.95 * w.lower <= ep.capture_time[0] <= 1.05 * w.upper
