"""Compiled (numba) kernels of synchronous BOIDS frames. Private: use `flock_env.dynamics`.

`run_metric` and `run_topological` advance B flocks of N agents by `n_frames`
frames. Inside, the state is held as separate coordinate arrays (structure of
arrays, each (B, N)) so that the inner loop over the other agents j reads
contiguous memory and compiles to SIMD code. The work of one frame is split
over agents (a flat prange over B x N); every agent's new state depends only on
the previous frame, so the result does not depend on the number of threads or
on how many flocks share the batch.

Interface arrays are float64 and C-contiguous:
    X, V  (B, N, 3)  positions in m, velocities in m per frame
    J     (B, N, K)  interaction weights (K = 3 metric, 4 topological)
    r0    (B, N)     per-agent separation radius base in m (topological)
Outputs filled in place:
    min_nn (B, n_frames)  min over agents of the nearest-neighbour distance (m)
                          of the state after each frame
    radius (B, n_frames)  max_i |X_i - mean X| (m) of the state after each frame
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

# Sums may be reassociated (so that the loops over j vectorise) and multiply-adds
# fused; no assumption about NaN or inf is made, so the inf sentinels are safe.
_FAST = {"reassoc", "contract"}


@njit(inline="always")
def _unit(x: float, y: float, z: float) -> tuple[float, float, float]:
    """unit(v) = v/|v|, and unit(0) = 0 (SPEC section 2)."""
    n = math.sqrt(x * x + y * y + z * z)
    if n > 0.0:
        return x / n, y / n, z / n
    return 0.0, 0.0, 0.0


@njit(inline="always")
def _heading(
    bx: float, by: float, bz: float, vx: float, vy: float, vz: float, eta: float
) -> tuple[float, float, float]:
    """The new heading e = unit(unit(b) + eta unit(V_i)) (eq:BOIDS_metric, eq:BOIDS_topo)."""
    ux, uy, uz = _unit(bx, by, bz)
    wx, wy, wz = _unit(vx, vy, vz)
    return _unit(ux + eta * wx, uy + eta * wy, uz + eta * wz)


# ----------------------------------------------------------------------------------
# Layout and per-frame statistics
# ----------------------------------------------------------------------------------


@njit(cache=True)
def _split(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(B, N, 3) -> three contiguous (B, N) coordinate arrays."""
    return (
        np.ascontiguousarray(A[:, :, 0]),
        np.ascontiguousarray(A[:, :, 1]),
        np.ascontiguousarray(A[:, :, 2]),
    )


