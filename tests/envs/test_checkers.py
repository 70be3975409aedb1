"""Gymnasium's and stable-baselines3's env checkers accept the envs."""

from __future__ import annotations

import warnings

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env

import flock_env  # noqa: F401  (registers the ids)
from flock_env.envs.registration import ENV_IDS


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_gymnasium_check_env_without_warnings(env_id: str) -> None:
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # unwrapped keeps the spec, so the checker also builds every render mode.
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []
    env.close()


# SB3 recommends [-1, 1] action boxes; the issue fixes the action to J in [0, 1].
SB3_ALLOWED = ("We recommend you to use a symmetric and normalized Box action space",)


@pytest.mark.parametrize("env_id", ["Flock-Metric-v0", "Flock-Topological-v0"])
def test_sb3_check_env(env_id: str) -> None:
    env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env_checker.check_env(env, warn=True)
    unexpected = [str(w.message) for w in caught if not str(w.message).startswith(SB3_ALLOWED)]
    assert unexpected == []
    env.close()
