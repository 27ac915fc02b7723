"""The batched envs (:mod:`pe_env.vector_env`) against N scalar role envs, and their APIs.

The reference for every equality is the ecosystem's own vectoriser over the scalar env:
Gymnasium's ``SyncVectorEnv`` of ``RoleEnv`` (each auto-reset mode) and SB3's ``DummyVecEnv``.
Short episodes from close starts so that captures and time limits both end many episodes.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import pe_env
from pe_env import GameParams, PursuitEvasionVectorEnv, RoleEnv, make_sb3_vec_env
from pe_env.vector_env import GameBatch

PARAMS = GameParams(pursuer_max_accel=4.0, capture_radius=0.25)
# dt 0.1 over 1.5 s: 15 steps; starts within 0.5..3 of each other, so that about half the
# episodes end by capture.
GAME = {"params": PARAMS, "dt": 0.1, "max_time": 1.5, "initial_distance": (0.5, 3.0)}
N = 6


def distance_potential(states):
    """A shaping potential on the last axis: serves the scalar and the batched envs."""
    return -np.hypot(states[..., 4] - states[..., 0], states[..., 5] - states[..., 1])


class LineOfSight:
    """Deterministic, stateless and batched: full effort along the line of sight, tilted by the
    pursuer's velocity (so that every component of the state matters)."""

    def reset(self, states, mask=None):
        pass

    def act(self, states):
        states = np.asarray(states, dtype=np.float64)
        los = states[..., 4:6] - states[..., 0:2] - 0.3 * states[..., 2:4]
        return 1.5 * los / np.linalg.norm(los, axis=-1, keepdims=True)


def _opponents():
    opponents = [
        pytest.param("straight", id="straight"),
        pytest.param(LineOfSight(), id="line_of_sight"),
    ]
    try:
        import baselines.nash  # noqa: F401
    except ImportError:
        return opponents
    return [*opponents, pytest.param("paper_replanned", id="paper_replanned")]


STEPS = {
    "paper_replanned": 32
}  # the solver is slow on tiny batches: a shorter run (still with resets)


def _learner_actions(rng, obs, role):
    """Noisy steering that ends episodes both ways: in even envs the pursuer thrusts along the
    line of sight with some damping (the evader walks into the pursuer), in odd envs it thrusts
    away (the evader flees). Some actions are outside the unit disk (the envs project them)."""
    los = obs[:, 0:2] / np.linalg.norm(obs[:, 0:2], axis=1, keepdims=True)
    chase = np.where(np.arange(len(obs)) % 2 == 0, 1.0, -1.0)[:, None]
    steer = chase * los - 0.2 * obs[:, 2:4] if role == "pursuer" else -chase * los
    return (1.3 * (steer + rng.uniform(-0.5, 0.5, los.shape))).astype(np.float32)


def _capture_times(values):
    return np.array([np.nan if v is None else v for v in values], dtype=np.float64)


def _assert_infos_equal(batched, reference, mask=None):
    rows = slice(None) if mask is None else mask
    np.testing.assert_array_equal(batched["time"][rows], reference["time"][rows])
    np.testing.assert_array_equal(batched["captured"][rows], reference["captured"][rows])
    np.testing.assert_array_equal(
        batched["capture_time"][rows], _capture_times(reference["capture_time"][rows])
    )
    for key in ("_time", "_captured", "_capture_time"):
        np.testing.assert_array_equal(batched[key][rows], reference[key][rows])


@pytest.mark.parametrize("opponent", _opponents())
@pytest.mark.parametrize("role", ["pursuer", "evader"])
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_batch_equals_n_role_envs_step_for_step_across_resets(mode, role, opponent):
    kwargs = {**GAME, "capture_bonus": 2.0, "reward_shaping": distance_potential}
    reference = SyncVectorEnv(
        [lambda: RoleEnv(role, opponent, **kwargs) for _ in range(N)], autoreset_mode=mode
    )
    batched = PursuitEvasionVectorEnv(N, role, opponent, autoreset_mode=mode, **kwargs)
    assert batched.metadata["autoreset_mode"] is mode
    obs, infos = batched.reset(seed=5)
    ref_obs, ref_infos = reference.reset(seed=5)
    np.testing.assert_array_equal(obs, ref_obs)
    _assert_infos_equal(infos, ref_infos)
    rng = np.random.default_rng(0)
    ends = {"captured": 0, "truncated": 0}
    for _ in range(STEPS.get(opponent, 80) if isinstance(opponent, str) else 80):
        actions = _learner_actions(rng, obs, role)
        got = batched.step(actions)
        obs = got[0]
        want = reference.step(actions)
        for name, a, b in zip(
            ("obs", "rewards", "terms", "truncs"), got[:4], want[:4], strict=True
        ):
            np.testing.assert_array_equal(a, b, err_msg=name)
        assert got[1].dtype == np.float64 and got[2].dtype == got[3].dtype == np.bool_
        _assert_infos_equal(got[4], want[4])
        if mode is AutoresetMode.SAME_STEP and want[2].any() | want[3].any():
            ended = want[4]["_final_obs"]
            np.testing.assert_array_equal(got[4]["_final_obs"], ended)
            np.testing.assert_array_equal(
                np.stack(got[4]["final_obs"][ended]), np.stack(want[4]["final_obs"][ended])
            )
            _assert_infos_equal(got[4]["final_info"], want[4]["final_info"], ended)
        ends["captured"] += int(got[2].sum())
        ends["truncated"] += int(got[3].sum())
    enough = 1 if opponent in STEPS else 3
    assert ends["captured"] >= enough and ends["truncated"] >= enough, ends


