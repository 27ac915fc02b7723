"""Kick-starting a PPO agent from a teacher policy: demonstrations, then supervised fitting.

Before PPO learns from its own games, :func:`pretrain` fits the fresh model to a teacher (a
``pe_env`` policy, e.g. the ``"expert"`` pursuer, the HJI grid's controls), DAgger-style
(Ross, Gordon and Bagnell, 2011):

1. round 0 plays the teacher itself in the training envs, its action perturbed by Gaussian
   noise of standard deviation ``noise`` (so that the states near its path are seen too);
   later rounds play the model being fitted (stochastic, as PPO explores);
2. every state visited is labelled with the teacher's action at that state;
3. after each round the policy's mean action is fitted to the labels of all rounds so far (mean
   squared error of the action plus that of its norm, so that the fitted policy keeps the
   teacher's full thrust where the teacher's direction switches) and the value head to the
   observed returns (the training envs' rewards, shaping included, discounted by PPO's
   ``gamma``; only episodes that end by capture within the round count, since a cut episode has
   no return).

PPO then starts from a policy that already plays like the teacher and a critic that already
knows what its games are worth, instead of from a random one. The configuration entry is
``pretrain`` (``training/hyperparams/ppo.yml``; null: no pretraining)::

    pretrain: {teacher: expert, rounds: 3, samples: 100000, noise: 0.3,
               epochs: 20, batch_size: 1024, learning_rate: 1.0e-3}

``samples`` is the number of labelled states per round (over all envs). The teacher acts on the
raw ``(N, 6)`` states of the training envs, so any registered policy of the learner's role can
teach, whatever it observes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from pe_env.policy import Policy

__all__ = ["DEFAULTS", "Demonstrations", "check_pretrain", "collect", "fit", "pretrain"]

FloatArray = npt.NDArray[np.float64]

DEFAULTS: dict[str, Any] = {
    "teacher": "expert",
    "rounds": 3,
    "samples": 100_000,
    "noise": 0.3,
    "epochs": 20,
    "batch_size": 1024,
    "learning_rate": 1.0e-3,
}
"""The ``pretrain`` entry's settings when the configuration leaves them out."""


