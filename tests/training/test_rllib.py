"""The RLlib path (the ``rllib`` extra): the MultiAgentEnv adapter against RLlib's own env checks
and the parallel env, a tiny two-policy run (checkpoint, restore, act), one role against an
opponent, a killed run resumed, and the checkpoints as pe_env policies.

Skipped where Ray is not installed (the default install); README, "RLlib", gives the set-up that
runs them. The module starts a local Ray (2 CPUs) and shuts it down at the end.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("ray.rllib")

from pe_env import GameParams, parallel_env  # noqa: E402
from pe_env.policy import make_policy  # noqa: E402
from pe_env.rllib_env import PursuitEvasionMultiAgentEnv, game_features  # noqa: E402
from tests._common import ROOT  # noqa: E402
from training import rllib as trainer  # noqa: E402
from training.common import CheckpointError, make_opponent, play_batch, policy_name  # noqa: E402
from training.rllib import TABLE_POTENTIALS  # noqa: E402
from training.rllib_policy import RLlibPolicy  # noqa: E402

# A tiny run: short episodes, small batches, one epoch; every iteration checkpointed.
TINY = {
    "n_timesteps": 600,
    "env.max_time": 4.0,
    "ppo.train_batch_size_per_learner": 200,
    "ppo.minibatch_size": 100,
    "ppo.num_epochs": 1,
    "model.fcnet_hiddens": [16, 16],
    "env_runners.num_envs_per_env_runner": 2,
    "checkpoint.freq": 1,
    "checkpoint.keep": 2,
}


@pytest.fixture(scope="module")
def ray_cluster():
    """A local Ray for this module: started here, shut down after the last test."""
    assert not ray.is_initialized()
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()


@pytest.fixture(scope="module")
def both_run(ray_cluster, tmp_path_factory):
    """A tiny run of both roles at once (in this process, on the module's Ray)."""
    run_dir = tmp_path_factory.mktemp("rllib") / "both"
    config = trainer.load_config("both", overrides=TINY)
    last, interrupted = trainer.train(config, 3, run_dir, verbose=False)
    return run_dir, last, interrupted, config


# ---- the env adapter --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "config",
    [
        {},
        {"observation": "features", "shaping": TABLE_POTENTIALS["line_table"], "dt": 0.05},
        {"opponents": {"evader": "paper_replanned"}},
        {"opponents": {"pursuer": "pure_pursuit"}, "observation": "features"},
    ],
)
def test_adapter_passes_rllibs_env_checks(config):
    from ray.rllib.utils.pre_checks.env import check_multiagent_environments

    env = PursuitEvasionMultiAgentEnv(config)
    learners = [a for a in ("pursuer", "evader") if a not in config.get("opponents", {})]
    assert env.possible_agents == learners  # set at construction, before any reset
    assert set(env.observation_spaces) == set(env.action_spaces) == set(learners)
    check_multiagent_environments(env)  # what RLlib's runners run on every env they build
    obs, infos = env.reset(seed=1)
    for agent in learners:
        assert env.get_observation_space(agent).contains(obs[agent])
        assert infos[agent] == {"time": 0.0, "captured": False, "capture_time": None}


def _random_actions(rng, agents):
    # beyond the unit disk at times: the projection is part of the game
    return {a: rng.uniform(-1.3, 1.3, 2).astype(np.float32) for a in agents}


def test_adapter_equals_the_parallel_env_step_for_step():
    kwargs = {"dt": 0.05, "max_time": 6.0, "initial_distance": (1.0, 4.0)}
    env = PursuitEvasionMultiAgentEnv(kwargs)
    ref = parallel_env(**kwargs)
    rng = np.random.default_rng(0)
    ended = {"captured": 0, "truncated": 0}
    for episode in range(12):
        seed = None if episode == 5 else 100 + episode
        if seed is None:  # an unseeded reset continues the generator in both
            ref_obs, ref_infos = ref.reset()
            obs, infos = env.reset()
        else:
            ref_obs, ref_infos = ref.reset(seed=seed)
            obs, infos = env.reset(seed=seed)
        while True:
            np.testing.assert_array_equal(env.state(), ref.state())
            for agent in ("pursuer", "evader"):
                np.testing.assert_array_equal(obs[agent], ref_obs[agent])
                assert infos[agent] == ref_infos[agent]
            actions = _random_actions(rng, ("pursuer", "evader"))
            if episode % 2 == 0:  # the pursuer chases along the line of sight: some captures
                actions["pursuer"] = 1.2 * obs["pursuer"][:2] / np.hypot(*obs["pursuer"][:2])
            ref_obs, ref_rew, ref_term, ref_trunc, ref_infos = ref.step(actions)
            obs, rew, term, trunc, infos = env.step(actions)
            assert rew == ref_rew and all(type(r) is float for r in rew.values())
            assert {a: term[a] for a in ref_term} == ref_term
            assert {a: trunc[a] for a in ref_trunc} == ref_trunc
            assert term["__all__"] == any(ref_term.values())
            assert trunc["__all__"] == any(ref_trunc.values())
            if not ref.agents:
                assert env.agents == []
                ended["captured" if term["__all__"] else "truncated"] += 1
                np.testing.assert_array_equal(obs["pursuer"], ref_obs["pursuer"])
                assert infos == ref_infos
                break
    assert ended["captured"] > 0 and ended["truncated"] > 0  # both endings were compared