def test_sb3_vec_env_equals_dummy_vec_env_of_role_envs():
    from stable_baselines3.common.vec_env import DummyVecEnv

    kwargs = {**GAME, "capture_bonus": 1.0}
    reference = DummyVecEnv([lambda: RoleEnv("evader", "straight", **kwargs) for _ in range(N)])
    batched = make_sb3_vec_env(N, "evader", "straight", monitor=False, **kwargs)
    for env in (reference, batched):
        env.seed(3)
        env.set_options([{"state": [0.0, 0.0, 0.0, 0.0, 1.0, 0.5]}] + [{}] * (N - 1))
    obs = batched.reset()
    np.testing.assert_array_equal(obs, reference.reset())
    assert batched.reset_infos == reference.reset_infos
    rng = np.random.default_rng(1)
    dones = 0
    for _ in range(60):
        actions = _learner_actions(rng, obs, "evader")
        got, want = batched.step(actions), reference.step(actions)
        obs = got[0]
        for a, b in zip(got[:3], want[:3], strict=True):
            np.testing.assert_array_equal(a, b)
            assert a.dtype == b.dtype
        for info, ref_info in zip(got[3], want[3], strict=True):
            assert info.keys() == ref_info.keys()
            if "terminal_observation" in ref_info:
                np.testing.assert_array_equal(
                    info.pop("terminal_observation"), ref_info.pop("terminal_observation")
                )
            assert info == ref_info
        dones += int(got[2].sum())
    assert dones >= 5
    assert batched.reset_infos == reference.reset_infos
    assert batched.get_attr("dt") == [0.1] * N
    assert batched.env_is_wrapped(gym.Wrapper) == [False] * N


def test_sb3_vec_env_takes_a_seed_and_is_monitored():
    from stable_baselines3.common.vec_env import VecMonitor

    a = make_sb3_vec_env(16, "pursuer", "pure_evasion", seed=0)
    b = make_sb3_vec_env(16, "pursuer", "pure_evasion", seed=0)
    assert isinstance(a, VecMonitor)
    np.testing.assert_array_equal(a.reset(), b.reset())
    assert not np.array_equal(a.reset(), make_sb3_vec_env(16, "pursuer", seed=1).reset())
    with pytest.raises(TypeError, match="seed"):
        make_sb3_vec_env(2, seed=0.5)


def test_sb3_ppo_learns_on_the_vec_env():
    from stable_baselines3 import PPO

    vec_env = make_sb3_vec_env(32, "pursuer", "straight", **GAME)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        model = PPO("MlpPolicy", vec_env, n_steps=8, batch_size=64, n_epochs=1, seed=0)
        model.learn(32 * 8 * 2)
    assert model.num_timesteps == 512
    assert len(model.ep_info_buffer) > 0  # VecMonitor saw whole episodes end


@pytest.mark.parametrize(("env_id", "role"), [("pe_env/Pursuer-v0", "pursuer"),
                                              ("pe_env/Evader-v0", "evader")])  # fmt: skip
def test_make_vec_returns_the_batched_env_and_its_batched_spaces(env_id, role):
    env = gym.make_vec(env_id, num_envs=5, opponent="straight", params=PARAMS, dt=0.05)
    assert isinstance(env, PursuitEvasionVectorEnv)
    assert env.games.role == role and env.num_envs == 5 and env.games.dt == 0.05
    single = RoleEnv(role, "straight", params=PARAMS, dt=0.05)
    assert env.single_observation_space == single.observation_space
    assert env.single_action_space == single.action_space
    assert env.observation_space == gym.vector.utils.batch_space(single.observation_space, 5)
    assert env.action_space.shape == (5, 2) and env.observation_space.shape == (5, 4)
    assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    obs, _ = env.reset(seed=0)
    assert obs in env.observation_space
    obs, rewards, terms, truncs, _ = env.step(env.action_space.sample())
    assert obs in env.observation_space and rewards.shape == terms.shape == truncs.shape == (5,)
    assert env.spec is not None and env.spec.id == env_id
    sync = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync", params=PARAMS)
    assert isinstance(sync, SyncVectorEnv)
    env.close()


