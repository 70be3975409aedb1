"""Recording env episodes: the `RecordEpisode` wrapper and the recorder behind render_mode="html".

`RecordEpisode(env, folder)` writes every finished episode of a flock env to
`folder/<name_prefix>-<k>.npz` (`flock_env.record` format, viewable with
`flock-opt view`), the way gymnasium's RecordVideo writes videos. The same
`EnvEpisode` recorder backs `FlockEnv(render_mode="html")`, whose `render()`
returns the viewer page of the episode so far.

Both record with `flock_env.record.EpisodeRecorder`: each step's interval is
flown again from the recorded state with the step's (clipped) action through
`advance_interval`, the one interval function the env itself calls, and the
result is checked to be the env's state (RuntimeError otherwise). This costs one
more simulation per step, and gives the states inside the interval
(`every` < sample_every) and the event frames and agents, which the env does
not keep.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from flock_env.envs.settings import check_action
from flock_env.record import EpisodeRecorder, Recording

__all__ = ["EnvEpisode", "RecordEpisode"]


def _flock_env(env: gym.Env[Any, Any]) -> Any:
    """The FlockEnv under any wrappers (TypeError for another env)."""
    base = env.unwrapped
    if not hasattr(base, "positions") or not hasattr(base, "settings"):
        raise TypeError(f"RecordEpisode needs a flock env (FlockEnv), got {type(base).__name__}")
    return base


class EnvEpisode:
    """The recording of a FlockEnv's current episode.

    Args:
        env: The FlockEnv (unwrapped), just reset.
        seed: The reset seed, if known (stored with the recording).
        every: Record every this many frames (a divisor of sample_every;
            default sample_every).
    """

    def __init__(self, env: Any, seed: int | None = None, every: int | None = None) -> None:
        self.env = env
        s = env.settings
        r0 = env.r0
        self._rec = EpisodeRecorder(
            s.params,
            env.positions[None],
            env.velocities[None],
            None if r0 is None else r0[None],
            every=every,
            n_max=s.n_profile,
            border=s.border,
            seeds=[seed],
            env_id=env.spec.id if env.spec is not None else None,
        )

    @property
    def steps(self) -> int:
        """Steps recorded."""
        return self._rec.steps

    def step(self, action: npt.ArrayLike) -> None:
        """Record the step the env has just taken with `action` (as passed to env.step)."""
        s = self.env.settings
        J = check_action(action, s.action_shape)  # the env's own clipping
        self._rec.advance(J[None])
        X, V = self._rec.state
        if not (
            np.array_equal(X[0], self.env.positions) and np.array_equal(V[0], self.env.velocities)
        ):
            raise RuntimeError(
                "the recorded interval differs from the env's step: was the env stepped "
                "or reset outside the recorder?"
            )

    def recording(self) -> Recording:
        """The Recording of the steps so far (at least one)."""
        return self._rec.recording()


class RecordEpisode(gym.Wrapper[Any, Any, Any, Any]):
    """Write the episodes of a flock env as .npz recordings (viewable with `flock-opt view`).

    Args:
        env: A flock env (Flock-Metric-v0, Flock-Topological-v0, the PerAgent ids),
            possibly wrapped.
        folder: Directory of the recordings (created).
        name_prefix: Files are `<folder>/<name_prefix>-<episode index>.npz`.
        episode_trigger: Which episodes to record, a function of the episode index
            (from 0); default every episode.
        every: Record every this many frames (a divisor of sample_every; default
            every step, 1 every frame).
        html: Also write the viewer page beside each recording.

    Attributes:
        paths: The files written so far.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        folder: str | os.PathLike[str],
        *,
        name_prefix: str = "episode",
        episode_trigger: Any = None,
        every: int | None = None,
        html: bool = False,
    ) -> None:
        super().__init__(env)
        _flock_env(env)
        self.folder = Path(folder)
        self.name_prefix = name_prefix
        self.episode_trigger = episode_trigger or (lambda _k: True)
        self.every = every
        self.html = bool(html)
        self.paths: list[Path] = []
        self._episode: EnvEpisode | None = None
        self._index = -1

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the env; an unfinished recorded episode is written first."""
        self._flush()
        out = self.env.reset(**kwargs)
        self._index += 1
        if self.episode_trigger(self._index):
            seed = kwargs.get("seed")
            self._episode = EnvEpisode(_flock_env(self.env), seed=seed, every=self.every)
        return out

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the env and record the step; write the file when the episode ends."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self._episode is not None:
            self._episode.step(action)
            if terminated or truncated:
                self._flush()
        return obs, reward, terminated, truncated, info

    def _flush(self) -> None:
        if self._episode is None or self._episode.steps == 0:
            self._episode = None
            return
        rec = self._episode.recording()
        self._episode = None
        path = rec.save(self.folder / f"{self.name_prefix}-{self._index}.npz")
        self.paths.append(path)
        if self.html:
            from flock_env.viewer import write_page

            write_page(rec, path.with_suffix(".html"))

    def close(self) -> None:
        """Write an unfinished episode, then close the env."""
        self._flush()
        super().close()