def test_adapter_features_shaping_and_opponents_are_the_parallel_envs():
    """``observation: features`` is game_features of the parallel env's observation; shaping is
    the parallel env's with the same potential; an opponent plays on the raw state."""
    from training.common import ValueTable

    params = GameParams()
    table = ValueTable(params)
    kwargs = {"dt": 0.05, "max_time": 5.0}
    env = PursuitEvasionMultiAgentEnv(
        kwargs,
        observation="features",
        shaping=TABLE_POTENTIALS["line_table"],
        opponents={"evader": "paper_replanned"},
    )
    ref = parallel_env(reward_shaping=lambda s: -float(table(s)[0]), **kwargs)  # the same potential
    opponent = make_policy("paper_replanned", "evader", params, dt=0.05)
    rng = np.random.default_rng(1)
    for seed in (7, 8, 9):
        ref_obs, _ = ref.reset(seed=seed)
        obs, _ = env.reset(seed=seed)
        opponent.reset(ref.state()[None])
        assert list(obs) == ["pursuer"]
        while True:
            np.testing.assert_array_equal(obs["pursuer"], game_features(ref_obs["pursuer"]))
            action = _random_actions(rng, ("pursuer",))
            evader = np.asarray(opponent.act(ref.state()[None])).reshape(2)
            ref_obs, ref_rew, _, _, ref_infos = ref.step({**action, "evader": evader})
            obs, rew, term, trunc, infos = env.step(action)
            assert rew == {"pursuer": ref_rew["pursuer"]}
            assert infos == {"pursuer": ref_infos["pursuer"]}
            if not ref.agents:
                assert term["__all__"] or trunc["__all__"]
                break
        with pytest.raises(ValueError, match="played by the env's opponents"):
            env.reset(seed=0)
            env.step({"pursuer": np.zeros(2), "evader": np.zeros(2)})


def test_adapter_seeds_and_rejects_bad_options():
    env = PursuitEvasionMultiAgentEnv()
    a, _ = env.reset(seed=4)
    b, _ = env.reset(seed=4)
    c, _ = env.reset(seed=5)
    np.testing.assert_array_equal(a["pursuer"], b["pursuer"])
    assert not np.array_equal(a["pursuer"], c["pursuer"])
    with pytest.raises(ValueError, match="unknown roles"):
        PursuitEvasionMultiAgentEnv(opponents={"attacker": "paper_replanned"})
    with pytest.raises(ValueError, match="at least one role"):
        PursuitEvasionMultiAgentEnv(
            opponents={"pursuer": "paper_replanned", "evader": "paper_replanned"}
        )
    with pytest.raises(ValueError, match="observation must be"):
        PursuitEvasionMultiAgentEnv(observation="pixels")
    with pytest.raises(ValueError, match="pursuer"):  # an evader policy as the pursuer
        PursuitEvasionMultiAgentEnv(opponents={"pursuer": "pure_evasion"})
    env = PursuitEvasionMultiAgentEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()  # no arguments, as Gymnasium's and the game's
    assert frame.ndim == 3 and frame.shape[2] == 3
    env.close()


# ---- training, checkpoints, policies ----------------------------------------------------------


