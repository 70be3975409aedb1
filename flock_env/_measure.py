"""Compiled (numba) measurements of B flock snapshots. Private: use `flock_env.measures`.

Every formula of SPEC section 6 that is evaluated on a snapshot lives here
once, as a per-flock function; the batch entry points loop over flocks (a
prange when there are several flocks and threads) and `flock_env.measures`
validates the input and calls them. The envs use `snapshot`, which measures
in one call everything a step needs: gamma_t(n) for the requested ranks, the
nearest-neighbour distances of the features, the metric neighbour count,
polarisation, radius and mean speed.

Interface arrays are float64 and C-contiguous:
    X, V  (B, N, 3)  positions in m, velocities in any unit
    orders (m,) int64 neighbour ranks n >= 1 of gamma_t(n), any order, repeats allowed

Neighbour search: below GRID_FROM_N agents, all pairs without an N x N
matrix: one pass over the agents j, each entering every agent's sorted list of
k by a vectorised compare-exchange chain; from GRID_FROM_N agents on, the
cell-list k-NN of `flock_env._grid` (exact, the same neighbours in the same
order) and a cell-list count within R. Either way ties are broken by the lower
index (the order of a stable sort of (distance, index)). A rank that has no
neighbour (fewer than k candidates) is marked by index -1 and distance inf.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba
import numpy as np
from numba import njit, prange

from flock_env import _grid, _threads

EIG_RTOL: float = 1e-10
"""Relative gap below which M's two smallest eigenvalues count as equal (see measures)."""

_TINY: float = float(np.finfo(np.float64).tiny)

BORDER_CODES: dict[str, int] = {"none": 0, "sphere": 1, "sphere_only": 2, "hanisch": 3}
"""The border methods as the kernels' integer codes."""

# Rows of the (B, 5) statistics of `snapshot`.
STAT_POLARIZATION, STAT_MIN_NN, STAT_MEAN_NN, STAT_RADIUS, STAT_MEAN_SPEED = range(5)
N_STATS = 5


# ----------------------------------------------------------------------------------
# Per-flock formulas
# ----------------------------------------------------------------------------------


@njit(inline="always")
def _unit3(x: float, y: float, z: float) -> tuple[float, float, float]:
    """unit(v) = v / |v|, unit(0) = 0, scaled by the largest component first.

    The same operations in the same order as `measures.unit`, so the two agree
    bit for bit, and neither overflows nor underflows for finite input.
    """
    s = max(abs(x), abs(y), abs(z))
    if s == 0.0:
        return 0.0, 0.0, 0.0
    x /= s
    y /= s
    z /= s
    n = math.sqrt(x * x + y * y + z * z)
    return x / n, y / n, z / n


@njit(cache=True)
def _polarization(v: np.ndarray) -> float:
    """|mean_i unit(V_i)| in [0, 1] of one flock's velocities v (N, 3)."""
    N = v.shape[0]
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for i in range(N):
        ux, uy, uz = _unit3(v[i, 0], v[i, 1], v[i, 2])
        sx += ux
        sy += uy
        sz += uz
    sx /= N
    sy /= N
    sz /= N
    return min(math.sqrt(sx * sx + sy * sy + sz * sz), 1.0)


@njit(cache=True)
def _centre(x: np.ndarray) -> tuple[float, float, float]:
    """Centre of mass (m) of one flock's positions x (N, 3)."""
    N = x.shape[0]
    cx = 0.0
    cy = 0.0
    cz = 0.0
    for i in range(N):
        cx += x[i, 0]
        cy += x[i, 1]
        cz += x[i, 2]
    return cx / N, cy / N, cz / N


@njit(cache=True)
def _radius(x: np.ndarray) -> float:
    """Flock radius max_i |X_i - mean X| in m of one flock (SPEC section 5)."""
    cx, cy, cz = _centre(x)
    r2 = 0.0
    for i in range(x.shape[0]):
        dx = x[i, 0] - cx
        dy = x[i, 1] - cy
        dz = x[i, 2] - cz
        r2 = max(r2, dx * dx + dy * dy + dz * dz)
    return math.sqrt(r2)


