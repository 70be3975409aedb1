"""The torch modules of the shared per-agent policy: one MLP applied to every agent's row.

DeepSets (Zaheer et al. 2017): the actor applies phi to each agent's
observation row, the critic pools psi over the agents (a mean), so the actor
is permutation-equivariant, the critic invariant, and no weight depends on
the number of agents N. `optimizers.rl.shared_policy.SharedAgentPolicy`
assembles them into an SB3 policy.
"""

from __future__ import annotations

from optimizers.rl.sb3 import _require_sb3

_require_sb3()

import torch as th  # noqa: E402  (after the "install flock-opt[rl]" check)
from gymnasium import spaces  # noqa: E402
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor  # noqa: E402
from torch import nn  # noqa: E402

__all__ = ["AgentFeatures", "PerAgentHead", "SharedAgentExtractor"]


def _mlp(n_in: int, sizes: list[int], activation: type[nn.Module]) -> tuple[nn.Module, int]:
    """Linear + activation layers n_in -> sizes[0] -> ... ; acts on the last axis."""
    layers: list[nn.Module] = []
    last = n_in
    for h in sizes:
        layers += [nn.Linear(last, h), activation()]
        last = h
    return nn.Sequential(*layers), last


class AgentFeatures(BaseFeaturesExtractor):
    """Keep the per-agent observation as it is: (B, N, F) -> (B, N, F).

    SB3's default FlattenExtractor would mix the agents into one (B, N F)
    vector; the shared policy needs the rows. `features_dim` is F, the
    features of one agent.

    Args:
        observation_space: Box of shape (N, F).
    """

    def __init__(self, observation_space: spaces.Box) -> None:
        if len(observation_space.shape) != 2:
            raise ValueError(
                f"the per-agent observation must have shape (N, F), got {observation_space.shape}"
            )
        super().__init__(observation_space, features_dim=int(observation_space.shape[1]))

    def forward(self, observations: th.Tensor) -> th.Tensor:
        """Return the observations (B, N, F) unchanged."""
        return observations


class SharedAgentExtractor(nn.Module):
    """Actor latents per agent and a critic latent pooled over agents.

    Args:
        n_features: F, features of one agent.
        pi_arch: Hidden sizes of phi (the actor's per-agent MLP).
        vf_arch: Hidden sizes of the critic: psi is the first layer, applied to
            each agent, then the mean over agents, then the remaining layers.
        activation_fn: Activation class (SB3's default for PPO: Tanh).

    Attributes:
        latent_dim_pi: H, the last size of pi_arch (F if empty).
        latent_dim_vf: The critic latent size.
    """

    def __init__(
        self,
        n_features: int,
        pi_arch: list[int],
        vf_arch: list[int],
        activation_fn: type[nn.Module],
    ) -> None:
        super().__init__()
        self.policy_net, self.latent_dim_pi = _mlp(n_features, pi_arch, activation_fn)
        self.value_encoder, enc = _mlp(n_features, vf_arch[:1], activation_fn)
        self.value_net, self.latent_dim_vf = _mlp(enc, vf_arch[1:], activation_fn)

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """(B, N, F) -> (actor latents (B, N, H), critic latents (B, H'))."""
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        """(B, N, F) -> (B, N, H): phi applied to each agent's row."""
        return self.policy_net(features)

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        """(B, N, F) -> (B, H'): rho(mean over agents of psi(o_i)), permutation-invariant."""
        return self.value_net(self.value_encoder(features).mean(dim=-2))


class PerAgentHead(nn.Module):
    """The action mean of every agent: (B, N, H) -> (B, N K), one shared Linear(H, K).

    Args:
        latent_dim: H.
        n_weights: K, weights per agent.
    """

    def __init__(self, latent_dim: int, n_weights: int) -> None:
        super().__init__()
        self.linear = nn.Linear(latent_dim, n_weights)

    def forward(self, latent: th.Tensor) -> th.Tensor:
        """(B, N, H) -> (B, N K), row-major (agent-major) as SB3 flattens (N, K)."""
        return self.linear(latent).flatten(start_dim=-2)
