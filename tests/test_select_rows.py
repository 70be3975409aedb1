"""flock_env._grid.select_rows and the measurements' k-NN above 6 ranks equal the pair chain.

`select_rows` is `select_keys` for any number of ranks (gamma(n) up to n_max =
25 in `reproduce`): the same int32 keys, one vectorised pass per rank. It must
give the neighbours, their order and their squared distances of the
(distance, index) chain (`_grid.insert_chain`, through `_measure._chain`) bit
for bit, near-ties included (those agents are selected again exactly). And
`_measure._neighbours`, which uses it for k > `_grid.KEY_RANKS` (also on the
members alone, for sphere_only), must equal the chain there, and a brute-force
sort by (distance, index).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from flock_env import _grid, _measure
from tests.test_select_keys import _near_tie

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def _rows_and_chain(
    X: FloatArray, K: int, serve: IntArray | None = None
) -> tuple[int, FloatArray, FloatArray, FloatArray, FloatArray]:
    """(agents redone, topd, topj by `select_rows`, topd, topj by the chain) of the
    agents `serve` (default all) of one flock X (N, 3), for K ranks."""
    N = X.shape[0]
    serve = np.arange(N) if serve is None else serve
    m = len(serve)
    x, y, z = (np.ascontiguousarray(X[:, c]) for c in range(3))
    P = np.zeros((4, N))
    P[:3, :m] = X[serve].T
    P[3, :m] = serve
    keys = np.zeros((K + 1, N), dtype=np.int32)
    kcur = np.zeros(_grid.CHAIN_GROUP * N, dtype=np.int32)
    d1, j1 = np.full((K, N), 7.0), np.full((K, N), 7.0)
    redone = _grid.select_rows(x, y, z, P, m, K, keys, kcur, d1, j1)
    everyone = np.ones(N, dtype=np.bool_)
    d2, j2 = _measure._chain(x, y, z, K, everyone, False, 0.0, np.zeros(N, dtype=np.int64))
    return redone, d1[:, :m], j1[:, :m], d2[:, serve], j2[:, serve]


@pytest.mark.parametrize("N", [2, 9, 60, 150])
@pytest.mark.parametrize("K", [7, 12, 25])
def test_rows_equal_the_chain_on_random_states(N: int, K: int) -> None:
    """Also where K > N - 1: inf and index -1 beyond the last other agent in both."""
    X = np.random.default_rng(N * 100 + K).uniform(-4.0, 4.0, size=(N, 3))
    redone, d1, j1, d2, j2 = _rows_and_chain(X, K)
    assert redone < max(N // 4, 1)  # the keys decided (nearly) every agent
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(j1, j2)


def test_rows_equal_the_chain_with_exact_ties() -> None:
    """Integer coordinates (many equal distances) and coincident agents."""
    X = np.round(np.random.default_rng(3).uniform(-2.0, 2.0, size=(90, 3)))
    X[10:20] = X[0]
    _, d1, j1, d2, j2 = _rows_and_chain(X, 25)
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(j1, j2)


@pytest.mark.parametrize("rank", [0, 11, 24])
def test_rows_near_ties_are_selected_again_exactly(rank: int) -> None:
    """Inside the 25 (their order) and at the 25th rank (the set)."""
    X = _near_tie(64, rank, k=25)
    for serve in ([0], [5, 0, 9]):
        redone, d1, j1, d2, j2 = _rows_and_chain(X, 25, np.array(serve))
        assert redone >= 1
        np.testing.assert_array_equal(d1, d2)
        np.testing.assert_array_equal(j1, j2)
    redone, d1, j1, d2, j2 = _rows_and_chain(X, 25, np.array([63]))
    assert redone == 0  # no near-tie of its own: the keys hold
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(j1, j2)


def _neighbours(
    X: FloatArray, k: int, member: npt.NDArray[np.bool_], only_members: bool
) -> tuple[FloatArray, IntArray]:
    N = X.shape[0]
    nb_d2 = np.full((N, k), 7.0)
    nb_i = np.full((N, k), 7, dtype=np.int64)
    count = np.zeros(N, dtype=np.int64)
    _measure._neighbours(X, member, k, member, only_members, 0.0, nb_d2, nb_i, count)
    return nb_d2, nb_i


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("k", [7, 25])
def test_neighbours_of_the_members_equal_the_chain(seed: int, k: int) -> None:
    """sphere_only's search: the members among the members; the other rows empty.
    Seed 2 keeps fewer members than 25 + 1 (ranks beyond them are inf, -1)."""
    rng = np.random.default_rng(seed)
    N = 120
    X = rng.uniform(-3.0, 3.0, size=(N, 3))
    X[7] = X[40]  # a coincident pair
    member = rng.random(N) < (0.15 if seed == 2 else 0.6)
    nb_d2, nb_i = _neighbours(X, k, member, True)
    x, y, z = (np.ascontiguousarray(X[:, c]) for c in range(3))
    td, tj = _measure._chain(x, y, z, k, member, True, 0.0, np.zeros(N, np.int64))
    np.testing.assert_array_equal(nb_d2[member], td.T[member])
    np.testing.assert_array_equal(nb_i[member], tj.T[member].astype(np.int64))
    assert np.all(np.isin(nb_i[member], np.append(np.flatnonzero(member), -1)))
    assert np.all(nb_d2[~member] == np.inf) and np.all(nb_i[~member] == -1)
    if seed == 2 and k == 25:
        assert member.sum() <= k  # the case of the docstring is exercised
        assert np.all(nb_i[member][:, member.sum() - 1 :] == -1)


def test_neighbours_above_six_ranks_match_a_brute_force_sort() -> None:
    """An independent reference: every other agent sorted by (distance, index)."""
    rng = np.random.default_rng(9)
    X = rng.uniform(-3.0, 3.0, size=(80, 3))
    X[5] = X[6]
    k = 25
    nb_d2, nb_i = _neighbours(X, k, np.ones(80, dtype=np.bool_), False)
    for i in range(80):
        d2 = ((X - X[i]) ** 2).sum(axis=1)
        others = np.array([j for j in range(80) if j != i])
        order = others[np.lexsort((others, d2[others]))][:k]
        np.testing.assert_array_equal(nb_i[i], order)
        np.testing.assert_allclose(nb_d2[i], d2[order], rtol=1e-15, atol=0.0)