def test_reset_options_state_mask_and_scenario():
    env = PursuitEvasionVectorEnv(3, "pursuer", "straight", **GAME)
    start = [0.0, 0.0, 0.0, 0.0, 2.0, 0.0]
    obs, _ = env.reset(options={"state": start})
    np.testing.assert_array_equal(obs, np.tile([2.0, 0.0, 0.0, 0.0], (3, 1)))
    starts = np.array([start, [1.0, 1.0, 0.5, 0.0, 2.0, 2.0], [0.0, 0.0, 0.0, 1.0, 0.0, -1.5]])
    obs, _ = env.reset(options={"state": starts})
    np.testing.assert_array_equal(env.games.states, starts)
    env.step(np.zeros((3, 2)))
    before = env.games.states.copy()
    obs, infos = env.reset(seed=[None, 4, None], options={"reset_mask": np.array([0, 1, 0], bool)})
    np.testing.assert_array_equal(env.games.states[[0, 2]], before[[0, 2]])
    single = RoleEnv("pursuer", "straight", **GAME)
    np.testing.assert_array_equal(obs[1], single.reset(seed=4)[0])
    assert infos["time"].tolist() == [0.1, 0.0, 0.1]
    with pytest.raises(ValueError, match=r"states\[1\].*pursuer_max_speed"):
        env.reset(options={"state": [start, [0.0, 0.0, 5.0, 0.0, 3.0, 0.0], start]})
    with pytest.raises(ValueError, match="scenario="):
        env.reset(options={"scenario": "II"})
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": np.zeros(3, bool)})
    scenario = PursuitEvasionVectorEnv(2, scenario="II", params=PARAMS)
    scenario.reset(seed=0)
    np.testing.assert_array_equal(
        scenario.games.states, np.tile(pe_env.SCENARIOS["II"].initial_state, (2, 1))
    )


def test_bad_actions_raise_and_change_nothing():
    env = PursuitEvasionVectorEnv(4, "evader", LineOfSight(), **GAME)
    env.reset(seed=0)
    before = (env.games.states.copy(), env.games.steps.copy(), env.games.time.copy())
    bad = np.zeros((4, 2))
    bad[2, 1] = np.nan
    for actions, match in ((bad, "evader action of env 2"), (np.zeros((3, 2)), "shape")):
        with pytest.raises(ValueError, match=match):
            env.step(actions)
    after = (env.games.states, env.games.steps, env.games.time)
    for a, b in zip(after, before, strict=True):
        np.testing.assert_array_equal(a, b)

    class Broken(LineOfSight):
        def act(self, states):
            return np.zeros((len(states), 3))

    broken = PursuitEvasionVectorEnv(2, "evader", Broken(), **GAME)
    broken.reset(seed=0)
    with pytest.raises(ValueError, match="pursuer \\(opponent policy\\)"):
        broken.step(np.zeros((2, 2)))
    with pytest.raises(RuntimeError, match="reset"):
        PursuitEvasionVectorEnv(2, **GAME).step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="render"):
        PursuitEvasionVectorEnv(2, render_mode="rgb_array")
    with pytest.raises(ValueError, match="num_envs"):
        GameBatch(0)
    with pytest.raises(ValueError, match="one per env"):
        env.reset(seed=[1, 2])


def test_disabled_autoreset_needs_masked_resets():
    env = PursuitEvasionVectorEnv(2, autoreset_mode="Disabled", **{**GAME, "max_time": 0.2})
    env.reset(seed=0)
    env.step(np.zeros((2, 2)))
    *_, truncs, _ = env.step(np.zeros((2, 2)))
    assert truncs.all()
    with pytest.raises(RuntimeError, match="reset_mask"):
        env.step(np.zeros((2, 2)))
    env.reset(options={"reset_mask": np.array([True, True])})
    env.step(np.zeros((2, 2)))


def test_shaping_potential_must_be_batched():
    with pytest.raises(ValueError, match="last axis"):  # refused when the env is built
        PursuitEvasionVectorEnv(3, reward_shaping=lambda s: float(s[0, 4]), **GAME)


def test_seeds_give_per_env_streams_and_reproducible_batches():
    env = PursuitEvasionVectorEnv(4, **GAME)
    first, _ = env.reset(seed=10)
    again, _ = env.reset(seed=[10, 11, 12, 13])
    np.testing.assert_array_equal(first, again)
    other, _ = env.reset(seed=11)
    np.testing.assert_array_equal(other[:3], first[1:])
    assert len(env.np_random) == 4
    unseeded, _ = env.reset()
    assert not np.array_equal(unseeded, first)


def test_a_potential_written_for_one_state_is_refused_even_where_the_shape_fits():
    """``s[4]`` of a batch is its fifth state: at 6 envs the result has the right shape and the
    wrong numbers; the probe batch (7 states, whole and row by row) catches it at any size."""

    def one_state(s):
        return -np.hypot(s[4] - s[0], s[5] - s[1])

    def batched(s):
        return -np.hypot(s[..., 4] - s[..., 0], s[..., 5] - s[..., 1])

    for n in (6, 8):
        with pytest.raises(ValueError, match="reward_shaping"):
            PursuitEvasionVectorEnv(n, "pursuer", reward_shaping=one_state)
    shaped = PursuitEvasionVectorEnv(6, "pursuer", reward_shaping=batched)
    plain = PursuitEvasionVectorEnv(6, "pursuer")
    # the probe draws from its own generator: the envs' starts are kept
    np.testing.assert_array_equal(shaped.reset(seed=0)[0], plain.reset(seed=0)[0])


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
