"""RecordEpisode and render_mode="html": env episodes recorded the way flock_env.record does."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flock_env  # noqa: F401  (registers the ids)
from flock_env.envs.record_episode import RecordEpisode
from flock_env.record import load, record_episode

J = np.array([0.19, 0.895, 1.0], dtype=np.float32)


def test_wrapper_writes_the_episode_the_env_flew(tmp_path) -> None:
    env = RecordEpisode(gym.make("Flock-Metric-v0", n_agents=30, n_samples=6), tmp_path)
    env.reset(seed=9)
    rewards, positions = [], []
    done = False
    while not done:
        _, r, term, trunc, _ = env.step(J)
        rewards.append(r)
        positions.append(env.unwrapped.positions.copy())
        done = term or trunc
    assert env.paths == [tmp_path / "episode-0.npz"]
    rec = load(env.paths[0])
    assert rec.env_id == "Flock-Metric-v0" and rec.seeds == (9,)
    np.testing.assert_array_equal(rec.X[1:, 0], np.array(positions))
    valid = np.isfinite(rec.gamma[:, 0, 0])
    np.testing.assert_array_equal(rec.gamma[valid, 0, 0], np.array(rewards)[valid])
    # The same as recording the trial directly with the env's J (as float32 -> float64).
    direct = record_episode(
        env.unwrapped.params, J.astype(np.float64), [9], n_max=rec.gamma.shape[2]
    )
    np.testing.assert_array_equal(direct.X, rec.X)
    env.close()


def test_wrapper_records_a_terminated_per_agent_episode_every_frame(tmp_path) -> None:
    base = gym.make("Flock-Metric-PerAgent-v0", n_agents=20, n_samples=10)
    env = RecordEpisode(base, tmp_path, every=5, name_prefix="pa")
    env.reset(seed=1)
    action = np.tile([1.0, 0.1, 0.05], (20, 1)).astype(np.float32)  # collides
    steps, term, trunc = 0, False, False
    while not (term or trunc):
        _, _, term, trunc, _ = env.step(action)
        steps += 1
    assert term
    rec = load(tmp_path / "pa-0.npz")
    assert rec.frame.tolist() == list(range(0, 20 * steps + 1, 5))
    assert rec.J.shape == (steps, 1, 20, 3)
    assert any(e.kind == 0 for e in rec.events)


def test_trigger_and_unfinished_episode_on_close(tmp_path) -> None:
    env = RecordEpisode(gym.make("Flock-Metric-v0", n_agents=20), tmp_path,
                        episode_trigger=lambda k: k == 1)  # fmt: skip
    env.reset(seed=0)
    env.step(J)
    env.reset(seed=1)
    env.step(J)
    env.step(J)
    env.close()
    assert env.paths == [tmp_path / "episode-1.npz"]
    assert load(env.paths[0]).gamma.shape[0] == 2


def test_render_html_returns_the_page_of_the_episode_so_far() -> None:
    env = gym.make("Flock-Metric-v0", n_agents=20, render_mode="html")
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.render()  # (gym.make's order enforcer would stop it first)
    env.reset(seed=2)
    assert '"frames":[0]' in env.render()  # the initial state
    for _ in range(3):
        env.step(J)
    page = env.render()
    assert isinstance(page, str) and page.startswith("<!DOCTYPE html>")
    assert '"frames":[0,20,40,60]' in page
    env.close()


def test_vector_env_has_no_html_mode() -> None:
    with pytest.raises(ValueError, match="render_mode"):
        gym.make_vec("Flock-Metric-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     render_mode="html")  # fmt: skip


def test_wrapper_needs_a_flock_env(tmp_path) -> None:
    with pytest.raises(TypeError, match="flock env"):
        RecordEpisode(gym.make("CartPole-v1"), tmp_path)
