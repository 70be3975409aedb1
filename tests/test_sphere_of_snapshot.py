"""Border "sphere" from a snapshot's kept neighbours (`measures.gamma_sphere_of`), bit for bit.

The reference is `measures.gamma_profile(..., border="sphere")`, which searches
the neighbours again: both must give the same numbers to the last bit on
random, degenerate and large (grid-searched) flocks, and reproduce's
multi-border observation must give the same gamma whichever border the
kernel measured.
"""

from __future__ import annotations

import numpy as np
import pytest

from flock_env import MetricParams, TopologicalParams, measures
from flock_env.dynamics import initial_state
from optimizers.experiments.reproduce.observe import observe_batch


def _states(B: int, N: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(B, N, 3)) * np.array([3.0, 1.5, 0.8])
    V = rng.normal(size=(B, N, 3)) + np.array([1.0, 0.2, 0.0])
    return X, V


def _check(X: np.ndarray, V: np.ndarray, n_max: int) -> None:
    snap = measures.snapshot(X, V, n_max, "none", n_neighbours=n_max)
    got = measures.gamma_sphere_of(snap, X, V, n_max)
    want = measures.gamma_profile(X, V, n_max=n_max, border="sphere")
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize(("N", "n_max", "seed"), [(100, 25, 0), (37, 10, 1), (12, 11, 2)])
def test_random_flocks(N: int, n_max: int, seed: int) -> None:
    _check(*_states(6, N, seed), n_max)


def test_degenerate_flocks() -> None:
    X, V = _states(3, 20, 3)
    X[0, 5] = X[0, 6] = X[0, 7]  # coincident agents
    X[1, 3] = X[1, 4] + 30.0  # an isolated agent
    X[2, :] = X[2, :] * 1e-3  # a tight clump
    _check(X, V, 8)
    _check(*_states(4, 2, 4), 1)  # N = 2: one neighbour each, too few centres


def test_large_flock_on_the_grid() -> None:
    p = MetricParams(n_agents=1200)
    X, V = initial_state(p, 2, np.random.default_rng(5))
    _check(X, V, 6)


def test_too_few_kept_neighbours_is_refused() -> None:
    X, V = _states(2, 30, 6)
    snap = measures.snapshot(X, V, 5, "none", n_neighbours=4)
    with pytest.raises(ValueError, match="n_max = 5"):
        measures.gamma_sphere_of(snap, X, V, 5)


@pytest.mark.parametrize("model", ["metric", "topological"])
@pytest.mark.parametrize("n_max", [12, 2])  # kept neighbours, and a second search
def test_observation_is_the_same_whichever_border_the_kernel_measured(
    model: str, n_max: int
) -> None:
    short = {"n_agents": 40, "n_samples": 5, "sample_every": 5}
    p = MetricParams(**short) if model == "metric" else TopologicalParams(**short, r0_std=0.3)
    J = np.tile((0.19, 0.895, 1.0) if model == "metric" else (0.3, 0.9, 0.6, 0.2), (4, 1))
    state = initial_state(p, 4, np.random.default_rng(7))
    fused = observe_batch(p, J, state, n_max, ("none", "sphere", "sphere_only"))
    first = observe_batch(p, J, state, n_max, ("sphere", "none", "sphere_only"))
    for b in ("none", "sphere", "sphere_only"):
        np.testing.assert_array_equal(fused[0][b], first[0][b], err_msg=b)
