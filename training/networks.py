"""A policy network that knows the game's symmetry: it acts in the line-of-sight frame.

The game is invariant under rotations of the plane: rotate the relative position ``(dx, dy)``
and the pursuer's velocity ``(vPx, vPy)`` together and both players' optimal controls rotate with
them. :class:`LineOfSightPolicy` (the ``policy: line_of_sight`` setting of
``training/hyperparams/ppo.yml``) builds that in, so the network learns a function of three
numbers instead of four and never has to learn the rotation:

* the features (:class:`LineOfSightFeatures`) are the invariants ``log(max(r, 1e-3))``,
  ``r / position_scale``, ``v_par / speed_scale`` and ``v_perp / speed_scale`` (the pursuer's
  velocity along and across the line of sight ``(dx, dy) / r``), followed by the line of sight's
  unit vector itself;
* the actor's and the critic's MLPs (:class:`LineOfSightExtractor`) read the invariants only; the
  unit vector bypasses them, appended to the actor's latent;
* the action head (:class:`RotatedHead`) maps the actor's latent to ``(a_par, a_perp)`` and
  rotates it onto the world frame with that unit vector.

So the policy's mean action is exactly equivariant and its value exactly invariant. The action
noise (PPO's exploration, a diagonal Gaussian or gSDE) stays in the world frame. The inputs are
the env's usual ``(dx, dy, vPx, vPy)`` observations: a checkpoint plays everywhere an
``MlpPolicy`` one does (:class:`training.common.PPOPolicy`).
"""

from __future__ import annotations

from typing import Any

import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, MlpExtractor
from torch import nn

from training.common import GameFeatures, ScaledFeatures

__all__ = ["POLICIES", "LineOfSightExtractor", "LineOfSightFeatures", "LineOfSightPolicy"]

_INVARIANTS = 4  # log r, r, v_par, v_perp; then the unit vector (cos, sin)


class LineOfSightFeatures(ScaledFeatures):
    """``(log(max(r, 1e-3)), r / position_scale, v_par / speed_scale, v_perp / speed_scale,
    cos, sin)`` of observations ``(dx, dy, vPx, vPy)``, with ``(cos, sin) = (dx, dy) / r`` (the
    x axis at ``r = 0``). Parameter-free; the scales are stored in the checkpoint."""

    FEATURES = _INVARIANTS + 2

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        dx, dy = observations[..., 0], observations[..., 1]
        vx, vy = observations[..., 2], observations[..., 3]
        r = torch.hypot(dx, dy)
        far = r > 1e-6
        safe = torch.where(far, r, torch.ones_like(r))
        cos = torch.where(far, dx / safe, torch.ones_like(r))
        sin = torch.where(far, dy / safe, torch.zeros_like(r))
        return torch.stack(
            [
                torch.log(torch.clamp(r, min=1e-3)),
                r / self.position_scale,
                (vx * cos + vy * sin) / self.speed_scale,
                (vy * cos - vx * sin) / self.speed_scale,
                cos,
                sin,
            ],
            dim=-1,
        )


class LineOfSightExtractor(nn.Module):
    """SB3's ``MlpExtractor`` on the invariant features; the actor's latent carries the line of
    sight's unit vector (the last two features) on to :class:`RotatedHead`."""

    def __init__(
        self,
        feature_dim: int,
        net_arch: Any,
        activation_fn: type[nn.Module],
        device: torch.device | str = "auto",
    ) -> None:
        super().__init__()
        if feature_dim != _INVARIANTS + 2:
            raise ValueError(
                f"LineOfSightExtractor needs LineOfSightFeatures ({_INVARIANTS + 2} features), "
                f"got {feature_dim}"
            )
        self.mlp = MlpExtractor(_INVARIANTS, net_arch, activation_fn, device=device)
        self.latent_dim_pi = self.mlp.latent_dim_pi + 2
        self.latent_dim_vf = self.mlp.latent_dim_vf

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        latent = self.mlp.forward_actor(features[..., :_INVARIANTS])
        return torch.cat([latent, features[..., _INVARIANTS:]], dim=-1)

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        return self.mlp.forward_critic(features[..., :_INVARIANTS])


class RotatedHead(nn.Module):
    """A linear map of the actor's latent (less its last two entries, the unit vector
    ``(cos, sin)``) to ``(a_par, a_perp)``, rotated onto the world frame."""

    def __init__(self, latent_dim: int) -> None:
        super().__init__()
        self.linear = nn.Linear(latent_dim - 2, 2)

    def forward(self, latent: torch.Tensor) -> torch.Tensor:
        a = self.linear(latent[..., :-2])
        cos, sin = latent[..., -2], latent[..., -1]
        a_par, a_perp = a[..., 0], a[..., 1]
        return torch.stack([cos * a_par - sin * a_perp, sin * a_par + cos * a_perp], dim=-1)


class LineOfSightPolicy(ActorCriticPolicy):
    """SB3's actor-critic policy with :class:`LineOfSightFeatures`, :class:`LineOfSightExtractor`
    and :class:`RotatedHead` (see the module docstring). ``policy_kwargs`` as for
    ``MlpPolicy`` (``net_arch``, ``log_std_init``, ...); ``features_extractor_kwargs`` take the
    scales."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("features_extractor_class", LineOfSightFeatures)
        if kwargs.get("share_features_extractor", True) is False:
            raise ValueError("LineOfSightPolicy shares its (parameter-free) features extractor")
        super().__init__(*args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = LineOfSightExtractor(
            self.features_dim, self.net_arch, self.activation_fn, device=self.device
        )

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        head = RotatedHead(self.mlp_extractor.latent_dim_pi)
        if self.ortho_init:
            head.apply(lambda module: self.init_weights(module, gain=0.01))
        self.action_net = head
        # the optimizer over the parameters as they now are (the head replaced SB3's linear one)
        self.optimizer = self.optimizer_class(
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )


POLICIES: dict[str, tuple[Any, type[BaseFeaturesExtractor]]] = {
    "mlp": ("MlpPolicy", GameFeatures),
    "line_of_sight": (LineOfSightPolicy, LineOfSightFeatures),
}
"""The ``policy`` setting of a configuration entry, as ``(SB3 policy, features extractor)``:
SB3's ``MlpPolicy`` on :class:`training.common.GameFeatures` (``"mlp"``, the default) or
:class:`LineOfSightPolicy`."""
