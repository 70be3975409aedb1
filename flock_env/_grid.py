"""Uniform grids (cell lists) for large flocks, in numba; private, shared with the measures.

All-pairs neighbour searches cost O(N^2) per frame. Above `GRID_MIN_N` agents the
kernels and `knn_flock` bin the agents of a flock into a uniform grid of cubic
cells and search only the cells near each agent, O(N) per frame at a fixed
density. The results are the same as the all-pairs search (the same neighbours,
in the same order, ties by the lower index), so the switch is invisible except
for the time.

Layout of a grid of one flock (built by `build_grid`):
    origin (3,)       m, the lower corner of the grid
    h                 m, the cell side
    dims (3,) int64   cells per axis (nx, ny, nz); cell (cx, cy, cz) has the linear
                      index cx + nx (cy + ny cz), so the cells of one x-row are
                      consecutive
    start (C + 1,)    agents of cell c are order[start[c]:start[c + 1]]
    order (N,) int64  agent indices sorted by cell (a counting sort: stable, so
                      ascending index within a cell)

Public entry points:
    knn_flock(P, k, d2, idx)   compiled; the k nearest others of every agent
    knn(X, k)                  Python; B flocks at once, returns (dist, idx)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

#: From this many agents on, neighbour searches use the grid (below, all pairs).
#: Measured crossing point of the two on this project's machine (docs/MODEL.md,
#: "Kernels"); both give the same results.
GRID_MIN_N = 400

#: Mean number of agents per cell the k-NN grid aims at (for k = 6).
_KNN_PER_CELL = 3.0
#: At most this many cells per agent (bounds the memory of sparse or elongated flocks).
_MAX_CELLS_PER_AGENT = 4


@njit(cache=True)
def bounds(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lower corner (3,), upper corner (3,)) in m of the box around the points P (N, 3)."""
    N = P.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for a in range(3):
        lo[a] = P[0, a]
        hi[a] = P[0, a]
    for i in range(1, N):
        for a in range(3):
            v = P[i, a]
            if v < lo[a]:
                lo[a] = v
            if v > hi[a]:
                hi[a] = v
    return lo, hi


@njit(cache=True)
def grid_shape(P: np.ndarray, h: float) -> tuple[np.ndarray, float, np.ndarray]:
    """(origin (3,) m, cell side m, dims (3,)) of a grid over the points P (N, 3).

    The cell side is at least h; it grows when more than _MAX_CELLS_PER_AGENT x N
    cells would be needed (an isolated agent far away, or a very flat flock).
    """
    N = P.shape[0]
    lo, hi = bounds(P)
    side = h if h > 0.0 else 1.0
    max_cells = _MAX_CELLS_PER_AGENT * N + 27
    dims = np.empty(3, dtype=np.int64)
    while True:
        total = 1
        for a in range(3):
            dims[a] = max(1, math.floor((hi[a] - lo[a]) / side) + 1)
            total *= dims[a]
        if total <= max_cells:
            break
        side *= 1.5
    return lo, side, dims


