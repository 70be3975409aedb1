"""The three learners of the controller, their hyperparameters, and their start at J*.

| algo        | env                         | policy                                     |
|-------------|-----------------------------|--------------------------------------------|
| "ppo"       | Flock-Metric-v0 (shared J)  | SB3 MlpPolicy, 64 x 64 tanh                 |
| "ppo-agent" | Flock-Metric-PerAgent-v0    | optimizers.rl.shared_policy.SharedAgentPolicy |
| "sac"       | Flock-Metric-v0 (shared J)  | SB3 SAC MlpPolicy, 64 x 64 ReLU             |

Hyperparameters follow rl-baselines3-zoo's choices for continuous-control envs
with `normalize: true` (hyperparams/ppo.yml, e.g. BipedalWalker-v3 and the
Minitaur envs: n_steps 2048 / n_envs, 10 epochs, gamma 0.99, GAE 0.95, clip
0.2, lr 3e-4, ent_coef 0); departures, for a 2-core CPU: 16 envs x n_steps
160 (two whole 80-step episodes per env and rollout) and minibatches of 256
instead of 64 (4x fewer gradient steps per rollout). SAC: the zoo's defaults
(lr 3e-4, buffer 1e6 capped at the run, batch 256, tau 0.005, gamma 0.99,
automatic entropy), four gradient steps per vector step of the 16 envs
(train_freq = 1, gradient_steps = 4: one update per 4 env steps, a quarter of
the zoo's one per env step, for the CPU budget); learning_starts = 100 steps
per env, during which SB3 samples uniform actions.

Every learner starts at the constant optimum: its deterministic action at
the start is exactly J* (PPO: the output layer's bias J* and its weights
zero, so the first update starts them; SAC: the mean layer's bias
atanh(2 J* - 1) and weights zero), with exploration noise log std -2 (std
0.14; SAC's in the pre-tanh space, then tuned by its entropy coefficient).
So training asks whether *reacting* to the flock improves on the best
constant J, not whether PPO can find J* from scratch (the previous round
showed it does not in 64 k steps; docs/COMPARISON.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from optimizers.rl.sb3 import _require_sb3

__all__ = ["ALGOS", "ENV_IDS", "hyperparameters", "make_model", "model_class"]

ENV_IDS = {"ppo": "Flock-Metric-v0", "ppo-agent": "Flock-Metric-PerAgent-v0",
           "sac": "Flock-Metric-v0"}  # fmt: skip
ALGOS = tuple(ENV_IDS)
LOG_STD_INIT = -2.0


def hyperparameters(algo: str, n_envs: int) -> dict[str, Any]:
    """The SB3 keyword arguments of `algo` (module docstring), JSON-able."""
    if algo in ("ppo", "ppo-agent"):
        return {"n_steps": 160, "batch_size": 256, "n_epochs": 10, "gamma": 0.99,
                "gae_lambda": 0.95, "clip_range": 0.2, "ent_coef": 0.0, "vf_coef": 0.5,
                "max_grad_norm": 0.5, "learning_rate": 3e-4}  # fmt: skip
    if algo == "sac":
        return {"learning_rate": 3e-4, "buffer_size": 1_000_000, "batch_size": 256,
                "tau": 0.005, "gamma": 0.99, "train_freq": 1, "gradient_steps": 4,
                "learning_starts": 100 * n_envs, "ent_coef": "auto"}  # fmt: skip
    raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")


def model_class(algo: str) -> Any:
    """The SB3 algorithm class of `algo`."""
    _require_sb3()
    from stable_baselines3 import PPO, SAC

    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    return SAC if algo == "sac" else PPO


def make_model(algo: str, env: Any, seed: int, j_start: tuple[float, ...], total_steps: int) -> Any:
    """A new SB3 model of `algo` on `env` whose deterministic action is j_start.

    Args:
        algo: "ppo", "ppo-agent" or "sac".
        env: The (normalised) SB3 VecEnv.
        seed: Seed of the learner (SB3 seeds torch, numpy and random with it).
        j_start: (K,) the starting weights, inside (0, 1).
        total_steps: The run's env steps (caps SAC's replay buffer).

    Returns:
        The model.
    """
    kw = hyperparameters(algo, env.num_envs)
    J = np.asarray(j_start, dtype=np.float64)
    if not np.all((J > 0) & (J < 1)):
        raise ValueError(f"j_start must lie inside (0, 1), got {j_start}")
    common = {"seed": int(seed), "device": "cpu", "verbose": 0}
    cls = model_class(algo)
    if algo == "ppo-agent":
        from optimizers.rl.shared_policy import SharedAgentPolicy

        pk = {"net_arch": [64, 64], "action_bias_init": [float(v) for v in J],
              "log_std_init": LOG_STD_INIT}  # fmt: skip
        model = cls(SharedAgentPolicy, env, policy_kwargs=pk, **kw, **common)
        import torch as th

        with th.no_grad():
            model.policy.action_net.linear.weight.zero_()
        return model
    if algo == "ppo":
        model = cls("MlpPolicy", env, policy_kwargs={"net_arch": [64, 64],
                    "log_std_init": LOG_STD_INIT}, **kw, **common)  # fmt: skip
        import torch as th

        with th.no_grad():
            model.policy.action_net.weight.zero_()
            model.policy.action_net.bias.copy_(th.as_tensor(J, dtype=th.float32))
        return model
    kw["buffer_size"] = int(min(kw["buffer_size"], max(total_steps, 1000)))
    model = cls("MlpPolicy", env, policy_kwargs={"net_arch": [64, 64]}, **kw, **common)
    import torch as th

    # SAC acts with tanh(mu) in [-1, 1], rescaled to the Box [0, 1]: a = (tanh(mu) + 1) / 2.
    actor = model.actor
    with th.no_grad():
        actor.mu.weight.zero_()
        actor.mu.bias.copy_(th.as_tensor(np.arctanh(2 * J - 1), dtype=th.float32))
        actor.log_std.weight.mul_(0.01)
        actor.log_std.bias.fill_(LOG_STD_INIT)
    return model
