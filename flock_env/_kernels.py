"""Compiled (numba) kernels of synchronous BOIDS frames. Private: use `flock_env.dynamics`.

`run` advances B flocks of N agents of either model by `n_frames` frames.
Inside, the state is one array S (2, 6, B, N): two buffers (frame f
reads S[f % 2] and writes S[1 - f % 2]) of the six coordinate rows x, y, z,
vx, vy, vz (structure of arrays), so that the inner loop over the other agents j
reads contiguous memory and compiles to SIMD code.

One function updates one agent (`_metric_agent`, `_topological_agent`); all
helpers are inlined into the drivers (a call per agent with a dozen array
arguments cost as much as the update itself), and the model test sits outside
the agent loops. The three drivers only differ in how they loop:
    "flocks": a prange over flocks, each thread running all frames of its flocks
              (one parallel region per call; the default when B >= 2),
    "agents": a prange over the agents of every frame (for one large flock),
    "serial": plain loops (one thread, or one small flock).
Every agent's new state depends only on the previous frame, so all three give
bit-identical results, for any number of threads and any batch size.

Interface arrays are float64 and C-contiguous:
    X, V  (B, N, 3)  positions in m, velocities in m per frame
    J     (B, N, K)  interaction weights (K = 3 metric, 4 topological)
    r0    (B, N)     per-agent separation radius base in m (topological)
`run` also returns:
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
        inv = 1.0 / n  # one division, not three (within an ulp of x / n)
        return x * inv, y * inv, z * inv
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
# Per-flock statistics
# ----------------------------------------------------------------------------------


@njit(inline="always", fastmath=_FAST)
def _distances_row(S: np.ndarray, src: int, b: int, i: int, row: np.ndarray) -> None:
    """row[j] = |X_j - X_i|^2 in m^2 for every j of flock b (row[i] = 0)."""
    x = S[src, 0, b]
    y = S[src, 1, b]
    z = S[src, 2, b]
    xi = x[i]
    yi = y[i]
    zi = z[i]
    for j in range(x.shape[0]):
        dx = x[j] - xi
        dy = y[j] - yi
        dz = z[j] - zi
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


@njit(inline="always")
def _flock_stats(S: np.ndarray, src: int, b: int, sp: np.ndarray, com: np.ndarray) -> None:
    """Speeds sp[b, i] = |V_i| (m per frame) and centre of mass com[b] (m) of flock b."""
    N = S.shape[3]
    cx = 0.0
    cy = 0.0
    cz = 0.0
    for i in range(N):
        vx = S[src, 3, b, i]
        vy = S[src, 4, b, i]
        vz = S[src, 5, b, i]
        sp[b, i] = math.sqrt(vx * vx + vy * vy + vz * vz)
        cx += S[src, 0, b, i]
        cy += S[src, 1, b, i]
        cz += S[src, 2, b, i]
    com[b, 0] = cx / N
    com[b, 1] = cy / N
    com[b, 2] = cz / N


@njit(inline="always")
def _radius(S: np.ndarray, src: int, b: int) -> float:
    """max_i |X_i - mean X| in m of flock b."""
    N = S.shape[3]
    cx = 0.0
    cy = 0.0
    cz = 0.0
    for i in range(N):
        cx += S[src, 0, b, i]
        cy += S[src, 1, b, i]
        cz += S[src, 2, b, i]
    cx /= N
    cy /= N
    cz /= N
    r2 = 0.0
    for i in range(N):
        d2 = (S[src, 0, b, i] - cx) ** 2 + (S[src, 1, b, i] - cy) ** 2
        d2 += (S[src, 2, b, i] - cz) ** 2
        if d2 > r2:
            r2 = d2
    return math.sqrt(r2)


@njit(inline="always")
def _nearest(S: np.ndarray, src: int, b: int, i: int, row: np.ndarray) -> float:
    """Distance in m from agent i of flock b to its nearest other agent."""
    _distances_row(S, src, b, i, row)
    best, _ = _nearest_other(row, i)
    return math.sqrt(best)


# ----------------------------------------------------------------------------------
# Metric model (SPEC section 2)
# ----------------------------------------------------------------------------------


@njit(inline="always", fastmath=_FAST)
def _metric_sums(
    S: np.ndarray, src: int, sp: np.ndarray, b: int, i: int, R2: float, row: np.ndarray
) -> tuple[float, float, float, float, float, float, float, float]:
    """Sums over N_i = {j : r_ij < R}, i included, and the squared distances into row.

    Returns (count, sum dx, sum dy, sum dz, sum vx, sum vy, sum vz, sum |V_j|).
    The selection is a 0/1 weight rather than a branch so that the loop vectorises.
    """
    x = S[src, 0, b]
    y = S[src, 1, b]
    z = S[src, 2, b]
    vx = S[src, 3, b]
    vy = S[src, 4, b]
    vz = S[src, 5, b]
    spb = sp[b]
    xi = x[i]
    yi = y[i]
    zi = z[i]
    cnt = 0.0
    cx = 0.0
    cy = 0.0
    cz = 0.0
    ax = 0.0
    ay = 0.0
    az = 0.0
    spd = 0.0
    for j in range(x.shape[0]):
        dx = x[j] - xi
        dy = y[j] - yi
        dz = z[j] - zi
        d2 = dx * dx + dy * dy + dz * dz
        row[j] = d2
        w = 1.0 if d2 < R2 else 0.0
        cnt += w
        cx += w * dx
        cy += w * dy
        cz += w * dz
        ax += w * vx[j]
        ay += w * vy[j]
        az += w * vz[j]
        spd += w * spb[j]
    return cnt, cx, cy, cz, ax, ay, az, spd


@njit(inline="always", fastmath=_FAST)
def _metric_agent(
    S: np.ndarray,
    src: int,
    sp: np.ndarray,
    J: np.ndarray,
    b: int,
    i: int,
    R: float,
    R0: float,
    eta: float,
    row: np.ndarray,
) -> float:
    """Write agent i of flock b at the next frame into S[1 - src] (metric model).

    Returns agent i's nearest-neighbour distance in m in the input state.
    """
    dst = 1 - src
    cnt, cx, cy, cz, ax, ay, az, spd = _metric_sums(S, src, sp, b, i, R * R, row)
    best, j1 = _nearest_other(row, i)
    dmin = math.sqrt(best)
    xi = S[src, 0, b, i]
    yi = S[src, 1, b, i]
    zi = S[src, 2, b, i]
    # v_C = unit(mean_{N_i} X_j - X_i)  (eq:VC_metric)
    ucx, ucy, ucz = _unit(cx / cnt, cy / cnt, cz / cnt)
    # v_A = unit(sum_{N_i} V_j)  (eq:VA_metric)
    uax, uay, uaz = _unit(ax, ay, az)
    # v_S = -unit(X_j1 - X_i) if r_i,j1 < R0, else 0  (eq:VS_metric_mod)
    usx = 0.0
    usy = 0.0
    usz = 0.0
    if j1 >= 0 and dmin < R0:
        sx, sy, sz = _unit(S[src, 0, b, j1] - xi, S[src, 1, b, j1] - yi, S[src, 2, b, j1] - zi)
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
        S[src, 3, b, i],
        S[src, 4, b, i],
        S[src, 5, b, i],
        eta,
    )
    # |V_i(l+1)| = mean_{N_i} |V_j(l)|;  X_i(l+1) = X_i(l) + V_i(l+1)
    s = spd / cnt
    S[dst, 3, b, i] = s * ex
    S[dst, 4, b, i] = s * ey
    S[dst, 5, b, i] = s * ez
    S[dst, 0, b, i] = xi + s * ex
    S[dst, 1, b, i] = yi + s * ey
    S[dst, 2, b, i] = zi + s * ez
    return dmin


# ----------------------------------------------------------------------------------
# Topological model (SPEC section 3)
# ----------------------------------------------------------------------------------


#: speed_rule codes: mean |V_j| over the n with r < R_n (faithful), or over all n_c.
SPEED_INSIDE_RN = 0
SPEED_ALL_NC = 1
#: separation codes: the weight w of X_j(n) - X_i in v_MS: 1, 1/r, 1/r^2.
SEP_RAW = 0
SEP_UNIT = 1
SEP_INVERSE_DISTANCE = 2
SPEED_RULES = {"inside_Rn": SPEED_INSIDE_RN, "all_nc": SPEED_ALL_NC}
SEPARATIONS = {"raw": SEP_RAW, "unit": SEP_UNIT, "inverse_distance": SEP_INVERSE_DISTANCE}


@njit(inline="always")
def _separation_weight(d2: float, separation: int) -> float:
    """Weight of X_j(n) - X_i (at squared distance d2 = r^2 in m^2) in the sum of v_MS.

    SEP_RAW: 1 (eq:VS_topo_mod); SEP_UNIT: 1/r (unit vectors); SEP_INVERSE_DISTANCE:
    1/r^2 (unit vectors weighted by 1/r). A coincident neighbour (r = 0) has no
    direction: it adds nothing, as unit(0) = 0.
    """
    if separation == SEP_RAW:
        return 1.0
    if d2 <= 0.0:
        return 0.0
    if separation == SEP_UNIT:
        return 1.0 / math.sqrt(d2)
    return 1.0 / d2


#: n_c with a selection compiled for it (its compare-exchange chain unrolled and
#: held in registers); other n_c take the generic selection (about 1.6x slower).
UNROLLED_NC = 6


@njit(inline="always")
def _select_unrolled(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    lo: int,
    hi: int,
    K: int,
    topd: np.ndarray,
    topj: np.ndarray,
) -> None:
    """T_i for i = lo..hi-1, the n_c = K nearest others, sorted.

    topd[k, i - lo], topj[k, i - lo] = the k-th smallest |X_j - X_i|^2 (m^2) over
    j != i, ascending, and its index j (as a float); x, y, z: (N,) positions in m
    of one flock.

    One pass over j; for each j the loop over i is branch-free and vectorises: j
    enters every agent's sorted list by a chain of K compare-exchanges (a sorting
    network for one new element). The order is by (distance, index), so among
    equal distances the lower index comes first, as with a stable sort (an
    element pushed down the chain by j must stay before its equals). K must be a
    compile-time constant here (so that the chain unrolls into registers); see
    `_select_generic`.
    """
    m = hi - lo
    for k in range(K):
        for ii in range(m):
            topd[k, ii] = np.inf
            topj[k, ii] = -1.0
    for j in range(x.shape[0]):
        xj = x[j]
        yj = y[j]
        zj = z[j]
        fj = float(j)
        for ii in range(m):
            i = lo + ii
            dx = x[i] - xj
            dy = y[i] - yj
            dz = z[i] - zj
            d = dx * dx + dy * dy + dz * dz
            d = np.inf if i == j else d
            c = fj
            for k in range(K):
                t = topd[k, ii]
                tj = topj[k, ii]
                # (d, c) before (t, tj) in the order (distance, index)
                less = (d < t) | ((d == t) & (c < tj))
                topd[k, ii] = d if less else t
                topj[k, ii] = c if less else tj
                d = t if less else d
                c = tj if less else c


@njit(inline="always")
def _select_generic(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    lo: int,
    hi: int,
    K: int,
    topd: np.ndarray,
    topj: np.ndarray,
    cur: np.ndarray,
) -> None:
    """`_select_unrolled` for any K (a runtime value).

    The same compare-exchange chain, one vectorised pass over i per rank k, the
    travelling element kept in cur (2, N) scratch.
    """
    m = hi - lo
    for k in range(K):
        for ii in range(m):
            topd[k, ii] = np.inf
            topj[k, ii] = -1.0
    dcur = cur[0]
    ccur = cur[1]
    for j in range(x.shape[0]):
        xj = x[j]
        yj = y[j]
        zj = z[j]
        fj = float(j)
        for ii in range(m):
            i = lo + ii
            dx = x[i] - xj
            dy = y[i] - yj
            dz = z[i] - zj
            d = dx * dx + dy * dy + dz * dz
            dcur[ii] = np.inf if i == j else d
            ccur[ii] = fj
        for k in range(K):
            tk = topd[k]
            jk = topj[k]
            for ii in range(m):
                t = tk[ii]
                tj = jk[ii]
                d = dcur[ii]
                c = ccur[ii]
                less = (d < t) | ((d == t) & (c < tj))
                tk[ii] = d if less else t
                jk[ii] = c if less else tj
                dcur[ii] = t if less else d
                ccur[ii] = tj if less else c


@njit(inline="always")
def _topological_agent(
    S: np.ndarray,
    src: int,
    sp: np.ndarray,
    com: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    b: int,
    i: int,
    n_c: int,
    R0: float,
    nearest_separation: bool,
    speed_rule: int,
    separation: int,
    eta: float,
    topd: np.ndarray,
    topj: np.ndarray,
    ii: int,
    cbrt: np.ndarray,
) -> None:
    """Write agent i of flock b at the next frame into S[1 - src] (topological model).

    topd[:n_c, ii], topj[:n_c, ii]: T_i, the squared distances (m^2, ascending) and
    indices of agent i's n_c nearest others (`_select_*`); cbrt[n - 1] = n^(1/3).
    speed_rule: SPEED_INSIDE_RN or SPEED_ALL_NC; separation: SEP_RAW, SEP_UNIT or
    SEP_INVERSE_DISTANCE (docs/MODEL.md, "Readings").
    """
    dst = 1 - src
    xi = S[src, 0, b, i]
    yi = S[src, 1, b, i]
    zi = S[src, 2, b, i]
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
    spd_all = 0.0
    n_in = 0
    ri = abs(r0[b, i])
    for n in range(n_c):
        j = int(topj[n, ii])
        dx = S[src, 0, b, j] - xi
        dy = S[src, 1, b, j] - yi
        dz = S[src, 2, b, j] - zi
        cx += dx
        cy += dy
        cz += dz
        ax += S[src, 3, b, j]
        ay += S[src, 4, b, j]
        az += S[src, 5, b, j]
        spd_all += sp[b, j]
        # Theta(R_n - r_i,j(n)) with R_n = |r0_i| n^(1/3)  (eq:VS_topo_mod),
        # compared as r^2 < R_n^2 (no square root).
        d2 = topd[n, ii]
        rn = ri * cbrt[n]
        if d2 < rn * rn:
            if separation == SEP_RAW:
                sx += dx
                sy += dy
                sz += dz
            else:
                w = _separation_weight(d2, separation)
                sx += w * dx
                sy += w * dy
                sz += w * dz
            spd += sp[b, j]
            n_in += 1
    if nearest_separation and topd[0, ii] < R0 * R0:
        # Non-faithful option: the metric model's nearest-neighbour separation
        # added to the topological sum, with the same weight (docs/MODEL.md).
        j = int(topj[0, ii])
        w = _separation_weight(topd[0, ii], separation)
        sx += w * (S[src, 0, b, j] - xi)
        sy += w * (S[src, 1, b, j] - yi)
        sz += w * (S[src, 2, b, j] - zi)
    # v_TC = unit(mean_{T_i} X_j - X_i)  (eq:VC_topo, with the mean: SPEC section 3)
    utx, uty, utz = _unit(cx / n_c, cy / n_c, cz / n_c)
    # v_TA = unit(sum_{T_i} V_j)  (eq:VA_topo)
    uax, uay, uaz = _unit(ax, ay, az)
    # v_MS = -unit(sum_n Theta(...) w_n (X_j(n) - X_i))  (eq:VS_topo_mod, w_n = 1 raw)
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
        S[src, 3, b, i],
        S[src, 4, b, i],
        S[src, 5, b, i],
        eta,
    )
    # Speed: mean |V_j(n)| over the neighbours inside R_n (or over all n_c with
    # SPEED_ALL_NC); none: keep own speed.
    if speed_rule == SPEED_ALL_NC:
        s = spd_all / n_c
    else:
        s = spd / n_in if n_in > 0 else sp[b, i]
    S[dst, 3, b, i] = s * ex
    S[dst, 4, b, i] = s * ey
    S[dst, 5, b, i] = s * ez
    S[dst, 0, b, i] = xi + s * ex
    S[dst, 1, b, i] = yi + s * ey
    S[dst, 2, b, i] = zi + s * ez


# ----------------------------------------------------------------------------------
# Drivers: n_frames frames, with the per-frame statistics
# ----------------------------------------------------------------------------------


@njit(cache=True)
def _frame(
    model: int,
    S: np.ndarray,
    src: int,
    sp: np.ndarray,
    com: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    b: int,
    lo: int,
    hi: int,
    R: float,
    R0: float,
    eta: float,
    n_c: int,
    nearest_separation: bool,
    speed_rule: int,
    separation: int,
    nn: np.ndarray,
    rows: np.ndarray,
    dists: np.ndarray,
    t: int,
    cbrt: np.ndarray,
) -> None:
    """Write agents lo..hi-1 of flock b at the next frame into S[1 - src].

    nn[b, i] receives agent i's nearest-neighbour distance in m in the input state.
    Every driver calls this one compiled function for every agent update, so that
    all drivers run the same machine code and agree bit for bit. The model test is
    outside the agent loops so that each loop holds one model. The scratch arrays
    are passed whole with the thread's slot t (a slice taken inside a prange has
    another array type, so it would compile another, not bit-identical, version).
    """
    if model == 0:
        _frame_metric(S, src, sp, J, b, lo, hi, R, R0, eta, nn, rows, t)
    else:
        _frame_topological(
            S, src, sp, com, J, r0, b, lo, hi, n_c, R0, nearest_separation, speed_rule,
            separation, eta, nn, rows, dists, t, cbrt,
        )  # fmt: skip


@njit(cache=True, fastmath=_FAST)
def _frame_metric(
    S: np.ndarray,
    src: int,
    sp: np.ndarray,
    J: np.ndarray,
    b: int,
    lo: int,
    hi: int,
    R: float,
    R0: float,
    eta: float,
    nn: np.ndarray,
    rows: np.ndarray,
    t: int,
) -> None:
    """`_frame` of the metric model. Reassociated sums: the loops over j vectorise."""
    row = rows[t, 0]
    for i in range(lo, hi):
        nn[b, i] = _metric_agent(S, src, sp, J, b, i, R, R0, eta, row)


@njit(cache=True)
def _frame_topological(
    S: np.ndarray,
    src: int,
    sp: np.ndarray,
    com: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    b: int,
    lo: int,
    hi: int,
    n_c: int,
    R0: float,
    nearest_separation: bool,
    speed_rule: int,
    separation: int,
    eta: float,
    nn: np.ndarray,
    rows: np.ndarray,
    dists: np.ndarray,
    t: int,
    cbrt: np.ndarray,
) -> None:
    """`_frame` of the topological model, in strict IEEE order.

    Its sums over the n_c neighbours are short; reassociating them would let the
    optimiser change results from one calling context to another.
    """
    topd = dists[t, 0]
    topj = dists[t, 1]
    x = S[src, 0, b]
    y = S[src, 1, b]
    z = S[src, 2, b]
    # T_i of agents lo..hi-1; the n_c of the paper gets the unrolled selection.
    if n_c == UNROLLED_NC:
        _select_unrolled(x, y, z, lo, hi, UNROLLED_NC, topd, topj)
    else:
        _select_generic(x, y, z, lo, hi, n_c, topd, topj, rows[t])
    for i in range(lo, hi):
        ii = i - lo
        _topological_agent(
            S, src, sp, com, J, r0, b, i, n_c, R0, nearest_separation, speed_rule,
            separation, eta, topd, topj, ii, cbrt,
        )  # fmt: skip
        nn[b, i] = math.sqrt(topd[0, ii])


@njit(cache=True)
def _stats(S: np.ndarray, src: int, b: int, sp: np.ndarray, com: np.ndarray) -> None:
    """Speeds and centre of mass of flock b (`_flock_stats`), compiled once for all drivers."""
    _flock_stats(S, src, b, sp, com)


@njit(cache=True)
def _final_nn(
    S: np.ndarray, src: int, b: int, lo: int, hi: int, nn: np.ndarray, rows: np.ndarray, t: int
) -> None:
    """nn[b, i] = nearest-neighbour distance in m of agent i in S[src], i = lo..hi-1."""
    row = rows[t, 0]
    for i in range(lo, hi):
        nn[b, i] = _nearest(S, src, b, i, row)


@njit(cache=True)
def _advance_flock(
    model: int,
    S: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    b: int,
    R: float,
    R0: float,
    eta: float,
    n_c: int,
    nearest_separation: bool,
    speed_rule: int,
    separation: int,
    n_frames: int,
    min_nn: np.ndarray,
    radius: np.ndarray,
    sp: np.ndarray,
    com: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
    dists: np.ndarray,
    t: int,
    cbrt: np.ndarray,
) -> None:
    """Run all n_frames frames of flock b serially, with the scratch slot t."""
    N = S.shape[3]
    for f in range(n_frames):
        src = f % 2
        _stats(S, src, b, sp, com)
        _frame(
            model, S, src, sp, com, J, r0, b, 0, N, R, R0, eta, n_c, nearest_separation,
            speed_rule, separation, nn, rows, dists, t, cbrt,
        )  # fmt: skip
        if f > 0:  # nn describes the input state, i.e. the state after frame f - 1
            min_nn[b, f - 1] = nn[b].min()
        radius[b, f] = _radius(S, 1 - src, b)
    if n_frames > 0:
        _final_nn(S, n_frames % 2, b, 0, N, nn, rows, t)
        min_nn[b, n_frames - 1] = nn[b].min()


@njit(parallel=True, cache=True)
def _run_by_flock(
    model: int,
    S: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    R: float,
    R0: float,
    eta: float,
    n_c: int,
    nearest_separation: bool,
    speed_rule: int,
    separation: int,
    n_frames: int,
    min_nn: np.ndarray,
    radius: np.ndarray,
    sp: np.ndarray,
    com: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
    dists: np.ndarray,
    cbrt: np.ndarray,
) -> None:
    """Driver "flocks": each thread runs every frame of its share of the flocks."""
    for b in prange(S.shape[2]):
        t = numba.get_thread_id()
        _advance_flock(
            model, S, J, r0, b, R, R0, eta, n_c, nearest_separation, speed_rule, separation,
            n_frames, min_nn, radius, sp, com, nn, rows, dists, t, cbrt,
        )  # fmt: skip


@njit(cache=True)
def _run_serial(
    model: int,
    S: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    R: float,
    R0: float,
    eta: float,
    n_c: int,
    nearest_separation: bool,
    speed_rule: int,
    separation: int,
    n_frames: int,
    min_nn: np.ndarray,
    radius: np.ndarray,
    sp: np.ndarray,
    com: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
    dists: np.ndarray,
    cbrt: np.ndarray,
) -> None:
    """Driver "serial": one thread, flock after flock."""
    for b in range(S.shape[2]):
        _advance_flock(
            model, S, J, r0, b, R, R0, eta, n_c, nearest_separation, speed_rule, separation,
            n_frames, min_nn, radius, sp, com, nn, rows, dists, 0, cbrt,
        )  # fmt: skip


#: Agents per work item of the "agents" driver.
AGENT_CHUNK = 32


@njit(parallel=True, cache=True)
def _run_by_agent(
    model: int,
    S: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    R: float,
    R0: float,
    eta: float,
    n_c: int,
    nearest_separation: bool,
    speed_rule: int,
    separation: int,
    n_frames: int,
    min_nn: np.ndarray,
    radius: np.ndarray,
    sp: np.ndarray,
    com: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
    dists: np.ndarray,
    cbrt: np.ndarray,
) -> None:
    """Driver "agents": every frame is split over chunks of AGENT_CHUNK agents."""
    B = S.shape[2]
    N = S.shape[3]
    per = (N + AGENT_CHUNK - 1) // AGENT_CHUNK
    for f in range(n_frames):
        src = f % 2
        for b in range(B):
            _stats(S, src, b, sp, com)
        for k in prange(B * per):
            b = k // per
            lo = (k - b * per) * AGENT_CHUNK
            hi = min(lo + AGENT_CHUNK, N)
            t = numba.get_thread_id()
            _frame(
                model, S, src, sp, com, J, r0, b, lo, hi, R, R0, eta, n_c, nearest_separation,
                speed_rule, separation, nn, rows, dists, t, cbrt,
            )  # fmt: skip
        for b in range(B):
            if f > 0:
                min_nn[b, f - 1] = nn[b].min()
            radius[b, f] = _radius(S, 1 - src, b)
    if n_frames > 0:
        last = n_frames % 2
        for k in prange(B * per):
            b = k // per
            lo = (k - b * per) * AGENT_CHUNK
            hi = min(lo + AGENT_CHUNK, N)
            _final_nn(S, last, b, lo, hi, nn, rows, numba.get_thread_id())
        for b in range(B):
            min_nn[b, n_frames - 1] = nn[b].min()


# ----------------------------------------------------------------------------------
# Entry points
# ----------------------------------------------------------------------------------

#: One flock with at least this many agents is split over threads agent by agent.
AGENT_SPLIT_MIN_N = 400

DRIVERS = ("auto", "flocks", "agents", "serial")


@njit(cache=True)
def _cube_roots(k: int) -> np.ndarray:
    """(k,) table of n^(1/3), n = 1..k: the R_n = |r0| n^(1/3) factors (eq:VS_topo_mod)."""
    out = np.empty(k)
    for n in range(k):
        out[n] = (n + 1.0) ** (1.0 / 3.0)
    return out


def choose_driver(B: int, N: int, threads: int) -> str:
    """The driver "auto" picks: serial for one thread or one small flock, else parallel."""
    if threads <= 1:
        return "serial"
    if B >= 2:
        return "flocks"
    return "agents" if N >= AGENT_SPLIT_MIN_N else "serial"


def run(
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
    driver: str = "auto",
    speed_rule: int = SPEED_INSIDE_RN,
    separation: int = SEP_RAW,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Advance model 0 (metric) or 1 (topological) by n_frames frames.

    Returns (X, V, min_nn (B, n_frames), radius (B, n_frames)).
    """
    B, N, _ = X.shape
    threads = numba.get_num_threads()
    if driver == "auto":
        driver = choose_driver(B, N, threads)
    S = np.empty((2, 6, B, N))
    S[0, :3] = np.moveaxis(X, 2, 0)
    S[0, 3:] = np.moveaxis(V, 2, 0)
    min_nn = np.empty((B, n_frames))
    radius = np.empty((B, n_frames))
    # Scratch rows indexed by numba's thread id, which is below NUMBA_NUM_THREADS.
    slots = int(numba.config.NUMBA_NUM_THREADS)
    k = max(n_c, 1)
    args = (
        model, S, J, r0, R, R0, eta, n_c, nearest_separation, speed_rule, separation,
        n_frames, min_nn, radius,
        np.empty((B, N)), np.empty((B, 3)), np.empty((B, N)), np.empty((slots, 2, N)),
        np.empty((slots, 2, k, N)), _cube_roots(k),
    )  # fmt: skip
    if driver == "flocks":
        _run_by_flock(*args)
    elif driver == "agents":
        _run_by_agent(*args)
    elif driver == "serial":
        _run_serial(*args)
    else:
        raise ValueError(f"driver must be one of {DRIVERS}, got {driver!r}")
    last = S[n_frames % 2]
    X_out = np.ascontiguousarray(np.moveaxis(last[:3], 0, 2))
    V_out = np.ascontiguousarray(np.moveaxis(last[3:], 0, 2))
    return X_out, V_out, min_nn, radius
