"""stable-baselines3 SAC as a `PolicySearch` (registry "sac")."""

from __future__ import annotations

from typing import Any

from optimizers.rl.sb3 import SB3PolicySearch

__all__ = ["SACOptimizer"]


class SACOptimizer(SB3PolicySearch):
    """stable-baselines3 SAC (see the module docstring).

    learning_starts = min(100, total_steps / 4), buffer = total steps (<= 10^6).
    """

    name = "sac"
    algorithm = "SAC"

    def _model_kwargs(self, rollout_steps: int, total_steps: int) -> dict[str, Any]:
        return {
            "learning_starts": int(min(100, total_steps // 4)),
            "buffer_size": int(min(1_000_000, max(total_steps, 1000))),
            "batch_size": 64,
        }
