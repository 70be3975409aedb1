"""Held-out trials of a per-agent controller (a trained policy or a constant J) in one vector env.

Trial t is sub-env t reset with seeds[t]: the same initial flock as
`FlockObjective` and `flock-opt evaluate` draw for that seed. Events do not
end an episode (check_collision = check_breakup = False): they are recorded
and the flock flies on, as in the paper's measurements.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.evaluation.stats import nan_mean_sem

__all__ = ["Controller", "Rollout", "constant_controller", "policy_controller", "rollout"]

#: callable(obs (M, N, F) float32) -> weights (M, N, K).
Controller = Callable[[npt.NDArray[np.float32]], npt.ArrayLike]


@dataclass
class Rollout:
    """Held-out trials of one controller.

    Attributes:
        gamma: (M, n_max) per-trial gamma(n), the mean over the T samples.
        collided: (M,) some frame had a collision.
        broke_up: (M,) some frame had a breaking-up.
        actions: (S, M, N, K) clipped weights of every step (or None).
        rel: (S, M, N, 3) position relative to the centre in the flock frame
            (h heading, s side, u up) divided by R_break, before each step (or None).
    """

    gamma: npt.NDArray[np.float64]
    collided: npt.NDArray[np.bool_]
    broke_up: npt.NDArray[np.bool_]
    actions: npt.NDArray[np.float32] | None = None
    rel: npt.NDArray[np.float32] | None = None

    def stats(self) -> dict[str, Any]:
        """gamma(n) mean and standard error over trials, FC, breaking-up rate."""
        mean, sem, _ = nan_mean_sem(self.gamma)
        return {
            "trials": int(self.gamma.shape[0]),
            "gamma": mean.tolist(),
            "gamma_sem": sem.tolist(),
            "fc": float(self.collided.mean()),
            "breakup_rate": float(self.broke_up.mean()),
            "feasible": bool(not (self.collided.any() or self.broke_up.any())),
        }


def rollout(
    env_id: str,
    seeds: Sequence[int],
    controller: Controller,
    env_kwargs: dict[str, Any],
    record: bool = False,
) -> Rollout:
    """Fly the held-out trials with a controller in one vector env (module docstring).

    Args:
        env_id: A per-agent env id.
        seeds: M trial seeds.
        controller: callable(obs (M, N, F) float32) -> weights (M, N, K).
        env_kwargs: Env / model overrides.
        record: Keep the actions and relative positions of every step.

    Returns:
        The Rollout.
    """
    import gymnasium as gym

    import flock_env  # noqa: F401  (registers the ids)

    venv = gym.make_vec(env_id, num_envs=len(seeds), vectorization_mode="vector_entry_point",
                        check_collision=False, check_breakup=False, **env_kwargs)  # fmt: skip
    obs, _ = venv.reset(seed=list(seeds))
    m = len(seeds)
    gam, coll, brk, acts, rels = [], np.zeros(m, bool), np.zeros(m, bool), [], []
    while True:
        a = np.clip(np.asarray(controller(obs), dtype=np.float64), 0.0, 1.0)
        if record:
            acts.append(a.astype(np.float32))
            rels.append(obs[..., 0:3].copy())
        obs, _r, term, trunc, info = venv.step(a)
        gam.append(np.asarray(info["gamma"], dtype=np.float64))
        coll |= np.asarray(info["collided"], dtype=bool)
        brk |= np.asarray(info["broke_up"], dtype=bool)
        if np.all(term | trunc):
            break
    venv.close()
    return Rollout(
        gamma=np.mean(gam, axis=0),
        collided=coll,
        broke_up=brk,
        actions=np.stack(acts) if record else None,
        rel=np.stack(rels) if record else None,
    )


def policy_controller(model: Any) -> Controller:
    """The shared policy's deterministic (mean) weights, for flocks of any size."""
    from optimizers.rl.shared_policy import agent_action_means

    return lambda obs: agent_action_means(model.policy, obs)


def constant_controller(J: Sequence[float], n_agents: int) -> Controller:
    """The same J for every agent and step, scaled to max 0.999 (only the ratios matter)."""
    j = np.asarray(J, dtype=np.float64)
    j = 0.999 * j / j.max()  # inside the box [0, 1]
    return lambda obs: np.broadcast_to(j, (obs.shape[0], n_agents, j.size))