@njit(cache=True)
def _semi_axes(x: np.ndarray, out: np.ndarray) -> None:
    """Fill out (3,) with sqrt(5 lambda_k), ascending: semi-axes in m of the matched ellipsoid.

    lambda_k are the eigenvalues of the 1/N position covariance; a uniform
    ellipsoid of semi-axis a has second moment a^2 / 5 along it.
    """
    N = x.shape[0]
    cx, cy, cz = _centre(x)
    cov = np.zeros((3, 3))
    for i in range(N):
        d0 = x[i, 0] - cx
        d1 = x[i, 1] - cy
        d2 = x[i, 2] - cz
        cov[0, 0] += d0 * d0
        cov[0, 1] += d0 * d1
        cov[0, 2] += d0 * d2
        cov[1, 1] += d1 * d1
        cov[1, 2] += d1 * d2
        cov[2, 2] += d2 * d2
    cov[1, 0] = cov[0, 1]
    cov[2, 0] = cov[0, 2]
    cov[2, 1] = cov[1, 2]
    cov /= N
    lam = np.linalg.eigvalsh(cov)
    for k in range(3):
        out[k] = math.sqrt(5.0 * max(lam[k], 0.0))


@njit(cache=True)
def _sphere_mask(x: np.ndarray, out: np.ndarray) -> int:
    """Mark in out (N,) the agents strictly within r_s = sqrt(5 lambda_min) of the centre.

    Returns their count. r_s is the smallest semi-axis (SPEC section 6, "sphere").
    """
    axes = np.empty(3)
    _semi_axes(x, axes)
    r_s = axes[0]
    cx, cy, cz = _centre(x)
    count = 0
    for i in range(x.shape[0]):
        dx = x[i, 0] - cx
        dy = x[i, 1] - cy
        dz = x[i, 2] - cz
        inside = math.sqrt(dx * dx + dy * dy + dz * dz) < r_s
        out[i] = inside
        count += inside
    return count


ANALYTIC_MIN_GAP: float = 1e-3
"""Smallest gap lambda_2 - lambda_1 (M has trace 1) solved in closed form; below it, eigh.

The closed form's W has an error of about 1e-16 / gap, like eigh's; above
1e-3 the two agree to about 1e-13, and every sample near the dropping
threshold (gap 1e-10) or with two nearly equal eigenvalues goes to eigh.
"""


@njit(inline="always")
def _smallest_eigvec(
    a00: float, a01: float, a02: float, a11: float, a12: float, a22: float, out: np.ndarray
) -> bool:
    """The unit eigenvector out (3,) of the smallest eigenvalue of a symmetric 3 x 3 matrix.

    Closed form (Smith 1961): the eigenvalues from the trigonometric solution
    of the characteristic cubic, the eigenvector as the largest cross product
    of two rows of M - lambda_1 I. Returns False (out unchanged) where this is
    not accurate to rounding, i.e. unless the gap of the two smallest
    eigenvalues exceeds ANALYTIC_MIN_GAP x trace; the caller then uses eigh.
    """
    q = (a00 + a11 + a22) / 3.0
    b00 = a00 - q
    b11 = a11 - q
    b22 = a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)
    if not p2 > 0.0:
        return False
    p = math.sqrt(p2 / 6.0)
    det = (
        b00 * (b11 * b22 - a12 * a12)
        - a01 * (a01 * b22 - a12 * a02)
        + a02 * (a01 * a12 - b11 * a02)
    )
    r = det / (2.0 * p * p * p)
    if r > 1.0 - 1e-3:  # the two smallest nearly equal: acos loses accuracy
        return False
    r = max(r, -1.0)
    phi = math.acos(r) / 3.0
    l2 = q + 2.0 * p * math.cos(phi)
    l0 = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    l1 = 3.0 * q - l0 - l2
    if not l1 - l0 > ANALYTIC_MIN_GAP * 3.0 * abs(q):
        return False
    r00 = a00 - l0
    r11 = a11 - l0
    r22 = a22 - l0
    # Cross products of the rows (r00, a01, a02), (a01, r11, a12), (a02, a12, r22).
    x0 = a01 * a12 - a02 * r11
    y0 = a02 * a01 - r00 * a12
    z0 = r00 * r11 - a01 * a01
    x1 = a01 * r22 - a02 * a12
    y1 = a02 * a02 - r00 * r22
    z1 = r00 * a12 - a01 * a02
    x2 = r11 * r22 - a12 * a12
    y2 = a12 * a02 - a01 * r22
    z2 = a01 * a12 - r11 * a02
    n0 = x0 * x0 + y0 * y0 + z0 * z0
    n1 = x1 * x1 + y1 * y1 + z1 * z1
    n2 = x2 * x2 + y2 * y2 + z2 * z2
    if n0 >= n1 and n0 >= n2:
        x, y, z, n = x0, y0, z0, n0
    elif n1 >= n2:
        x, y, z, n = x1, y1, z1, n1
    else:
        x, y, z, n = x2, y2, z2, n2
    if not n > 0.0:
        return False
    inv = 1.0 / math.sqrt(n)
    out[0] = x * inv
    out[1] = y * inv
    out[2] = z * inv
    return True


