"""The episode's rules (:mod:`pe_env.game`): the functional env over a batch plays exactly the
games of the PettingZoo parallel env (one game in Python floats), bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pe_env import GameParams, parallel_env
from pe_env import game as G

PARAMS = GameParams()
N = 6


def distance_potential(s):
    return -np.hypot(s[..., 4] - s[..., 0], s[..., 5] - s[..., 1])


@pytest.mark.parametrize("shaping", [None, distance_potential])
def test_the_functional_env_plays_the_parallel_envs_games_bit_for_bit(shaping):
    kwargs = {"dt": 0.05, "max_time": 3.0, "reward_shaping": shaping}
    if shaping is not None:
        kwargs.update(shaping_gamma=0.99, capture_bonus=1.5)
    envs = [parallel_env(params=PARAMS, **kwargs) for _ in range(N)]
    fenv = G.PursuitEvasionFunctional({"num_games": N})
    spec = fenv.get_default_params(params=PARAMS, **kwargs)
    assert spec == envs[0].spec
    starts = []
    for i, env in enumerate(envs):
        env.reset(seed=i, options={"state": [0, 0, 0, 0, 0.5 + 0.4 * i, 0.1]} if i < 3 else None)
        starts.append(env.state())
    potentials = distance_potential(np.array(starts)) if shaping else 0.0
    state = G.start(np.array(starts), potentials)
    rng = np.random.default_rng(0)
    ended = np.zeros(N, dtype=bool)
    sums = np.zeros(N)
    seen = {"captured": 0, "truncated": 0}
    for _ in range(spec.max_steps):
        u = rng.uniform(-1.5, 1.5, (N, 2))
        d = state.state[:3, 4:6] - state.state[:3, 0:2]  # three pursuers chase
        u[:3] = d / np.hypot(d[:, :1], d[:, 1:])
        w = rng.uniform(-1.5, 1.5, (N, 2))
        nxt = fenv.transition(state, (u, w), None, spec)
        rewards = fenv.reward(state, (u, w), nxt, None, spec)
        obs = fenv.observation(nxt, None, spec)
        terms, truncs = fenv.terminal(nxt, None, spec), fenv.truncation(nxt, spec)
        info = fenv.state_info(nxt, spec)
        for i, env in enumerate(envs):
            if ended[i]:
                continue
            o, r, te, tr, inf = env.step({"pursuer": u[i], "evader": w[i]})
            np.testing.assert_array_equal(o["pursuer"], obs[i])
            assert r["pursuer"] == rewards[i] and r["evader"] == -rewards[i]
            assert te["pursuer"] == terms[i] and tr["pursuer"] == truncs[i]
            assert inf["pursuer"]["time"] == info["time"][i]
            assert inf["pursuer"]["captured"] == info["captured"][i]
            ct = inf["pursuer"]["capture_time"]
            assert (ct is None and math.isnan(info["capture_time"][i])) or ct == info[
                "capture_time"
            ][i]
            sums[i] += r["pursuer"]
            if te["pursuer"] or tr["pursuer"]:
                ended[i] = True
                seen["captured" if te["pursuer"] else "truncated"] += 1
                if shaping is None:  # the charges sum to the episode time exactly
                    assert sums[i] == -inf["pursuer"]["time"]
        state = nxt
        if ended.all():
            break
    assert ended.all() and seen["captured"] > 0 and seen["truncated"] > 0


def test_one_game_and_a_batch_advance_alike():
    """:func:`pe_env.game.advance` on Python floats is row ``i`` of it on arrays."""
    spec = G.EpisodeSpec.make(PARAMS, dt=0.1, max_time=0.3, reward_shaping=distance_potential)
    rows = [(0.0, 0.0, 0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 1.0, 0.0, 0.3, 0.0)]
    batch = G.start(np.array(rows), distance_potential(np.array(rows)))
    ones = [G.start(r, float(distance_potential(np.array(r)))) for r in rows]
    captured = np.array([False, True])
    elapsed = np.array([0.1, 0.037])
    nxt = np.array(rows) + 0.01
    potentials = distance_potential(nxt)
    after = G.advance(batch, nxt, captured, elapsed, spec, potentials)
    for i, one in enumerate(ones):
        single = G.advance(
            one, tuple(nxt[i]), bool(captured[i]), float(elapsed[i]), spec, float(potentials[i])
        )
        for field, value in zip(G.GameState._fields, single, strict=True):
            got = getattr(after, field)[i]
            assert (value != value and got != got) or np.all(got == value), field
        assert G.reward(one, single, spec) == G.reward(batch, after, spec)[i]
        assert G.info(single) == G.infos(after)[i]
    assert after.potential[1] == 0.0 and after.capture_time[1] == 0.037


def test_a_bad_spec_is_a_clear_error():
    with pytest.raises(ValueError, match="dt"):
        G.EpisodeSpec.make(dt=0.0)
    with pytest.raises(ValueError, match="capture_radius 0"):
        G.EpisodeSpec.make(GameParams(capture_radius=0.0))
    with pytest.raises(TypeError, match="reward_shaping"):
        G.EpisodeSpec.make(reward_shaping=3.0)
    with pytest.raises(ValueError, match="num_games"):
        G.PursuitEvasionFunctional({"num_games": 0})
    with pytest.raises(ValueError, match="unknown scenario"):
        G.EpisodeSpec.make(scenario="III")
