"""Bad actions and reset options raise ValueError naming the problem; out-of-box J is clipped."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flock_env  # noqa: F401  (registers the ids)
from flock_env.envs import FlockEnv


@pytest.mark.parametrize(
    ("env_id", "action", "match"),
    [
        ("Flock-Metric-v0", [0.1, np.nan, 0.3], "NaN or inf"),
        ("Flock-Metric-v0", [np.inf, 0.2, 0.3], "NaN or inf"),
        ("Flock-Topological-v0", [0.1, 0.2, 0.3, -np.inf], "NaN or inf"),
        ("Flock-Metric-v0", [0.1, 0.2, 0.3, 0.4], r"shape \(3,\)"),
        ("Flock-Topological-v0", [0.1, 0.2, 0.3], r"shape \(4,\)"),
        ("Flock-Metric-v0", np.zeros((100, 3)), r"shape \(3,\)"),
        ("Flock-Metric-PerAgent-v0", [0.1, 0.2, 0.3], r"shape \(100, 3\)"),
        ("Flock-Metric-v0", ["a", "b", "c"], "numeric"),
        ("Flock-Metric-v0", 0.5, "shape"),
    ],
)
def test_bad_actions_raise(env_id: str, action: object, match: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


def test_nan_in_one_agent_row_is_reported_with_its_index() -> None:
    env = gym.make("Flock-Metric-PerAgent-v0")
    env.reset(seed=0)
    J = np.full((100, 3), 0.5)
    J[17, 2] = np.nan
    with pytest.raises(ValueError, match=r"\(17, 2\)"):
        env.step(J)


def test_values_outside_the_box_are_clipped() -> None:
    a, b = gym.make("Flock-Metric-v0"), gym.make("Flock-Metric-v0")
    a.reset(seed=3)
    b.reset(seed=3)
    obs_a, r_a, *_ = a.step(np.array([2.0, -1.0, 0.5]))
    obs_b, r_b, *_ = b.step(np.array([1.0, 0.0, 0.5]))
    np.testing.assert_array_equal(obs_a, obs_b)
    assert r_a == r_b
    np.testing.assert_array_equal(obs_a[12:], [1.0, 0.0, 0.5])  # the clipped last action


def test_all_zero_weights_are_allowed() -> None:
    env = gym.make("Flock-Topological-v0")
    env.reset(seed=1)
    obs, reward, *_ = env.step(np.zeros(4, dtype=np.float32))
    assert np.isfinite(obs).all() and np.isfinite(reward)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"heading": (0.0, 0.0, 0.0)}, "non-zero"),
        ({"heading": (1.0, np.nan, 0.0)}, "finite"),
        ({"heading": (1.0, 0.0)}, "shape"),
        ({"speed": 3}, "unknown reset option"),
    ],
)
def test_bad_reset_options_raise(options: dict, match: str) -> None:
    env = gym.make("Flock-Metric-v0")
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


def test_step_before_reset_raises() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        FlockEnv().step(np.zeros(3))
