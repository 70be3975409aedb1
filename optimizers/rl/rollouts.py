"""How many env steps an SB3 run trains: the episode budget cut to whole rollouts.

Training runs in whole rollouts (PPO: n_steps x n_envs steps; SAC: n_envs
steps), so that SB3's `learn` stops exactly at the budget; the evaluation
episodes that give the recommendation are paid from the budget first.
"""

from __future__ import annotations

__all__ = ["episodes_per_rollout", "largest_divisor_at_most", "train_steps"]


def episodes_per_rollout(episodes: int, n_envs: int, cap: int) -> int:
    """Episodes k per env and rollout (1 <= k <= cap) that waste the fewest of `episodes`.

    Training runs in whole rollouts of k x n_envs episodes; the larger k among
    those that keep the most of the budget.
    """
    best_k, best_kept = 1, -1
    for k in range(1, max(1, min(cap, episodes)) + 1):
        kept = episodes // (k * n_envs) * (k * n_envs)
        if kept >= best_kept:
            best_k, best_kept = k, kept
    return best_k


def largest_divisor_at_most(n: int, cap: int) -> int:
    """The largest d <= cap that divides n (PPO's mini-batch of a rollout of n steps)."""
    for d in range(min(n, cap), 0, -1):
        if n % d == 0:
            return d
    return 1


def train_steps(train_episodes: int, T: int, rollout_steps: int) -> int:
    """Training steps: train_episodes x T steps, rounded down to whole rollouts.

    At least one rollout: a budget too small for one (a rollout fixed by
    algo_kwargs n_steps, or fewer episodes than n_envs) overshoots by the
    rest of that rollout, the only case where a run spends more than its budget.

    Args:
        train_episodes: Episodes of the budget left for training (>= 1).
        T: Env steps per episode.
        rollout_steps: Steps of one rollout, the granularity of SB3's `learn`.
    """
    R = rollout_steps
    return max(R, train_episodes * T // R * R)
