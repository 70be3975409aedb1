"""Compiled (numba) kernels of one synchronous BOIDS frame. Private: use `flock_env.dynamics`.

Each kernel advances B flocks of N agents by `n_frames` frames. The work of
one frame is split over agents (a flat prange over B x N), and every agent's
new state depends only on the previous frame, so the result does not depend on
the number of threads or on how many flocks share the batch.

All arrays are float64 and C-contiguous:
    X, V  (B, N, 3)  positions in m, velocities in m per frame
    J     (B, N, K)  interaction weights (K = 3 metric, 4 topological)
    r0    (B, N)     per-agent separation radius base in m (topological)
Outputs:
    min_nn (B, n_frames)  min over agents of the nearest-neighbour distance (m)
                          of the state after each frame
    radius (B, n_frames)  max_i |X_i - mean X| (m) of the state after each frame
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# The separation test and the collision statistic both use the nearest other
# agent; for the last frame of a run there is no following step to compute it,
# so `_nearest_distance` is called once per run (n_frames + 1 passes for n frames).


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
    """e = unit(unit(b) + eta unit(V_i)) (eq:BOIDS_metric / eq:BOIDS_topo)."""
    ux, uy, uz = _unit(bx, by, bz)
    wx, wy, wz = _unit(vx, vy, vz)
    return _unit(ux + eta * wx, uy + eta * wy, uz + eta * wz)


@njit(cache=True)
def _radius_into(X: np.ndarray, out: np.ndarray, col: int) -> None:
    """out[b, col] = max_i |X_i - mean X| for each flock b (sequential per flock)."""
    B, N, _ = X.shape
    for b in range(B):
        cx = 0.0
        cy = 0.0
        cz = 0.0
        for i in range(N):
            cx += X[b, i, 0]
            cy += X[b, i, 1]
            cz += X[b, i, 2]
        cx /= N
        cy /= N
        cz /= N
        r2 = 0.0
        for i in range(N):
            dx = X[b, i, 0] - cx
            dy = X[b, i, 1] - cy
            dz = X[b, i, 2] - cz
            d2 = dx * dx + dy * dy + dz * dz
            if d2 > r2:
                r2 = d2
        out[b, col] = math.sqrt(r2)


@njit(parallel=True, cache=True)
def _nearest_distance(X: np.ndarray, nn: np.ndarray) -> None:
    """nn[b, i] = distance in m from agent i to its nearest other agent."""
    B, N, _ = X.shape
    for k in prange(B * N):
        b = k // N
        i = k - b * N
        best = np.inf
        for j in range(N):
            if j != i:
                dx = X[b, j, 0] - X[b, i, 0]
                dy = X[b, j, 1] - X[b, i, 1]
                dz = X[b, j, 2] - X[b, i, 2]
                d2 = dx * dx + dy * dy + dz * dz
                if d2 < best:
                    best = d2
        nn[b, i] = math.sqrt(best)


@njit(parallel=True, cache=True)
def _metric_frame(
    X: np.ndarray,
    V: np.ndarray,
    J: np.ndarray,
    R: float,
    R0: float,
    eta: float,
    Xo: np.ndarray,
    Vo: np.ndarray,
    nn: np.ndarray,
) -> None:
    """One frame of the metric model (SPEC section 2) from (X, V) into (Xo, Vo).

    Also writes nn[b, i], agent i's nearest-neighbour distance in the input state.
    """
    B, N, _ = X.shape
    R2 = R * R
    for k in prange(B * N):
        b = k // N
        i = k - b * N
        xi = X[b, i, 0]
        yi = X[b, i, 1]
        zi = X[b, i, 2]
        # Sums over the metric neighbourhood N_i = {j : r_ij < R}, i included.
        cnt = 0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        ax = 0.0
        ay = 0.0
        az = 0.0
        spd = 0.0
        best = np.inf
        j1 = -1
        for j in range(N):
            dx = X[b, j, 0] - xi
            dy = X[b, j, 1] - yi
            dz = X[b, j, 2] - zi
            d2 = dx * dx + dy * dy + dz * dz
            if j != i and d2 < best:
                best = d2
                j1 = j
            if d2 < R2:
                cnt += 1
                cx += dx
                cy += dy
                cz += dz
                vx = V[b, j, 0]
                vy = V[b, j, 1]
                vz = V[b, j, 2]
                ax += vx
                ay += vy
                az += vz
                spd += math.sqrt(vx * vx + vy * vy + vz * vz)
        # v_C = unit(mean_{N_i} X_j - X_i)  (eq:VC_metric)
        ucx, ucy, ucz = _unit(cx / cnt, cy / cnt, cz / cnt)
        # v_A = unit(sum_{N_i} V_j)  (eq:VA_metric)
        uax, uay, uaz = _unit(ax, ay, az)
        # v_S = -unit(X_j1 - X_i) if r_i,j1 < R0 (eq:VS_metric_mod)
        usx = 0.0
        usy = 0.0
        usz = 0.0
        dmin = math.sqrt(best)
        nn[b, i] = dmin
        if j1 >= 0 and dmin < R0:
            sx, sy, sz = _unit(X[b, j1, 0] - xi, X[b, j1, 1] - yi, X[b, j1, 2] - zi)
            usx = -sx
            usy = -sy
            usz = -sz
        j_c = J[b, i, 0]
        j_a = J[b, i, 1]
        j_s = J[b, i, 2]
        bx = j_c * ucx + j_a * uax + j_s * usx
        by = j_c * ucy + j_a * uay + j_s * usy
        bz = j_c * ucz + j_a * uaz + j_s * usz
        ex, ey, ez = _heading(bx, by, bz, V[b, i, 0], V[b, i, 1], V[b, i, 2], eta)
        # |V_i(l+1)| = mean_{N_i} |V_j(l)|; X_i(l+1) = X_i(l) + V_i(l+1)
        s = spd / cnt
        Vo[b, i, 0] = s * ex
        Vo[b, i, 1] = s * ey
        Vo[b, i, 2] = s * ez
        Xo[b, i, 0] = xi + s * ex
        Xo[b, i, 1] = yi + s * ey
        Xo[b, i, 2] = zi + s * ez


@njit(parallel=True, cache=True)
def _topological_frame(
    X: np.ndarray,
    V: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    n_c: int,
    R0: float,
    nearest_separation: bool,
    eta: float,
    Xo: np.ndarray,
    Vo: np.ndarray,
    nn: np.ndarray,
    work_d: np.ndarray,
    work_j: np.ndarray,
) -> None:
    """One frame of the topological model (SPEC section 3) from (X, V) into (Xo, Vo).

    work_d (B*N, n_c) float and work_j (B*N, n_c) int are scratch rows holding each
    agent's n_c nearest others, sorted by distance (ties: lower index first).
    """
    B, N, _ = X.shape
    # Centre of mass of each flock, for the global cohesion v_GC.
    com = np.zeros((B, 3))
    for b in range(B):
        for i in range(N):
            com[b, 0] += X[b, i, 0]
            com[b, 1] += X[b, i, 1]
            com[b, 2] += X[b, i, 2]
        com[b, 0] /= N
        com[b, 1] /= N
        com[b, 2] /= N
    for k in prange(B * N):
        b = k // N
        i = k - b * N
        xi = X[b, i, 0]
        yi = X[b, i, 1]
        zi = X[b, i, 2]
        dist = work_d[k]
        idx = work_j[k]
        m = 0  # how many of the n_c slots are filled
        for j in range(N):
            if j == i:
                continue
            dx = X[b, j, 0] - xi
            dy = X[b, j, 1] - yi
            dz = X[b, j, 2] - zi
            d2 = dx * dx + dy * dy + dz * dz
            if m < n_c or d2 < dist[m - 1]:
                # Insertion into the sorted list; strict > keeps the lower index
                # first among equal distances.
                p = m if m < n_c else n_c - 1
                while p > 0 and dist[p - 1] > d2:
                    dist[p] = dist[p - 1]
                    idx[p] = idx[p - 1]
                    p -= 1
                dist[p] = d2
                idx[p] = j
                if m < n_c:
                    m += 1
        nn[b, i] = math.sqrt(dist[0])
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
            dx = X[b, j, 0] - xi
            dy = X[b, j, 1] - yi
            dz = X[b, j, 2] - zi
            cx += dx
            cy += dy
            cz += dz
            vx = V[b, j, 0]
            vy = V[b, j, 1]
            vz = V[b, j, 2]
            ax += vx
            ay += vy
            az += vz
            # Theta(R_n - r_i,j(n)) with R_n = |r0_i| n^(1/3)  (eq:VS_topo_mod)
            if math.sqrt(dist[n]) < ri * (n + 1.0) ** (1.0 / 3.0):
                sx += dx
                sy += dy
                sz += dz
                spd += math.sqrt(vx * vx + vy * vy + vz * vz)
                n_in += 1
        if nearest_separation and math.sqrt(dist[0]) < R0:
            # Non-faithful option: the metric model's nearest-neighbour separation
            # added to the topological sum (docs/MODEL.md).
            j = idx[0]
            sx += X[b, j, 0] - xi
            sy += X[b, j, 1] - yi
            sz += X[b, j, 2] - zi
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
        bx = j1 * utx + j2 * uax - j3 * umx + j4 * ugx
        by = j1 * uty + j2 * uay - j3 * umy + j4 * ugy
        bz = j1 * utz + j2 * uaz - j3 * umz + j4 * ugz
        vix = V[b, i, 0]
        viy = V[b, i, 1]
        viz = V[b, i, 2]
        ex, ey, ez = _heading(bx, by, bz, vix, viy, viz, eta)
        # Speed: mean |V_j(n)| over the neighbours inside R_n; none: keep own speed.
        if n_in > 0:
            s = spd / n_in
        else:
            s = math.sqrt(vix * vix + viy * viy + viz * viz)
        Vo[b, i, 0] = s * ex
        Vo[b, i, 1] = s * ey
        Vo[b, i, 2] = s * ez
        Xo[b, i, 0] = xi + s * ex
        Xo[b, i, 1] = yi + s * ey
        Xo[b, i, 2] = zi + s * ez


@njit(cache=True)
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
    B, N, _ = X.shape
    Xa = X.copy()
    Va = V.copy()
    Xb = np.empty_like(X)
    Vb = np.empty_like(V)
    nn = np.empty((B, N))
    for f in range(n_frames):
        _metric_frame(Xa, Va, J, R, R0, eta, Xb, Vb, nn)
        if f > 0:  # nn holds the state after frame f - 1
            for b in range(B):
                min_nn[b, f - 1] = nn[b].min()
        _radius_into(Xb, radius, f)
        Xa, Xb = Xb, Xa
        Va, Vb = Vb, Va
    if n_frames > 0:
        _nearest_distance(Xa, nn)
        for b in range(B):
            min_nn[b, n_frames - 1] = nn[b].min()
    return Xa, Va


@njit(cache=True)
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
    B, N, _ = X.shape
    Xa = X.copy()
    Va = V.copy()
    Xb = np.empty_like(X)
    Vb = np.empty_like(V)
    nn = np.empty((B, N))
    work_d = np.empty((B * N, n_c))
    work_j = np.empty((B * N, n_c), dtype=np.int64)
    for f in range(n_frames):
        _topological_frame(
            Xa, Va, J, r0, n_c, R0, nearest_separation, eta, Xb, Vb, nn, work_d, work_j
        )
        if f > 0:
            for b in range(B):
                min_nn[b, f - 1] = nn[b].min()
        _radius_into(Xb, radius, f)
        Xa, Xb = Xb, Xa
        Va, Vb = Vb, Va
    if n_frames > 0:
        _nearest_distance(Xa, nn)
        for b in range(B):
            min_nn[b, n_frames - 1] = nn[b].min()
    return Xa, Va