def _module_weights(module):
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def test_tiny_two_policy_run_checkpoints_restores_and_acts(both_run, ray_cluster):
    import torch
    from ray.rllib.algorithms.ppo import PPO

    run_dir, _, interrupted, config = both_run
    assert not interrupted
    final = run_dir / "final"
    meta = json.loads((final / "pe_env.json").read_text())
    assert meta["roles"] == ["pursuer", "evader"]
    assert meta["timesteps"] >= TINY["n_timesteps"]
    kept = trainer.checkpoint_dirs(run_dir)
    assert 1 <= len(kept) <= TINY["checkpoint.keep"]
    assert kept[-1].name == f"iter_{meta['iteration']:06d}"
    lines = (run_dir / "tb" / "result.json").read_text().splitlines()
    assert len(lines) == meta["iteration"]  # one line of RLlib's results per iteration
    assert any(p.name.startswith("events.out.tfevents") for p in (run_dir / "tb").iterdir())
    run = json.loads((run_dir / "run.json").read_text())
    assert run["versions"]["ray"] == ray.__version__ and run["seed"] == 3

    # Restored into a fresh algorithm: both modules come back with the trained weights.
    algo = PPO(config=trainer.build_algo_config(config, 3))
    fresh = {role: _module_weights(algo.get_module(role)) for role in ("pursuer", "evader")}
    algo.restore_from_path(str(final.resolve()))
    states = np.array([[0, 0, 0, 1, 3, 2], [0, 0, 1.5, 0, -4, 1], [1, 1, 0, 0, 1.5, 1.4]])
    for role in ("pursuer", "evader"):
        module = algo.get_module(role)
        restored = _module_weights(module)
        assert any(not torch.equal(restored[k], fresh[role][k]) for k in restored)
        policy = RLlibPolicy(final, role)
        saved = _module_weights(policy.module)
        assert set(restored) <= set(saved)  # the runners' module is the learner's, inference-only
        assert all(torch.equal(saved[k], restored[k]) for k in restored)
        # The policy acts as the restored module does in RLlib's deterministic mode.
        obs = game_features(policy_obs(policy, states))
        out = module.forward_inference({"obs": torch.from_numpy(obs)})
        dist = module.get_inference_action_dist_cls().from_logits(out["action_dist_inputs"])
        expected = np.clip(dist.to_deterministic().sample().numpy(), -1, 1)
        np.testing.assert_allclose(policy.act(states), expected, rtol=0, atol=1e-6)
        assert policy.act(states).shape == (3, 2) and policy.act(states[0]).shape == (2,)
    algo.stop()


def policy_obs(policy, states):
    from pe_env import core

    return core.observe_clipped(states, policy._low, policy._high)


def test_checkpoints_play_as_pe_env_policies(both_run):
    run_dir, *_ = both_run
    spec = f"rllib:{run_dir}"
    pursuer = make_opponent(spec, "pursuer", GameParams(), 0.01)
    evader = make_opponent(str(run_dir / "final"), "evader", GameParams(), 0.01)
    assert isinstance(pursuer, RLlibPolicy) and isinstance(evader, RLlibPolicy)
    assert pursuer.path == evader.path == run_dir / "final"
    assert policy_name(str(run_dir / "final")) == "rllib:both/final"
    states = np.array([[0, 0, 0, 1, 3, 2], [0, 0, 1.5, 0, -2, 1]])
    result = play_batch(spec, "pure_evasion", states, GameParams(), dt=0.05, max_time=3.0)
    assert result.capture_time.shape == (2,)
    result = play_batch("pure_pursuit", evader, states, GameParams(), dt=0.05, max_time=3.0)
    assert np.all(result.capture_time > 0)


