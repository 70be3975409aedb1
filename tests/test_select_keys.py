"""flock_env._kernels: the topological selection by int32 keys equals the pair chain.

`_grid.select_keys` must give the neighbours, their order and their squared
distances of `_select_unrolled` bit for bit. Where its keys cannot vouch for an
agent (near-ties: distances that differ but share their keys' top bits) it
selects that agent again exactly, and counts it. Both are called here
directly, on the same gathered block.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from flock_env import _grid, _kernels, dynamics
from flock_env.dynamics import simulate
from flock_env.params import TopologicalParams
from tests.reference import reference_topological_step, unit

FloatArray = npt.NDArray[np.float64]
K = _kernels.UNROLLED_NC


def _both(
    X: FloatArray, serve: npt.NDArray[np.int64] | None = None
) -> tuple[int, FloatArray, FloatArray, FloatArray, FloatArray]:
    """(agents redone, topd, topj by keys, topd, topj by the chain) of the agents `serve`
    (default all) of one flock X (N, 3), gathered into one block as a frame does."""
    N = X.shape[0]
    serve = np.arange(N) if serve is None else serve
    m = len(serve)
    x, y, z = (np.ascontiguousarray(X[:, c]) for c in range(3))
    P = np.zeros((19, N))
    P[:3, :m] = X[serve].T
    P[3, :m] = serve
    keys = np.zeros((K + 1, N), dtype=np.int32)
    d1, j1 = np.full((K, N), 7.0), np.full((K, N), 7.0)
    d2, j2 = np.full((K, N), 7.0), np.full((K, N), 7.0)
    kcur = np.zeros(_grid.CHAIN_GROUP * N, dtype=np.int32)
    redone = _grid.select_keys(x, y, z, P, m, K, keys, kcur, d1, j1)
    _kernels._select_unrolled(x, y, z, P, m, K, d2, j2)
    return redone, d1[:, :m], j1[:, :m], d2[:, :m], j2[:, :m]


@pytest.mark.parametrize("N", [2, 5, 7, 60, 399])
@pytest.mark.parametrize("seed", [0, 1])
def test_keys_equal_the_chain_on_random_states(N: int, seed: int) -> None:
    X = np.random.default_rng(seed * 1000 + N).uniform(-4.0, 4.0, size=(N, 3))
    redone, d1, j1, d2, j2 = _both(X)
    assert redone < N  # the keys decided (nearly) every agent
    np.testing.assert_array_equal(d1, d2)  # inf and -1 where fewer than K others
    np.testing.assert_array_equal(j1, j2)


def test_keys_equal_the_chain_with_exact_ties() -> None:
    """Coincident and equidistant agents: exact ties go to the lower index in both."""
    X = np.random.default_rng(5).uniform(-3.0, 3.0, size=(40, 3))
    X[3] = X[2]
    X[9:14] = X[20]
    X[30:36] = X[0] + np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0],
                                [0, 0, 1.0], [0, 0, -1.0]])  # fmt: skip
    _, d1, j1, d2, j2 = _both(X)
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(j1, j2)


def _near_tie(N: int, rank: int, k: int = K) -> FloatArray:
    """Agent 0 at the origin; on the x axis its neighbours at ranks 0..k, where the
    ones at ranks `rank` and `rank` + 1 have squared distances that differ but whose
    keys share their top bits, the nearer of the two at the higher index."""
    L = int(np.ceil(np.log2(N)))
    X = np.zeros((N, 3))
    X[1:, 1] = 50.0 + np.arange(N - 1)  # the rest far away
    r = 1.0 + 0.1 * np.arange(k + 1)
    ra = r[rank]
    rb = ra
    bits = lambda v: int(np.float32(v * v).view(np.int32))  # noqa: E731  (`_grid._key_of`)
    while True:  # the next double whose square differs in the low L bits only
        rb = np.nextafter(rb, np.inf)
        if rb * rb != ra * ra:
            break
    assert bits(rb) >> L == bits(ra) >> L
    order = [q for q in range(k + 1) if q not in (rank, rank + 1)]
    slots = {q: 1 + i for i, q in enumerate(order)}
    slots[rank] = len(order) + 2  # the nearer one at the higher index
    slots[rank + 1] = len(order) + 1
    dist = dict(enumerate(r))
    dist[rank] = ra
    dist[rank + 1] = rb
    for q, slot in slots.items():
        X[slot] = (dist[q], 0.0, 0.0)
    return X


@pytest.mark.parametrize("rank", [0, 2, K - 1])
def test_near_ties_are_selected_again_exactly(rank: int) -> None:
    """Inside the K (order) and at the K-th rank (the set): the keys cannot vouch,
    and the agent is selected again; the result is the chain's."""
    X = _near_tie(16, rank)
    for serve in ([0], [5, 0, 9]):
        redone, d1, j1, d2, j2 = _both(X, np.array(serve))
        assert redone >= 1
        np.testing.assert_array_equal(d1, d2)
        np.testing.assert_array_equal(j1, j2)
    # Another agent, without a near-tie of its own: the keys hold.
    redone, d1, j1, d2, j2 = _both(X, np.array([15]))
    assert redone == 0
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(j1, j2)


