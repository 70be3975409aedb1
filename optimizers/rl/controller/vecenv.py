"""The flock's native vector env as a stable-baselines3 VecEnv, and agent-pooled VecNormalize.

SB3 steps a `VecEnv` (reset() -> obs, step -> obs, reward, done, infos list,
the finished sub-envs reset in the same step with their last observation in
info["terminal_observation"]). The flock's `FlockVectorEnv`
(`gymnasium.make_vec(id, vectorization_mode="vector_entry_point")`) runs all
B flocks in one batched simulation but follows Gymnasium's NEXT_STEP
autoreset. `FlockSB3VecEnv` adapts it: after a step it resets the sub-envs
that ended (`options["reset_mask"]`, each from its own generator), so SB3
sees its own convention, and one `simulate` call still steps all flocks.

The end of an episode at T = 80 steps is a true end of the task (the
objective is the mean gamma over one 8 s observation, and the elapsed
fraction is in the observation), so info["TimeLimit.truncated"] is False and
SB3 does not bootstrap past it.

`AgentPooledVecNormalize` is SB3's VecNormalize whose observation statistics
are one mean and variance per *feature*, pooled over the N agents of a
per-agent (N, F) observation: agents are exchangeable, and per-(agent,
feature) statistics would give agent row i a normalisation of its own and
break the shared policy's permutation equivariance.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.rl.sb3 import _require_sb3

_require_sb3()

from stable_baselines3.common.running_mean_std import RunningMeanStd  # noqa: E402
from stable_baselines3.common.vec_env import VecEnv, VecNormalize  # noqa: E402

__all__ = ["AgentPooledVecNormalize", "FlockSB3VecEnv", "PooledRunningMeanStd"]


class FlockSB3VecEnv(VecEnv):
    """B flocks of a registered id in one FlockVectorEnv, with SB3's autoreset.

    Args:
        env_id: A registered flock id, e.g. "Flock-Metric-v0".
        num_envs: B.
        seed: The first reset seeds sub-env k with seed + k; later resets
            continue each sub-env's own generator.
        env_kwargs: Env / model keywords (as for gymnasium.make).

    Attributes:
        episode_stats: (return, length, mean gamma_t(reward_n), collided,
            broke_up) of every episode finished since the last `pop_episodes`.
    """

    def __init__(
        self, env_id: str, num_envs: int, seed: int, env_kwargs: dict[str, Any] | None = None
    ) -> None:
        import gymnasium as gym

        import flock_env  # noqa: F401  (registers the ids)

        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs or {})
        self.venv = gym.make_vec(
            env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **self.env_kwargs
        )
        super().__init__(
            num_envs, self.venv.single_observation_space, self.venv.single_action_space
        )
        self._first_seed: int | None = int(seed)
        self._actions: npt.NDArray[np.float64] | None = None
        self._ret = np.zeros(num_envs)
        self._len = np.zeros(num_envs, dtype=np.int64)
        self._gam = np.zeros(num_envs)
        self._ended = np.zeros(num_envs, dtype=bool)
        self._coll = np.zeros(num_envs, dtype=bool)
        self._brk = np.zeros(num_envs, dtype=bool)
        self.episode_stats: list[tuple[float, int, float, bool, bool]] = []
        self.reward_n = int(self.venv.settings.reward_n)

    def reset(self) -> npt.NDArray[np.float32]:
        """Reset every sub-env (seeded the first time only)."""
        obs, _ = self.venv.reset(seed=self._first_seed)
        self._first_seed = None
        self._ret[:] = 0.0
        self._len[:] = 0
        self._gam[:] = 0.0
        self._coll[:] = False
        self._brk[:] = False
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Keep the actions (B, *action_shape) for step_wait."""
        self._actions = np.asarray(actions, dtype=np.float64).reshape(
            (self.num_envs, *self.action_space.shape)
        )

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Step all flocks; reset the finished ones in the same call (SB3's convention)."""
        assert self._actions is not None, "step_async before step_wait"
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        done = term | trunc
        gam = np.asarray(info["gamma"])[:, self.reward_n - 1]
        self._ret += rew
        self._len += 1
        self._gam += gam
        self._coll |= np.asarray(info["collided"], dtype=bool)
        self._brk |= np.asarray(info["broke_up"], dtype=bool)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done.any():
            for k in np.flatnonzero(done):
                infos[k]["terminal_observation"] = obs[k].copy()
                infos[k]["TimeLimit.truncated"] = False  # the 8 s episode is the task
                infos[k]["episode"] = {"r": float(self._ret[k]), "l": int(self._len[k])}
                self.episode_stats.append(
                    (
                        float(self._ret[k]),
                        int(self._len[k]),
                        float(self._gam[k] / self._len[k]),
                        bool(self._coll[k]),
                        bool(self._brk[k]),
                    )
                )
            obs, _ = self.venv.reset(options={"reset_mask": done.copy()})
            self._ret[done] = 0.0
            self._len[done] = 0
            self._gam[done] = 0.0
            self._coll[done] = False
            self._brk[done] = False
        return obs, rew.astype(np.float32), done, infos

    def pop_episodes(self) -> list[tuple[float, int, float, bool, bool]]:
        """The finished episodes' stats since the last call (and forget them)."""
        out, self.episode_stats = self.episode_stats, []
        return out

    def close(self) -> None:
        """Close the vector env."""
        self.venv.close()

    # The rest of SB3's VecEnv interface: attributes of the one vector env.
    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """The vector env's attribute, once per selected sub-env."""
        return [getattr(self.venv, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute of the vector env."""
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
    ) -> list[Any]:
        """Call a method of the vector env once."""
        return [getattr(self.venv, method_name)(*method_args, **method_kwargs)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        """No sub-env is wrapped."""
        return [False] * len(self._get_indices(indices))

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next reset (sub-env k gets seed + k)."""
        self._first_seed = None if seed is None else int(seed)
        return [None if seed is None else int(seed) + k for k in range(self.num_envs)]


class PooledRunningMeanStd(RunningMeanStd):
    """RunningMeanStd of shape (F,) fed with arrays (..., F): every row counts once."""

    def update(self, arr: np.ndarray) -> None:
        """Update with all rows of arr reshaped to (-1, F)."""
        super().update(np.asarray(arr).reshape(-1, self.mean.shape[-1]))


class AgentPooledVecNormalize(VecNormalize):
    """VecNormalize with observation statistics per feature, pooled over agents (module doc).

    Takes VecNormalize's arguments; the observation must be a (N, F) Box.
    """

    def __init__(self, venv: VecEnv, *args: Any, **kwargs: Any) -> None:
        super().__init__(venv, *args, **kwargs)
        shape = self.observation_space.shape
        if shape is None or len(shape) != 2:
            raise ValueError(f"AgentPooledVecNormalize needs a (N, F) observation, got {shape}")
        self.obs_rms = PooledRunningMeanStd(shape=(shape[1],))