def test_bad_checkpoints_are_clear_errors(both_run, tmp_path):
    run_dir, *_ = both_run
    with pytest.raises(ValueError, match="role must be"):
        RLlibPolicy(run_dir / "final", "attacker")
    with pytest.raises(CheckpointError, match="does not exist"):
        RLlibPolicy(tmp_path / "nothing", "pursuer")
    with pytest.raises(CheckpointError, match="not an RLlib checkpoint"):
        RLlibPolicy(tmp_path, "pursuer")
    broken = tmp_path / "broken"
    shutil.copytree(run_dir / "final", broken)
    state = broken / "learner_group" / "learner" / "rl_module" / "pursuer" / "module_state.pkl"
    state.write_bytes(state.read_bytes()[:40])  # truncated
    with pytest.raises(CheckpointError, match="cannot be loaded"):
        RLlibPolicy(broken, "pursuer")
    (broken / "pe_env.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="corrupt"):
        RLlibPolicy(broken, "evader")
    with pytest.raises(CheckpointError, match="corrupt"):
        trainer.resume_path(broken)
    # A checkpoint whose states are torn cannot be resumed from, and nothing is written.
    torn = tmp_path / "torn"
    shutil.copytree(run_dir / "final", torn)
    state = torn / "learner_group" / "learner" / "state.pkl"
    state.write_bytes(state.read_bytes()[:40])
    target = tmp_path / "resumed"
    config = trainer.load_config("both", overrides=TINY)
    with pytest.raises(CheckpointError, match="cannot be restored"):
        trainer.train(config, 3, target, resume=torn, verbose=False)
    assert not any(target.iterdir())


def _cli(*args, **kwargs):
    return subprocess.run(
        [sys.executable, "-m", "training.rllib", *args],
        cwd=ROOT, capture_output=True, text=True, timeout=300, **kwargs,
    )  # fmt: skip


def _sets(overrides):
    return ["--set", *(f"{k}={json.dumps(v)}" for k, v in overrides.items())]


def test_one_role_run_against_an_opponent(ray_cluster, tmp_path):
    run_dir = tmp_path / "pursuer"
    sets = _sets({**TINY, "n_timesteps": 200})
    args = ["--role", "pursuer", "--opponent", "pure_evasion", "--run-dir", str(run_dir), *sets]
    out = _cli(*args, "--address", ray_cluster)
    assert out.returncode == 0, out.stderr[-3000:]
    meta = json.loads((run_dir / "final" / "pe_env.json").read_text())
    assert meta["roles"] == ["pursuer"] and meta["opponent"] == "pure_evasion"
    assert (run_dir / "final" / "learner_group" / "learner" / "rl_module" / "pursuer").is_dir()
    assert not (run_dir / "final" / "learner_group" / "learner" / "rl_module" / "evader").exists()
    with pytest.raises(ValueError, match="cannot play the evader"):
        RLlibPolicy(run_dir, "evader")
    RLlibPolicy(run_dir, "pursuer").act(np.array([0, 0, 0, 0, 2, 2.0]))
    # A used directory is refused; bad input is one line.
    again = _cli(*args, "--address", ray_cluster)
    assert again.returncode == 2 and "already holds a run" in again.stderr
    bad = _cli("--role", "both", "--opponent", "paper_replanned", "--run-dir", str(tmp_path / "x"))
    assert bad.returncode != 0 and "--opponent needs --role" in bad.stderr
    bad = _cli("--role", "evader", "--opponent", "no_such", "--run-dir", str(tmp_path / "y"))
    assert bad.returncode != 0 and "registered opponent" in bad.stderr


def test_a_killed_run_resumes_from_its_last_checkpoint(ray_cluster, tmp_path):
    run_dir = tmp_path / "killed"
    args = ["--run-dir", str(run_dir), "--address", ray_cluster]
    proc = subprocess.Popen(
        [sys.executable, "-m", "training.rllib", *args, *_sets({**TINY, "n_timesteps": 10**6})],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 180
        while len(trainer.checkpoint_dirs(run_dir)) < 2:
            assert proc.poll() is None, proc.stdout.read()[-3000:]
            assert time.monotonic() < deadline, "no two checkpoints in 180 s"
            time.sleep(0.2)
        os.kill(proc.pid, signal.SIGKILL)  # no chance to save anything
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    latest = trainer.checkpoint_dirs(run_dir)[-1]
    meta = json.loads((latest / "pe_env.json").read_text())
    target = meta["timesteps"] + 300
    out = _cli("--resume", str(run_dir), "--address", ray_cluster, *_sets({"n_timesteps": target}))
    assert out.returncode == 0, out.stderr[-3000:]
    # It carried on from the checkpoint: the iteration and step counters continue.
    first = next(line for line in out.stdout.splitlines() if line.startswith("iter "))
    assert first.startswith(f"iter {meta['iteration'] + 1},")
    final = json.loads((run_dir / "final" / "pe_env.json").read_text())
    assert target <= final["timesteps"] < target + 400
    assert final["iteration"] > meta["iteration"]
    assert json.loads((run_dir / "run.json").read_text())["resumed_from"] == str(latest)


def test_remote_env_runner_and_learner(ray_cluster, tmp_path):
    """--num-env-runners and --num-learners put the sampling and the update on Ray actors; the
    checkpoint the driver writes holds the remote learner's modules."""
    run_dir = tmp_path / "remote"
    sets = _sets({**TINY, "n_timesteps": 400})
    out = _cli(
        "--run-dir", str(run_dir), "--address", ray_cluster, "--num-env-runners", "1",
        "--num-learners", "1", *sets,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    run = json.loads((run_dir / "run.json").read_text())
    assert run["num_env_runners"] == 1 and run["num_learners"] == 1
    assert json.loads((run_dir / "final" / "pe_env.json").read_text())["timesteps"] >= 400
    for role in ("pursuer", "evader"):
        assert RLlibPolicy(run_dir, role).act(np.array([0, 0, 0, 1, 3, 3.0])).shape == (2,)