@pytest.mark.parametrize("rank", [0, 2, K - 1])
def test_near_ties_with_every_agent_served(rank: int) -> None:
    """Every agent, in order (the chain's pass without a self test per pair, the self
    key set after) and permuted (the test per pair): the chain's result, agent 0 redone."""
    X = _near_tie(16, rank)
    for serve in (np.arange(16), np.random.default_rng(rank).permutation(16)):
        redone, d1, j1, d2, j2 = _both(X, serve)
        assert redone >= 1
        np.testing.assert_array_equal(d1, d2)
        np.testing.assert_array_equal(j1, j2)


def test_a_short_scratch_row_is_refused() -> None:
    """kcur holds CHAIN_GROUP rows of keys: a shorter one is an error, not a write past it."""
    N = 12
    X = np.random.default_rng(2).uniform(-1.0, 1.0, size=(N, 3))
    x, y, z = (np.ascontiguousarray(X[:, c]) for c in range(3))
    P = np.zeros((19, N))
    P[:3] = X.T
    P[3] = np.arange(N)
    keys = np.zeros((K + 1, N), dtype=np.int32)
    topd, topj = np.zeros((K, N)), np.zeros((K, N))
    with pytest.raises(ValueError, match="kcur"):
        _grid.select_keys(x, y, z, P, N, K, keys, np.zeros(N, dtype=np.int32), topd, topj)


def test_collided_flocks_equal_the_chain() -> None:
    """States of the faithful reading after 400 frames: near-coincident agents, whose
    keys tie, so that many agents are redone (by the pass over the candidates whose top
    bits can still make the K nearest); the result is the chain's for every agent."""
    tp = TopologicalParams(n_agents=60)
    rng = np.random.default_rng(0)
    X, V, r0 = dynamics.initial_state(tp, 4, rng)
    J = rng.uniform(0.0, 1.0, (4, 4))
    final = simulate(X, V, J, tp, 400, r0).X
    total = 0
    for b in range(4):
        for serve in (None, np.arange(1, 60, 2)):
            redone, d1, j1, d2, j2 = _both(final[b], serve)
            total += redone
            np.testing.assert_array_equal(d1, d2)
            np.testing.assert_array_equal(j1, j2)
    assert total >= 10  # the redo was exercised


def test_frame_with_a_near_tie_at_the_kth_rank_takes_the_true_neighbours() -> None:
    """Through the kernel: the 6th neighbour is the nearer of the near-tied pair."""
    N = 16
    X = _near_tie(N, K - 1)[None]
    rng = np.random.default_rng(3)
    V = unit(rng.normal(size=(1, N, 3))) * 0.05
    tp = TopologicalParams(n_agents=N)
    r0 = np.full((1, N), 0.1)
    J = np.array([[0.0, 1.0, 0.0, 0.0]])  # alignment only: V_0 depends on the set T_0
    got = simulate(X, V, J, tp, 1, r0, search="pairs").V
    _, ref = reference_topological_step(X, V, J, r0, tp)
    np.testing.assert_allclose(got[0, 0], ref[0, 0], rtol=0, atol=1e-12)


