"""Compiled (numba) kernels of BOIDS frames. Private: use `flock_env.dynamics`.

`run` advances B flocks of N agents of either model by `n_frames` frames.
Inside, the state is one array S (2, 6, B, N): two buffers (frame f
reads S[f % 2] and writes S[1 - f % 2]) of the six coordinate rows x, y, z,
vx, vy, vz (structure of arrays), so that the inner loops over agents read
contiguous memory and compile to SIMD code.

The physics is written once: `_metric_sums_run` + `_metric_velocity` (metric) and
`_topological_gathers` + `_topological_velocity` (topological) update one agent
from its neighbours. How
the neighbours are found depends on N only, never on the driver:
    N < GRID_MIN_N: all pairs. Metric: one vectorised pass over j per agent.
        Topological: T_i of all agents by one branch-free pass over j
        (`_grid.select_keys`, int32 keys, for n_c = 6; `_select_generic` for
        other n_c).
    N >= GRID_MIN_N: a grid of cells (`flock_env._grid`). Metric: cells of side
        max(R, R0); the agents of the 27 cells around an agent's cell copied into
        one contiguous run (kept for the next agent of the same cell) and searched
        by one vectorised pass per agent, two agents of the cell at a time.
        Topological: blocks of agents of one row of cells by int32 keys over
        the cells around them (`_select_grid_keys`, n_c = 6), else (and for
        the agents those cells cannot vouch for) `_grid.knn_one`, exact k-NN.
The metric update runs in blocks: the neighbour sums of the block's agents
first, then their updates in one tight loop (`_metric_updates`).
Both give the same neighbours (ties by the lower index); sums may be added in
another order (results agree to about 1e-14).

A frame of flock b is `_prepare` (speeds, centre of mass, the grid), `_begin`,
`_frame` on ranges of the agents that update (their new velocities), then
`_finish` (every agent moves X + V(new); min_nn, radius). Which agents update,
and in which order, is the frame's row of the update plan (`run`'s `plan`, drawn
in numpy by `flock_env.dynamics.update_plan`): all agents in index order for the
synchronous scheme, so all three schemes run this one frame. The sequential
scheme reads the velocities (and speeds, and with the metric grid its sorted
copy Q) of the next frame as they are filled in. The three drivers only differ
in how they loop:
    "flocks": a prange over flocks, each thread running all frames of the flocks
              it takes (one parallel region per call; the default when B >= 2),
    "agents": a prange over chunks of agents of every frame (one large flock),
    "serial": plain loops (one thread, or one small flock).
All call the same compiled `_prepare` and `_frame`, so all three give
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
from llvmlite import ir
from numba import njit, prange, types
from numba.extending import intrinsic

from flock_env import _grid, _measure, _threads

# Sums may be reassociated (so that the loops over j vectorise) and multiply-adds
# fused; no assumption about NaN or inf is made, so the inf sentinels are safe.
_FAST = {"reassoc", "contract"}

#: Rows of the per-thread work space of the frames (`_frame`'s gat).
GATHER_ROWS = 21

#: Option codes, the layout of the int64 array `opt` passed to the drivers.
#: O_R0_BITS: the bits of R0^2 (m^2) read as int64 (see `_bits_of`).
#: O_SEQ: 1 for the sequential update scheme (velocities read as they are at each
#: agent's turn), else 0.
O_MODEL, O_NC, O_NEAREST, O_SPEED, O_SEP, O_GRID, O_R0_BITS, O_SEQ = 0, 1, 2, 3, 4, 5, 6, 7
#: The layout of the float64 array `prm`: R (m), R0 (m), eta.
P_R, P_R0, P_ETA = 0, 1, 2


@intrinsic
def _bits_of(typingctx, x):  # type: ignore[no-untyped-def]
    """The bits of a float64 read as an int64 (a register move).

    Non-negative doubles order as their bits read as int64, and an integer
    minimum vectorises where a floating-point one (NaN rules) does not: the
    squared distances are compared by their bits.
    """
    if not isinstance(x, types.Float):
        return None

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


#: The bits of +inf read as int64: above those of every finite non-negative double.
_INF_BITS = int(np.array(np.inf).view(np.int64))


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
    bx: float, by: float, bz: float, vx: float, vy: float, vz: float, speed: float, eta: float
) -> tuple[float, float, float]:
    """The new heading e = unit(unit(b) + eta unit(V_i)) (eq:BOIDS_metric, eq:BOIDS_topo).

    speed = |V_i| (m per frame), known from `_flock_stats`: unit(V_i) = V_i / speed
    without a second square root (0 for an agent at rest).
    """
    ux, uy, uz = _unit(bx, by, bz)
    inv = 1.0 / speed if speed > 0.0 else 0.0
    return _unit(ux + eta * (vx * inv), uy + eta * (vy * inv), uz + eta * (vz * inv))


@njit(cache=True)
def _keep_velocities(S: np.ndarray, src: int, b: int) -> None:
    """V_i(l+1) = V_i(l) for every agent of flock b: who does not update flies straight on."""
    dst = 1 - src
    for c in range(3, 6):
        for i in range(S.shape[3]):
            S[dst, c, b, i] = S[src, c, b, i]


@njit(cache=True)
def _move(S: np.ndarray, src: int, b: int) -> None:
    """X_i(l+1) = X_i(l) + V_i(l+1) for every agent of flock b, at the end of the frame."""
    dst = 1 - src
    for c in range(3):
        for i in range(S.shape[3]):
            S[dst, c, b, i] = S[src, c, b, i] + S[dst, c + 3, b, i]


@njit(inline="always")
def _speed_now(S: np.ndarray, src: int, b: int, i: int) -> float:
    """|V_i(l+1)| (m per frame) just written into S[1 - src] (the sequential scheme's speeds)."""
    dst = 1 - src
    vx = S[dst, 3, b, i]
    vy = S[dst, 4, b, i]
    vz = S[dst, 5, b, i]
    return math.sqrt(vx * vx + vy * vy + vz * vz)


# ----------------------------------------------------------------------------------
# Per-flock statistics
# ----------------------------------------------------------------------------------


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


@njit(cache=True)
def _min_pair2(S: np.ndarray, src: int, b: int) -> float:
    """The minimum over pairs i != j of |X_j - X_i|^2 (m^2) of flock b, all pairs."""
    x = S[src, 0, b]
    y = S[src, 1, b]
    z = S[src, 2, b]
    best = np.inf
    for i in range(x.shape[0]):
        for j in range(i + 1, x.shape[0]):
            d2 = (x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2 + (z[j] - z[i]) ** 2
            best = min(best, d2)
    return best


# ----------------------------------------------------------------------------------
# Metric model (SPEC section 2)
# ----------------------------------------------------------------------------------


@njit(inline="always", fastmath=_FAST)
def _metric_sums_one(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    vz: np.ndarray,
    sp: np.ndarray,
    j0: int,
    j1: int,
    pa: tuple[float, float, float],
    R2: float,
    ra: np.ndarray,
    ia: int,
) -> tuple[tuple[float, float, float, float, float, float, float, float], int]:
    """Sums over the j in j0..j1-1 with r < R (N_i, i included) of one agent a.

    x .. sp: (n,) positions (m), velocities (m per frame) and speeds of the agents
    searched; pa: the position (m) of agent a, at place ia of the run. Writes
    ra[j] = r_aj^2 (m^2). Returns (count, sum dx, sum dy, sum dz, sum vx, sum vy,
    sum vz, sum |V_j|) and the bits (`_bits_of`) of the smallest r^2 over the j
    other than a itself (+inf's bits if none). One vectorised pass: the selection
    is a 0/1 weight rather than a branch, and the minimum is taken in the same
    pass (a separate pass over the row cost about 4-8 % of a frame). One agent
    per pass: its 8 running sums and its minimum stay in the 16 AVX2 registers,
    where two agents per pass (sharing the loads of j) spilled 18 vectors to
    the stack and loaded them back every iteration: the metric kernel ran
    1.32-1.43x faster at N = 100 after the change on Zen 3 (docs/MODEL.md).
    """
    xa, ya, za = pa
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    a4 = 0.0
    a5 = 0.0
    a6 = 0.0
    a7 = 0.0
    ma = _INF_BITS
    for j in range(j0, j1):
        dx = x[j] - xa
        dy = y[j] - ya
        dz = z[j] - za
        d2 = dx * dx + dy * dy + dz * dz
        ra[j] = d2
        m = _bits_of(d2) if j != ia else _INF_BITS
        ma = m if m < ma else ma
        w = 1.0 if d2 < R2 else 0.0
        a0 += w
        a1 += w * dx
        a2 += w * dy
        a3 += w * dz
        a4 += w * vx[j]
        a5 += w * vy[j]
        a6 += w * vz[j]
        a7 += w * sp[j]
    return (a0, a1, a2, a3, a4, a5, a6, a7), ma


@njit(inline="always", fastmath=_FAST)
def _metric_sums_run(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    vz: np.ndarray,
    sp: np.ndarray,
    j0: int,
    j1: int,
    pa: tuple[float, float, float],
    pb: tuple[float, float, float],
    R2: float,
    ra: np.ndarray,
    rb: np.ndarray,
    ia: int,
    ib: int,
) -> tuple[
    tuple[float, float, float, float, float, float, float, float],
    tuple[float, float, float, float, float, float, float, float],
    int,
    int,
]:
    """`_metric_sums_one` of two agents a and b (rows ra, rb), or of a alone if ib == ia.

    Returns their sums, then their minimum bits; with ib == ia, b's are a copy of
    a's (rb is not written).
    """
    sa, ma = _metric_sums_one(x, y, z, vx, vy, vz, sp, j0, j1, pa, R2, ra, ia)
    if ib == ia:
        return sa, sa, ma, ma
    sb, mb = _metric_sums_one(x, y, z, vx, vy, vz, sp, j0, j1, pb, R2, rb, ib)
    return sa, sb, ma, mb


@njit(inline="always")
def _min_bits2(ba: np.ndarray, bb: np.ndarray, n: int, ia: int, ib: int) -> tuple[int, int]:
    """The smallest of ba[:n] and of bb[:n] (bits read as int64), their own entries ia, ib excluded.

    Both rows in one pass (bound by the latency of the running minima); the own
    entries are set to +inf.
    """
    ba[ia] = _INF_BITS
    bb[ib] = _INF_BITS
    ma = _INF_BITS
    mb = _INF_BITS
    for j in range(n):
        va = ba[j]
        vb = bb[j]
        ma = va if va < ma else ma
        mb = vb if vb < mb else mb
    return ma, mb


@njit(inline="always")
def _first_at2(
    ba: np.ndarray, bb: np.ndarray, j0: int, j1: int, va: int, vb: int, k: int, label=None
) -> tuple[int, int]:
    """For rows a and b: min(k, the lowest label[j] (or j), j0 <= j < j1, with bits[j] == v).

    Branch-free (an integer minimum, which vectorises), unlike a search that
    stops at the first match; both rows in one pass, as the pass is bound by the
    latency of its running minima (two rows cost about what one does).
    """
    ka = k
    kb = k
    for j in range(j0, j1):
        lj = j if label is None else label[j]
        ca = lj if ba[j] == va else k
        cb = lj if bb[j] == vb else k
        ka = ca if ca < ka else ka
        kb = cb if cb < kb else kb
    return ka, kb


@njit(inline="always")
def _metric_velocity(W: np.ndarray, w: int, eta: float) -> tuple[float, float, float]:
    """V_i(l+1) (m per frame) of the agent in column w of the scratch W (metric model).

    W rows 0-7: `_metric_sums_run` over N_i (count, sum of X_j - X_i, sum of V_j,
    sum of |V_j|); rows 8-10: X_j1 - X_i in m where the nearest other j1 is
    closer than R0, else 0; rows 11-13: V_i; row 14: |V_i|; rows 15-17: J1, J2, J3.
    """
    cnt = W[0, w]
    # v_C = unit(mean_{N_i} X_j - X_i)  (eq:VC_metric) = unit(sum_{N_i} (X_j - X_i)),
    # as cnt >= 1 (i is in N_i): no division before the unit().
    ucx, ucy, ucz = _unit(W[1, w], W[2, w], W[3, w])
    # v_A = unit(sum_{N_i} V_j)  (eq:VA_metric)
    uax, uay, uaz = _unit(W[4, w], W[5, w], W[6, w])
    # v_S = -unit(X_j1 - X_i) if r_i,j1 < R0, else 0  (eq:VS_metric_mod)
    usx, usy, usz = _unit(W[8, w], W[9, w], W[10, w])
    j_c = W[15, w]
    j_a = W[16, w]
    j_s = W[17, w]
    # b = J1 v_C + J2 v_A + J3 v_S;  e = unit(unit(b) + eta unit(V_i))
    ex, ey, ez = _heading(
        j_c * ucx + j_a * uax - j_s * usx,
        j_c * ucy + j_a * uay - j_s * usy,
        j_c * ucz + j_a * uaz - j_s * usz,
        W[11, w],
        W[12, w],
        W[13, w],
        W[14, w],
        eta,
    )
    # |V_i(l+1)| = mean_{N_i} |V_j(l)|;  X_i(l+1) = X_i(l) + V_i(l+1)
    s = W[7, w] / cnt
    return s * ex, s * ey, s * ez


@njit(cache=True, error_model="numpy")
def _metric_velocities(W: np.ndarray, n: int, eta: float) -> None:
    """`_metric_velocity` of the columns 0..n-1 of W, written into W rows 11-13.

    One loop over independent agents that compiles to SIMD code (square roots and
    divisions of 4 agents per instruction): it has no branch left, as
    error_model="numpy" drops the zero-division check of W[7] / cnt (cnt >= 1,
    i is in N_i). Compiled once, in strict IEEE order (no fastmath), and not
    inlined into the fastmath loops that call it: its result must not depend on
    the calling context (drivers, batch sizes).
    """
    for w in range(n):
        vx, vy, vz = _metric_velocity(W, w, eta)
        W[11, w] = vx
        W[12, w] = vy
        W[13, w] = vz


@njit(inline="always")
def _keep(W: np.ndarray, w: int, sums: tuple, sdx: float, sdy: float, sdz: float) -> None:
    """Column w of the scratch W (GATHER_ROWS, M): rows 0-7 the sums of N_i, 8-10 X_j1 - X_i (m)."""
    for k in range(8):
        W[k, w] = sums[k]
    W[8, w] = sdx
    W[9, w] = sdy
    W[10, w] = sdz


@njit(inline="always")
def _metric_updates(
    S: np.ndarray,
    src: int,
    sp: np.ndarray,
    J: np.ndarray,
    b: int,
    ids: np.ndarray,
    a0: int,
    a1: int,
    W: np.ndarray,
    eta: float,
    seq: bool,
) -> None:
    """Write the agents ids[a0..a1-1] of flock b at the next frame into S[1 - src].

    Their sums are in W[0:11, a - a0] (`_keep`). Their own state is gathered into
    W rows 11-17, the new velocities computed for the whole block by one SIMD
    loop (`_metric_velocities`) and scattered into S[1 - src] (positions move at
    the end of the frame, `_move`). In the sequential scheme blocks have one
    agent, and each update is written into sp at once for the agents after it.
    The agents' J are read from J[b, i] (J (B, N, 3)).
    """
    n = a1 - a0
    for w in range(n):
        i = ids[a0 + w]
        W[11, w] = S[src, 3, b, i]
        W[12, w] = S[src, 4, b, i]
        W[13, w] = S[src, 5, b, i]
        W[14, w] = sp[b, i]
        W[15, w] = J[b, i, 0]
        W[16, w] = J[b, i, 1]
        W[17, w] = J[b, i, 2]
    _metric_velocities(W, n, eta)
    dst = 1 - src
    for w in range(n):
        i = ids[a0 + w]
        S[dst, 3, b, i] = W[11, w]
        S[dst, 4, b, i] = W[12, w]
        S[dst, 5, b, i] = W[13, w]
        if seq:
            sp[b, i] = _speed_now(S, src, b, i)


@njit(inline="always")
def _nearest2(
    ba: np.ndarray,
    bb: np.ndarray,
    j0: int,
    j1: int,
    ia: int,
    ib: int,
    best_a: int,
    best_b: int,
    r0_bits: int,
    N: int,
    label=None,
) -> tuple[int, int]:
    """The nearest other j1 of agents a and b (at places ia, ib of the run), or -1.

    ba, bb: their rows of squared distances (bits read as int64, as written by
    `_metric_sums_run`); best_a, best_b: their smallest over the others. j1 is
    given (its index j, or label[j] if given, the lowest one at the minimum)
    only where it is closer than R0 (bits below r0_bits). The own entries are
    set to +inf here: i is not its own nearest other.
    """
    need_a = best_a < r0_bits
    need_b = best_b < r0_bits
    if not (need_a or need_b):
        return -1, -1
    ba[ia] = _INF_BITS
    bb[ib] = _INF_BITS
    ka, kb = _first_at2(ba, bb, j0, j1, best_a, best_b, N, label)
    return (ka if need_a else -1), (kb if need_b else -1)


@njit(cache=True, fastmath=_FAST)
def _frame_metric_pairs(
    S: np.ndarray,
    src: int,
    sp: np.ndarray,
    J: np.ndarray,
    b: int,
    lo: int,
    hi: int,
    opt: np.ndarray,
    prm: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
    ids: np.ndarray,
    W: np.ndarray,
) -> None:
    """Metric agents ids[lo..hi-1] of flock b, all pairs; nn[b, i] = squared nn distance.

    Two agents at a time (`_metric_sums_run`, one pass over j each): ids[a] and
    ids[a + 1] of the block, whose nearest others are then found in one pass.
    Velocities and speeds are read from S[src] and sp, or with O_SEQ from
    S[1 - src] and sp as updated so far this frame (the sequential scheme, one
    agent per block). rows (2, N) and W (GATHER_ROWS, N) are scratch (rows 0-17,
    `_keep` and `_metric_updates`).
    """
    R = prm[P_R]
    x = S[src, 0, b]
    y = S[src, 1, b]
    z = S[src, 2, b]
    N = x.shape[0]
    seq = opt[O_SEQ] != 0
    vs = 1 - src if seq else src
    ra = rows[0]
    rb = rows[1]
    bits_a = ra.view(np.int64)
    bits_b = rb.view(np.int64)
    nn_bits = nn.view(np.int64)
    r0_bits = opt[O_R0_BITS]
    blk = 1 if seq else max(hi - lo, 1)
    # The rows every pass reads, taken once (a view costs a reference count).
    vx = S[vs, 3, b]
    vy = S[vs, 4, b]
    vz = S[vs, 5, b]
    spb = sp[b]
    for a0 in range(lo, hi, blk):
        a1 = min(a0 + blk, hi)
        for a in range(a0, a1, 2):
            i = ids[a]
            k = ids[a + 1] if a + 1 < a1 else i  # one agent: served twice
            sa, sb, best_a, best_b = _metric_sums_run(
                x, y, z, vx, vy, vz, spb, 0, N,
                (x[i], y[i], z[i]), (x[k], y[k], z[k]), R * R, ra, rb, i, k,
            )  # fmt: skip
            near_a, near_b = _nearest2(bits_a, bits_b, 0, N, i, k, best_a, best_b, r0_bits, N)
            for t in range(2 if k != i else 1):
                me = i if t == 0 else k
                best = best_a if t == 0 else best_b
                j1 = near_a if t == 0 else near_b
                sdx = 0.0
                sdy = 0.0
                sdz = 0.0
                if j1 >= 0:
                    sdx = x[j1] - x[me]
                    sdy = y[j1] - y[me]
                    sdz = z[j1] - z[me]
                _keep(W, a + t - a0, sa if t == 0 else sb, sdx, sdy, sdz)
                nn_bits[b, me] = best
        _metric_updates(S, src, sp, J, b, ids, a0, a1, W, prm[P_ETA], seq)


@njit(inline="always")
def _cell_candidates(
    cx: int,
    cy: int,
    cz: int,
    nx: int,
    ny: int,
    nz: int,
    start: np.ndarray,
    order: np.ndarray,
    Q: np.ndarray,
    W: np.ndarray,
    lab: np.ndarray,
) -> tuple[int, int, int]:
    """Copy the agents of the 27 cells around cell (cx, cy, cz) into one contiguous run.

    W[11:18, :m] = their x, y, z, vx, vy, vz, |V| (from Q, sorted by cell) and lab[:m]
    = their indices. Returns (m; the offset in the run, and the first sorted
    position, of the run of the centre row of cells, where the agents of the cell
    itself are).
    """
    x0 = max(cx - 1, 0)
    x1 = min(cx + 1, nx - 1)
    m = 0
    centre = 0
    centre_q0 = 0
    for gz in range(max(cz - 1, 0), min(cz + 1, nz - 1) + 1):
        for gy in range(max(cy - 1, 0), min(cy + 1, ny - 1) + 1):
            base = nx * (gy + ny * gz)
            q0 = start[base + x0]
            q1 = start[base + x1 + 1]
            if gz == cz and gy == cy:
                centre = m
                centre_q0 = q0
            for c in range(7):
                for q in range(q0, q1):
                    W[11 + c, m + q - q0] = Q[c, q]
            for q in range(q0, q1):
                lab[m + q - q0] = order[q]
            m += q1 - q0
    return m, centre, centre_q0


@njit(cache=True, fastmath=_FAST)
def _frame_metric_grid(
    S: np.ndarray,
    src: int,
    sp: np.ndarray,
    J: np.ndarray,
    b: int,
    lo: int,
    hi: int,
    opt: np.ndarray,
    prm: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
    geom: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    Q: np.ndarray,
    pos: np.ndarray,
    ids: np.ndarray,
    W: np.ndarray,
) -> None:
    """Metric agents ids[lo..hi-1] of flock b with the cell list of `_prepare`.

    Q (7, N): x, y, z, vx, vy, vz, |V| of the agents sorted by cell (order); pos[i]:
    agent i's place in that order. Cells have side >= max(R, R0), so the 27 cells
    around agent i hold every j with r_ij < max(R, R0). They are copied into one
    contiguous run (`_cell_candidates`), searched by one vectorised pass for two
    agents of the same cell at a time (consecutive when the agents go in cell
    order, `_plan_row`) and kept for the next agents of that cell. nn[b, i] = the
    squared distance to the nearest other agent found in them (exact when it is
    below the cell side squared). With O_SEQ (one agent per block) each update is
    copied into Q and sp at once, and the run is copied afresh for every agent.
    rows (2, N) and W (GATHER_ROWS, N) are scratch: W rows 0-10 `_keep`, 11-17 the
    run, 18 its agents' indices (as int64).
    """
    R = prm[P_R]
    seq = opt[O_SEQ] != 0
    ra = rows[0]
    rb = rows[1]
    bits_a = ra.view(np.int64)
    bits_b = rb.view(np.int64)
    nn_bits = nn.view(np.int64)
    lab = W[18].view(np.int64)
    r0_bits = opt[O_R0_BITS]
    N = S.shape[3]
    blk = 1 if seq else max(hi - lo, 1)
    loaded = -1  # the cell whose 27-cell run is in W
    m = 0
    centre = 0
    centre_q0 = 0
    for a0 in range(lo, hi, blk):
        a1 = min(a0 + blk, hi)
        a = a0
        while a < a1:
            i = ids[a]
            cx, cy, cz, nx, ny, nz = _grid.cell_coords(
                S[src, 0, b, i], S[src, 1, b, i], S[src, 2, b, i], geom
            )
            cell = cx + nx * (cy + ny * cz)
            if seq or cell != loaded:
                m, centre, centre_q0 = _cell_candidates(
                    cx, cy, cz, nx, ny, nz, start, order, Q, W, lab
                )
                loaded = cell
            # The partner: the next agent of the block if it is in the same cell.
            k = i
            if a + 1 < a1:
                k2 = ids[a + 1]
                c2 = _grid.cell_coords(S[src, 0, b, k2], S[src, 1, b, k2], S[src, 2, b, k2], geom)
                if c2[0] + nx * (c2[1] + ny * c2[2]) == cell:
                    k = k2
            ia = centre + pos[i] - centre_q0  # the places of i and k in the run
            ib = centre + pos[k] - centre_q0
            sa, sb, _, _ = _metric_sums_run(
                W[11], W[12], W[13], W[14], W[15], W[16], W[17], 0, m,
                (S[src, 0, b, i], S[src, 1, b, i], S[src, 2, b, i]),
                (S[src, 0, b, k], S[src, 1, b, k], S[src, 2, b, k]), R * R, ra, rb, ia, ib,
            )  # fmt: skip
            # Here the minimum fused into the pass above measured slower (the run
            # is short: 27 cells) than one more pass over both rows.
            best_a, best_b = _min_bits2(bits_a, bits_b, m, ia, ib)
            near_a, near_b = _nearest2(
                bits_a, bits_b, 0, m, ia, ib, best_a, best_b, r0_bits, N, lab
            )
            for t in range(2 if k != i else 1):
                me = i if t == 0 else k
                best = best_a if t == 0 else best_b
                j1 = near_a if t == 0 else near_b
                sdx = 0.0
                sdy = 0.0
                sdz = 0.0
                if j1 >= 0:
                    sdx = S[src, 0, b, j1] - S[src, 0, b, me]
                    sdy = S[src, 1, b, j1] - S[src, 1, b, me]
                    sdz = S[src, 2, b, j1] - S[src, 2, b, me]
                _keep(W, a + t - a0, sa if t == 0 else sb, sdx, sdy, sdz)
                nn_bits[b, me] = best
            a += 2 if k != i else 1
        _metric_updates(S, src, sp, J, b, ids, a0, a1, W, prm[P_ETA], seq)
        if seq:
            i = ids[a0]
            me = pos[i]
            for c in range(3):
                Q[3 + c, me] = S[1 - src, 3 + c, b, i]
            Q[6, me] = sp[b, i]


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


@njit(inline="always")
def _gather(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    ids: np.ndarray,
    lo: int,
    hi: int,
    P: np.ndarray,
) -> None:
    """P[:, ii] = (x, y, z, float(i)) of agent i = ids[lo + ii], ii < hi - lo.

    The selections then read contiguous rows whatever agents a frame updates.
    """
    for ii in range(hi - lo):
        i = ids[lo + ii]
        P[0, ii] = x[i]
        P[1, ii] = y[i]
        P[2, ii] = z[i]
        P[3, ii] = float(i)


#: n_c with a selection compiled for it (its compare-exchange chain unrolled and
#: held in registers); other n_c take the generic selection (about 1.6x slower).
UNROLLED_NC = _grid.KEY_RANKS


@njit(inline="always")
def _select_unrolled(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    P: np.ndarray,
    m: int,
    K: int,
    topd: np.ndarray,
    topj: np.ndarray,
) -> None:
    """T_i for the m agents i gathered in P, the n_c = K nearest others, sorted.

    P (4, N): rows x, y, z (m) and the index (as a float) of the agents to serve,
    in columns 0..m-1 (`_gather`); x, y, z: (N,) positions in m of one flock.
    topd[k, ii], topj[k, ii] = the k-th smallest |X_j - X_i|^2 (m^2) over j != i
    for i = P[3, ii], ascending, and its index j (as a float).

    One pass over j; for each j the loop over i is branch-free and vectorises: j
    enters every agent's sorted list by a chain of K compare-exchanges (a sorting
    network for one new element). The order is by (distance, index), so among
    equal distances the lower index comes first, as with a stable sort (an
    element pushed down the chain by j must stay before its equals). K must be a
    compile-time constant here (so that the chain unrolls into registers); see
    `_select_generic`.
    """
    px = P[0]
    py = P[1]
    pz = P[2]
    pi = P[3]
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
            d = _grid.sq_dist(px[ii], py[ii], pz[ii], xj, yj, zj)
            d = np.inf if pi[ii] == fj else d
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


#: Agents per block of the grid's key selection (`_select_grid_keys`), at most.
_LANES = 32
#: Blocks are padded to at least this many agents (the compiled loop over a
#: block's agents is a vector loop from 24 agents on; below, scalar code, about
#: 4x slower per pair, measured on Zen 3).
_MIN_LANES = 24
#: At most this many cells along x in one block (the block searches its x-run of
#: cells widened by one, times the 3 x 3 rows around it).
_BLOCK_CELLS = 8
#: Blocks of fewer agents search by `_grid.knn_one` instead (a padded block costs
#: about what 2-3 agents by `knn_one` do): agents that do not go in cell order
#: (the asynchronous and sequential schemes) rarely share a row with the next.
_MIN_BLOCK = 4
#: Agents per cell of the grid of the key selection, per 6 neighbours, over the
#: bounding box (`_grid.knn_cell_side`): large enough that the 6 nearest are
#: nearly always within the searched cells.
KEYS_PER_CELL = 1.5


@njit(inline="always")
def _select_grid_keys(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    ids: np.ndarray,
    lo: int,
    hi: int,
    K: int,
    geom: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    Q: np.ndarray,
    P: np.ndarray,
    topd: np.ndarray,
    topj: np.ndarray,
    kcur: np.ndarray,
) -> int:
    """T_i of the agents ids[lo..hi-1] with the grid, by int32 keys; returns the agents redone.

    Consecutive agents in one x-row of cells (at most _BLOCK_CELLS cells, _LANES
    agents: in a frame of every agent they go in cell order) form a block,
    gathered into P[0:4, :lanes] (lanes >= _MIN_LANES, padded with its first
    agent); a block of fewer than _MIN_BLOCK agents goes to `_grid.knn_one`
    agent by agent. Its candidates are the agents of the cells
    around it: its cells widened by one along x, in the 3 x 3 rows around its
    row, each a contiguous run of Q (positions sorted by cell) labelled by
    order; they go through `_grid.key_chain` at once for the block. An agent keeps
    the result where `_grid.decode_keys` vouches for it and its K-th is strictly
    nearer than every unsearched cell (`_grid.free_span`); else it is selected
    again, exactly, by `_grid.knn_one`. So the neighbours, their order and topd
    are those of the all-pairs selection. Column a - lo of topd, topj (K, M) is
    agent ids[a]'s. kcur (>= _grid.CHAIN_GROUP * _LANES,) int32 scratch.
    """
    N = x.shape[0]
    L = _grid.key_shift(N)
    keys = P[4 : 5 + K].view(np.int32)
    h = geom[3]
    redone = 0
    a = lo
    while a < hi:
        i = ids[a]
        cx0, cy, cz, nx, ny, nz = _grid.cell_coords(x[i], y[i], z[i], geom)
        cx1 = cx0
        n = 1
        while a + n < hi and n < _LANES:
            k = ids[a + n]
            c = _grid.cell_coords(x[k], y[k], z[k], geom)
            if c[1] != cy or c[2] != cz or c[0] < cx0 or c[0] >= cx0 + _BLOCK_CELLS:
                break
            cx1 = max(cx1, c[0])
            n += 1
        if n < _MIN_BLOCK:
            for ii in range(n):
                k = ids[a + ii]
                _grid.knn_one(
                    k, x[k], y[k], z[k], Q[0], Q[1], Q[2], geom, start, order, K, topd, topj,
                    a + ii - lo,
                )  # fmt: skip
            a += n
            continue
        lanes = max(_MIN_LANES, (n + 7) // 8 * 8)
        for ii in range(lanes):
            k = ids[a + min(ii, n - 1)]
            P[0, ii] = x[k]
            P[1, ii] = y[k]
            P[2, ii] = z[k]
            P[3, ii] = float(k)
        _grid.clear_keys(keys, K, lanes)
        g0 = max(cx0 - 1, 0)
        g1 = min(cx1 + 1, nx - 1)
        y0 = max(cy - 1, 0)
        y1 = min(cy + 1, ny - 1)
        z0 = max(cz - 1, 0)
        z1 = min(cz + 1, nz - 1)
        for gz in range(z0, z1 + 1):
            for gy in range(y0, y1 + 1):
                base = nx * (gy + ny * gz)
                _grid.key_chain(
                    P[0], P[1], P[2], P[3], lanes, Q[0], Q[1], Q[2],
                    start[base + g0], start[base + g1 + 1], K, keys, kcur, L, order,
                )  # fmt: skip
        _grid.decode_keys(x, y, z, P[0], P[1], P[2], keys, n, K, L, topd, topj, a - lo, kcur)
        for ii in range(n):
            k = ids[a + ii]
            col = a + ii - lo
            xk = x[k]
            yk = y[k]
            zk = z[k]
            if kcur[ii] == 0:  # kcur: decode_keys' bad flags, 0 where the keys vouch
                fx, ox = _grid.free_span(xk, g0, g1, nx, geom[0], h)
                fy, oy = _grid.free_span(yk, y0, y1, ny, geom[1], h)
                fz, oz = _grid.free_span(zk, z0, z1, nz, geom[2], h)
                free = min(fx, fy, fz)
                if (ox and oy and oz) or (free > 0.0 and topd[K - 1, col] < free * free):
                    continue
            redone += 1
            _grid.knn_one(k, xk, yk, zk, Q[0], Q[1], Q[2], geom, start, order, K, topd, topj, col)
        a += n
    return redone


@njit(inline="always")
def _select_generic(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    P: np.ndarray,
    m: int,
    K: int,
    topd: np.ndarray,
    topj: np.ndarray,
    cur: np.ndarray,
) -> None:
    """`_select_unrolled` for any K (a runtime value).

    The same compare-exchange chain, one vectorised pass over i per rank k, the
    travelling element kept in cur (2, N) scratch.
    """
    px = P[0]
    py = P[1]
    pz = P[2]
    pi = P[3]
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
            d = _grid.sq_dist(px[ii], py[ii], pz[ii], xj, yj, zj)
            dcur[ii] = np.inf if pi[ii] == fj else d
            ccur[ii] = fj
        _grid.insert_chain(topd, topj, dcur, ccur, m, K)


@njit(inline="always")
def _topological_gathers(
    S: np.ndarray,
    src: int,
    vs: int,
    sp: np.ndarray,
    com: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    b: int,
    ids: np.ndarray,
    lo: int,
    hi: int,
    n_c: int,
    R0: float,
    nearest_separation: bool,
    speed_rule: int,
    separation: int,
    topd: np.ndarray,
    topj: np.ndarray,
    cbrt: np.ndarray,
    W: np.ndarray,
    nn: np.ndarray,
    seq: bool,
    eta: float,
) -> None:
    """Agents ids[lo..hi-1] of flock b: their sums over T_i into columns of the scratch W (21, M).

    Column ii (the sequential scheme: column 0, then the agent's velocity at
    once) holds agent i = ids[lo + ii]'s sums (topological model), and
    nn[b, i] = its squared nearest-neighbour distance (m^2).
    topd[:n_c, ii], topj[:n_c, ii]: T_i, the squared distances (m^2, ascending) and
    indices of agent i's n_c nearest others (`_select_*`); cbrt[n - 1] = n^(1/3).
    speed_rule: SPEED_INSIDE_RN or SPEED_ALL_NC; separation: SEP_RAW, SEP_UNIT or
    SEP_INVERSE_DISTANCE (docs/MODEL.md, "Readings"). The neighbours' velocities
    are read from S[vs] (S[src], or S[1 - src] in the sequential scheme).
    W rows 0-2: sum of X_j - X_i over T_i (m); 3-5: sum of V_j; 6-8: the
    separation sum; 9-11: the centre of mass minus X_i (m); 12-14: V_i; 15:
    |V_i|; 16-19: J1-J4; 20: the new speed (m per frame). `_topological_velocity`
    turns a column into V_i(l+1).

    The loop over the agents is in here, not around a call per agent: an
    inlined call binds its array arguments anew, and each binding is an atomic
    reference count (NRT_incref, then NRT_decref) that the compiler could not
    prune across the branches of the body. Per agent, 9 arrays cost 18 atomic
    operations; with those of the per-agent key decode before `_grid.decode_keys`
    they drew a quarter of a one-thread profile of topological frames at N = 100
    on Zen 3 (docs/PERFORMANCE.md, session 14).
    """
    dst = 1 - src
    for ii in range(hi - lo):
        i = ids[lo + ii]
        w = 0 if seq else ii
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
            ax += S[vs, 3, b, j]
            ay += S[vs, 4, b, j]
            az += S[vs, 5, b, j]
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
                    wn = _separation_weight(d2, separation)
                    sx += wn * dx
                    sy += wn * dy
                    sz += wn * dz
                spd += sp[b, j]
                n_in += 1
        if nearest_separation and topd[0, ii] < R0 * R0:
            # Non-faithful option: the metric model's nearest-neighbour separation
            # added to the topological sum, with the same weight (docs/MODEL.md).
            j = int(topj[0, ii])
            wn = _separation_weight(topd[0, ii], separation)
            sx += wn * (S[src, 0, b, j] - xi)
            sy += wn * (S[src, 1, b, j] - yi)
            sz += wn * (S[src, 2, b, j] - zi)
        W[0, w] = cx
        W[1, w] = cy
        W[2, w] = cz
        W[3, w] = ax
        W[4, w] = ay
        W[5, w] = az
        W[6, w] = sx
        W[7, w] = sy
        W[8, w] = sz
        W[9, w] = com[b, 0] - xi
        W[10, w] = com[b, 1] - yi
        W[11, w] = com[b, 2] - zi
        W[12, w] = S[src, 3, b, i]
        W[13, w] = S[src, 4, b, i]
        W[14, w] = S[src, 5, b, i]
        W[15, w] = sp[b, i]
        for k in range(4):
            W[16 + k, w] = J[b, i, k]
        # Speed: mean |V_j(n)| over the neighbours inside R_n (or over all n_c with
        # SPEED_ALL_NC); none: keep own speed.
        if speed_rule == SPEED_ALL_NC:
            W[20, w] = spd_all / n_c
        else:
            W[20, w] = spd / n_in if n_in > 0 else sp[b, i]
        nn[b, i] = topd[0, ii]
        if seq:
            # In the sequential scheme each agent is updated before the next one's sums.
            _topological_velocities(W, np.int64(1), float(n_c), eta)  # int64: one version
            S[dst, 3, b, i] = W[0, 0]
            S[dst, 4, b, i] = W[1, 0]
            S[dst, 5, b, i] = W[2, 0]
            sp[b, i] = _speed_now(S, src, b, i)


@njit(inline="always")
def _topological_velocity(
    W: np.ndarray, w: int, n_c: float, eta: float
) -> tuple[float, float, float]:
    """V_i(l+1) (m per frame) of the agent in column w of W (`_topological_gathers`)."""
    # v_TC = unit(mean_{T_i} X_j - X_i)  (eq:VTC_topo, with the mean: SPEC section 3)
    utx, uty, utz = _unit(W[0, w] / n_c, W[1, w] / n_c, W[2, w] / n_c)
    # v_TA = unit(sum_{T_i} V_j)  (eq:VA_topo)
    uax, uay, uaz = _unit(W[3, w], W[4, w], W[5, w])
    # v_MS = -unit(sum_n Theta(...) w_n (X_j(n) - X_i))  (eq:VS_topo_mod, w_n = 1 raw)
    umx, umy, umz = _unit(W[6, w], W[7, w], W[8, w])
    # v_GC = unit(mean_all X_j - X_i)  (eq:VGC_topo, with the mean)
    ugx, ugy, ugz = _unit(W[9, w], W[10, w], W[11, w])
    j1 = W[16, w]
    j2 = W[17, w]
    j3 = W[18, w]
    j4 = W[19, w]
    ex, ey, ez = _heading(
        j1 * utx + j2 * uax - j3 * umx + j4 * ugx,
        j1 * uty + j2 * uay - j3 * umy + j4 * ugy,
        j1 * utz + j2 * uaz - j3 * umz + j4 * ugz,
        W[12, w],
        W[13, w],
        W[14, w],
        W[15, w],
        eta,
    )
    s = W[20, w]
    return s * ex, s * ey, s * ez


@njit(cache=True, error_model="numpy")
def _topological_velocities(W: np.ndarray, n: int, n_c: float, eta: float) -> None:
    """`_topological_velocity` of the columns 0..n-1 of W, written into W rows 0-2.

    One SIMD loop over independent agents, like `_metric_velocities` (and for
    the same reasons compiled once, in strict IEEE order, not inlined): the
    square roots and divisions of 4 agents per instruction.
    """
    for w in range(n):
        vx, vy, vz = _topological_velocity(W, w, n_c, eta)
        W[0, w] = vx
        W[1, w] = vy
        W[2, w] = vz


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
    opt: np.ndarray,
    prm: np.ndarray,
    nn: np.ndarray,
    cur: np.ndarray,
    topd: np.ndarray,
    topj: np.ndarray,
    cbrt: np.ndarray,
    geom: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    Q: np.ndarray,
    ids: np.ndarray,
    P: np.ndarray,
) -> None:
    """Topological agents ids[lo..hi-1] of flock b; nn[b, i] = squared nn distance.

    In strict IEEE order: its sums over the n_c neighbours are short, and
    reassociating them would let the optimiser change results from one calling
    context to another. topd, topj (K, N), cur (2, N) and P (GATHER_ROWS, N) are scratch.
    With O_SEQ the neighbours' velocities and speeds are those updated so far
    this frame (S[1 - src] and sp), and every update is written into sp at once.
    """
    x = S[src, 0, b]
    y = S[src, 1, b]
    z = S[src, 2, b]
    n_c = opt[O_NC]
    seq = opt[O_SEQ] != 0
    vs = 1 - src if seq else src
    m = hi - lo
    # T_i of agents ids[lo..hi-1]: the grid from GRID_MIN_N agents, else all pairs
    # (the n_c of the paper with the unrolled selection).
    # The key paths' int32 scratch (4N >= CHAIN_GROUP agents' rows): the generic
    # selection's cur (2, N), free with n_c = 6.
    kcur = cur.reshape(cur.size).view(np.int32)
    if opt[O_GRID] and n_c == UNROLLED_NC and x.shape[0] >= _LANES:  # P holds a block
        _select_grid_keys(x, y, z, ids, lo, hi, n_c, geom, start, order, Q, P, topd, topj, kcur)
    elif opt[O_GRID]:
        for ii in range(m):
            i = ids[lo + ii]
            _grid.knn_one(
                i, x[i], y[i], z[i], Q[0], Q[1], Q[2], geom, start, order, n_c, topd, topj, ii
            )
    else:
        _gather(x, y, z, ids, lo, hi, P)
        if n_c == UNROLLED_NC:
            keys = P[4 : 5 + UNROLLED_NC].view(np.int32)
            _grid.select_keys(x, y, z, P, m, UNROLLED_NC, keys, kcur, topd, topj)
        else:
            _select_generic(x, y, z, P, m, n_c, topd, topj, cur)
    # The updates: each agent's sums over T_i into a column of P (the selection
    # is done with it), then their velocities by one SIMD loop. In the
    # sequential scheme each agent is updated before the next one's sums.
    eta = prm[P_ETA]
    dst = 1 - src
    _topological_gathers(
        S, src, vs, sp, com, J, r0, b, ids, lo, hi, n_c, prm[P_R0], opt[O_NEAREST] != 0,
        opt[O_SPEED], opt[O_SEP], topd, topj, cbrt, P, nn, seq, eta,
    )  # fmt: skip
    if not seq:
        _topological_velocities(P, m, float(n_c), eta)
        for ii in range(m):
            i = ids[lo + ii]
            S[dst, 3, b, i] = P[0, ii]
            S[dst, 4, b, i] = P[1, ii]
            S[dst, 5, b, i] = P[2, ii]


# ----------------------------------------------------------------------------------
# One frame of one flock, and the drivers
# ----------------------------------------------------------------------------------


@njit(cache=True)
def _prepare(
    S: np.ndarray,
    src: int,
    b: int,
    sp: np.ndarray,
    com: np.ndarray,
    opt: np.ndarray,
    prm: np.ndarray,
    geom: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    Q: np.ndarray,
    pos: np.ndarray,
) -> None:
    """Speeds and centre of mass of flock b in S[src]; with the grid, its cells.

    Metric: cells of side max(R, R0) and the agents' state sorted by cell into
    Q[b] (7, N) (x, y, z, vx, vy, vz, |V|), pos[b, i] = agent i's place there.
    Topological: cells for a k-NN search of n_c neighbours, positions sorted by
    cell into Q[b, :3].
    """
    _flock_stats(S, src, b, sp, com)
    if opt[O_GRID] == 0:
        return
    x = S[src, 0, b]
    y = S[src, 1, b]
    z = S[src, 2, b]
    if opt[O_MODEL] == 0:
        h = max(prm[P_R], prm[P_R0])
    else:
        per_cell = KEYS_PER_CELL if opt[O_NC] == UNROLLED_NC else _grid._KNN_PER_CELL
        h = _grid.knn_cell_side(x, y, z, opt[O_NC], per_cell)
    _grid.build(x, y, z, h, geom[b], start[b], order[b])
    ncol = 7 if opt[O_MODEL] == 0 else 3
    for q in range(x.shape[0]):
        j = order[b, q]
        for c in range(min(ncol, 6)):
            Q[b, c, q] = S[src, c, b, j]
        if ncol == 7:
            Q[b, 6, q] = sp[b, j]
        pos[b, j] = q


@njit(cache=True)
def _frame(
    S: np.ndarray,
    src: int,
    sp: np.ndarray,
    com: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    b: int,
    lo: int,
    hi: int,
    opt: np.ndarray,
    prm: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
    tops: np.ndarray,
    t: int,
    cbrt: np.ndarray,
    geom: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    Q: np.ndarray,
    pos: np.ndarray,
    ids: np.ndarray,
    gat: np.ndarray,
) -> None:
    """Write the new velocities of agents ids[lo..hi-1] of flock b into S[1 - src].

    ids (N,): the agents that update this frame, in the order they update (the
    frame's row of the update plan, see `run`). nn[b, i] receives agent i's
    squared nearest-neighbour distance (m^2) in the input state. Every driver
    calls this one compiled function for every agent update, so that all drivers
    run the same machine code and agree bit for bit. The scratch arrays are passed
    whole with the thread's slot t (a slice taken inside a prange has another
    array type, so it would compile another version); gat (slots, GATHER_ROWS, N)
    is the per-thread work space of the frames (topological: the gathered
    agents and their keys, then the sums of `_topological_gathers`, rows 0-20;
    metric: sums 0-10 and the grid's contiguous run 11-18).
    """
    if opt[O_MODEL] == 0:
        if opt[O_GRID]:
            _frame_metric_grid(
                S, src, sp, J, b, lo, hi, opt, prm, nn, rows[t], geom[b], start[b], order[b],
                Q[b], pos[b], ids, gat[t],
            )  # fmt: skip
        else:
            _frame_metric_pairs(S, src, sp, J, b, lo, hi, opt, prm, nn, rows[t], ids, gat[t])
    else:
        _frame_topological(
            S, src, sp, com, J, r0, b, lo, hi, opt, prm, nn, rows[t], tops[t, 0], tops[t, 1],
            cbrt, geom[b], start[b], order[b], Q[b], ids, gat[t],
        )  # fmt: skip


@njit(inline="always")
def _plan_row(
    ids: np.ndarray, cnt: np.ndarray, b: int, f: int, opt: np.ndarray, order: np.ndarray
) -> tuple[np.ndarray, int]:
    """(the agents that update in frame f of flock b, in order; how many of them).

    A plan of shape (1, 1, N) (the synchronous scheme: every agent, in index
    order) serves every flock and frame. With the grid, where every agent
    updates and the order does not matter (not sequential), they go in the
    order of their cells (order[b], built by `_prepare`), so that consecutive
    agents search the same cells (cache locality); each agent's result does not
    depend on when it is computed.
    """
    # (int64 casts: a prange index is unsigned, and min(uint64, int64) is a float)
    bi = min(np.int64(b), np.int64(ids.shape[0] - 1))
    fi = min(np.int64(f), np.int64(ids.shape[1] - 1))
    c = cnt[bi, fi]
    if opt[O_GRID] != 0 and opt[O_SEQ] == 0 and c == ids.shape[2]:
        return order[b], c
    return ids[bi, fi], c


@njit(cache=True)
def _begin(S: np.ndarray, src: int, b: int, opt: np.ndarray, c: int) -> None:
    """Before a frame of flock b in which c agents update.

    Where not every agent updates, or in the sequential scheme (whose agents read
    the velocities of the next frame as they are filled in), the velocities of
    the next frame start as copies of the current ones.
    """
    if c < S.shape[3] or opt[O_SEQ] != 0:
        _keep_velocities(S, src, b)


@njit(cache=True)
def _finish(
    S: np.ndarray,
    src: int,
    b: int,
    f: int,
    c: int,
    opt: np.ndarray,
    geom: np.ndarray,
    nn: np.ndarray,
    min_nn: np.ndarray,
    radius: np.ndarray,
    rows: np.ndarray,
    tops: np.ndarray,
    t: int,
    start: np.ndarray,
    order: np.ndarray,
) -> None:
    """After frame f of flock b (c agents updated): positions, min_nn[b, f - 1], radius[b, f].

    min_nn[b, f - 1] describes the input state of frame f. Where every agent
    updated, it is the minimum of their nn; otherwise nn is partly stale and the
    minimum is searched afresh (`_min_nn2`).
    """
    _move(S, src, b)
    if f > 0:  # nn describes the input state, i.e. the state after frame f - 1
        if c < S.shape[3]:
            m = _min_nn2(S, src, b, opt, rows, tops, t, geom, start, order)
        else:
            m = nn[b].min()
            if opt[O_MODEL] == 0 and opt[O_GRID] and m >= geom[b, 3] ** 2:
                m = _min_pair2(S, src, b)  # no pair within a cell side: search all
        min_nn[b, f - 1] = math.sqrt(m)
    radius[b, f] = _radius(S, 1 - src, b)


@njit(cache=True)
def _min_nn2(
    S: np.ndarray,
    src: int,
    b: int,
    opt: np.ndarray,
    rows: np.ndarray,
    tops: np.ndarray,
    t: int,
    geom: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
) -> float:
    """The minimum over agents of the squared nearest-neighbour distance (m^2) of flock b in S[src].

    All pairs, or with the grid a k = 1 grid search (it overwrites flock b's grid).
    """
    if opt[O_GRID] == 0:
        return _min_pair2(S, src, b)
    x = S[src, 0, b]
    y = S[src, 1, b]
    z = S[src, 2, b]
    h = _grid.knn_cell_side(x, y, z, np.int64(1), _grid._KNN_PER_CELL)
    _grid.build(x, y, z, h, geom[b], start[b], order[b])
    topd = tops[t, 0]
    topj = tops[t, 1]
    qs = rows[t]  # (2, N) scratch: two of the sorted coordinates
    _grid.sort_by_cell(x, order[b], qs[0])
    _grid.sort_by_cell(y, order[b], qs[1])
    qz = np.empty(x.shape[0])
    _grid.sort_by_cell(z, order[b], qz)
    best = np.inf
    for i in range(x.shape[0]):
        _grid.knn_one(
            i, x[i], y[i], z[i], qs[0], qs[1], qz, geom[b], start[b], order[b], 1, topd, topj, 0
        )
        best = min(best, topd[0, 0])
    return best


@njit(cache=True)
def _advance_flock(
    S: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    opt: np.ndarray,
    prm: np.ndarray,
    b: int,
    t: int,
    n_frames: int,
    min_nn: np.ndarray,
    radius: np.ndarray,
    sp: np.ndarray,
    com: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
    tops: np.ndarray,
    cbrt: np.ndarray,
    geom: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    Q: np.ndarray,
    pos: np.ndarray,
    ids: np.ndarray,
    cnt: np.ndarray,
    gat: np.ndarray,
) -> None:
    """Run all n_frames frames of flock b serially, with the scratch slot t."""
    for f in range(n_frames):
        src = f % 2
        _prepare(S, src, b, sp, com, opt, prm, geom, start, order, Q, pos)
        row, c = _plan_row(ids, cnt, b, f, opt, order)
        _begin(S, src, b, opt, c)
        # np.int64(0), not 0: a literal would compile another _frame (see _run_serial).
        _frame(
            S, src, sp, com, J, r0, b, np.int64(0), c, opt, prm, nn, rows, tops, t, cbrt, geom,
            start, order, Q, pos, row, gat,
        )  # fmt: skip
        _finish(S, src, b, f, c, opt, geom, nn, min_nn, radius, rows, tops, t, start, order)
    if n_frames > 0:
        last = n_frames % 2
        m = _min_nn2(S, last, b, opt, rows, tops, t, geom, start, order)
        min_nn[b, n_frames - 1] = math.sqrt(m)


@njit(cache=True)
def _output_flock(
    S: np.ndarray, n_frames: int, b: int, Xo: np.ndarray, Vo: np.ndarray, mq: tuple, mo: tuple
) -> None:
    """Copy flock b's final state into Xo[b], Vo[b] (N, 3); with a request, measure it there.

    mq: (orders, border, hull (1, N), n_keep, want_nn, R, use_grid, active) of a
    `_measure.Request`; mo: the outputs of `_measure.outputs`. The measurement
    is `_measure._flock`, the one the batch snapshot calls, so its values are
    the same whether it runs here (in the kernel's parallel region, right after
    the flock's frames) or in a separate call.
    """
    last = n_frames % 2
    for i in range(S.shape[3]):
        for c in range(3):
            Xo[b, i, c] = S[last, c, b, i]
            Vo[b, i, c] = S[last, 3 + c, b, i]
    orders, border, hull, n_keep, want_nn, R, use_grid, active = mq
    if active:
        gamma, axes, dist, idx, count, stats = mo
        _measure._flock(
            Xo[b], Vo[b], orders, border, hull[0], n_keep, want_nn, R, gamma[b], axes[b],
            dist[b], idx[b], count[b], stats[b], use_grid,
        )  # fmt: skip


@njit(parallel=True, cache=True)
def _run_by_flock(
    S: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    opt: np.ndarray,
    prm: np.ndarray,
    n_frames: int,
    min_nn: np.ndarray,
    radius: np.ndarray,
    sp: np.ndarray,
    com: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
    tops: np.ndarray,
    cbrt: np.ndarray,
    geom: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    Q: np.ndarray,
    pos: np.ndarray,
    ids: np.ndarray,
    cnt: np.ndarray,
    gat: np.ndarray,
    Xo: np.ndarray,
    Vo: np.ndarray,
    mq: tuple,
    mo: tuple,
) -> None:
    """Driver "flocks": each thread runs every frame of the flocks it takes."""
    for bb in prange(S.shape[2]):
        # A prange index is unsigned: cast it, so that the serial and parallel
        # drivers call the same compiled _advance_flock (signature with int64 b).
        _advance_flock(
            S, J, r0, opt, prm, np.int64(bb), numba.get_thread_id(), n_frames, min_nn, radius,
            sp, com, nn, rows, tops, cbrt, geom, start, order, Q, pos, ids, cnt, gat,
        )  # fmt: skip
        _output_flock(S, n_frames, np.int64(bb), Xo, Vo, mq, mo)


@njit(cache=True)
def _run_serial(
    S: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    opt: np.ndarray,
    prm: np.ndarray,
    n_frames: int,
    min_nn: np.ndarray,
    radius: np.ndarray,
    sp: np.ndarray,
    com: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
    tops: np.ndarray,
    cbrt: np.ndarray,
    geom: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    Q: np.ndarray,
    pos: np.ndarray,
    ids: np.ndarray,
    cnt: np.ndarray,
    gat: np.ndarray,
    Xo: np.ndarray,
    Vo: np.ndarray,
    mq: tuple,
    mo: tuple,
) -> None:
    """Driver "serial": one thread, flock after flock."""
    for b in range(S.shape[2]):
        # The slot as np.int64(0): a literal 0 is typed Literal[int](0), and numba
        # would compile a second _advance_flock, _frame, _finish and _min_nn2 for it
        # (about 20 s of compilation on a cold cache) beside the parallel drivers'.
        _advance_flock(
            S, J, r0, opt, prm, b, np.int64(0), n_frames, min_nn, radius, sp, com, nn, rows,
            tops, cbrt, geom, start, order, Q, pos, ids, cnt, gat,
        )  # fmt: skip
        _output_flock(S, n_frames, b, Xo, Vo, mq, mo)


#: Agents per work item of the "agents" driver.
AGENT_CHUNK = 64


@njit(parallel=True, cache=True)
def _run_by_agent(
    S: np.ndarray,
    J: np.ndarray,
    r0: np.ndarray,
    opt: np.ndarray,
    prm: np.ndarray,
    n_frames: int,
    min_nn: np.ndarray,
    radius: np.ndarray,
    sp: np.ndarray,
    com: np.ndarray,
    nn: np.ndarray,
    rows: np.ndarray,
    tops: np.ndarray,
    cbrt: np.ndarray,
    geom: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    Q: np.ndarray,
    pos: np.ndarray,
    ids: np.ndarray,
    cnt: np.ndarray,
    gat: np.ndarray,
    Xo: np.ndarray,
    Vo: np.ndarray,
    mq: tuple,
    mo: tuple,
) -> None:
    """Driver "agents": every frame is split over chunks of AGENT_CHUNK updating agents.

    The sequential scheme is one chain of updates: its frames are not split (one
    work item per flock).
    """
    B = S.shape[2]
    N = S.shape[3]
    seq = opt[O_SEQ] != 0
    chunk = N if seq else AGENT_CHUNK
    per = (N + chunk - 1) // chunk
    for f in range(n_frames):
        src = f % 2
        for b in range(B):
            _prepare(S, src, b, sp, com, opt, prm, geom, start, order, Q, pos)
            _begin(S, src, b, opt, _plan_row(ids, cnt, b, f, opt, order)[1])
        for kk in prange(B * per):
            k = np.int64(kk)  # signed, as in the other drivers (one compiled _frame)
            bk = k // per
            row, c = _plan_row(ids, cnt, bk, f, opt, order)
            lo = (k - bk * per) * chunk
            hi = min(lo + chunk, c)
            if lo < hi:
                _frame(
                    S, src, sp, com, J, r0, bk, lo, hi, opt, prm, nn, rows, tops,
                    numba.get_thread_id(), cbrt, geom, start, order, Q, pos, row, gat,
                )  # fmt: skip
        for b in range(B):
            c = _plan_row(ids, cnt, b, f, opt, order)[1]
            _finish(
                S, src, b, f, c, opt, geom, nn, min_nn, radius, rows, tops, np.int64(0), start,
                order,
            )  # fmt: skip
    if n_frames > 0:
        last = n_frames % 2
        for b in range(B):
            m = _min_nn2(S, last, b, opt, rows, tops, np.int64(0), geom, start, order)
            min_nn[b, n_frames - 1] = math.sqrt(m)
    for b in range(B):
        _output_flock(S, n_frames, b, Xo, Vo, mq, mo)


# ----------------------------------------------------------------------------------
# Entry points
# ----------------------------------------------------------------------------------

DRIVERS = ("auto", "flocks", "agents", "serial")


@njit(cache=True)
def _cube_roots(k: int) -> np.ndarray:
    """(k,) table of n^(1/3), n = 1..k: the R_n = |r0| n^(1/3) factors (eq:VS_topo_mod)."""
    out = np.empty(k)
    for n in range(k):
        out[n] = (n + 1.0) ** (1.0 / 3.0)
    return out


usable_cpus = _threads.usable_cpus


#: One-thread cost per agent pair and frame (s), for the load rule's estimate of a
#: call's work (measured: metric N = 100 about 12 us per flock-frame on one thread;
#: topological 18 us since session 15's key selection, make bench row 1 at B = 1,
#: 2.5e-9 before; the grid caps the pairs at about GRID_MIN_N per agent).
PAIR_COST_S = {0: 1.2e-9, 1: 1.8e-9}


def region_work(model: int, B: int, N: int, n_frames: int) -> float:
    """Estimated one-thread time (s) of n_frames frames of B flocks of N agents."""
    return PAIR_COST_S[model] * B * max(n_frames, 1) * N * min(N, _grid.GRID_MIN_N)


def choose_threads(B: int, N: int, work_s: float = 0.0) -> int:
    """The number of threads "auto" uses.

    numba's setting, at most the number of flocks (an idle thread only waits),
    and the load rule of `flock_env._threads` for a call of estimated one-thread
    work work_s (s): all usable CPUs for a long call, else at most the CPUs left
    free by other processes.
    """
    # One flock is not capped: the "agents" driver splits it over the threads.
    return _threads.region_threads(B if B >= 2 else numba.get_num_threads(), work_s)


def choose_driver(B: int, N: int, threads: int) -> str:
    """The driver "auto" picks: "flocks" for B >= 2 flocks and 2+ threads, else serial.

    One flock is never split over threads by default: the "agents" driver opens a
    parallel region every frame, and with other processes on the cores each frame
    waits for a descheduled thread (measured: N = 1000, two threads 11-20 ms per
    frame against 2.4-4.2 ms on one). It stays available as driver="agents".
    """
    if threads <= 1 or B < 2:
        return "serial"
    return "flocks"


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
    use_grid: int = -1,
    plan: tuple[np.ndarray, np.ndarray] | None = None,
    sequential: bool = False,
    measure: _measure.Request | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple | None]:
    """Advance model 0 (metric) or 1 (topological) by n_frames frames.

    use_grid: 1 cell lists, 0 all pairs, -1 (default) cell lists from
    `_grid.GRID_MIN_N` agents on.
    plan: the update plan (ids, cnt): ids (B, n_frames, N) int64, cnt (B, n_frames)
        int64; in frame f of flock b the agents ids[b, f, :cnt[b, f]] update, in that
        order, and the others keep their velocity. None: every agent every frame
        (the synchronous scheme).
    sequential: the agents of a frame update one after another, each reading the
        velocities (and speeds) as the earlier ones left them; positions move at the
        end of the frame. False: all read the previous frame's state.
    measure: a snapshot of the final state (`_measure.Request`, not hanisch),
        taken by the thread that ran the flock's frames right after them, in the
        same parallel region: one parallel region per interval instead of two,
        which matters when other processes deschedule a thread (docs/MODEL.md,
        "Kernels"). None: no measurement.

    Returns (X, V, min_nn (B, n_frames), radius (B, n_frames), measured): measured
    is the outputs of `_measure.snapshot` (gamma, axes, dist, idx, count_R, stats),
    or None without a request.
    """
    B, N, _ = X.shape
    if plan is None:
        ids = np.arange(N, dtype=np.int64).reshape(1, 1, N)
        cnt = np.full((1, 1), N, dtype=np.int64)
    else:
        ids, cnt = plan
        if ids.shape != (B, n_frames, N) or cnt.shape != (B, n_frames):
            raise ValueError(f"plan must be ({B}, {n_frames}, {N}) and ({B}, {n_frames})")
        ids = _measure._writable(np.ascontiguousarray(ids, dtype=np.int64))
        cnt = _measure._writable(np.ascontiguousarray(cnt, dtype=np.int64))
        if n_frames == 0:  # keep the arrays indexable
            ids = np.zeros((1, 1, N), dtype=np.int64)
            cnt = np.zeros((1, 1), dtype=np.int64)
    grid = use_grid == 1 or (use_grid < 0 and N >= _grid.GRID_MIN_N)
    work = region_work(model, B, N, n_frames)
    if measure is not None:
        work += B * N * _measure.MEASURE_COST_S
    if driver == "auto":
        threads = choose_threads(B, N, work)
        driver = choose_driver(B, N, threads)
    else:  # a driver asked for by name: the CPUs, not the load rule
        threads = choose_threads(B, N, _threads.LONG_REGION_S)
    if driver not in DRIVERS:
        raise ValueError(f"driver must be one of {DRIVERS}, got {driver!r}")
    S = np.empty((2, 6, B, N))
    S[0, :3] = X.transpose(2, 0, 1)
    S[0, 3:] = V.transpose(2, 0, 1)
    min_nn = np.empty((B, n_frames))
    radius = np.empty((B, n_frames))
    # Scratch indexed by numba's thread id, which is below NUMBA_NUM_THREADS.
    slots = int(numba.config.NUMBA_NUM_THREADS)
    k = max(n_c, 1)
    r0_bits = int(np.array(R0 * R0).view(np.int64))
    opt = np.array(
        [
            model,
            n_c,
            int(nearest_separation),
            speed_rule,
            separation,
            int(grid),
            r0_bits,
            int(sequential),
        ],
        dtype=np.int64,
    )
    prm = np.array([R, R0, eta], dtype=np.float64)
    Bg, Ng = (B, N) if grid else (1, 1)
    args = (
        S, _measure._writable(J), _measure._writable(r0), opt, prm, n_frames, min_nn, radius,
        np.empty((B, N)), np.empty((B, 3)), np.empty((B, N)), np.empty((slots, 2, N)),
        np.empty((slots, 2, k, N)), _cube_roots(k), np.empty((Bg, 7)),
        np.empty((Bg, _grid.max_cells(Ng) + 1), dtype=np.int64),
        np.empty((Bg, Ng), dtype=np.int64), np.empty((Bg, 7, Ng)),
        np.empty((Bg, Ng), dtype=np.int64), ids, cnt, np.empty((slots, GATHER_ROWS, N)),
    )  # fmt: skip
    X_out = np.empty((B, N, 3))
    V_out = np.empty((B, N, 3))
    if measure is None:  # arrays of the same types: one compiled version of each driver
        mq = (_NO_ORDERS, 0, np.zeros((1, N)), 0, False, 0.0, -1, False)
        mo = _measure.outputs(1, N, 0, 0)
    else:
        if measure.border == _measure.BORDER_CODES["hanisch"]:
            raise ValueError("the hanisch border cannot be measured inside the kernel")
        mq = (_measure._writable(np.ascontiguousarray(measure.orders, dtype=np.int64)),
              int(measure.border),
              np.zeros((1, N)), int(measure.n_keep), bool(measure.want_nn), float(measure.R),
              int(measure.use_grid), True)  # fmt: skip
        mo = _measure.outputs(B, N, mq[0].shape[0], mq[3])
    args = (*args, X_out, V_out, mq, mo)
    if driver == "serial":
        _run_serial(*args)
    else:
        _run_parallel(_run_by_flock if driver == "flocks" else _run_by_agent, args, threads)
    return X_out, V_out, min_nn, radius, (None if measure is None else mo)


_NO_ORDERS = np.zeros(0, dtype=np.int64)


#: Work items a thread takes at a time in the parallel drivers (dynamic schedule).
PARALLEL_CHUNK = 1


def _run_parallel(fn: object, args: tuple, threads: int) -> None:
    """Call a parallel driver with `threads` threads and a dynamic schedule.

    A static split of the flocks over the threads waits for the slowest thread:
    on a busy machine a descheduled thread holds up the whole call. With chunks
    of PARALLEL_CHUNK work items taken as threads become free, the other threads
    take over its share (docs/MODEL.md, "Kernels").
    """
    # Each of numba's setters costs microseconds: only the ones that change a value.
    before_threads = numba.get_num_threads()
    want = max(1, min(threads, before_threads))
    if want != before_threads:
        numba.set_num_threads(want)
    before_chunk = numba.set_parallel_chunksize(PARALLEL_CHUNK)  # returns the old size
    try:
        fn(*args)  # type: ignore[operator]
    finally:
        if before_chunk != PARALLEL_CHUNK:
            numba.set_parallel_chunksize(before_chunk)
        if want != before_threads:
            numba.set_num_threads(before_threads)
