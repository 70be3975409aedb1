"""The "ppo-shared" search: PPO with the parameter-shared per-agent policy (per-agent envs)."""

from __future__ import annotations

from typing import Any

from optimizers.rl.params import SharedPolicyParams
from optimizers.rl.ppo import PPOOptimizer
from optimizers.rl.shared_policy import SharedAgentPolicy

__all__ = ["SharedPolicyPPO"]


class SharedPolicyPPO(PPOOptimizer):
    """optimizers.rl's PPO baseline with `SharedAgentPolicy` (per-agent envs only).

    Everything else (budget in episodes, history rows, checkpoints, model.zip,
    x = the mean deterministic action) is PPOOptimizer's. Hyperparameters:
    `SharedPolicyParams`, PPOOptimizer's (`net_arch` sets phi and the critic)
    plus `policy_kwargs`, further SharedAgentPolicy arguments, e.g.
    {"action_bias_init": [0.19, 0.895, 0.999], "log_std_init": -2.0}.
    """

    name = "ppo-shared"
    Params = SharedPolicyParams

    def _policy(self, env: Any) -> tuple[Any, dict[str, Any]]:
        if len(env.action_space.shape) != 2:
            raise ValueError(
                "ppo-shared needs a per-agent env (action (N, K)), e.g. "
                f"Flock-Metric-PerAgent-v0; got action shape {env.action_space.shape}"
            )
        kwargs = {"net_arch": list(self.params.net_arch), **self.params.policy_kwargs}
        return SharedAgentPolicy, kwargs
