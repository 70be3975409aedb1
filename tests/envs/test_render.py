"""rgb_array frames, human mode on a headless backend, and the GIF helper."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import flock_env  # noqa: F401  (registers the ids)
from flock_env.envs import FlockRenderer, record_gif, save_gif

CASE3 = np.array([0.190, 0.895, 1.0], dtype=np.float32)


def test_rgb_array_is_an_image_of_the_flock() -> None:
    env = gym.make("Flock-Metric-v0", render_mode="rgb_array")
    env.reset(seed=0, options={"heading": (1.0, 0.0, 0.0)})
    first = env.render()
    assert isinstance(first, np.ndarray) and first.dtype == np.uint8
    assert first.shape == (480, 480, 3)
    assert first.std() > 5  # not a blank canvas
    for _ in range(5):
        env.step(CASE3)
    assert not np.array_equal(env.render(), first)
    env.close()
    env.close()


def test_no_render_mode_renders_nothing() -> None:
    env = gym.make("Flock-Metric-v0")
    env.reset(seed=0)
    assert env.render() is None


def test_human_mode_runs_headless() -> None:
    env = gym.make("Flock-Topological-v0", render_mode="human")
    env.reset(seed=0)  # renders
    env.step(np.array([0.2, 1.0, 0.6, 0.1], dtype=np.float32))
    assert env.render() is None
    env.close()
    venv = gym.make_vec("Flock-Metric-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        render_mode="human")  # fmt: skip
    venv.reset(seed=0)
    venv.step(np.tile(CASE3, (2, 1)))
    assert venv.render() is None
    venv.close()


def test_vector_env_renders_one_frame_per_sub_env() -> None:
    venv = gym.make_vec("Flock-Metric-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        render_mode="rgb_array")  # fmt: skip
    venv.reset(seed=0)
    frames = venv.render()
    assert isinstance(frames, tuple) and len(frames) == 2
    assert all(f.shape == (480, 480, 3) and f.dtype == np.uint8 for f in frames)
    assert not np.array_equal(frames[0], frames[1])


def test_record_gif(tmp_path: Path) -> None:
    from PIL import Image

    env = gym.make("Flock-Metric-v0", render_mode="rgb_array", n_samples=3)
    path = record_gif(env, tmp_path / "flock.gif", CASE3, seed=1)
    with Image.open(path) as gif:
        assert gif.size == (480, 480)
        assert gif.n_frames == 4  # the reset and 3 steps
    with pytest.raises(ValueError, match="rgb_array"):
        record_gif(gym.make("Flock-Metric-v0"), tmp_path / "x.gif", CASE3)


def test_save_gif_checks_its_frames(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="at least one"):
        save_gif([], tmp_path / "a.gif")
    with pytest.raises(ValueError, match="frame 1"):
        save_gif([np.zeros((8, 8, 3), np.uint8), np.zeros((8, 9, 3), np.uint8)], tmp_path / "b.gif")
    with pytest.raises(ValueError, match="half_width"):
        FlockRenderer(0.0)
    small = FlockRenderer(5.0, width=64, height=48)
    X = np.random.default_rng(0).normal(size=(10, 3))
    assert small.rgb_array(X, np.ones((10, 3))).shape == (48, 64, 3)