@njit(cache=True)
def build_grid(
    P: np.ndarray, origin: np.ndarray, h: float, dims: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bin the points P (N, 3) into the grid; returns (cell (N,), start (C+1,), order (N,))."""
    N = P.shape[0]
    C = dims[0] * dims[1] * dims[2]
    cell = np.empty(N, dtype=np.int64)
    counts = np.zeros(C + 1, dtype=np.int64)
    for i in range(N):
        c = _cell_of(P[i, 0], P[i, 1], P[i, 2], origin, h, dims)
        cell[i] = c
        counts[c + 1] += 1
    for c in range(C):
        counts[c + 1] += counts[c]
    start = counts.copy()
    fill = counts[:C].copy()
    order = np.empty(N, dtype=np.int64)
    for i in range(N):  # ascending i: stable within a cell
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    return cell, start, order


@njit(inline="always")
def _axis_cell(v: float, o: float, h: float, n: int) -> int:
    c = math.floor((v - o) / h)
    return min(max(c, 0), n - 1)


@njit(inline="always")
def _cell_of(x: float, y: float, z: float, origin: np.ndarray, h: float, dims: np.ndarray) -> int:
    cx = _axis_cell(x, origin[0], h, dims[0])
    cy = _axis_cell(y, origin[1], h, dims[1])
    cz = _axis_cell(z, origin[2], h, dims[2])
    return cx + dims[0] * (cy + dims[1] * cz)


@njit(inline="always")
def _insert(d: float, j: int, k: int, d2: np.ndarray, idx: np.ndarray, i: int) -> None:
    """Insert (d, j) into the sorted row i of (d2, idx) (k entries), ordered by (d, j)."""
    if d > d2[i, k - 1] or (d == d2[i, k - 1] and j > idx[i, k - 1]):
        return
    p = k - 1
    while p > 0 and (d2[i, p - 1] > d or (d2[i, p - 1] == d and idx[i, p - 1] > j)):
        d2[i, p] = d2[i, p - 1]
        idx[i, p] = idx[i, p - 1]
        p -= 1
    d2[i, p] = d
    idx[i, p] = j


@njit(cache=True)
def _knn_grid(P: np.ndarray, k: int, d2: np.ndarray, idx: np.ndarray) -> None:
    """k-NN of every point by expanding shells of grid cells (exact)."""
    N = P.shape[0]
    lo, hi = bounds(P)
    vol = 1.0
    for a in range(3):
        vol *= max(hi[a] - lo[a], 1e-12)
    h0 = (vol * _KNN_PER_CELL * max(k, 1) / 6.0 / N) ** (1.0 / 3.0)
    origin, h, dims = grid_shape(P, h0)
    _, start, order = build_grid(P, origin, h, dims)
    nx, ny, nz = dims[0], dims[1], dims[2]
    for i in range(N):
        for q in range(k):
            d2[i, q] = np.inf
            idx[i, q] = N  # sorts after every real index
        xi = P[i, 0]
        yi = P[i, 1]
        zi = P[i, 2]
        cx = _axis_cell(xi, origin[0], h, nx)
        cy = _axis_cell(yi, origin[1], h, ny)
        cz = _axis_cell(zi, origin[2], h, nz)
        s = 0
        while True:
            # Visit the cells of Chebyshev distance exactly s from (cx, cy, cz).
            for gz in range(max(cz - s, 0), min(cz + s, nz - 1) + 1):
                for gy in range(max(cy - s, 0), min(cy + s, ny - 1) + 1):
                    on_shell = abs(gz - cz) == s or abs(gy - cy) == s
                    step = 1 if on_shell else 2 * s
                    gx = cx - s
                    while gx <= cx + s:
                        if 0 <= gx < nx:
                            c = gx + nx * (gy + ny * gz)
                            for q in range(start[c], start[c + 1]):
                                j = order[q]
                                if j == i:
                                    continue
                                dx = P[j, 0] - xi
                                dy = P[j, 1] - yi
                                dz = P[j, 2] - zi
                                _insert(dx * dx + dy * dy + dz * dz, j, k, d2, idx, i)
                        gx += step if step > 0 else 1
            # Every point outside the visited cube is farther than `free`.
            fx, ox = _free(xi, cx, s, nx, origin[0], h)
            fy, oy = _free(yi, cy, s, ny, origin[1], h)
            fz, oz = _free(zi, cz, s, nz, origin[2], h)
            if ox and oy and oz:
                break  # the cube covers the whole grid
            free = min(fx, fy, fz)
            # Stop when the k-th is strictly nearer than anything unvisited (so a
            # tie with an unvisited point of lower index cannot be missed).
            if free > 0.0 and d2[i, k - 1] < free * free:
                break
            s += 1


@njit(inline="always")
def _free(v: float, c: int, s: int, n: int, o: float, h: float) -> tuple[float, bool]:
    """Along one axis, the margin of the visited cells c - s .. c + s around v.

    Returns (distance in m from v to the nearest face with unvisited cells beyond
    it, inf if none; whether no face has).
    """
    free = np.inf
    if c - s > 0:
        free = v - (o + (c - s) * h)
    if c + s < n - 1:
        free = min(free, o + (c + s + 1) * h - v)
    return free, c - s <= 0 and c + s >= n - 1


@njit(cache=True)
def _knn_all_pairs(P: np.ndarray, k: int, d2: np.ndarray, idx: np.ndarray) -> None:
    """k-NN of every point against all others, by insertion (exact)."""
    N = P.shape[0]
    for i in range(N):
        for q in range(k):
            d2[i, q] = np.inf
            idx[i, q] = N
        xi = P[i, 0]
        yi = P[i, 1]
        zi = P[i, 2]
        for j in range(N):
            if j == i:
                continue
            dx = P[j, 0] - xi
            dy = P[j, 1] - yi
            dz = P[j, 2] - zi
            _insert(dx * dx + dy * dy + dz * dz, j, k, d2, idx, i)


@njit(cache=True)
def knn_flock(P: np.ndarray, k: int, d2: np.ndarray, idx: np.ndarray, use_grid: int = -1) -> None:
    """The k nearest other points of every point of one flock (compiled; call from numba).

    Exact: the same neighbours as a stable sort of all distances, ordered by
    (distance, index), so ties go to the lower index.

    Args:
        P: (N, 3) float64 positions in m (C-contiguous), N >= k + 1.
        k: Number of neighbours, 1 <= k <= N - 1.
        d2: (N, k) float64 output: squared distances in m^2, ascending per row.
        idx: (N, k) int64 output: the neighbours' indices into P.
        use_grid: 1 grid, 0 all pairs, -1 (default) the grid from GRID_MIN_N points.
    """
    N = P.shape[0]
    grid = use_grid == 1 or (use_grid < 0 and N >= GRID_MIN_N)
    if grid:
        _knn_grid(P, k, d2, idx)
    else:
        _knn_all_pairs(P, k, d2, idx)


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
        (dist (B, N, k) in m ascending, idx (B, N, k) int64), ties by lower index.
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


__all__ = ["GRID_MIN_N", "build_grid", "grid_shape", "knn", "knn_flock"]
