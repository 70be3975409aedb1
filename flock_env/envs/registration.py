"""Registration of the flock env ids with Gymnasium (lazy entry points).

`import flock_env` calls `register_envs()`. Registering again (a re-import, a
reload) is a no-op for ids that are already in `gymnasium.registry`, so it never
warns about overriding.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

ENTRY_POINT = "flock_env.envs.flock_env:FlockEnv"
VECTOR_ENTRY_POINT = "flock_env.envs.vector:FlockVectorEnv"
MAX_EPISODE_STEPS = 80  # T = n_samples of the paper's 8 s observation

ENV_IDS: dict[str, dict[str, Any]] = {
    "Flock-Metric-v0": {"model": "metric", "per_agent": False},
    "Flock-Topological-v0": {"model": "topological", "per_agent": False},
    "Flock-Metric-PerAgent-v0": {"model": "metric", "per_agent": True},
    "Flock-Topological-PerAgent-v0": {"model": "topological", "per_agent": True},
}
"""The registered ids and their fixed constructor kwargs."""


def register_envs() -> None:
    """Register the four flock ids that are not registered yet."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point=ENTRY_POINT,
            vector_entry_point=VECTOR_ENTRY_POINT,
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs=dict(kwargs),
        )
