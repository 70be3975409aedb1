"""The candidates x trials batch, written once: trial states and candidate-major tiling.

Trial t of every candidate starts from `trial_states(params, seeds)[t]`, the
state `initial_state(params, 1, np.random.default_rng(seeds[t]))` that the
env's `reset(seed=seeds[t])` draws (gymnasium seeds `np_random` with
`Generator(PCG64(SeedSequence(seed)))`, which is `default_rng(seed)`). Flock
b = i * m + t of a batch is candidate i on trial t (m trials); every flock is
simulated independently, so a batch may be cut into chunks anywhere.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from flock_env.params import FlockParams
from optimizers.common.validation import is_int

__all__ = ["tile_trials", "trial_states"]

Array = npt.NDArray[np.float64]


def trial_states(params: FlockParams, seeds: Sequence[int]) -> tuple[Array, ...]:
    """The initial states of the trials, one flock per seed.

    Args:
        params: Model parameters.
        seeds: Trial seeds (non-negative integers).

    Returns:
        (X, V) or (X, V, r0) with leading dimension len(seeds): X (m, N, 3) in m,
        V (m, N, 3) in m per frame, r0 (m, N) in m (topological model).

    Raises:
        ValueError: On a seed that is not a non-negative integer.
    """
    from flock_env.dynamics import initial_state

    parts = []
    for s in seeds:
        if not is_int(s) or s < 0:
            raise ValueError(f"trial seeds must be non-negative integers, got {s!r}")
        parts.append(initial_state(params, 1, np.random.default_rng(int(s))))
    return tuple(np.concatenate(arrs, axis=0) for arrs in zip(*parts, strict=True))


def tile_trials(J: npt.ArrayLike, state: tuple[Array, ...]) -> tuple[Array, tuple[Array, ...]]:
    """Every candidate on every trial, candidate-major: flock b = i * m + t.

    Args:
        J: (n, K) or (n, N, K) weights of n candidates.
        state: The m trials' states (`trial_states`), leading dimension m.

    Returns:
        (weights (n m, ...) C-contiguous, states with leading dimension n m).
    """
    W = np.asarray(J, dtype=np.float64)
    n, m = W.shape[0], state[0].shape[0]
    tiled = tuple(np.tile(s, (n,) + (1,) * (s.ndim - 1)) for s in state)
    return np.ascontiguousarray(np.repeat(W, m, axis=0)), tiled