@njit(cache=True)
def _gamma_of_m(
    m: np.ndarray, count: int, vx: float, vy: float, vz: float, axis: np.ndarray
) -> float:
    """gamma_t = (W . Vhat)^2 from the summed u u^T m (6,) of `count` directions; NaN if dropped.

    m holds the upper triangle (xx, xy, xz, yy, yz, zz) of sum_i u_i u_i^T;
    dividing by the count gives M (paper eq:M, trace 1). M is irregular when
    fewer than 3 directions are defined or its two smallest eigenvalues are
    equal to rounding (W undefined); the sample is dropped (SPEC section 6)
    then, and when Vhat = 0. axis (3,) receives W (NaN where M is irregular).
    """
    axis[:] = np.nan
    if count < 3:
        return np.nan
    w3 = np.empty(3)
    if _smallest_eigvec(
        m[0] / count, m[1] / count, m[2] / count, m[3] / count, m[4] / count, m[5] / count, w3
    ):
        # A gap above ANALYTIC_MIN_GAP: far from the dropping threshold.
        axis[0] = w3[0]
        axis[1] = w3[1]
        axis[2] = w3[2]
        if vx == 0.0 and vy == 0.0 and vz == 0.0:
            return np.nan
        w = w3[0] * vx + w3[1] * vy + w3[2] * vz
        return min(w * w, 1.0)  # eq:defgamma
    M = np.empty((3, 3))
    M[0, 0] = m[0] / count
    M[0, 1] = m[1] / count
    M[0, 2] = m[2] / count
    M[1, 1] = m[3] / count
    M[1, 2] = m[4] / count
    M[2, 2] = m[5] / count
    M[1, 0] = M[0, 1]
    M[2, 0] = M[0, 2]
    M[2, 1] = M[1, 2]
    lam, vec = np.linalg.eigh(M)  # ascending eigenvalues
    if not (lam[1] - lam[0]) > EIG_RTOL * max(lam[2], _TINY):
        return np.nan
    axis[0] = vec[0, 0]
    axis[1] = vec[1, 0]
    axis[2] = vec[2, 0]
    if vx == 0.0 and vy == 0.0 and vz == 0.0:
        return np.nan
    w = vec[0, 0] * vx + vec[1, 0] * vy + vec[2, 0] * vz  # W: smallest eigenvalue's vector
    return min(w * w, 1.0)  # eq:defgamma


