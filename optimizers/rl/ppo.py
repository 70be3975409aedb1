"""stable-baselines3 PPO as a `PolicySearch` (registry "ppo"): rollouts of whole episodes."""

from __future__ import annotations

from typing import Any

from optimizers.rl.rollouts import episodes_per_rollout, largest_divisor_at_most
from optimizers.rl.sb3 import SB3PolicySearch

__all__ = ["PPOOptimizer"]


class PPOOptimizer(SB3PolicySearch):
    """stable-baselines3 PPO (see the module docstring).

    Rollouts of n_steps = k x T steps per env (whole episodes, at most 1024
    steps; k chosen by `episodes_per_rollout` to cut the least of the
    budget), mini-batches dividing the rollout (<= 128).
    """

    name = "ppo"
    algorithm = "PPO"

    def _rollout_steps(self, train_episodes: int, T: int) -> int:
        if "n_steps" in self.params.algo_kwargs:
            return int(self.params.algo_kwargs["n_steps"]) * self.params.n_envs
        k = episodes_per_rollout(train_episodes, self.params.n_envs, max(1, 1024 // T))
        return k * T * self.params.n_envs

    def _model_kwargs(self, rollout_steps: int, total_steps: int) -> dict[str, Any]:
        T = rollout_steps
        # total_steps is whole rollouts (`_train_steps`): the same k divides it.
        n_steps = self._rollout_steps(total_steps // T, T) // self.params.n_envs
        batch = largest_divisor_at_most(n_steps * self.params.n_envs, 128)
        return {"n_steps": n_steps, "batch_size": batch, "n_epochs": 10}
