"""A parameter-shared, permutation-equivariant stable-baselines3 policy for per-agent weights.

The per-agent envs (Flock-Metric-PerAgent-v0, Flock-Topological-PerAgent-v0)
observe each agent's own features, obs (N, F), and act with each agent's own
weights, action Box(0, 1, (N, K)). `SharedAgentPolicy` is an SB3
`ActorCriticPolicy` for them in which one small MLP is applied to every
agent's row (DeepSets; Zaheer et al. 2017):

    actor   h_i   = phi(o_i)                    phi: F -> H, shared by all agents
            mu_i  = W h_i + b                   (K,) the mean of agent i's weights
            a_i  ~ Normal(mu_i, diag(exp(2 log_std)))  log_std (K,), shared
    critic  V(o)  = rho(mean_i psi(o_i))        psi: F -> H', rho: H' -> 1

So permuting the agents (the rows of o) permutes the rows of the action mean
and of a sampled action the same way (equivariance), the value does not
change (invariance), the log-probability of a permuted action under the
permuted observation is the same, and no weight depends on N: the same
network acts on flocks of any size (`agent_action_means`).

For SB3 the action is the flattened (N K,) vector, row-major (agent i's
weights at [i K, (i + 1) K)), which is how SB3 flattens Box(0, 1, (N, K));
the log-probability sums over the N K independent coordinates.

`action_bias_init` (default 0.5) starts every agent's mean weights in the
middle of the box [0, 1] instead of SB3's 0 (which the env would clip to
J = 0 half of the time); the output layer has SB3's small orthogonal gain
0.01, so the initial policy is J ~ 0.5 for every agent plus the exploration
noise exp(log_std_init) (default -1: std 0.37).

`optimizers.rl.ppo_shared.SharedPolicyPPO` is optimizers.rl's PPO baseline
with this policy (registry name "ppo-shared").
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.rl.sb3 import _require_sb3

_require_sb3()

import torch as th  # noqa: E402  (after the "install flock-opt[rl]" check)
from gymnasium import spaces  # noqa: E402
from stable_baselines3.common.distributions import DiagGaussianDistribution  # noqa: E402
from stable_baselines3.common.policies import ActorCriticPolicy  # noqa: E402
from torch import nn  # noqa: E402

from optimizers.rl.agent_networks import (  # noqa: E402
    AgentFeatures,
    PerAgentHead,
    SharedAgentExtractor,
)

__all__ = [
    "AgentFeatures",
    "PerAgentHead",
    "SharedAgentExtractor",
    "SharedAgentPolicy",
    "agent_action_means",
]


class SharedAgentPolicy(ActorCriticPolicy):
    """SB3 actor-critic policy with one MLP shared by all agents (module docstring).

    Takes ActorCriticPolicy's arguments (net_arch: a list of hidden sizes used
    for both phi and the critic, or {"pi": [...], "vf": [...]}; activation_fn;
    ortho_init; log_std_init; optimizer_class/kwargs) plus:

    Args:
        observation_space: Box (N, F), the per-agent observation.
        action_space: Box (N, K), the per-agent weights.
        lr_schedule: SB3's learning-rate schedule.
        *args: ActorCriticPolicy's positional arguments.
        action_bias_init: Initial mean of the weights (the output layer's bias): one
            number for all K weights or K numbers, e.g. the best constant J, so
            that training starts from that flock and learns agent-dependent
            deviations from it.
        log_std_init: Initial log standard deviation of every weight.
        **kwargs: ActorCriticPolicy's keyword arguments. `use_sde` and a
            features extractor other than AgentFeatures are refused.

    Raises:
        ValueError: If the spaces are not (N, F) and (N, K) Boxes with the same
            N, or gSDE is asked for.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Any,
        *args: Any,
        action_bias_init: float | Sequence[float] = 0.5,
        log_std_init: float = -1.0,
        **kwargs: Any,
    ) -> None:
        if not (isinstance(observation_space, spaces.Box) and len(observation_space.shape) == 2):
            raise ValueError(
                f"SharedAgentPolicy needs a (N, F) Box observation, got {observation_space}"
            )
        if not (isinstance(action_space, spaces.Box) and len(action_space.shape) == 2):
            raise ValueError(f"SharedAgentPolicy needs a (N, K) Box action, got {action_space}")
        if observation_space.shape[0] != action_space.shape[0]:
            raise ValueError(
                f"observation rows {observation_space.shape[0]} != action rows "
                f"{action_space.shape[0]} (one row per agent)"
            )
        if kwargs.get("use_sde"):
            raise ValueError("SharedAgentPolicy does not support gSDE (use_sde=True)")
        extractor = kwargs.pop("features_extractor_class", AgentFeatures)
        if extractor is not AgentFeatures:
            raise ValueError("SharedAgentPolicy uses its own AgentFeatures extractor")
        self.n_weights = int(action_space.shape[1])
        bias = np.broadcast_to(np.asarray(action_bias_init, dtype=np.float64), (self.n_weights,))
        if not (np.all(np.isfinite(bias)) and np.isfinite(log_std_init)):
            raise ValueError("action_bias_init and log_std_init must be finite")
        self.action_bias_init: float | list[float] = (
            float(action_bias_init) if np.ndim(action_bias_init) == 0 else [float(v) for v in bias]
        )
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            *args,
            log_std_init=log_std_init,
            features_extractor_class=AgentFeatures,
            **kwargs,
        )

    def _arch(self) -> tuple[list[int], list[int]]:
        arch = self.net_arch
        if arch is None:
            return [64, 64], [64, 64]
        if isinstance(arch, dict):
            return list(arch.get("pi", [])), list(arch.get("vf", []))
        return list(arch), list(arch)

    def _build_mlp_extractor(self) -> None:
        pi, vf = self._arch()
        self.mlp_extractor = SharedAgentExtractor(  # type: ignore[assignment]
            self.features_dim, pi, vf, self.activation_fn
        )

    def _build(self, lr_schedule: Any) -> None:
        """Create phi, the per-agent head, the shared log_std, the critic and the optimiser."""
        if not isinstance(self.action_dist, DiagGaussianDistribution):
            raise ValueError("SharedAgentPolicy needs a Gaussian policy (a Box action)")
        self._build_mlp_extractor()
        self.action_net = PerAgentHead(self.mlp_extractor.latent_dim_pi, self.n_weights)
        # One log std per weight k, shared by all agents (expanded in
        # _get_action_dist_from_latent), so it does not depend on N either.
        self.log_std = nn.Parameter(th.full((self.n_weights,), float(self.log_std_init)))
        self.value_net = nn.Linear(self.mlp_extractor.latent_dim_vf, 1)
        if self.ortho_init:
            # SB3's gains: sqrt(2) hidden, 0.01 policy output, 1 value output.
            for module, gain in (
                (self.mlp_extractor, np.sqrt(2)),
                (self.action_net, 0.01),
                (self.value_net, 1.0),
            ):
                module.apply(partial(self.init_weights, gain=gain))
        bias = np.broadcast_to(
            np.asarray(self.action_bias_init, dtype=np.float32), (self.n_weights,)
        )
        with th.no_grad():
            self.action_net.linear.bias.copy_(th.as_tensor(bias.copy()))
        self.optimizer = self.optimizer_class(  # type: ignore[call-arg]
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    def _get_action_dist_from_latent(self, latent_pi: th.Tensor) -> Any:
        """Gaussian over the flattened (N K,) action; latent_pi is (B, N, H)."""
        mean = self.action_net(latent_pi)  # (B, N K)
        n_agents = latent_pi.shape[-2]
        return self.action_dist.proba_distribution(mean, self.log_std.repeat(n_agents))

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["action_bias_init"] = self.action_bias_init
        data.pop("features_extractor_class", None)
        return data


def agent_action_means(
    policy: SharedAgentPolicy, observations: npt.ArrayLike
) -> npt.NDArray[np.float64]:
    """The deterministic (mean) weights of every agent, for flocks of any size N'.

    Unlike `policy.predict`, which checks the observation against the space the
    policy was trained on, this applies the shared network directly, so a
    policy trained with N agents acts on N' agents.

    Args:
        policy: A SharedAgentPolicy.
        observations: (B, N', F) or (N', F) per-agent observations.

    Returns:
        (B, N', K) or (N', K) action means (not clipped to [0, 1]).
    """
    obs = np.asarray(observations, dtype=np.float32)
    single = obs.ndim == 2
    if single:
        obs = obs[None]
    if obs.ndim != 3 or obs.shape[-1] != policy.features_dim:
        raise ValueError(
            f"observations must have shape (B, N, {policy.features_dim}), got {obs.shape}"
        )
    with th.no_grad():
        t = th.as_tensor(obs, device=policy.device)
        latent = policy.mlp_extractor.forward_actor(policy.extract_features(t))
        mean = policy.action_net.linear(latent).cpu().numpy().astype(np.float64)
    return mean[0] if single else mean


def __getattr__(name: str) -> Any:
    # SharedPolicyPPO, the "ppo-shared" search, lives in optimizers.rl.ppo_shared.
    if name == "SharedPolicyPPO":
        from optimizers.rl.ppo_shared import SharedPolicyPPO

        return SharedPolicyPPO
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
