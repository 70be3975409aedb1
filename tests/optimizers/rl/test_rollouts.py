"""The budget in whole rollouts: which k, which mini-batch, how many training steps."""

from __future__ import annotations

import pytest

from optimizers.rl.rollouts import episodes_per_rollout, largest_divisor_at_most, train_steps


def test_episodes_per_rollout_keeps_the_most_of_the_budget() -> None:
    # 10 episodes on 2 envs: k = 5 keeps all 10 (one rollout of 5 x 2); k = 4 would keep 8.
    assert episodes_per_rollout(10, 2, cap=12) == 5
    # 7 episodes on 2 envs: every k keeps at most 6; the largest such k (k = 3) wins.
    assert episodes_per_rollout(7, 2, cap=12) == 3
    assert episodes_per_rollout(100, 1, cap=4) == 4  # the cap (1024 // T) binds
    assert episodes_per_rollout(0, 2, cap=4) == 1


@pytest.mark.parametrize(
    ("n", "cap", "d"), [(320, 128, 80), (97, 64, 1), (64, 128, 64), (12, 5, 4)]
)
def test_largest_divisor_at_most(n: int, cap: int, d: int) -> None:
    assert largest_divisor_at_most(n, cap) == d


def test_train_steps_are_whole_rollouts_and_at_least_one() -> None:
    assert train_steps(10, 5, 20) == 40  # 50 steps cut to 2 rollouts of 20
    assert train_steps(1, 5, 20) == 20  # one rollout even when the budget pays for less
    assert train_steps(8, 80, 640) == 640
