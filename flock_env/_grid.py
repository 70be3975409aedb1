"""Uniform grids (cell lists) for large flocks in numba; private, shared with the measures.

All-pairs neighbour searches cost O(N^2) per frame. From `GRID_MIN_N` agents on,
the kernels (`flock_env._kernels`) and `knn_flock` bin the agents of a flock into a
uniform grid of cubic cells and search only the cells near each agent: O(N) per
frame at a fixed density. The results are those of the all-pairs search (the
same neighbours, in the same order, ties by the lower index), so the switch is
invisible except for the time.

A grid of one flock lives in three arrays (built by `build`):
    geom (7,) float64    origin x, y, z (m), cell side h (m), nx, ny, nz (cells per
                         axis); cell (cx, cy, cz) has the linear index
                         cx + nx (cy + ny cz), so the cells of one x-row are
                         consecutive
    start (C + 1,) int64 the agents of cell c are order[start[c]:start[c + 1]];
                         C <= max_cells(N)
    order (N,) int64     agent indices sorted by cell (a counting sort: stable, so
                         ascending index within a cell)

Entry points for other modules:
    knn_flock(P, k, d2, idx, use_grid)  compiled (call it from numba): the k nearest
                                        other agents of every agent of one flock
    knn(X, k)                           Python: B flocks, returns (dist, idx)
    select_keys, key_chain, decode_keys compiled: the k-NN selection by int32 keys
                                        of the topological kernel (all pairs, and
                                        its grid blocks) and of the measurements
                                        (all pairs, up to 6 ranks)
    insert_chain, sq_dist               compiled: the (distance, index) chain, and
                                        the one squared distance of every k-NN
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.extending import intrinsic

#: From this many agents on, neighbour searches use the grid (below, all pairs).
#: Near the measured crossing point of the two (docs/MODEL.md, "Kernels").
GRID_MIN_N = 400

#: Agents per cell of the k-NN grid, per 6 neighbours, counted over the bounding box
#: (about twice as many inside a ball-shaped flock); measured best of 0.35-10.
_KNN_PER_CELL = 0.6
#: At most this many cells per agent (bounds the memory of sparse or elongated flocks).
_CELLS_PER_AGENT = 4


@njit(inline="always")
def sq_dist(ax: float, ay: float, az: float, bx: float, by: float, bz: float) -> float:
    """|a - b|^2 (m^2), in this one order of operations.

    Every k-NN of the package (the topological kernel's selections, the grid
    search, the measurements' all-pairs search) computes its squared distances
    here, so that they agree bit for bit: the key selection of
    `flock_env._kernels` recomputes the distances of its neighbours and must get
    the values of the pass that ranked them.
    """
    dx = ax - bx
    dy = ay - by
    dz = az - bz
    return dx * dx + dy * dy + dz * dz


@njit(cache=True)
def max_cells(N: int) -> int:
    """The largest number of cells `build` uses for N agents (size start as C + 1)."""
    return _CELLS_PER_AGENT * N + 27


@njit(inline="always")
def _axis_cell(v: float, o: float, h: float, n: int) -> int:
    c = math.floor((v - o) / h)
    return min(max(c, 0), n - 1)


@njit(cache=True)
def build(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    h: float,
    geom: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
) -> None:
    """Bin the N agents at (x, y, z) (each (N,), m) into cells of side >= h (m).

    The side grows (x 1.5 at a time) while more than max_cells(N) cells would be
    needed (an isolated agent far away, or a very flat flock). Writes geom (7,),
    start (>= C + 1,) and order (N,); see the module docstring.
    """
    N = x.shape[0]
    lo = np.array([x[0], y[0], z[0]])
    hi = lo.copy()
    for i in range(1, N):
        lo[0] = min(lo[0], x[i])
        lo[1] = min(lo[1], y[i])
        lo[2] = min(lo[2], z[i])
        hi[0] = max(hi[0], x[i])
        hi[1] = max(hi[1], y[i])
        hi[2] = max(hi[2], z[i])
    side = h if h > 0.0 else 1.0
    dims = np.empty(3, dtype=np.int64)
    while True:
        total = 1
        for a in range(3):
            dims[a] = max(1, math.floor((hi[a] - lo[a]) / side) + 1)
            total *= dims[a]
        if total <= max_cells(N):
            break
        side *= 1.5
    nx, ny, nz = dims[0], dims[1], dims[2]
    C = nx * ny * nz
    geom[0] = lo[0]
    geom[1] = lo[1]
    geom[2] = lo[2]
    geom[3] = side
    geom[4] = nx
    geom[5] = ny
    geom[6] = nz
    cell = np.empty(N, dtype=np.int64)
    start[: C + 1] = 0
    for i in range(N):
        cx = _axis_cell(x[i], lo[0], side, nx)
        cy = _axis_cell(y[i], lo[1], side, ny)
        cz = _axis_cell(z[i], lo[2], side, nz)
        c = cx + nx * (cy + ny * cz)
        cell[i] = c
        start[c + 1] += 1
    for c in range(C):
        start[c + 1] += start[c]
    fill = start[:C].copy()
    for i in range(N):  # ascending i: stable within a cell
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1


@njit(inline="always")
def cell_coords(
    xi: float, yi: float, zi: float, geom: np.ndarray
) -> tuple[int, int, int, int, int, int]:
    """(cx, cy, cz, nx, ny, nz): the cell of the point (xi, yi, zi) m and the grid's dims."""
    h = geom[3]
    nx = int(geom[4])
    ny = int(geom[5])
    nz = int(geom[6])
    cx = _axis_cell(xi, geom[0], h, nx)
    cy = _axis_cell(yi, geom[1], h, ny)
    cz = _axis_cell(zi, geom[2], h, nz)
    return cx, cy, cz, nx, ny, nz


@njit(inline="always")
def free_span(v: float, c0: int, c1: int, n: int, o: float, h: float) -> tuple[float, bool]:
    """Along one axis, the margin around v of the visited cells c0 .. c1 (of n, side h m).

    Returns (distance in m from v to the nearest face with unvisited cells beyond
    it, inf if none; whether no face has).
    """
    free = np.inf
    if c0 > 0:
        free = v - (o + c0 * h)
    if c1 < n - 1:
        free = min(free, o + (c1 + 1) * h - v)
    return free, c0 <= 0 and c1 >= n - 1


@njit(inline="always")
def _free(v: float, c: int, s: int, n: int, o: float, h: float) -> tuple[float, bool]:
    """`free_span` of the cells c - s .. c + s."""
    return free_span(v, c - s, c + s, n, o, h)


@njit(inline="always")
def _insert(d: float, fj: float, k: int, topd: np.ndarray, topj: np.ndarray, ii: int) -> None:
    """Insert (d, index fj) into the sorted column ii of topd, topj (k, M), by (d, j).

    A quick rejection, then a branch-free chain of compare-exchanges (the element
    pushed down stays before its equals, as the order is by (distance, index)).
    """
    if d > topd[k - 1, ii] or (d == topd[k - 1, ii] and fj > topj[k - 1, ii]):
        return
    for p in range(k):
        t = topd[p, ii]
        tj = topj[p, ii]
        less = (d < t) | ((d == t) & (fj < tj))
        topd[p, ii] = d if less else t
        topj[p, ii] = fj if less else tj
        d = t if less else d
        fj = tj if less else fj


@njit(inline="always")
def knn_one(
    i: int,
    xi: float,
    yi: float,
    zi: float,
    qx: np.ndarray,
    qy: np.ndarray,
    qz: np.ndarray,
    geom: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    k: int,
    topd: np.ndarray,
    topj: np.ndarray,
    ii: int,
) -> None:
    """The k nearest others of agent i at (xi, yi, zi) m, by expanding shells of cells.

    qx, qy, qz (N,): the positions in m sorted by cell (qx[q] is agent order[q]),
    so that each row of cells is one contiguous run. Exact. Writes column ii of
    topd (k, M), the squared distances in m^2 ascending, and topj (k, M), the
    indices as floats, ordered by (distance, index).
    """
    N = qx.shape[0]
    for q in range(k):
        topd[q, ii] = np.inf
        topj[q, ii] = float(N)  # sorts after every real index
    h = geom[3]
    cx, cy, cz, nx, ny, nz = cell_coords(xi, yi, zi, geom)
    s = 0
    while True:
        # The cells at Chebyshev distance exactly s from (cx, cy, cz): whole rows
        # where |gy - cy| or |gz - cz| is s, else the two end cells of the row.
        for gz in range(max(cz - s, 0), min(cz + s, nz - 1) + 1):
            for gy in range(max(cy - s, 0), min(cy + s, ny - 1) + 1):
                base = nx * (gy + ny * gz)
                full_row = s == 0 or abs(gz - cz) == s or abs(gy - cy) == s
                for part in range(1 if full_row else 2):
                    if full_row:
                        g0 = max(cx - s, 0)
                        g1 = min(cx + s, nx - 1)
                    else:
                        g0 = cx - s if part == 0 else cx + s
                        g1 = g0
                        if g0 < 0 or g0 >= nx:
                            continue
                    for q in range(start[base + g0], start[base + g1 + 1]):
                        j = order[q]
                        if j == i:
                            continue
                        _insert(
                            sq_dist(qx[q], qy[q], qz[q], xi, yi, zi), float(j), k, topd, topj, ii
                        )
        # Every point outside the visited cube is farther than `free`.
        fx, ox = _free(xi, cx, s, nx, geom[0], h)
        fy, oy = _free(yi, cy, s, ny, geom[1], h)
        fz, oz = _free(zi, cz, s, nz, geom[2], h)
        if ox and oy and oz:
            break  # the cube covers the whole grid
        free = min(fx, fy, fz)
        # Stop when the k-th is strictly nearer than anything unvisited, so that a
        # tie with an unvisited point of lower index cannot be missed.
        if free > 0.0 and topd[k - 1, ii] < free * free:
            break
        s += 1


@njit(cache=True)
def sort_by_cell(v: np.ndarray, order: np.ndarray, out: np.ndarray) -> None:
    """out[q] = v[order[q]]: a per-agent array (N,) in the order of the cells."""
    for q in range(order.shape[0]):
        out[q] = v[order[q]]


@njit(cache=True)
def knn_cell_side(x: np.ndarray, y: np.ndarray, z: np.ndarray, k: int, per_cell: float) -> float:
    """Cell side in m for a k-NN grid: about per_cell x k / 6 agents per cell.

    per_cell has no default: an omitted argument is another numba type, and
    would compile another version (`_KNN_PER_CELL` is the k-NN grid's value).
    """
    N = x.shape[0]
    vol = max(x.max() - x.min(), 1e-9) * max(y.max() - y.min(), 1e-9)
    vol *= max(z.max() - z.min(), 1e-9)
    return (vol * per_cell * max(k, 1) / 6.0 / N) ** (1.0 / 3.0)


@njit(cache=True)
def knn_flock(P: np.ndarray, k: int, d2: np.ndarray, idx: np.ndarray, use_grid: int = -1) -> None:
    """The k nearest other points of every point of one flock (compiled; call from numba).

    Exact: the same neighbours as a stable sort of all distances, ordered by
    (distance, index), so ties go to the lower index.

    Args:
        P: (N, 3) float64 positions in m, N >= k + 1.
        k: Number of neighbours, 1 <= k <= N - 1.
        d2: (N, k) float64 output: squared distances in m^2, ascending per row.
        idx: (N, k) int64 output: the neighbours' indices into P.
        use_grid: 1 grid, 0 all pairs, -1 (default) the grid from GRID_MIN_N points.
    """
    N = P.shape[0]
    x = np.ascontiguousarray(P[:, 0])
    y = np.ascontiguousarray(P[:, 1])
    z = np.ascontiguousarray(P[:, 2])
    topd = np.empty((k, N))
    topj = np.empty((k, N))
    geom = np.empty(7)
    start = np.empty(max_cells(N) + 1, dtype=np.int64)
    order = np.empty(N, dtype=np.int64)
    if use_grid == 1 or (use_grid < 0 and N >= GRID_MIN_N):
        build(x, y, z, knn_cell_side(x, y, z, k, _KNN_PER_CELL), geom, start, order)
    else:
        build(x, y, z, np.inf, geom, start, order)  # one cell: all pairs
    qx = np.empty(N)
    qy = np.empty(N)
    qz = np.empty(N)
    sort_by_cell(x, order, qx)
    sort_by_cell(y, order, qy)
    sort_by_cell(z, order, qz)
    for i in range(N):
        knn_one(i, x[i], y[i], z[i], qx, qy, qz, geom, start, order, k, topd, topj, i)
        for q in range(k):
            d2[i, q] = topd[q, i]
            idx[i, q] = int(topj[q, i])


@njit(parallel=True, cache=True)
def _knn_batch(X: np.ndarray, k: int, d2: np.ndarray, idx: np.ndarray, use_grid: int) -> None:
    for b in prange(X.shape[0]):
        knn_flock(X[b], k, d2[b], idx[b], use_grid)


def knn(X: np.ndarray, k: int, use_grid: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """The k nearest other agents of every agent of B flocks.

    Args:
        X: (B, N, 3) positions in m.
        k: Number of neighbours, 1 <= k <= N - 1.
        use_grid: 1 grid, 0 all pairs, -1 (default) chosen from N (GRID_MIN_N).

    Returns:
        (dist (B, N, k) in m, ascending; idx (B, N, k) int64), ties by lower index.
    """
    Xa = np.ascontiguousarray(X, dtype=np.float64)
    if Xa.ndim != 3 or Xa.shape[2] != 3:
        raise ValueError(f"X must have shape (B, N, 3), got {Xa.shape}")
    B, N, _ = Xa.shape
    if not 1 <= int(k) <= N - 1:
        raise ValueError(f"k must be in [1, N - 1] = [1, {N - 1}], got {k!r}")
    if not np.all(np.isfinite(Xa)):
        raise ValueError("X must be finite")
    d2 = np.empty((B, N, int(k)))
    idx = np.empty((B, N, int(k)), dtype=np.int64)
    _knn_batch(Xa, int(k), d2, idx, int(use_grid))
    return np.sqrt(d2), idx


__all__ = ["GRID_MIN_N", "build", "knn", "knn_flock", "knn_one", "max_cells", "sort_by_cell"]


@intrinsic
def _key_of(typingctx, d, high, j):  # type: ignore[no-untyped-def]
    """The key of a pair: (the bits of f32(d), read as an int32, & high) | j.

    d is a squared distance (m^2), rounded to float32 to nearest. Rounding is
    monotone (a <= b gives f32(a) <= f32(b)), and non-negative floats order as
    their bits, so the bits of f32(r^2) order as the squared distances do
    except where two of them round together. 32-bit keys put 8 agents in an
    AVX2 register (16 with AVX-512) and their min and max are single
    instructions on every x86-64 with AVX2, where the int64 ones are not. The
    and and the or stay in 32-bit lanes here: numba types int32 & int32 as
    int64, so the same expression written in Python widens every key to 64
    bits and packs it back (three more instructions per 4 keys on AVX2).
    """
    if not (isinstance(d, types.Float) and high == types.int32 and j == types.int32):
        return None

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        bits = builder.bitcast(builder.fptrunc(args[0], ir.FloatType()), ir.IntType(32))
        return builder.or_(builder.and_(bits, args[1]), args[2])

    return types.int32(types.float64, types.int32, types.int32), codegen


#: Ranks of the compiled key selection (its chain unrolled into registers): the
#: n_c = 6 of the paper; the measurements' all-pairs k-NN uses it up to 6 ranks.
KEY_RANKS = 6
#: Candidates that `key_chain` pushes through the agents' keys in one pass (its
#: chain pass is written out for four: k1..k4).
CHAIN_GROUP = 4
#: Largest int32: the key of "no agent" (self, and empty ranks) in `select_keys`.
NO_KEY = np.int32(np.iinfo(np.int32).max)


@njit(inline="always")
def key_shift(N: int) -> int:
    """L: the low bits of a key that hold the index j, the least with N <= 2^L."""
    L = 1
    while (1 << L) < N:
        L += 1
    return L


@njit(inline="always")
def _pair_key(
    px: np.ndarray,
    py: np.ndarray,
    pz: np.ndarray,
    pi: np.ndarray,
    ii: int,
    xj: float,
    yj: float,
    zj: float,
    fj: float,
    jj: np.int32,
    high: np.int32,
) -> np.int32:
    """The key of agent ii and candidate j: `_key_at`, NO_KEY if j is ii.

    px, py, pz, pi as in `key_chain`; (xj, yj, zj): j's position (m), fj and jj
    its index as a float and as an int32.
    """
    key = _key_at(px, py, pz, ii, xj, yj, zj, jj, high)
    return NO_KEY if pi[ii] == fj else key


@njit(inline="always")
def _key_at(
    px: np.ndarray,
    py: np.ndarray,
    pz: np.ndarray,
    ii: int,
    xj: float,
    yj: float,
    zj: float,
    jj: np.int32,
    high: np.int32,
) -> np.int32:
    """`_key_of` the squared distance of agent ii and (xj, yj, zj), with index bits jj.

    The one key formula of `key_chain`, `key_rows` and `_decode_all`'s redo.
    """
    d = sq_dist(px[ii], py[ii], pz[ii], xj, yj, zj)
    return _key_of(d, high, jj)  # 32-bit lanes (numba widens int32 | int32)


@njit(inline="always")
def clear_keys(keys: np.ndarray, K: int, m: int) -> None:
    """NO_KEY into the K + 1 sorted keys of the agents ii < m (keys (K + 1, >= m))."""
    for k in range(K + 1):
        for ii in range(m):
            keys[k, ii] = NO_KEY


@njit(inline="always")
def key_chain(
    px: np.ndarray,
    py: np.ndarray,
    pz: np.ndarray,
    pi: np.ndarray,
    m: int,
    cx: np.ndarray,
    cy: np.ndarray,
    cz: np.ndarray,
    q0: int,
    q1: int,
    K: int,
    keys: np.ndarray,
    kcur: np.ndarray,
    L: int,
    label=None,
    aligned: bool = False,
) -> None:
    """Push the candidates q0..q1-1 through the K + 1 smallest keys of the agents ii < m.

    px, py, pz, pi: the agents' positions (m) and indices (as floats); cx, cy, cz:
    the candidates' positions (m), candidate q being agent label[q] (or q). The
    key of (i, j) is the bits of f32(r_ij^2) (`_key_of`) with the lowest L
    bits replaced by j; i itself gets NO_KEY. For CHAIN_GROUP (4) candidates
    at a time, branch-free loops over ii that vectorise: their keys of all
    agents into CHAIN_GROUP rows of kcur (>= CHAIN_GROUP * m,) int32 scratch,
    then one pass in which each agent's sorted keys (K + 1, >= m) int32 take
    the four keys by four chains of K + 1 compare-exchanges (each one min and
    one max), the second chain reading each level as the first left it; the
    rest of the candidates one at a time. The keys are distinct (NO_KEY
    aside), so the K + 1 smallest do not depend on the order of insertion.
    Separate loops for the keys and the chains: the compiler vectorises a
    loop by the width of its widest type, so in one loop with the float64
    distances the int32 chain ran 4 agents per AVX2 instruction; alone it
    runs 8 (with `decode_keys`, `select_keys` at N = 100 1.46x faster on Zen
    3, docs/PERFORMANCE.md, session 14). Four candidates per pass load and
    store the agents' keys once instead of four times. aligned: agent ii is
    candidate ii (pi[ii] == ii, no label, q0 = 0, q1 = m, every agent of the
    flock in order), so the keys need no self test per pair: the self key is
    set to NO_KEY after each row (with both and `_decode_all`'s narrower redo,
    the frame 1.12-1.27x faster at N = 100, docs/PERFORMANCE.md, session 15).
    """
    if kcur.shape[0] < CHAIN_GROUP * m:
        raise ValueError("key_chain: kcur needs CHAIN_GROUP * m entries")
    high = np.int32(~((1 << L) - 1))
    q = q0
    while q + CHAIN_GROUP <= q1:
        # CHAIN_GROUP candidates per pass: their keys of all agents into rows of kcur,
        # then one pass of the agents' keys through four chains at once.
        for r in range(CHAIN_GROUP):
            qq = q + r
            j = qq if label is None else label[qq]
            xj = cx[qq]
            yj = cy[qq]
            zj = cz[qq]
            fj = float(j)
            jj = np.int32(j)
            row = r * m
            if aligned:
                # Agent ii is candidate ii: no test per agent, the one self key after.
                for ii in range(m):
                    kcur[row + ii] = _key_at(px, py, pz, ii, xj, yj, zj, jj, high)
                kcur[row + qq] = NO_KEY
            else:
                for ii in range(m):
                    kcur[row + ii] = _pair_key(px, py, pz, pi, ii, xj, yj, zj, fj, jj, high)
        for ii in range(m):
            k1 = kcur[ii]
            k2 = kcur[m + ii]
            k3 = kcur[2 * m + ii]
            k4 = kcur[3 * m + ii]
            for k in range(K + 1):
                # Level k of the sorted keys after inserting k1, then k2, k3, k4: each
                # chain reads the level the one before it left (a, b, c).
                t = keys[k, ii]
                a = min(k1, t)
                k1 = max(k1, t)
                b = min(k2, a)
                k2 = max(k2, a)
                c = min(k3, b)
                k3 = max(k3, b)
                keys[k, ii] = min(k4, c)
                k4 = max(k4, c)
        q += CHAIN_GROUP
    rest = q
    for q in range(rest, q1):
        xj = cx[q]
        yj = cy[q]
        zj = cz[q]
        j = q if label is None else label[q]
        fj = float(j)
        jj = np.int32(j)
        for ii in range(m):
            kcur[ii] = _pair_key(px, py, pz, pi, ii, xj, yj, zj, fj, jj, high)
        for ii in range(m):
            key = kcur[ii]
            for k in range(K + 1):
                t = keys[k, ii]
                keys[k, ii] = min(key, t)
                key = max(key, t)


@njit(inline="always")
def decode_keys(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    px: np.ndarray,
    py: np.ndarray,
    pz: np.ndarray,
    keys: np.ndarray,
    m: int,
    K: int,
    L: int,
    topd: np.ndarray,
    topj: np.ndarray,
    col0: int,
    bad: np.ndarray,
) -> None:
    """The K nearest of the agents ii < m from their keys into columns col0 + ii of topd, topj.

    x, y, z (N,): the flock's positions (m); px, py, pz: the agents' (as in
    `key_chain`). bad[ii] (int32) = 1 where the keys cannot vouch for agent ii,
    else 0. The keys order as (distance, index) except between distances that
    share their top 31 - L bits and still differ (relative difference below
    about 2^(L - 23)). Where such a pair could change the set or the order of
    the K nearest (two consecutive keys of the K + 1 with equal top bits:
    different distances, or the K-th and the (K + 1)-th) the agent is bad and
    the caller selects it again exactly. topd is recomputed by `sq_dist` (as in
    the pass), inf and index -1 where there are fewer than K candidates
    (NO_KEY, which sorts last). Branch-free loops over ii, one per rank, that
    vectorise (an agent at a time, with an early exit, cost about a third of
    the selection at N = 100).
    """
    low = np.int32((1 << L) - 1)
    for ii in range(m):
        bad[ii] = 0
    for k in range(K):
        for ii in range(m):
            key = keys[k, ii]
            valid = key != NO_KEY
            j = (key & low) if valid else np.int32(0)
            d = sq_dist(px[ii], py[ii], pz[ii], x[j], y[j], z[j])  # as in the pass
            d = d if valid else np.inf
            if k > 0:
                # distances that differ but share their top bits
                tie = valid and d != topd[k - 1, col0 + ii] and (key >> L) == (keys[k - 1, ii] >> L)
                bad[ii] |= np.int32(tie)
            topd[k, col0 + ii] = d
            topj[k, col0 + ii] = float(j) if valid else -1.0
    for ii in range(m):
        # the K-th and the next tie
        nxt = keys[K, ii]
        tie = nxt != NO_KEY and (nxt >> L) == (keys[K - 1, ii] >> L)
        bad[ii] |= np.int32(tie)


@njit(inline="always")
def select_keys(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    P: np.ndarray,
    m: int,
    K: int,
    keys: np.ndarray,
    kcur: np.ndarray,
    topd: np.ndarray,
    topj: np.ndarray,
) -> int:
    """The K nearest others of the agents gathered in P, by int32 keys; returns the agents redone.

    P (>= 4, N): rows x, y, z (m) and the index (as a float) of the m agents to
    serve; x, y, z (N,): the flock's positions (m). topd[k, ii], topj[k, ii] =
    the k-th smallest |X_j - X_i|^2 (m^2) over j != i for i = P[3, ii],
    ascending, and its index j (as a float), ordered by (distance, index) as a
    stable sort would; inf and -1 where there are fewer than K others (the
    results of the (distance, index) chains, `_kernels._select_unrolled` and
    `insert_chain`, bit for bit).

    One `key_chain` over all j, so that each compare-exchange of the chain is
    one min and one max (8 agents per AVX2 instruction); keys (K + 1, >= m)
    and kcur (>= CHAIN_GROUP * m,) int32 scratch. K must be known when compiling (a constant
    such as KEY_RANKS), so that the chain is unrolled into registers;
    `select_rows` takes any K. Where `decode_keys` cannot vouch for an agent,
    that agent alone is selected again, exactly, by `_insert` over all j. So
    the neighbours, their order and topd are always those of
    `_select_unrolled`.
    """
    L = key_shift(x.shape[0])
    clear_keys(keys, K, m)
    N = x.shape[0]
    aligned = m == N  # every agent, in order (the synchronous frame and the measurements)
    for ii in range(m):
        aligned = aligned and P[3, ii] == float(ii)
    key_chain(P[0], P[1], P[2], P[3], m, x, y, z, 0, N, K, keys, kcur, L, None, aligned)
    return _decode_all(x, y, z, P, m, K, keys, kcur, topd, topj, L)


@njit(inline="always")
def select_rows(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    P: np.ndarray,
    m: int,
    K: int,
    keys: np.ndarray,
    kcur: np.ndarray,
    topd: np.ndarray,
    topj: np.ndarray,
) -> int:
    """`select_keys` for any K: `key_rows`, one vectorised pass per rank.

    kcur (>= m,) int32 scratch. The same results bit for bit; for the
    measurements' gamma(n) up to n_max (25 in `reproduce`).
    """
    L = key_shift(x.shape[0])
    clear_keys(keys, K, m)
    key_rows(P[0], P[1], P[2], P[3], m, x, y, z, 0, x.shape[0], K, keys, kcur, L)
    return _decode_all(x, y, z, P, m, K, keys, kcur, topd, topj, L)


@njit(inline="always")
def _decode_all(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    P: np.ndarray,
    m: int,
    K: int,
    keys: np.ndarray,
    bad: np.ndarray,
    topd: np.ndarray,
    topj: np.ndarray,
    L: int,
) -> int:
    """`decode_keys` of the m agents of P; an agent it cannot vouch for is redone by `_insert`.

    bad (>= m,) int32 scratch (the chain's kcur, free by then). Returns the
    number of agents redone.

    The redo only inserts the candidates whose key has top bits (above the L
    index bits) at most those of the agent's (K + 1)-th key, keys[K]: rounding
    to float32 and dropping low bits are monotone, so a candidate with higher
    top bits is strictly farther than each of the K + 1 candidates of the keys
    and cannot be among the K nearest. The others, typically K + 1 to a few
    more, go through the exact (distance, index) `_insert`. The same result as
    inserting every candidate. At N = 100 it cuts the cost of a redo about
    tenfold, and flocks that have collided (near-coincident agents, whose keys
    tie) redo a few agents per frame (docs/PERFORMANCE.md, session 15).
    """
    px = P[0]
    py = P[1]
    pz = P[2]
    pi = P[3]
    N = x.shape[0]
    decode_keys(x, y, z, px, py, pz, keys, m, K, L, topd, topj, 0, bad)
    high = np.int32(~((1 << L) - 1))
    zero = np.int32(0)
    redone = 0
    for ii in range(m):
        if bad[ii] == 0:
            continue
        redone += 1
        i = int(pi[ii])
        top = keys[K, ii] >> L  # NO_KEY (fewer than K + 1 candidates): every candidate
        for k in range(K):
            topd[k, ii] = np.inf
            topj[k, ii] = -1.0
        for j in range(N):
            if j != i:
                if (_key_at(px, py, pz, ii, x[j], y[j], z[j], zero, high) >> L) <= top:
                    d = sq_dist(px[ii], py[ii], pz[ii], x[j], y[j], z[j])  # as in the pass
                    _insert(d, float(j), K, topd, topj, ii)
    return redone


@njit(inline="always")
def key_rows(
    px: np.ndarray,
    py: np.ndarray,
    pz: np.ndarray,
    pi: np.ndarray,
    m: int,
    cx: np.ndarray,
    cy: np.ndarray,
    cz: np.ndarray,
    q0: int,
    q1: int,
    K: int,
    keys: np.ndarray,
    kcur: np.ndarray,
    L: int,
) -> None:
    """`key_chain` for any K: the same keys in the same K + 1 sorted rows, another loop order.

    kcur (>= m,) int32 scratch. For a K known only at run time, `key_chain`'s
    inner loop over the ranks is a serial chain of dependent min and max per
    agent; here each rank is one vectorised pass over the agents instead (the
    order of `insert_chain`): for each candidate, its keys of all agents into
    kcur, then per rank k one min and one max of keys[k] and kcur, 8 agents per
    AVX2 instruction.
    """
    high = np.int32(~((1 << L) - 1))
    for q in range(q0, q1):
        xj = cx[q]
        yj = cy[q]
        zj = cz[q]
        fj = float(q)
        jj = np.int32(q)
        for ii in range(m):
            kcur[ii] = _pair_key(px, py, pz, pi, ii, xj, yj, zj, fj, jj, high)
        for k in range(K + 1):
            kk = keys[k]
            for ii in range(m):
                t = kk[ii]
                c = kcur[ii]
                kk[ii] = min(c, t)
                kcur[ii] = max(c, t)


@njit(inline="always")
def insert_chain(
    topd: np.ndarray, topj: np.ndarray, dcur: np.ndarray, ccur: np.ndarray, m: int, K: int
) -> None:
    """Insert one candidate per row into the rows' sorted neighbour lists.

    For every row i < m, the candidate (dcur[i], ccur[i]) (a squared distance in
    m^2 and its agent index as a float) enters the ascending list topd[:K, i],
    topj[:K, i] by a chain of K compare-exchanges, ordered by (distance, index)
    as a stable sort would; dcur and ccur are overwritten (scratch). One
    vectorised pass over i per rank k: the selection of the topological kernel's
    generic path and of the measurements' all-pairs k-NN.
    """
    for k in range(K):
        tk = topd[k]
        jk = topj[k]
        for i in range(m):
            t = tk[i]
            tj = jk[i]
            d = dcur[i]
            c = ccur[i]
            less = (d < t) | ((d == t) & (c < tj))
            tk[i] = d if less else t
            jk[i] = c if less else tj
            dcur[i] = t if less else d
            ccur[i] = tj if less else c