@njit(cache=True)
def _join(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Three (B, N) coordinate arrays -> one (B, N, 3) array."""
    B, N = x.shape
    out = np.empty((B, N, 3))
    out[:, :, 0] = x
    out[:, :, 1] = y
    out[:, :, 2] = z
    return out


@njit(parallel=True, cache=True)
def _speeds(vx: np.ndarray, vy: np.ndarray, vz: np.ndarray, sp: np.ndarray) -> None:
    """sp[b, i] = |V_i| in m per frame."""
    B, N = vx.shape
    for k in prange(B * N):
        b = k // N
        i = k - b * N
        sp[b, i] = math.sqrt(vx[b, i] ** 2 + vy[b, i] ** 2 + vz[b, i] ** 2)


@njit(cache=True)
def _radius_into(x: np.ndarray, y: np.ndarray, z: np.ndarray, out: np.ndarray, col: int) -> None:
    """out[b, col] = max_i |X_i - mean X| in m for each flock b (sequential per flock)."""
    B, N = x.shape
    for b in range(B):
        cx = 0.0
        cy = 0.0
        cz = 0.0
        for i in range(N):
            cx += x[b, i]
            cy += y[b, i]
            cz += z[b, i]
        cx /= N
        cy /= N
        cz /= N
        r2 = 0.0
        for i in range(N):
            d2 = (x[b, i] - cx) ** 2 + (y[b, i] - cy) ** 2 + (z[b, i] - cz) ** 2
            if d2 > r2:
                r2 = d2
        out[b, col] = math.sqrt(r2)


@njit(inline="always", fastmath=_FAST)
def _distances_row(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, b: int, i: int, row: np.ndarray
) -> None:
    """row[j] = |X_j - X_i|^2 in m^2 for every j of flock b (row[i] = 0)."""
    xb = x[b]
    yb = y[b]
    zb = z[b]
    xi = xb[i]
    yi = yb[i]
    zi = zb[i]
    for j in range(xb.shape[0]):
        dx = xb[j] - xi
        dy = yb[j] - yi
        dz = zb[j] - zi
        row[j] = dx * dx + dy * dy + dz * dz


@njit(inline="always", fastmath=_FAST)
def _nearest_other(row: np.ndarray, i: int) -> tuple[float, int]:
    """(smallest row[j] over j != i, its index j; the lowest index on ties).

    A branch-free minimum first (it vectorises), then a scan for its index.
    """
    keep = row[i]
    row[i] = np.inf
    best = np.inf
    for j in range(row.shape[0]):
        d = row[j]
        best = d if d < best else best
    j1 = -1
    for j in range(row.shape[0]):
        if row[j] == best:
            j1 = j
            break
    row[i] = keep
    return best, j1


@njit(parallel=True, cache=True, fastmath=_FAST)
def _nearest_distance(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, rows: np.ndarray, nn: np.ndarray
) -> None:
    """nn[b, i] = distance in m from agent i to its nearest other agent."""
    B, N = x.shape
    for k in prange(B * N):
        b = k // N
        i = k - b * N
        row = rows[numba.get_thread_id()]
        _distances_row(x, y, z, b, i, row)
        best, _ = _nearest_other(row, i)
        nn[b, i] = math.sqrt(best)


# ----------------------------------------------------------------------------------
# Metric model (SPEC section 2)
# ----------------------------------------------------------------------------------


@njit(inline="always", fastmath=_FAST)
def _metric_sums(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    vz: np.ndarray,
    sp: np.ndarray,
    b: int,
    i: int,
    R2: float,
    row: np.ndarray,
) -> tuple[float, float, float, float, float, float, float, float]:
    """Sums over N_i = {j : r_ij < R}, i included, and the squared distances into row.

    Returns (count, sum dx, sum dy, sum dz, sum vx, sum vy, sum vz, sum |V_j|).
    The selection is a 0/1 weight rather than a branch so that the loop vectorises.
    """
    xb = x[b]
    yb = y[b]
    zb = z[b]
    vxb = vx[b]
    vyb = vy[b]
    vzb = vz[b]
    spb = sp[b]
    xi = xb[i]
    yi = yb[i]
    zi = zb[i]
    cnt = 0.0
    cx = 0.0
    cy = 0.0
    cz = 0.0
    ax = 0.0
    ay = 0.0
    az = 0.0
    spd = 0.0
    for j in range(xb.shape[0]):
        dx = xb[j] - xi
        dy = yb[j] - yi
        dz = zb[j] - zi
        d2 = dx * dx + dy * dy + dz * dz
        row[j] = d2
        w = 1.0 if d2 < R2 else 0.0
        cnt += w
        cx += w * dx
        cy += w * dy
        cz += w * dz
        ax += w * vxb[j]
        ay += w * vyb[j]
        az += w * vzb[j]
        spd += w * spb[j]
    return cnt, cx, cy, cz, ax, ay, az, spd


@njit(parallel=True, cache=True, fastmath=_FAST)
def _metric_frame(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    vz: np.ndarray,
    sp: np.ndarray,
    J: np.ndarray,
    R: float,
    R0: float,
    eta: float,
    out: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
) -> None:
    """One frame of the metric model from the state (x..vz, sp) into out (6, B, N).

    out holds the new x, y, z, vx, vy, vz. nn[b, i] receives agent i's
    nearest-neighbour distance in m in the input state.
    """
    B, N = x.shape
    for k in prange(B * N):
        b = k // N
        i = k - b * N
        row = rows[numba.get_thread_id()]
        cnt, cx, cy, cz, ax, ay, az, spd = _metric_sums(x, y, z, vx, vy, vz, sp, b, i, R * R, row)
        best, j1 = _nearest_other(row, i)
        dmin = math.sqrt(best)
        nn[b, i] = dmin
        xi = x[b, i]
        yi = y[b, i]
        zi = z[b, i]
        # v_C = unit(mean_{N_i} X_j - X_i)  (eq:VC_metric)
        ucx, ucy, ucz = _unit(cx / cnt, cy / cnt, cz / cnt)
        # v_A = unit(sum_{N_i} V_j)  (eq:VA_metric)
        uax, uay, uaz = _unit(ax, ay, az)
        # v_S = -unit(X_j1 - X_i) if r_i,j1 < R0, else 0  (eq:VS_metric_mod)
        usx = 0.0
        usy = 0.0
        usz = 0.0
        if j1 >= 0 and dmin < R0:
            sx, sy, sz = _unit(x[b, j1] - xi, y[b, j1] - yi, z[b, j1] - zi)
            usx = -sx
            usy = -sy
            usz = -sz
        j_c = J[b, i, 0]
        j_a = J[b, i, 1]
        j_s = J[b, i, 2]
        # b = J1 v_C + J2 v_A + J3 v_S;  e = unit(unit(b) + eta unit(V_i))
        ex, ey, ez = _heading(
            j_c * ucx + j_a * uax + j_s * usx,
            j_c * ucy + j_a * uay + j_s * usy,
            j_c * ucz + j_a * uaz + j_s * usz,
            vx[b, i],
            vy[b, i],
            vz[b, i],
            eta,
        )
        # |V_i(l+1)| = mean_{N_i} |V_j(l)|;  X_i(l+1) = X_i(l) + V_i(l+1)
        s = spd / cnt
        out[3, b, i] = s * ex
        out[4, b, i] = s * ey
        out[5, b, i] = s * ez
        out[0, b, i] = xi + s * ex
        out[1, b, i] = yi + s * ey
        out[2, b, i] = zi + s * ez


# ----------------------------------------------------------------------------------
# Topological model (SPEC section 3)
# ----------------------------------------------------------------------------------


@njit(inline="always")
def _select_nearest(row: np.ndarray, i: int, n_c: int, dist: np.ndarray, idx: np.ndarray) -> None:
    """dist[:n_c], idx[:n_c] = the n_c smallest row[j], j != i, ascending.

    Insertion into a sorted list; the strict > keeps the lower index first among
    equal distances.
    """
    m = 0
    for j in range(row.shape[0]):
        if j == i:
            continue
        d2 = row[j]
        if m < n_c or d2 < dist[m - 1]:
            p = m if m < n_c else n_c - 1
            while p > 0 and dist[p - 1] > d2:
                dist[p] = dist[p - 1]
                idx[p] = idx[p - 1]
                p -= 1
            dist[p] = d2
            idx[p] = j
            if m < n_c:
                m += 1


@njit(parallel=True, cache=True, fastmath=_FAST)
def _topological_frame(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    vz: np.ndarray,
    sp: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    n_c: int,
    R0: float,
    nearest_separation: bool,
    eta: float,
    out: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
    dists: np.ndarray,
    idxs: np.ndarray,
) -> None:
    """One frame of the topological model from the state into out (6, B, N).

    rows (threads, N), dists (threads, n_c) and idxs (threads, n_c) are scratch.
    """
    B, N = x.shape
    # Centre of mass of each flock, for the global cohesion v_GC.
    com = np.zeros((B, 3))
    for b in range(B):
        for i in range(N):
            com[b, 0] += x[b, i]
            com[b, 1] += y[b, i]
            com[b, 2] += z[b, i]
    com /= N
    for k in prange(B * N):
        b = k // N
        i = k - b * N
        t = numba.get_thread_id()
        row = rows[t]
        dist = dists[t]
        idx = idxs[t]
        _distances_row(x, y, z, b, i, row)
        _select_nearest(row, i, n_c, dist, idx)  # T_i: the n_c nearest others
        nn[b, i] = math.sqrt(dist[0])
        xi = x[b, i]
        yi = y[b, i]
        zi = z[b, i]
        cx = 0.0
        cy = 0.0
        cz = 0.0
        ax = 0.0
        ay = 0.0
        az = 0.0
        sx = 0.0
        sy = 0.0
        sz = 0.0
        spd = 0.0
        n_in = 0
        ri = abs(r0[b, i])
        for n in range(n_c):
            j = idx[n]
            dx = x[b, j] - xi
            dy = y[b, j] - yi
            dz = z[b, j] - zi
            cx += dx
            cy += dy
            cz += dz
            ax += vx[b, j]
            ay += vy[b, j]
            az += vz[b, j]
            # Theta(R_n - r_i,j(n)) with R_n = |r0_i| n^(1/3)  (eq:VS_topo_mod)
            if math.sqrt(dist[n]) < ri * (n + 1.0) ** (1.0 / 3.0):
                sx += dx
                sy += dy
                sz += dz
                spd += sp[b, j]
                n_in += 1
        if nearest_separation and math.sqrt(dist[0]) < R0:
            # Non-faithful option: the metric model's nearest-neighbour separation
            # added to the topological sum (docs/MODEL.md).
            j = idx[0]
            sx += x[b, j] - xi
            sy += y[b, j] - yi
            sz += z[b, j] - zi
        # v_TC = unit(mean_{T_i} X_j - X_i)  (eq:VC_topo, with the mean: SPEC section 3)
        utx, uty, utz = _unit(cx / n_c, cy / n_c, cz / n_c)
        # v_TA = unit(sum_{T_i} V_j)  (eq:VA_topo)
        uax, uay, uaz = _unit(ax, ay, az)
        # v_MS = -unit(sum_n Theta(...) (X_j(n) - X_i))  (eq:VS_topo_mod)
        umx, umy, umz = _unit(sx, sy, sz)
        # v_GC = unit(mean_all X_j - X_i)  (eq:VGC_topo, with the mean)
        ugx, ugy, ugz = _unit(com[b, 0] - xi, com[b, 1] - yi, com[b, 2] - zi)
        j1 = J[b, i, 0]
        j2 = J[b, i, 1]
        j3 = J[b, i, 2]
        j4 = J[b, i, 3]
        ex, ey, ez = _heading(
            j1 * utx + j2 * uax - j3 * umx + j4 * ugx,
            j1 * uty + j2 * uay - j3 * umy + j4 * ugy,
            j1 * utz + j2 * uaz - j3 * umz + j4 * ugz,
            vx[b, i],
            vy[b, i],
            vz[b, i],
            eta,
        )
        # Speed: mean |V_j(n)| over the neighbours inside R_n; none: keep own speed.
        s = spd / n_in if n_in > 0 else sp[b, i]
        out[3, b, i] = s * ex
        out[4, b, i] = s * ey
        out[5, b, i] = s * ez
        out[0, b, i] = xi + s * ex
        out[1, b, i] = yi + s * ey
        out[2, b, i] = zi + s * ez


# ----------------------------------------------------------------------------------
# Drivers: n_frames frames, with the per-frame statistics
# ----------------------------------------------------------------------------------


@njit(cache=True)
def _run(
    model: int,
    X: np.ndarray,
    V: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    R: float,
    R0: float,
    eta: float,
    n_c: int,
    nearest_separation: bool,
    n_frames: int,
    min_nn: np.ndarray,
    radius: np.ndarray,
    threads: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Advance model 0 (metric) or 1 (topological) by n_frames frames.

    threads bounds numba's thread ids (the size of the scratch rows).
    """
    B, N, _ = X.shape
    a = np.empty((6, B, N))
    a[0], a[1], a[2] = _split(X)
    a[3], a[4], a[5] = _split(V)
    c = np.empty_like(a)
    sp = np.empty((B, N))
    nn = np.empty((B, N))
    rows = np.empty((threads, N))
    dists = np.empty((threads, max(n_c, 1)))
    idxs = np.zeros((threads, max(n_c, 1)), dtype=np.int64)
    for f in range(n_frames):
        _speeds(a[3], a[4], a[5], sp)
        if model == 0:
            _metric_frame(a[0], a[1], a[2], a[3], a[4], a[5], sp, J, R, R0, eta, c, nn, rows)
        else:
            _topological_frame(
                a[0], a[1], a[2], a[3], a[4], a[5], sp, J, r0, n_c, R0,
                nearest_separation, eta, c, nn, rows, dists, idxs,
            )  # fmt: skip
        if f > 0:  # nn describes the input state, i.e. the state after frame f - 1
            for b in range(B):
                min_nn[b, f - 1] = nn[b].min()
        _radius_into(c[0], c[1], c[2], radius, f)
        a, c = c, a
    if n_frames > 0:
        _nearest_distance(a[0], a[1], a[2], rows, nn)
        for b in range(B):
            min_nn[b, n_frames - 1] = nn[b].min()
    return _join(a[0], a[1], a[2]), _join(a[3], a[4], a[5])


def _threads() -> int:
    """The largest number of threads numba may use (an upper bound of its thread ids)."""
    return int(numba.config.NUMBA_NUM_THREADS)


def run_metric(
    X: np.ndarray,
    V: np.ndarray,
    J: np.ndarray,
    R: float,
    R0: float,
    eta: float,
    n_frames: int,
    min_nn: np.ndarray,
    radius: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Advance the metric model by n_frames; fill min_nn and radius (B, n_frames)."""
    r0 = np.zeros((1, 1))
    return _run(0, X, V, J, r0, R, R0, eta, 0, False, n_frames, min_nn, radius, _threads())


def run_topological(
    X: np.ndarray,
    V: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    n_c: int,
    R0: float,
    nearest_separation: bool,
    eta: float,
    n_frames: int,
    min_nn: np.ndarray,
    radius: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Advance the topological model by n_frames; fill min_nn and radius (B, n_frames)."""
    return _run(
        1, X, V, J, r0, 0.0, R0, eta, n_c, nearest_separation, n_frames, min_nn, radius, _threads()
    )
