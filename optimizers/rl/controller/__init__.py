"""A closed-loop RL controller: a policy that sets J(t) every env step (issue 16, item 4).

Unlike the `PolicySearch` baselines (optimizers.rl.sb3), which train a policy
and then recommend one constant J, the controller *is* the policy: it reads
the flock's observation every 0.1 s and sets the weights for the next step.

- vecenv: the flock's native vector env as an SB3 VecEnv, and VecNormalize
  with statistics pooled over agents for the per-agent observation;
- algos: the three learners (PPO shared J, PPO per agent through
  optimizers.rl.shared_policy.SharedAgentPolicy, SAC shared J), started at J*
  or at the box's centre;
- config: ControllerConfig, one run's settings (its start among them);
- heldout: J*, the held-out seeds, flying a controller on them, paired tests;
- train: the training loop with held-out evaluations every N steps and
  checkpoints that resume (model, optimiser, VecNormalize, replay buffer);
- progress: a one-line progress bar;
- plots: learning curves and J(t) over a held-out episode.

Everything here imports stable-baselines3 and torch lazily (the `rl` extra).
"""

from optimizers.rl.controller.heldout import (
    HELDOUT_SEED,
    J_STAR,
    Flight,
    fly,
    heldout_trial_seeds,
    paired_test,
)
from optimizers.rl.controller.train import ControllerConfig, ControllerRun, train_controller

__all__ = [
    "HELDOUT_SEED",
    "J_STAR",
    "ControllerConfig",
    "ControllerRun",
    "Flight",
    "fly",
    "heldout_trial_seeds",
    "paired_test",
    "train_controller",
]
