"""flock_env._grid: the grid k-NN equals the all-pairs search and a stable sort."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from flock_env import _grid

FloatArray = npt.NDArray[np.float64]


def _sorted_neighbours(X: FloatArray, k: int) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Brute force: distances (B, N, k) and indices by a stable sort, ties by index."""
    D = np.linalg.norm(X[:, :, None, :] - X[:, None, :, :], axis=-1)
    idx = np.arange(X.shape[1])
    D[:, idx, idx] = np.inf
    order = np.argsort(D, axis=-1, kind="stable")[..., :k]
    return np.take_along_axis(D, order, axis=-1), order


def _flocks(N: int, seed: int, density: float = 0.54, B: int = 3) -> FloatArray:
    rng = np.random.default_rng(seed)
    side = (N / density) ** (1.0 / 3.0)
    return rng.uniform(-side / 2, side / 2, size=(B, N, 3)) + rng.normal(size=(B, 1, 3))


@pytest.mark.parametrize("use_grid", [0, 1, -1], ids=["all_pairs", "grid", "auto"])
@pytest.mark.parametrize("N", [2, 7, 60, 450])
@pytest.mark.parametrize("k", [1, 6, 11])
def test_knn_equals_stable_sort(use_grid: int, N: int, k: int) -> None:
    if k > N - 1:
        k = N - 1
    X = _flocks(N, seed=N * 100 + k)
    dist, idx = _grid.knn(X, k, use_grid=use_grid)
    d_ref, i_ref = _sorted_neighbours(X, k)
    np.testing.assert_array_equal(idx, i_ref)
    np.testing.assert_allclose(dist, d_ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("use_grid", [0, 1])
def test_knn_degenerate_states(use_grid: int) -> None:
    """Coincident agents (ties), an isolated agent far away, a flat flock."""
    X = _flocks(300, seed=5)
    X[0, 10:14] = X[0, 3]  # five agents at one point: ties broken by index
    X[1, 0] += np.array([500.0, -300.0, 80.0])  # isolated
    X[2, :, 2] = 0.25  # all in one plane: ties in z, a thin grid
    X[2, 40] = X[2, 41]
    for k in (1, 6):
        dist, idx = _grid.knn(X, k, use_grid=use_grid)
        d_ref, i_ref = _sorted_neighbours(X, k)
        np.testing.assert_array_equal(idx, i_ref)
        np.testing.assert_allclose(dist, d_ref, rtol=0, atol=1e-12)


def test_knn_bad_input() -> None:
    X = _flocks(10, seed=1)
    with pytest.raises(ValueError, match="k must be"):
        _grid.knn(X, 10)
    with pytest.raises(ValueError, match="shape"):
        _grid.knn(X[0], 3)
    X[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        _grid.knn(X, 3)