# ---------------------------------------------------------------- the grid path


def _grid_of(X: FloatArray) -> tuple[FloatArray, ...]:
    """(x, y, z, geom, start, order): the key selection's grid of one flock X (N, 3)."""
    N = X.shape[0]
    x, y, z = (np.ascontiguousarray(X[:, c]) for c in range(3))
    geom = np.empty(7)
    start = np.empty(_grid.max_cells(N) + 1, dtype=np.int64)
    order = np.empty(N, dtype=np.int64)
    h = _grid.knn_cell_side(x, y, z, K, _kernels.KEYS_PER_CELL)
    _grid.build(x, y, z, h, geom, start, order)
    return x, y, z, geom, start, order


def _grid_both(
    X: FloatArray, serve: npt.NDArray[np.int64]
) -> tuple[int, FloatArray, FloatArray, FloatArray, FloatArray]:
    """(agents redone, topd, topj by `_select_grid_keys`, topd, topj by the all-pairs
    chain) of the agents `serve` (in that order) of one flock X (N, 3)."""
    N = X.shape[0]
    x, y, z, geom, start, order = _grid_of(X)
    Q = np.ascontiguousarray(X[order].T)
    P = np.zeros((19, N))
    m = len(serve)
    d1, j1 = np.full((K, N), 7.0), np.full((K, N), 7.0)
    ids = np.concatenate([[0, 0], serve]).astype(np.int64)  # served from lo = 2
    kcur = np.zeros(_grid.CHAIN_GROUP * _kernels._LANES, dtype=np.int32)
    redone = _kernels._select_grid_keys(
        x, y, z, ids, 2, 2 + m, K, geom, start, order, Q, P, d1, j1, kcur
    )
    _, _, _, d2, j2 = _both(X, serve)
    return redone, d1[:, :m], j1[:, :m], d2, j2


def _grid_flock(seed: int) -> FloatArray:
    """A ball of 700 agents at the paper's density, a denser clump, a few outliers."""
    rng = np.random.default_rng(seed)
    p = TopologicalParams(n_agents=700)
    X = dynamics.initial_state(p, 1, rng)[0][0]
    X[:60] = X[60] + rng.normal(scale=0.05, size=(60, 3))  # a clump
    X[690:] += rng.normal(scale=30.0, size=(10, 3))  # far outliers: few cell neighbours
    return X


@pytest.mark.parametrize("seed", [0, 1])
def test_grid_keys_equal_the_chain(seed: int) -> None:
    """Served in cell order (a frame of every agent), in cell order with gaps, and
    in a random order."""
    X = _grid_flock(seed)
    order = _grid_of(X)[5].astype(np.int64)
    rng = np.random.default_rng(seed)
    some = order[np.sort(rng.permutation(len(X))[:500])]  # in cell order, with gaps
    for serve in (order, some):
        redone, d1, j1, d2, j2 = _grid_both(X, serve)
        assert 0 < redone < len(serve) // 4  # the outliers are redone, most agents are not
        np.testing.assert_array_equal(d1, d2)
        np.testing.assert_array_equal(j1, j2)
    # A random order: blocks of one or two agents, searched by knn_one.
    _, d1, j1, d2, j2 = _grid_both(X, rng.permutation(len(X))[:300])
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(j1, j2)


def test_grid_keys_with_exact_ties_and_near_ties() -> None:
    """A lattice (every distance tied), coincident agents and a near-tie (agent 99's
    two nearest, the nearer at the higher index)."""
    g = np.arange(9, dtype=float) * 0.7
    X = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)  # 729 agents
    X[5] = X[17]
    X[100] = X[99] + np.array([np.nextafter(0.35, 1.0), 0.0, 0.0])
    X[101] = X[99] + np.array([0.35, 0.0, 0.0])
    redone, d1, j1, d2, j2 = _grid_both(X, _grid_of(X)[5].astype(np.int64))  # cell order
    assert redone > 0
    col = int(np.flatnonzero(_grid_of(X)[5] == 99)[0])  # agent 99's column
    assert j2[0, col] == 101 and j2[1, col] == 100
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(j1, j2)
