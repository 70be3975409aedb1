"""The paper's cases through the env: Crowded collides, the GA optimum of Case 3 flies.

Both use the vector env with all seeds in one batch (one simulate call per step).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import flock_env  # noqa: F401  (registers the ids)


def _first_episodes(J: tuple[float, ...], seeds: int) -> dict[str, np.ndarray]:
    """Run the first episode of every sub-env with constant J; per-sub-env summaries."""
    venv = gym.make_vec("Flock-Metric-v0", num_envs=seeds, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    A = np.tile(np.asarray(J, dtype=np.float32), (seeds, 1))
    done = np.zeros(seeds, dtype=bool)
    terminated = np.zeros(seeds, dtype=bool)
    collided = np.zeros(seeds, dtype=bool)
    total = np.zeros(seeds)
    steps = np.zeros(seeds, dtype=int)
    while not done.all():
        _, rewards, terms, truncs, infos = venv.step(A)
        live = ~done
        total[live] += rewards[live]
        steps[live] += 1
        terminated |= live & terms
        collided |= live & infos["collided"]
        done |= terms | truncs
    venv.close()
    return {"terminated": terminated, "collided": collided, "mean": total / steps, "steps": steps}


def test_crowded_collides_on_every_seed() -> None:
    """J = (1, 0, 0): Table 3's Crowded flock, FC = 100 %."""
    out = _first_episodes((1.0, 0.0, 0.0), seeds=8)
    assert out["terminated"].all() and out["collided"].all()
    assert np.all(out["steps"] < 80)


def test_case3_optimum_flies_without_termination_and_is_anisotropic() -> None:
    """J = (0.190, 0.895, 1): the paper's third GA run (gamma = 0.797)."""
    out = _first_episodes((0.190, 0.895, 1.0), seeds=16)
    completed = ~out["terminated"]
    assert completed.sum() > 8  # most of 16 seeds
    assert np.all(out["steps"][completed] == 80)
    assert out["mean"][completed].mean() > 0.6