def check_pretrain(entry: Any) -> dict[str, Any]:
    """The ``pretrain`` entry with its defaults filled in; a clear error for a bad one."""
    if not isinstance(entry, dict):
        raise ValueError(f"pretrain must be a mapping or null, got {entry!r}")
    unknown = sorted(set(entry) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"pretrain has unknown keys {unknown}; known: {sorted(DEFAULTS)}")
    settings = dict(DEFAULTS, **entry)
    for key in ("rounds", "samples", "epochs", "batch_size"):
        value = settings[key]
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"pretrain.{key} must be an int >= 1, got {value!r}")
    for key in ("noise", "learning_rate"):
        value = settings[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
            raise ValueError(f"pretrain.{key} must be a number >= 0, got {value!r}")
    if settings["learning_rate"] == 0:
        raise ValueError("pretrain.learning_rate must be > 0")
    if not isinstance(settings["teacher"], str):
        raise ValueError(f"pretrain.teacher must be a policy name, got {settings['teacher']!r}")
    return settings


@dataclass
class Demonstrations:
    """Labelled states: observations ``(M, 4)`` float32, the teacher's actions ``(M, 2)``, the
    discounted returns ``(M,)`` and which of them are known (``has_return``)."""

    observations: npt.NDArray[np.float32]
    actions: FloatArray
    returns: FloatArray
    has_return: npt.NDArray[np.bool_]

    def __len__(self) -> int:
        return len(self.actions)

    def __add__(self, other: Demonstrations) -> Demonstrations:
        return Demonstrations(
            np.concatenate([self.observations, other.observations]),
            np.concatenate([self.actions, other.actions]),
            np.concatenate([self.returns, other.returns]),
            np.concatenate([self.has_return, other.has_return]),
        )


def collect(
    env: Any,
    teacher: Policy,
    samples: int,
    gamma: float,
    rng: np.random.Generator,
    *,
    model: Any = None,
    noise: float = 0.0,
) -> Demonstrations:
    """``samples`` states of the training VecEnv ``env`` labelled with ``teacher``'s actions.

    The games are played by ``model`` (a PPO model, stochastic) when given, else by the teacher
    with its action plus ``noise`` times a standard normal; the env projects out-of-range
    actions. Returns are the discounted sums of the env's rewards from each state to its
    episode's capture; states of episodes cut by the time limit or by the end of collection have
    none.
    """

    def states() -> FloatArray:  # the batch's raw states, through any VecEnv wrapper
        return env.get_attr("states")[0]

    n = env.num_envs
    steps = -(-samples // n)
    obs = env.reset()
    teacher.reset(states())
    all_obs = np.empty((steps, n, obs.shape[1]), dtype=np.float32)
    labels = np.empty((steps, n, 2))
    rewards = np.empty((steps, n))
    ended = np.zeros((steps, n), dtype=bool)  # the episode ended at this step...
    captured = np.zeros((steps, n), dtype=bool)  # ... by capture
    for k in range(steps):
        all_obs[k] = obs
        label = np.asarray(teacher.act(states()), dtype=np.float64)
        labels[k] = label
        if model is not None:
            action, _ = model.predict(obs, deterministic=False)
        else:
            action = label + noise * rng.standard_normal(label.shape)
        obs, reward, done, infos = env.step(np.asarray(action, dtype=np.float32))
        rewards[k] = reward
        ended[k] = done
        if done.any():
            rows = np.flatnonzero(done)
            captured[k, rows] = [bool(infos[i].get("captured")) for i in rows]
            teacher.reset(states(), done)
    returns = np.zeros((steps, n))
    known = np.zeros((steps, n), dtype=bool)
    running = np.zeros(n)
    valid = np.zeros(n, dtype=bool)
    for k in range(steps - 1, -1, -1):
        running = np.where(ended[k], 0.0, running)
        valid = np.where(ended[k], captured[k], valid)
        running = rewards[k] + gamma * running
        returns[k] = running
        known[k] = valid
    return Demonstrations(
        all_obs.reshape(-1, obs.shape[1]),
        labels.reshape(-1, 2),
        returns.reshape(-1),
        known.reshape(-1),
    )


def fit(
    model: Any,
    demos: Demonstrations,
    epochs: int,
    batch_size: int,
    learning_rate: float,
    rng: np.random.Generator,
) -> dict[str, float]:
    """Fit ``model``'s policy mean to the labels and its value head to the known returns (mean
    squared errors, Adam); the model's own optimizer is left as it was. Returns the last
    epoch's mean losses ``{"action_mse", "value_mse"}``."""
    import torch

    policy = model.policy
    policy.set_training_mode(True)
    optimizer = torch.optim.Adam(policy.parameters(), lr=learning_rate)
    obs = torch.as_tensor(demos.observations)
    target = torch.as_tensor(demos.actions, dtype=torch.float32)
    target_norm = torch.linalg.vector_norm(target, dim=-1)
    returns = torch.as_tensor(demos.returns, dtype=torch.float32)
    known = torch.as_tensor(demos.has_return)
    m = len(demos)
    losses = {"action_mse": float("nan"), "value_mse": float("nan")}
    for _ in range(epochs):
        order = torch.as_tensor(rng.permutation(m))
        action_sum = value_sum = 0.0
        batches = 0
        for start in range(0, m, batch_size):
            idx = order[start : start + batch_size]
            mean = policy.get_distribution(obs[idx]).distribution.mean
            action_loss = torch.mean((mean - target[idx]) ** 2)
            # The norms too: where the teacher's action jumps (a switching curve of its bang-bang
            # control) the squared error alone is least at a shrunken average, i.e. less thrust.
            norm_loss = torch.mean((torch.linalg.vector_norm(mean, dim=-1) - target_norm[idx]) ** 2)
            loss = action_loss + norm_loss
            rows = idx[known[idx]]
            value_loss = torch.zeros(())
            if len(rows):
                values = policy.predict_values(obs[rows]).flatten()
                value_loss = torch.mean((values - returns[rows]) ** 2)
                loss = loss + 0.5 * value_loss
            optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(policy.parameters(), 1.0)
            optimizer.step()
            action_sum += action_loss.item()
            value_sum += value_loss.item()
            batches += 1
        losses = {"action_mse": action_sum / batches, "value_mse": value_sum / batches}
    policy.set_training_mode(False)
    return losses


def pretrain(
    model: Any,
    env: Any,
    teacher: Policy,
    settings: dict[str, Any],
    gamma: float,
    seed: int,
    log: Any = print,
) -> list[dict[str, float]]:
    """DAgger rounds (see the module docstring) on ``model`` in its training VecEnv ``env``.
    ``settings``: :func:`check_pretrain`'s. Returns each round's losses and size."""
    rng = np.random.default_rng(seed)
    demos: Demonstrations | None = None
    history = []
    for k in range(int(settings["rounds"])):
        new = collect(
            env,
            teacher,
            int(settings["samples"]),
            gamma,
            rng,
            model=None if k == 0 else model,
            noise=float(settings["noise"]),
        )
        demos = new if demos is None else demos + new
        losses = fit(
            model,
            demos,
            int(settings["epochs"]),
            int(settings["batch_size"]),
            float(settings["learning_rate"]),
            rng,
        )
        row = {"round": k, "samples": len(demos), **losses}
        history.append(row)
        log(
            f"[pretrain round {k}] {len(demos)} labelled states, action MSE "
            f"{losses['action_mse']:.4f}, value MSE {losses['value_mse']:.4f}"
        )
    return history
