"""Where a `make_vec` step of 16 envs spends its time: `advance_interval` against the rest.

    .venv/bin/python -m benchmarks.env_split

`advance_interval` is the step's frames, its compiled measurement and their
Python set-up (one call); "rest" is everything else of the env's step (the
action checks, rewards, observation, infos, autoreset). 5 blocks of 400
steps after 100 warm-up steps, wall clock; each block printed (no best-of:
the split is the point).
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np

import flock_env  # noqa: F401  (registers the ids)
import flock_env.envs.core as core


def main(num_envs: int = 16, steps: int = 400, blocks: int = 5) -> None:
    spent = {"advance": 0.0}
    real = core.advance_interval

    def timed(*args: Any, **kwargs: Any) -> Any:
        t = time.perf_counter()
        out = real(*args, **kwargs)
        spent["advance"] += time.perf_counter() - t
        return out

    core.advance_interval = timed  # type: ignore[assignment]
    try:
        env = gym.make_vec("Flock-Metric-v0", num_envs=num_envs,
                           vectorization_mode="vector_entry_point")  # fmt: skip
        env.reset(seed=0)
        a = np.tile(np.array([0.19, 0.895, 1.0], dtype=np.float32), (num_envs, 1))
        for _ in range(100):
            env.step(a)
        for _ in range(blocks):
            spent["advance"] = 0.0
            t = time.perf_counter()
            for _ in range(steps):
                env.step(a)
            dt = time.perf_counter() - t
            print(f"env-steps/s {steps * num_envs / dt:,.0f}  step {dt / steps * 1e3:.3f} ms  "
                  f"advance_interval {spent['advance'] / steps * 1e3:.3f} ms  "
                  f"rest {(dt - spent['advance']) / steps * 1e3:.3f} ms")  # fmt: skip
    finally:
        core.advance_interval = real


if __name__ == "__main__":
    main()