@njit(inline="always")
def _chain(
    xs: np.ndarray,
    ys: np.ndarray,
    zs: np.ndarray,
    k: int,
    member: np.ndarray,
    only_members: bool,
    R: float,
    count_R: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(topd, topj) (max(k, 1), N) of `_neighbours` by the (distance, index) chain, any k.

    xs, ys, zs (N,): positions in m; member, only_members, R, count_R as there.
    """
    N = xs.shape[0]
    kk = max(k, 1)
    topd = np.full((kk, N), np.inf)
    topj = np.full((kk, N), -1.0)
    dcur = np.empty(N)
    ccur = np.empty(N)
    if R > 0.0:
        for i in range(N):
            count_R[i] = -1  # i itself (distance 0 < R) is counted below
    for j in range(N):
        if only_members and not member[j]:
            continue
        xj = xs[j]
        yj = ys[j]
        zj = zs[j]
        fj = float(j)
        for i in range(N):
            d = _grid.sq_dist(xs[i], ys[i], zs[i], xj, yj, zj)
            if R > 0.0:
                count_R[i] += math.sqrt(d) < R
            dcur[i] = np.inf if i == j else d
            ccur[i] = fj
        _grid.insert_chain(topd, topj, dcur, ccur, N, k)
    return topd, topj


@njit(cache=True)
def _neighbours(
    x: np.ndarray,
    rows: np.ndarray,
    k: int,
    member: np.ndarray,
    only_members: bool,
    R: float,
    nb_d2: np.ndarray,
    nb_i: np.ndarray,
    count_R: np.ndarray,
) -> None:
    """The k nearest others (squared distances nb_d2, indices nb_i, (N, k)) of every agent.

    With only_members, both the agents searched for and those searched among
    are the members (sphere_only; the rows of the others are not used). If
    R > 0, count_R[i] = the other agents closer than R (m). All pairs: O(N^2)
    time, O(k N) scratch. rows is accepted for the signature of `_search`.

    One pass over j; for each j the loop over all agents i is branch-free and
    vectorises: j enters every agent's sorted list (topd, topj (k, N)) by a
    chain of k compare-exchanges in the order (distance, index), so that among
    equal distances the lower index comes first, as with a stable sort (the
    selection of `flock_env._kernels`' topological frame, here for any k).
    Without a count, the int32 key selection instead (the same results bit for
    bit): `_grid.select_keys` for 1 <= k <= `_grid.KEY_RANKS`, `_grid.select_rows`
    above; with only_members on the members alone, gathered in ascending order
    (so that ties still go to the lower index).
    """
    N = x.shape[0]
    if R > 0.0 or k < 1:
        xs = np.empty(N)
        ys = np.empty(N)
        zs = np.empty(N)
        for j in range(N):
            xs[j] = x[j, 0]
            ys[j] = x[j, 1]
            zs[j] = x[j, 2]
        topd, topj = _chain(xs, ys, zs, k, member, only_members, R, count_R)
        for i in range(N):
            for q in range(k):
                nb_d2[i, q] = topd[q, i]
                nb_i[i, q] = int(topj[q, i])
        return
    # The agents searched (all, or the members): their coordinates as three
    # contiguous rows, so that the loops over them are SIMD code, and their
    # places 0..M-1 (as floats) in row 3: the layout of `_grid.select_keys`.
    agents = np.arange(N) if not only_members else np.flatnonzero(member)
    M = agents.shape[0]
    P = np.empty((4, M))
    for q in range(M):
        a = agents[q]
        P[0, q] = x[a, 0]
        P[1, q] = x[a, 1]
        P[2, q] = x[a, 2]
        P[3, q] = float(q)
    K = _grid.KEY_RANKS if k <= _grid.KEY_RANKS else k
    keys = np.empty((K + 1, M), dtype=np.int32)
    topd = np.empty((K, M))
    topj = np.empty((K, M))
    kcur = np.empty(_grid.CHAIN_GROUP * M, dtype=np.int32)
    if k <= _grid.KEY_RANKS:
        # Up to 6 ranks (the envs' default): the chain unrolled into registers.
        _grid.select_keys(P[0], P[1], P[2], P, M, _grid.KEY_RANKS, keys, kcur, topd, topj)
    else:
        _grid.select_rows(P[0], P[1], P[2], P, M, K, keys, kcur, topd, topj)
    if only_members:
        for i in range(N):
            for n in range(k):
                nb_d2[i, n] = np.inf
                nb_i[i, n] = -1
    for q in range(M):
        i = agents[q]
        for n in range(k):
            nb_d2[i, n] = topd[n, q]
            jq = int(topj[n, q])
            nb_i[i, n] = agents[jq] if jq >= 0 else -1


GRID_FROM_N: int = 1000
"""From this many agents on, the measurements search neighbours on `flock_env._grid`.

Measured per 100-agent-density flock (rho = 0.13 m^-3), k = 10, under load
~10: all pairs 0.19 / 1.9 / 6.9 / 30 / 90 ms at N = 100 / 400 / 1000 / 2000 /
5000, the grid 0.83 / 3.5 / 9.0 / 26 / 49 ms; for k = 1 the crossing is
about N = 1000 as well (2.9 ms both).
"""


@njit(cache=True)
def _count_within(x: np.ndarray, R: float, count_R: np.ndarray) -> None:
    """count_R[i] = the other agents closer than R (m) to agent i, on a grid of cells >= R."""
    N = x.shape[0]
    xs = np.ascontiguousarray(x[:, 0])
    ys = np.ascontiguousarray(x[:, 1])
    zs = np.ascontiguousarray(x[:, 2])
    geom = np.empty(7)
    start = np.empty(_grid.max_cells(N) + 1, dtype=np.int64)
    order = np.empty(N, dtype=np.int64)
    _grid.build(xs, ys, zs, R, geom, start, order)
    for i in range(N):
        cx, cy, cz, nx, ny, nz = _grid.cell_coords(xs[i], ys[i], zs[i], geom)
        c = 0
        for gz in range(max(cz - 1, 0), min(cz + 1, nz - 1) + 1):
            for gy in range(max(cy - 1, 0), min(cy + 1, ny - 1) + 1):
                for gx in range(max(cx - 1, 0), min(cx + 1, nx - 1) + 1):
                    cell = gx + nx * (gy + ny * gz)
                    for q in range(start[cell], start[cell + 1]):
                        j = order[q]
                        dx = xs[j] - xs[i]
                        dy = ys[j] - ys[i]
                        dz = zs[j] - zs[i]
                        c += math.sqrt(dx * dx + dy * dy + dz * dz) < R
        count_R[i] = c - 1  # i itself (distance 0 < R) excluded


@njit(cache=True)
def _search(
    x: np.ndarray,
    rows: np.ndarray,
    k: int,
    member: np.ndarray,
    only_members: bool,
    R: float,
    nb_d2: np.ndarray,
    nb_i: np.ndarray,
    count_R: np.ndarray,
    use_grid: int,
) -> None:
    """`_neighbours`, or on the grid of `flock_env._grid` (use_grid 1; -1: from GRID_FROM_N).

    The grid path fills every row (rows only saves work on the all-pairs path).
    """
    N = x.shape[0]
    if use_grid == 0 or (use_grid < 0 and N < GRID_FROM_N):
        _neighbours(x, rows, k, member, only_members, R, nb_d2, nb_i, count_R)
        return
    if R > 0.0:
        _count_within(x, R, count_R)
    if k <= 0:
        return
    if not only_members:
        _grid.knn_flock(x, k, nb_d2, nb_i, np.int64(1))
        return
    # sphere_only: the members alone, as a compact flock (ascending indices, so
    # ties still go to the lower original index).
    members = np.flatnonzero(member)
    M = members.shape[0]
    kk = min(k, M - 1)
    if kk < 1:
        return
    sub = np.empty((M, 3))
    for q in range(M):
        sub[q] = x[members[q]]
    d2 = np.empty((M, kk))
    ix = np.empty((M, kk), dtype=np.int64)
    _grid.knn_flock(sub, kk, d2, ix, np.int64(1))
    for q in range(M):
        for n in range(kk):
            nb_d2[members[q], n] = d2[q, n]
            nb_i[members[q], n] = members[ix[q, n]]


@njit(cache=True)
def _direction_sum(
    x: np.ndarray, n: int, centres: np.ndarray, hull_d: np.ndarray, hanisch: bool,
    nb_d2: np.ndarray, nb_i: np.ndarray, m: np.ndarray,
) -> int:  # fmt: skip
    """M (6,) = sum over the centres of u u^T for rank n (eq:M); returns the count.

    u u^T = d d^T / |d|^2 with d = X_j(n:i) - X_i and |d|^2 the selection's
    own value; a coincident neighbour (|d|^2 = 0) has no direction and is not
    counted. Hanisch: agent i is a centre only if its n-ball lies inside the
    hull, hull_d[i] > r_i,j(n).
    """
    m0 = 0.0
    m1 = 0.0
    m2 = 0.0
    m3 = 0.0
    m4 = 0.0
    m5 = 0.0
    count = 0
    for i in range(x.shape[0]):
        if not centres[i]:
            continue
        d2 = nb_d2[i, n - 1]
        if hanisch and not hull_d[i] > math.sqrt(d2):
            continue
        if d2 == 0.0 or nb_i[i, n - 1] < 0:
            continue
        j = nb_i[i, n - 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        inv = 1.0 / d2
        m0 += dx * dx * inv
        m1 += dx * dy * inv
        m2 += dx * dz * inv
        m3 += dy * dy * inv
        m4 += dy * dz * inv
        m5 += dz * dz * inv
        count += 1
    m[0] = m0
    m[1] = m1
    m[2] = m2
    m[3] = m3
    m[4] = m4
    m[5] = m5
    return count


@njit(cache=True)
def _gamma_ranks(
    x: np.ndarray, v: np.ndarray, orders: np.ndarray, border: int, n_member: int,
    centres: np.ndarray, hull_d: np.ndarray, nb_d2: np.ndarray, nb_i: np.ndarray,
    gamma: np.ndarray, axes: np.ndarray,
) -> None:  # fmt: skip
    """gamma_t(n) (m,) and W (m, 3) of every rank of `orders` from neighbour lists (eq:M).

    nb_d2, nb_i (N, k): each agent's k nearest squared distances and indices
    (those of the whole flock, or of the sphere's agents for sphere_only, whose
    rank n needs n + 1 agents in the sphere: NaN otherwise); centres (N,) the
    centre set C; Vhat is the unit mean velocity of all agents.
    """
    cx, cy, cz = _centre(v)  # the mean velocity of all agents
    hx, hy, hz = _unit3(cx, cy, cz)  # Vhat
    m = np.empty(6)
    for o in range(orders.shape[0]):
        n = orders[o]
        if border == 2 and n_member <= n:  # rank n needs n + 1 agents in the sphere
            gamma[o] = np.nan
            axes[o] = np.nan
            continue
        c = _direction_sum(x, n, centres, hull_d, border == 3, nb_d2, nb_i, m)
        gamma[o] = _gamma_of_m(m, c, hx, hy, hz, axes[o])


@njit(cache=True)
def _sphere_on_neighbours(
    x: np.ndarray, v: np.ndarray, nb_idx: np.ndarray, orders: np.ndarray,
    gamma: np.ndarray, axes: np.ndarray,
) -> None:  # fmt: skip
    """Border "sphere" of one flock from its whole-flock neighbour indices nb_idx (N, k).

    The sphere border's gamma is that of the whole flock's neighbour lists with
    the sphere's agents as centres, so a snapshot that measured border "none"
    and kept k >= max(orders) neighbour indices holds all it needs; the squared
    distances are recomputed by `_grid.sq_dist`, the one expression every
    search uses, so they (and gamma) equal those of `_flock` with border 1 bit
    for bit.
    """
    N = x.shape[0]
    k = nb_idx.shape[1]
    member = np.ones(N, dtype=np.bool_)
    n_member = _sphere_mask(x, member)
    nb_d2 = np.full((N, max(k, 1)), np.inf)
    for i in range(N):
        for q in range(k):
            j = nb_idx[i, q]
            if j >= 0:
                nb_d2[i, q] = _grid.sq_dist(x[i, 0], x[i, 1], x[i, 2], x[j, 0], x[j, 1], x[j, 2])
    hull_d = np.zeros(N)  # read only by the hanisch border
    _gamma_ranks(x, v, orders, np.int64(1), n_member, member, hull_d, nb_d2, nb_idx, gamma, axes)


@njit(cache=True)
def _flock(
    x: np.ndarray,
    v: np.ndarray,
    orders: np.ndarray,
    border: int,
    hull_d: np.ndarray,
    n_keep: int,
    want_nn: bool,
    R: float,
    gamma: np.ndarray,
    axes: np.ndarray,
    dist: np.ndarray,
    idx: np.ndarray,
    count_R: np.ndarray,
    stats: np.ndarray,
    use_grid: int,
) -> None:
    """Measure one flock x, v (N, 3); see `snapshot` for the arguments and outputs."""
    N = x.shape[0]
    n_orders = orders.shape[0]
    k_gamma = 0
    for o in range(n_orders):
        k_gamma = max(k_gamma, orders[o])
    k_gamma = min(k_gamma, N - 1)
    # Centres and, for sphere_only, the agents that remain in the flock.
    member = np.ones(N, dtype=np.bool_)
    n_member = N
    if border == 1 or border == 2:
        n_member = _sphere_mask(x, member)
    # The full-flock search serves the features, the nn statistics and gamma
    # (except sphere_only, whose gamma searches the sphere's agents only).
    k_full = n_keep
    if want_nn:
        k_full = max(k_full, 1)
    if border != 2 and n_orders > 0:
        k_full = max(k_full, k_gamma)
    k_full = min(k_full, N - 1)
    # Rows needed: every agent for the features; else only gamma's centres.
    rows = np.empty(N, dtype=np.bool_)
    every = n_keep > 0 or want_nn or R > 0.0
    for i in range(N):
        rows[i] = every or (n_orders > 0 and (border == 0 or border == 3 or member[i]))
    nb_d2 = np.full((N, max(k_full, 1)), np.inf)
    nb_i = np.full((N, max(k_full, 1)), -1, dtype=np.int64)
    # np.bool_, not a bool literal: one compiled _search and _neighbours for both calls.
    _search(x, rows, k_full, member, np.bool_(False), R, nb_d2, nb_i, count_R, use_grid)
    for i in range(N):
        for n in range(min(n_keep, k_full)):
            dist[i, n] = math.sqrt(nb_d2[i, n])
            idx[i, n] = nb_i[i, n]
    if n_orders > 0:
        src_d2, src_i = nb_d2, nb_i
        if border == 2 and k_gamma > 0:
            src_d2 = np.full((N, k_gamma), np.inf)
            src_i = np.full((N, k_gamma), -1, dtype=np.int64)
            _search(
                x, member, k_gamma, member, np.bool_(True), 0.0, src_d2, src_i, count_R, use_grid
            )  # fmt: skip
        centres = member if border != 0 else rows
        _gamma_ranks(x, v, orders, border, n_member, centres, hull_d, src_d2, src_i, gamma, axes)
    if want_nn:
        nn_min = np.inf
        nn_sum = 0.0
        speed = 0.0
        for i in range(N):
            d1 = math.sqrt(nb_d2[i, 0])
            nn_min = min(nn_min, d1)
            nn_sum += d1
            speed += math.sqrt(v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
        stats[STAT_POLARIZATION] = _polarization(v)
        stats[STAT_MIN_NN] = nn_min
        stats[STAT_MEAN_NN] = nn_sum / N
        stats[STAT_RADIUS] = _radius(x)
        stats[STAT_MEAN_SPEED] = speed / N


# ----------------------------------------------------------------------------------
# Batch drivers: the same per-flock function, serial or a prange over flocks
# ----------------------------------------------------------------------------------


@njit(cache=True)
def _snapshot_serial(X, V, orders, border, hull_d, n_keep, want_nn, R, g, w, d, ix, c, s, grid):  # type: ignore[no-untyped-def]
    for b in range(X.shape[0]):
        _flock(X[b], V[b], orders, border, hull_d[b], n_keep, want_nn, R, g[b], w[b], d[b],
               ix[b], c[b], s[b], grid)  # fmt: skip


@njit(cache=True, parallel=True)
def _snapshot_parallel(X, V, orders, border, hull_d, n_keep, want_nn, R, g, w, d, ix, c, s, grid):  # type: ignore[no-untyped-def]
    for b in prange(X.shape[0]):
        _flock(X[b], V[b], orders, border, hull_d[b], n_keep, want_nn, R, g[b], w[b], d[b],
               ix[b], c[b], s[b], grid)  # fmt: skip


@njit(cache=True)
def _sphere_serial(X, V, idx, orders, g, w):  # type: ignore[no-untyped-def]
    for b in range(X.shape[0]):
        _sphere_on_neighbours(X[b], V[b], idx[b], orders, g[b], w[b])


@njit(cache=True, parallel=True)
def _sphere_parallel(X, V, idx, orders, g, w):  # type: ignore[no-untyped-def]
    for b in prange(X.shape[0]):
        _sphere_on_neighbours(X[b], V[b], idx[b], orders, g[b], w[b])


@njit(cache=True)
def _polarization_batch(V: np.ndarray, out: np.ndarray) -> None:
    for b in range(V.shape[0]):
        out[b] = _polarization(V[b])


@njit(cache=True)
def _radius_batch(X: np.ndarray, out: np.ndarray) -> None:
    for b in range(X.shape[0]):
        out[b] = _radius(X[b])


@njit(cache=True)
def _semi_axes_batch(X: np.ndarray, out: np.ndarray) -> None:
    for b in range(X.shape[0]):
        _semi_axes(X[b], out[b])


@njit(cache=True)
def _sphere_batch(X: np.ndarray, out: np.ndarray) -> None:
    for b in range(X.shape[0]):
        _sphere_mask(X[b], out[b])


PARALLEL_MIN_FLOCKS: int = 64
"""Batches of at least this many flocks are measured by a prange over flocks.

Smaller ones are measured on one thread: the measurement costs 5-20% of the
frames before it, so splitting it gains little on a quiet machine, while with
other processes on the cores a parallel region waits for its descheduled
thread (measured at B = 16 under load 11 on 2 cores: 3-4 ms serial against
12-22 ms with two threads). The observation driver and the envs measure inside
the frame kernel's region instead (`_kernels.run`'s measure), where this rule
does not apply.
"""


MEASURE_COST_S: float = 5e-7
"""One-thread cost (s) of a snapshot per agent at N = 100 (about 50 us a flock), for the
load rule's estimate of a region's work (`flock_env._threads`)."""


def _threads_for(B: int, N: int) -> int:
    """Threads of a batch measurement: 1 below PARALLEL_MIN_FLOCKS, else `_threads.region_threads`.

    The same load rule as the frame kernels: a short region uses no more threads
    than CPUs left free by other processes (it waits for a descheduled thread).
    """
    if B < PARALLEL_MIN_FLOCKS:
        return 1
    return _threads.region_threads(B, B * N * MEASURE_COST_S)


def _by_flock(serial: Any, parallel: Any, B: int, N: int, args: tuple[Any, ...]) -> None:
    """Run a batch driver over B flocks of N agents: `parallel` (`_threads_for`) or `serial`."""
    threads = _threads_for(B, N)
    if threads < 2:
        serial(*args)
        return
    # Chunks of one flock handed out dynamically: a thread descheduled by
    # another process delays one flock, not a static half of the batch.
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        with numba.parallel_chunksize(1):
            parallel(*args)
    finally:
        numba.set_num_threads(before)


class Request(NamedTuple):
    """The checked arguments of a snapshot measured inside the frame kernel (`_kernels.run`).

    orders (m,) int64 ranks of gamma_t(n); border a BORDER_CODES value other
    than hanisch (whose hull distances need the final state in numpy first);
    n_keep, want_nn, R, use_grid as in `snapshot`.
    """

    orders: np.ndarray
    border: int
    n_keep: int
    want_nn: bool
    R: float
    use_grid: int = -1


def outputs(
    B: int, N: int, m: int, n_keep: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The output arrays of a snapshot of B flocks of N agents: see `snapshot`'s Returns."""
    return (
        np.empty((B, m)),
        np.empty((B, m, 3)),
        np.empty((B, N, n_keep)),
        np.empty((B, N, n_keep), dtype=np.int64),
        np.zeros((B, N), dtype=np.int64),
        np.zeros((B, N_STATS)),
    )


def _writable(a: np.ndarray) -> np.ndarray:
    """a, or a copy if it is read-only.

    numba types a read-only array as another type and would compile every
    function it reaches a second time (tens of seconds on a cold cache): the
    measurement wrappers here and `_kernels.run` pass their inputs through this.
    """
    return a if a.flags.writeable else a.copy()


def snapshot(
    X: np.ndarray,
    V: np.ndarray,
    orders: np.ndarray,
    border: int = 0,
    hull_d: np.ndarray | None = None,
    n_keep: int = 0,
    want_nn: bool = False,
    R: float = 0.0,
    use_grid: int = -1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Measure B flocks in one compiled call. Inputs must be checked by the caller.

    Args:
        X: (B, N, 3) C-contiguous float64 positions in m, N >= 2.
        V: (B, N, 3) velocities (only directions and norms are used).
        orders: (m,) int64 ranks n of gamma_t(n), 1 <= n <= N - 1 (m may be 0).
        border: BORDER_CODES value.
        hull_d: (B, N) distances in m to the convex hull's boundary (border 3 only).
        n_keep: Neighbour distances and indices to return per agent (0 for none).
        want_nn: Fill the statistics (polarisation, min and mean nearest-neighbour
            distance, radius, mean speed).
        R: If > 0, count per agent the other agents closer than R (m).
        use_grid: Neighbour search on the cell grid (1), all pairs (0), or the
            grid from GRID_FROM_N agents on (-1). The results are the same.

    Returns:
        gamma (B, m) (NaN where dropped), axes (B, m, 3) W of each rank (NaN where M
        is irregular), dist (B, N, n_keep) in m, idx (B, N, n_keep)
        int64, count_R (B, N) int64 (zeros unless R > 0), stats (B, N_STATS) (zeros
        unless want_nn; rows STAT_*).
    """
    B, N, _ = X.shape
    X, V, orders = _writable(X), _writable(V), _writable(orders)
    gamma, axes, dist, idx, count_R, stats = outputs(B, N, orders.shape[0], n_keep)
    hull = np.zeros((B, N)) if hull_d is None else _writable(hull_d)
    args = (X, V, orders, border, hull, n_keep, want_nn, R, gamma, axes, dist, idx, count_R, stats,
            use_grid)  # fmt: skip
    _by_flock(_snapshot_serial, _snapshot_parallel, B, N, args)
    return gamma, axes, dist, idx, count_R, stats


def sphere_on_neighbours(
    X: np.ndarray, V: np.ndarray, idx: np.ndarray, orders: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Border "sphere" of B flocks from a snapshot's kept neighbour indices. Inputs checked.

    Args:
        X: (B, N, 3) C-contiguous float64 positions in m, the snapshot's state.
        V: (B, N, 3) its velocities.
        idx: (B, N, k) int64 C-contiguous: the snapshot's neighbour indices of the
            whole flock (`snapshot`'s idx), k >= max(orders).
        orders: (m,) int64 ranks, 1 <= n <= k.

    Returns:
        gamma (B, m), axes (B, m, 3): those `snapshot` gives with border 1.
    """
    B, N, _ = X.shape
    X, V, idx, orders = _writable(X), _writable(V), _writable(idx), _writable(orders)
    gamma, axes = np.empty((B, orders.shape[0])), np.empty((B, orders.shape[0], 3))
    _by_flock(_sphere_serial, _sphere_parallel, B, N, (X, V, idx, orders, gamma, axes))
    return gamma, axes


def polarization(V: np.ndarray) -> np.ndarray:
    """(B,) polarisation of checked C-contiguous velocities (B, N, 3)."""
    out = np.empty(V.shape[0])
    _polarization_batch(_writable(V), out)
    return out


def radius(X: np.ndarray) -> np.ndarray:
    """(B,) flock radius in m of checked C-contiguous positions (B, N, 3)."""
    out = np.empty(X.shape[0])
    _radius_batch(_writable(X), out)
    return out


def semi_axes(X: np.ndarray) -> np.ndarray:
    """(B, 3) ascending semi-axes in m of checked C-contiguous positions (B, N, 3)."""
    out = np.empty((X.shape[0], 3))
    _semi_axes_batch(_writable(X), out)
    return out


def sphere_mask(X: np.ndarray) -> np.ndarray:
    """(B, N) sphere-extraction centres of checked C-contiguous positions (B, N, 3)."""
    out = np.empty(X.shape[:2], dtype=np.bool_)
    _sphere_batch(_writable(X), out)
    return out
