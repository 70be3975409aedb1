"""Reinforcement-learning baselines: stable-baselines3 PPO and SAC on the flock env.

These are not ask/tell optimisers: a policy learns to choose J at every env
step (every 20 frames) from the flock's observation. To compare them with the
black-box optimisers on the same terms they share the CLI, the run directory
and result.json through the `PolicySearch` contract (optimizers.rl.protocol:
`train`, called by `optimizers.run` instead of `optimizers.runs.driver.optimize`,
and `recommend`):

- Budget, in the same currency: one episode = T env steps (T =
  params.n_samples = 80 steps of 20 frames = one 1600-frame observation); the
  evaluation episodes are paid from it and training gets the rest, in whole
  rollouts (`optimizers.rl.rollouts`): a run spends 95-100% of its budget.
- x, the recommendation: the trained policy's mean deterministic action over
  `eval_episodes` evaluation episodes (seeds of their own stream), clipped into
  the gene box [0.001, 0.999]. These episodes count in `episodes` too. The
  run's headline is then x on the held-out seeds, exactly as for every other
  optimiser (FlockObjective, J held constant).
- Records: one history.csv row per finished training episode and per
  evaluation episode (`optimizers.rl.recorder`); the policy in DIR/model.zip.
- Resume: training runs in chunks of about `checkpoint_episodes` episodes,
  each followed by a checkpoint (`optimizers.rl.checkpoint`); `--resume`
  loads the last one, drops the training rows recorded after it and trains
  the remaining steps. Unlike the ask/tell optimisers a resumed RL run is not
  bit-identical to an uninterrupted one (the envs' generators and SB3's
  internal state are not all checkpointed).
- Seeding: SB3 seeds Python's `random`, numpy's global generator and torch
  itself (`model.seed`); the flock envs draw only from their own generators
  (the vector of training envs is seeded with seed, seed + 1, ...).

Install the extra with `pip install 'flock-opt[rl]'` (stable-baselines3, torch);
the import happens only when a policy is trained.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from optimizers.common.search import BoxSearch
from optimizers.common.seeds import stream_seeds
from optimizers.rl import checkpoint
from optimizers.rl.evaluate import mean_action
from optimizers.rl.params import SB3Params
from optimizers.rl.protocol import PolicyRun
from optimizers.rl.recorder import EpisodeRecorder
from optimizers.rl.rollouts import train_steps

__all__ = ["SB3PolicySearch"]

# Tag of the evaluation episodes' seed stream (distinct from the search's (seed, k)
# streams and from the held-out stream).
_EVAL_TAG = 0x5EED_E7A1


def _require_sb3() -> Any:
    try:
        import stable_baselines3
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError(
            "the ppo and sac optimisers need stable-baselines3: install flock-opt[rl] "
            "(pip install 'flock-opt[rl]')"
        ) from exc
    return stable_baselines3


class SB3PolicySearch(BoxSearch):
    """Common part of the SB3 baselines, a `PolicySearch` (see the module docstring).

    Args:
        dim: The env's action size, K or N x K.
        lower: Lower bound of the recommendation, scalar or (dim,) (0.001).
        upper: Upper bound of the recommendation, scalar or (dim,) (0.999).
        seed: Seed of the learner and of the training envs (seed, seed + 1, ...).
        **hyperparameters: The fields of `Params` (`SB3Params`; an unknown name
            raises TypeError).
    """

    name: ClassVar[str] = ""
    algorithm: ClassVar[str] = ""
    Params: ClassVar[type[SB3Params]] = SB3Params
    params: SB3Params
    #: Only a budget ends a training run.
    terminates: ClassVar[bool] = False
    #: The trained policy (an SB3 model), None before `train`.
    policy: Any = None
    #: The objective's reward rank n, set by `train`.
    reward_n: int = 1
    _x: npt.NDArray[np.float64] | None = None

    def recommend(self) -> npt.NDArray[np.float64]:
        """(dim,) the trained policy's mean deterministic action, inside the bounds."""
        if self._x is None:
            raise RuntimeError(f"{self.name}: recommend() before train()")
        return self._x.copy()

    # ---------------------------------------------------------------- SB3 glue
    def _model_kwargs(self, rollout_steps: int, total_steps: int) -> dict[str, Any]:
        """Algorithm keyword arguments for a run of `total_steps` steps (subclasses)."""
        return {}

    def _rollout_steps(self, train_episodes: int, T: int) -> int:
        """Steps of one rollout, the granularity of SB3's `learn` (subclasses)."""
        return self.params.n_envs

    def _policy(self, env: Any) -> tuple[Any, dict[str, Any]]:
        """The SB3 policy (class or name) and its policy_kwargs (subclasses)."""
        return "MlpPolicy", {"net_arch": list(self.params.net_arch)}

    def _train_steps(self, budget: int, T: int) -> int:
        """Training steps of a run: the budget minus the evaluation episodes, whole rollouts.

        Raises:
            ValueError: If the evaluation episodes alone use up the budget.
        """
        episodes = int(budget) - self.params.eval_episodes
        if episodes < 1:
            raise ValueError(
                f"{self.name}: a budget of {budget} episodes leaves nothing to train after "
                f"the {self.params.eval_episodes} evaluation episodes; raise --budget-episodes "
                "or lower eval_episodes"
            )
        return train_steps(episodes, T, self._rollout_steps(episodes, T))

    def _make_model(self, env: Any, total_steps: int, steps_per_episode: int) -> Any:
        sb3 = _require_sb3()
        policy, policy_kwargs = self._policy(env)
        kwargs = {
            "learning_rate": self.params.learning_rate,
            "seed": self.seed,
            "device": "cpu",
            "verbose": 0,
            "policy_kwargs": policy_kwargs,
            **self._model_kwargs(steps_per_episode, total_steps),
            **self.params.algo_kwargs,
        }
        return getattr(sb3, self.algorithm)(policy, env, **kwargs)

    def _load_model(self, path: str, env: Any) -> Any:
        sb3 = _require_sb3()
        return getattr(sb3, self.algorithm).load(path, env=env, device="cpu")

    # ---------------------------------------------------------------- PolicySearch
    def train(
        self,
        objective: Any,
        budget: int,
        *,
        rundir: Any = None,
        progress: Callable[[int], None] | None = None,
        resume: bool = False,
    ) -> PolicyRun:
        """Train the policy for `budget` episodes and return its mean action.

        Args:
            objective: The run's FlockObjective (its env_id, env_kwargs, params
                and bounds choose the training env).
            budget: Episodes of training (>= 1).
            rundir: optimizers.runs.rundir.RunDir for history rows, checkpoints and
                model.zip; None keeps nothing on disk.
            progress: Optional callable(episodes so far).
            resume: Continue from DIR/rl_checkpoint.zip if there is one.

        Returns:
            The PolicyRun.
        """
        if budget is None or int(budget) < 1:
            raise ValueError(f"{self.name} needs a budget of at least 1 episode, got {budget!r}")
        _require_sb3()
        if objective.dim != self.dim:
            raise ValueError(f"optimizer dim {self.dim} != objective dim {objective.dim}")
        T = int(objective.params.n_samples)
        total_steps = self._train_steps(int(budget), T)
        self.reward_n = int(objective.reward_n)
        recorder = EpisodeRecorder(self.name, self.reward_n, rundir, progress, T)
        model, done_steps = self._learn(objective, rundir, recorder, total_steps, T, resume)
        self.policy = model
        # x: the mean deterministic action over evaluation episodes of their own seeds.
        seeds = stream_seeds(self.seed, _EVAL_TAG, self.params.eval_episodes)
        x = mean_action(model, objective.env_id, objective.env_kwargs, seeds, self.reward_n,
                        recorder)  # fmt: skip
        self._x = np.clip(x, self.lower, self.upper)
        if rundir is not None:
            checkpoint.write_state(rundir, done_steps, recorder.rows, done=True)
        return PolicyRun(
            x=self._x.copy(),
            evaluations=recorder.rows + self.params.eval_episodes,
            episodes=math.ceil(done_steps / T) + self.params.eval_episodes,
            stop={"budget": int(budget)},
            seen_seeds=tuple(seeds),
            timesteps=done_steps,
        )

    def _learn(
        self,
        objective: Any,
        rundir: Any,
        recorder: EpisodeRecorder,
        total_steps: int,
        T: int,
        resume: bool,
    ) -> tuple[Any, int]:
        """SB3's `learn` in checkpointed chunks; returns (model, training steps done)."""
        from stable_baselines3.common.vec_env import DummyVecEnv

        env_id, env_kwargs = objective.env_id, dict(objective.env_kwargs)
        venv = DummyVecEnv([_maker(env_id, env_kwargs) for _ in range(self.params.n_envs)])
        venv.seed(self.seed)
        model, done_steps, rows = (
            checkpoint.restore(rundir, lambda path: self._load_model(path, venv))
            if resume
            else (None, 0, 0)
        )
        recorder.restore(rows)
        if model is None:
            model = self._make_model(venv, total_steps, T)
        cb = recorder.callback()
        # Checkpoints after whole rollouts, so that each `learn` stops where asked.
        R = int(getattr(model, "n_steps", 1)) * self.params.n_envs
        chunk = max(R, self.params.checkpoint_episodes * T // R * R)
        first = done_steps == 0
        while done_steps < total_steps:
            steps = min(chunk, total_steps - done_steps)
            model.learn(total_timesteps=steps, reset_num_timesteps=first, callback=cb)
            first = False
            done_steps = int(model.num_timesteps)
            if rundir is not None:
                checkpoint.save_checkpoint(model, rundir, done_steps, recorder.rows)
        venv.close()
        if rundir is not None:
            model.save(str(rundir.path / "model.zip"))
        return model, done_steps


def _maker(env_id: str, env_kwargs: dict[str, Any]) -> Callable[[], Any]:
    """A constructor of one training env (registering the flock ids first)."""
    import gymnasium as gym

    from flock_env.envs.registration import register_envs

    register_envs()
    return lambda: gym.make(env_id, **env_kwargs)


def __getattr__(name: str) -> Any:
    # PPOOptimizer and SACOptimizer moved to optimizers.rl.ppo / .sac; old imports still work.
    if name in ("PPOOptimizer", "SACOptimizer"):
        from optimizers.rl import ppo, sac

        return getattr(ppo if name == "PPOOptimizer" else sac, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
