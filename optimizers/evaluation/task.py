"""A batch of B independent flocks to observe (`BatchTask`) and what came of it (`BatchOutcome`).

`simulate_batch` is the one function every backend calls, in this process, in
a worker process or as a Ray task; cutting a task into chunks (`split`)
changes no per-flock number.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from flock_env.params import FlockParams

__all__ = ["BatchOutcome", "BatchTask", "simulate_batch"]


@dataclass(frozen=True)
class BatchTask:
    """B independent flock observations to simulate.

    Attributes:
        params: Model parameters (MetricParams or TopologicalParams).
        J: Interaction weights, float64 (B, K) or per agent (B, N, K).
        state: Initial state: (X, V) for the metric model, (X, V, r0) for the
            topological one; X, V float64 (B, N, 3) in m and m per frame, r0 (B, N) in m.
        n_max: Largest neighbour rank n of gamma(n).
        border: Border method of gamma ("none", "sphere", "hanisch").
        keep_state: If True, the outcome keeps the final X, V (for maps).
        stop_at_event: If True, each flock stops at the end of the interval of
            its first collision or breaking-up, as an env episode ends
            (`flock_env.observation.sample_intervals`); False flies the whole
            observation.
    """

    params: FlockParams
    J: npt.NDArray[np.float64]
    state: tuple[npt.NDArray[np.float64], ...]
    n_max: int = 10
    border: str = "none"
    keep_state: bool = False
    stop_at_event: bool = False

    @property
    def n_flocks(self) -> int:
        """B, the number of flocks of the task."""
        return int(self.J.shape[0])

    def split(self, n_chunks: int) -> list[BatchTask]:
        """Cut the task into at most `n_chunks` contiguous, non-empty chunks of flocks.

        Args:
            n_chunks: Wanted number of chunks (>= 1).

        Returns:
            Tasks whose flocks, concatenated in order, are this task's flocks.
        """
        n = max(1, min(int(n_chunks), self.n_flocks))
        bounds = np.linspace(0, self.n_flocks, n + 1).round().astype(int)
        return [
            dataclasses.replace(
                self,
                J=self.J[lo:hi],
                state=tuple(s[lo:hi] for s in self.state),
            )
            for lo, hi in itertools.pairwise(int(b) for b in bounds)
            if hi > lo
        ]


@dataclass(frozen=True)
class BatchOutcome:
    """What one observation of each of B flocks gave (a subset of `Observation`).

    Attributes:
        gamma: gamma(n) of each flock, nanmean over samples, float (B, n_max);
            NaN where every sample was dropped.
        collided: True where the flock collided during the observation, bool (B,).
        broke_up: True where the flock broke up during the observation, bool (B,).
        collision_frame: First collision frame, -1 if none, int (B,).
        breakup_frame: First breaking-up frame, -1 if none, int (B,).
        min_nn: Smallest nearest-neighbour distance of the observation in m, (B,).
        dropped: Dropped samples per n, int (B, n_max).
        X: Final positions in m (B, N, 3), or None unless the task kept them.
        V: Final velocities in m per frame (B, N, 3), or None.
    """

    gamma: npt.NDArray[np.float64]
    collided: npt.NDArray[np.bool_]
    broke_up: npt.NDArray[np.bool_]
    collision_frame: npt.NDArray[np.int64]
    breakup_frame: npt.NDArray[np.int64]
    min_nn: npt.NDArray[np.float64]
    dropped: npt.NDArray[np.int64]
    X: npt.NDArray[np.float64] | None = None
    V: npt.NDArray[np.float64] | None = None

    @staticmethod
    def from_observation(obs: Any, keep_state: bool) -> BatchOutcome:
        """The outcome of a `flock_env.observation.Observation` of B flocks (states if kept)."""
        return BatchOutcome(
            gamma=np.asarray(obs.gamma, dtype=np.float64),
            collided=np.asarray(obs.collided, dtype=bool),
            broke_up=np.asarray(obs.broke_up, dtype=bool),
            collision_frame=np.asarray(obs.collision_frame, dtype=np.int64),
            breakup_frame=np.asarray(obs.breakup_frame, dtype=np.int64),
            min_nn=np.asarray(obs.min_nn, dtype=np.float64),
            dropped=np.asarray(obs.dropped, dtype=np.int64),
            X=np.asarray(obs.X) if keep_state else None,
            V=np.asarray(obs.V) if keep_state else None,
        )

    @staticmethod
    def concatenate(parts: list[BatchOutcome]) -> BatchOutcome:
        """Join outcomes of consecutive chunks along the flock axis.

        Args:
            parts: Outcomes in flock order (at least one).

        Returns:
            One outcome over all their flocks.
        """
        if len(parts) == 1:
            return parts[0]
        fields: dict[str, Any] = {}
        for f in dataclasses.fields(BatchOutcome):
            values = [getattr(p, f.name) for p in parts]
            fields[f.name] = None if values[0] is None else np.concatenate(values, axis=0)
        return BatchOutcome(**fields)


def simulate_batch(task: BatchTask) -> BatchOutcome:
    """Run one observation of every flock of `task` (a pure function of the task).

    Args:
        task: The flocks to simulate.

    Returns:
        Their outcomes, flock b of the outcome being flock b of the task.
    """
    from flock_env.observation import run_observation

    obs = run_observation(
        task.params,
        task.J,
        task.n_flocks,
        # The initial state is given, so nothing random is left to draw; the seed
        # only satisfies the signature.
        0,
        n_max=task.n_max,
        border=task.border,
        state=task.state,
        stop_at_event=task.stop_at_event,
    )
    return BatchOutcome.from_observation(obs, task.keep_state)
