"""A trained policy's recommendation: its mean deterministic action over evaluation episodes."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.rl.recorder import EpisodeRecorder

__all__ = ["mean_action"]


def mean_action(
    model: Any,
    env_id: str,
    env_kwargs: dict[str, Any],
    seeds: list[int],
    reward_n: int,
    recorder: EpisodeRecorder,
) -> npt.NDArray[np.float64]:
    """Fly one episode per seed with the deterministic policy; the mean action over all steps.

    Each episode is recorded as an "eval" history row (its mean action, mean
    gamma_t(reward_n), events and seed).

    Args:
        model: A trained SB3 model (`predict`).
        env_id: The training env's id.
        env_kwargs: Its keyword arguments.
        seeds: One reset seed per evaluation episode.
        reward_n: The rank n of the reward's gamma(n).
        recorder: The run's EpisodeRecorder.

    Returns:
        (A,) the mean over every step of every episode of the action clipped
        into the action space (A = the flattened action size).
    """
    import gymnasium as gym

    env = gym.make(env_id, **dict(env_kwargs))
    low = env.action_space.low.astype(np.float64)
    high = env.action_space.high.astype(np.float64)
    total = np.zeros(int(np.prod(env.action_space.shape)))
    count = 0
    for e, s in enumerate(seeds):
        obs, _ = env.reset(seed=s)
        acts, gam, coll, brk = [], [], False, False
        while True:
            action, _ = model.predict(obs, deterministic=True)
            a = np.clip(np.asarray(action, dtype=np.float64), low, high)
            obs, _r, term, trunc, info = env.step(a)
            acts.append(a.reshape(-1))
            gam.append(float(np.asarray(info["gamma"])[reward_n - 1]))
            coll |= bool(info["collided"])
            brk |= bool(info["broke_up"])
            if term or trunc:
                break
        total += np.sum(acts, axis=0)
        count += len(acts)
        recorder.record_eval(e, np.mean(acts, axis=0), float(np.mean(gam)), coll, brk, s)
    env.close()
    return total / max(count, 1)
