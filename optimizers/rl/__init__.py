"""Reinforcement-learning baselines under the `PolicySearch` contract.

- protocol: PolicySearch (train under an episode budget, recommend, resume) and PolicyRun;
- params: their hyperparameters (SB3Params, SharedPolicyParams);
- sb3: the stable-baselines3 training loop shared by the baselines;
- ppo, sac: the PPO and SAC baselines (registry "ppo", "sac");
- rollouts: the budget in whole rollouts; checkpoint: save and resume;
- evaluate: the recommendation (mean deterministic action); recorder: history rows;
- agent_networks, shared_policy: the parameter-shared per-agent policy (imports
  torch); ppo_shared: PPO with it ("ppo-shared");
- rollout, agent_weights: held-out rollouts of a per-agent controller and where
  in the flock its weights go (examples/rl_agent_weights.py).
"""

from optimizers.rl.ppo import PPOOptimizer
from optimizers.rl.protocol import PolicyRun, PolicySearch
from optimizers.rl.sac import SACOptimizer
from optimizers.rl.sb3 import SB3PolicySearch

__all__ = ["PPOOptimizer", "PolicyRun", "PolicySearch", "SACOptimizer", "SB3PolicySearch"]
