"""The BOIDS dynamics: initial states and frames of B flocks at once.

This is the project's one physics implementation (SPEC sections 2-4). Every
other part (the observation driver, the Gymnasium envs, the optimisers'
objective) calls `simulate` or the one-frame functions here.

Shapes and units:
    X   (B, N, 3) float64  positions in m
    V   (B, N, 3) float64  velocities in m per frame (V = V'/FR)
    J   (B, K) or (B, N, K) interaction weights, K = 3 (metric: cohesion,
        alignment, separation) or 4 (topological: + global cohesion); only
        their ratios matter
    r0  (B, N) float64     per-agent separation base radius in m (topological)

Update schemes (`FlockParams.update`, docs/MODEL.md "Update schemes"): the
random part is drawn here, in numpy, and handed to the one compiled frame as an
update plan (`update_plan`); the kernels never draw.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from numba import njit

from flock_env import _kernels, _measure
from flock_env.params import FlockParams, MetricParams, TopologicalParams

Array = npt.NDArray[np.float64]

#: Neighbour searches of `simulate` and the kernels' code for them.
SEARCHES = {"auto": -1, "pairs": 0, "grid": 1}

__all__ = [
    "FrameRun",
    "initial_state",
    "metric_step",
    "simulate",
    "state_generators",
    "topological_step",
    "update_plan",
]


class FrameRun(NamedTuple):
    """What `simulate` returns.

    Attributes:
        X: (B, N, 3) positions in m after the last frame.
        V: (B, N, 3) velocities in m per frame after the last frame.
        min_nn: (B, n_frames) min over agents of the nearest-neighbour distance in
            m of the state after each frame. Collision at frame k: min_nn[:, k] < BL.
        radius: (B, n_frames) max_i |X_i - mean X| in m of the state after each
            frame. Breaking-up at frame k: radius[:, k] > R_break.
    """

    X: Array
    V: Array
    min_nn: Array
    radius: Array


# ----------------------------------------------------------------------------------
# Initial conditions (SPEC section 4)
# ----------------------------------------------------------------------------------


def _uniform_ball(n: int, radius: float, rng: np.random.Generator) -> Array:
    """(n, 3) points uniform in a ball of the given radius in m."""
    g = rng.standard_normal((n, 3))
    norms = np.linalg.norm(g, axis=1, keepdims=True)
    norms[norms == 0.0] = 1.0
    return g / norms * radius * rng.random((n, 1)) ** (1.0 / 3.0)


@njit(cache=True)
def _accept_hard_core(block: Array, accepted: Array, count: int, ws2: float) -> tuple[int, int]:
    """Accept, in order, the candidates of block (M, 3) >= sqrt(ws2) m from every accepted point.

    accepted (N, 3) holds `count` accepted points and receives the new ones, up
    to N. Returns (count, candidates examined). The squared distances are
    summed as numpy sums a row of 3, so the acceptances are those of the
    former per-candidate numpy test.
    """
    n = accepted.shape[0]
    examined = 0
    for q in range(block.shape[0]):
        examined += 1
        px = block[q, 0]
        py = block[q, 1]
        pz = block[q, 2]
        ok = True
        for a in range(count):
            dx = accepted[a, 0] - px
            dy = accepted[a, 1] - py
            dz = accepted[a, 2] - pz
            if not dx * dx + dy * dy + dz * dz >= ws2:
                ok = False
                break
        if ok:
            accepted[count, 0] = px
            accepted[count, 1] = py
            accepted[count, 2] = pz
            count += 1
            if count == n:
                break
    return count, examined


def _positions(params: FlockParams, rng: np.random.Generator) -> Array:
    """(N, 3) positions uniform in the ball of volume N/rho.

    initial_spacing "hard-core" (SPEC section 4): no pair closer than WS, by
    sequential rejection sampling: candidate points are drawn in blocks and each
    is accepted when it is at least WS from every accepted point.
    "uniform": N independent uniform points, one block of N draws, no hard core.
    """
    n, radius, ws = params.n_agents, params.ball_radius, params.wing_span
    if params.initial_spacing == "uniform":
        return _uniform_ball(n, radius, rng)
    accepted = np.empty((n, 3))
    count = 0
    tries = 0
    max_tries = 1000 * n
    while count < n:
        block = _uniform_ball(max(n, 16), radius, rng)
        count, examined = _accept_hard_core(block, accepted, count, ws * ws)
        tries += examined
        if tries > max_tries:
            raise ValueError(
                f"could not place {n} agents at least wing_span={ws} m apart in a ball of "
                f"radius {radius:.3f} m (density {params.density} m^-3 is too high)"
            )
    return accepted


def _unit_rows(a: Array) -> Array:
    """Each row of `a` divided by its norm; zero rows stay zero."""
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    return np.divide(a, n, out=np.zeros_like(a), where=n > 0)


def _check_heading(heading: npt.ArrayLike | None, n_flocks: int) -> Array | None:
    if heading is None:
        return None
    h = np.asarray(heading, dtype=np.float64)
    if h.shape == (3,):
        h = np.broadcast_to(h, (n_flocks, 3))
    if h.shape != (n_flocks, 3):
        raise ValueError(f"heading must have shape (3,) or ({n_flocks}, 3), got {h.shape}")
    norms = np.linalg.norm(h, axis=1)
    if not np.all(np.isfinite(h)) or np.any(norms == 0):
        raise ValueError(f"heading must be finite and non-zero, got {heading!r}")
    return h / norms[:, None]


def initial_state(
    params: FlockParams,
    n_flocks: int,
    rng: np.random.Generator,
    heading: npt.ArrayLike | None = None,
) -> tuple[Array, Array] | tuple[Array, Array, Array]:
    """Draw B = n_flocks initial flocks (SPEC section 4).

    Flock b is drawn entirely before flock b + 1, so one flock drawn from a
    generator equals flock 0 of a batch drawn from the same generator state.
    Per flock the draws are, in this order: the positions (rejection sampling
    with params.initial_spacing "hard-core", N plain uniform points with
    "uniform"); a heading uniform on
    the sphere (always drawn, so fixing `heading` leaves everything else
    unchanged); the speeds; the heading noise (if `params.heading_noise` > 0);
    r0 (topological model only).

    Args:
        params: MetricParams or TopologicalParams.
        n_flocks: B, the number of flocks.
        rng: The generator to draw from.
        heading: None (a uniform heading per flock), or (3,) or (B, 3) directions.

    Returns:
        (X, V) for the metric model, (X, V, r0) for the topological one, with X, V
        shaped (B, N, 3) in m and m per frame, and r0 (B, N) in m.
    """
    if not isinstance(params, FlockParams):
        raise TypeError(f"params must be MetricParams or TopologicalParams, got {type(params)}")
    if int(n_flocks) != n_flocks or n_flocks < 1:
        raise ValueError(f"n_flocks must be an integer >= 1, got {n_flocks!r}")
    B, N = int(n_flocks), params.n_agents
    fixed = _check_heading(heading, B)
    X = np.empty((B, N, 3))
    V = np.empty((B, N, 3))
    r0 = np.empty((B, N))
    mean, sd = params.speed, params.initial_speed_sd
    for b in range(B):
        X[b] = _positions(params, rng)
        h = _unit_rows(rng.standard_normal((1, 3)))[0]
        if fixed is not None:
            h = fixed[b]
        # Speeds ~ Gaussian(V', (V' - 1)/3) in m/s, redrawn until > 0.
        speeds = rng.normal(mean, sd, N)
        while np.any(bad := speeds <= 0):
            speeds[bad] = rng.normal(mean, sd, int(bad.sum()))
        dirs = np.broadcast_to(h, (N, 3)).copy()
        if params.heading_noise > 0:
            # Small-angle noise: add an isotropic Gaussian tangent to the heading,
            # of standard deviation heading_noise, and renormalise.
            g = rng.standard_normal((N, 3)) * params.heading_noise
            g -= np.outer(g @ h, h)
            dirs = _unit_rows(dirs + g)
        V[b] = dirs * (speeds / params.frame_rate)[:, None]
        if isinstance(params, TopologicalParams):
            r0[b] = rng.normal(params.R0, params.r0_std, N)
    if isinstance(params, TopologicalParams):
        return X, V, r0
    return X, V


# ----------------------------------------------------------------------------------
# Frames
# ----------------------------------------------------------------------------------


def _check_state(X: npt.ArrayLike, V: npt.ArrayLike) -> tuple[Array, Array]:
    Xa = np.ascontiguousarray(X, dtype=np.float64)
    Va = np.ascontiguousarray(V, dtype=np.float64)
    if Xa.ndim != 3 or Xa.shape[2] != 3 or Xa.shape[1] < 2:
        raise ValueError(f"X must have shape (B, N, 3) with N >= 2, got {Xa.shape}")
    if Va.shape != Xa.shape:
        raise ValueError(f"V must have the shape of X {Xa.shape}, got {Va.shape}")
    if not (np.isfinite(Xa).all() and np.isfinite(Va).all()):
        raise ValueError("X and V must be finite")
    return Xa, Va


def _check_weights(J: npt.ArrayLike, B: int, N: int, K: int) -> Array:
    """J as a contiguous (B, N, K) array; (B, K) is shared by all agents."""
    Ja = np.asarray(J, dtype=np.float64)
    if Ja.shape != (B, K) and Ja.shape != (B, N, K):
        raise ValueError(f"J must have shape ({B}, {K}) or ({B}, {N}, {K}), got {Ja.shape}")
    if not np.all(np.isfinite(Ja)):  # before broadcasting: B K values, not B N K
        raise ValueError("J must be finite (no NaN or inf)")
    if Ja.shape == (B, K):  # one copy into a new (B, N, K) array
        out = np.empty((B, N, K))
        out[...] = Ja[:, None, :]
        return out
    return np.ascontiguousarray(Ja)


def _check_r0(r0: npt.ArrayLike | None, B: int, N: int) -> Array:
    if r0 is None:
        raise ValueError("the topological model needs r0 shaped (B, N)")
    r = np.ascontiguousarray(r0, dtype=np.float64)
    if r.shape != (B, N):
        raise ValueError(f"r0 must have shape ({B}, {N}), got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError("r0 must be finite")
    return r


# ----------------------------------------------------------------------------------
# Update schemes (docs/MODEL.md, "Update schemes")
# ----------------------------------------------------------------------------------

Rngs = np.random.Generator | Sequence[np.random.Generator] | None


def state_generators(X: Array, V: Array) -> list[np.random.Generator]:
    """One generator per flock, seeded by that flock's state (X[b], V[b]).

    The default source of the update schemes' random numbers: a flock's draws
    then depend on nothing but its own state at the start of the call, so they
    reproduce, do not depend on B or on how a batch is split over workers, and
    are the same for every candidate J started from the same state (common
    random numbers). The seed is the 128-bit BLAKE2b digest of the bytes of
    X[b] and V[b] (float64, C order).

    Args:
        X: (B, N, 3) positions in m.
        V: (B, N, 3) velocities in m per frame.

    Returns:
        B numpy Generators (PCG64).
    """
    Xa = np.ascontiguousarray(X, dtype=np.float64)
    Va = np.ascontiguousarray(V, dtype=np.float64)
    out = []
    for b in range(Xa.shape[0]):
        h = hashlib.blake2b(Xa[b].tobytes(), digest_size=16)
        h.update(Va[b].tobytes())
        out.append(np.random.default_rng(int.from_bytes(h.digest(), "little")))
    return out


def _generators(rng: Rngs, Xa: Array, Va: Array) -> list[np.random.Generator]:
    """B generators, one per flock: the given ones, or `state_generators`."""
    B = Xa.shape[0]
    if rng is None:
        return state_generators(Xa, Va)
    if isinstance(rng, np.random.Generator):
        if B != 1:
            raise ValueError(
                f"rng: one numpy Generator serves one flock; pass a sequence of B={B} "
                "Generators (one per flock) or None"
            )
        return [rng]
    gens = list(rng)
    if len(gens) != B or not all(isinstance(g, np.random.Generator) for g in gens):
        raise ValueError(f"rng must be None, a Generator (B = 1) or B={B} Generators")
    return gens


def update_plan(
    params: FlockParams, X: Array, V: Array, n_frames: int, rng: Rngs = None
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]] | None:
    """The random part of `params.update` for n_frames frames of B flocks.

    Per flock b, one block u = g_b.random((n_frames, N)) is drawn from its own
    generator g_b (so u of a flock does not depend on B, and the frames of two
    consecutive calls with the same generator continue one stream). Agent i
    updates in frame f iff u[f, i] < p = params.update_probability. The agents
    that update go, in "asynchronous", in index order (they all read the previous
    frame, so the order does not matter) and, in "sequential", in ascending u: u
    restricted to the updating agents is i.i.d. uniform, so this is a uniformly
    random order, drawn without a second draw.

    Args:
        params: The model's parameters (update, update_probability).
        X: (B, N, 3) positions in m at the start (for the default generators).
        V: (B, N, 3) velocities in m per frame at the start.
        n_frames: Frames to plan.
        rng: None (`state_generators(X, V)`), a Generator (B = 1) or B Generators.

    Returns:
        None for "synchronous" (every agent, every frame, nothing drawn); else
        (ids (B, n_frames, N) int64, cnt (B, n_frames) int64): in frame f the agents
        ids[b, f, :cnt[b, f]] update, in that order.
    """
    if params.update == "synchronous":
        return None
    gens = _generators(rng, X, V)
    N = X.shape[1]
    u = np.empty((len(gens), n_frames, N))
    for b, g in enumerate(gens):
        u[b] = g.random((n_frames, N))
    moves = u < params.update_probability
    cnt = moves.sum(axis=2).astype(np.int64)
    key = np.where(moves, u, 2.0) if params.update == "sequential" else ~moves
    ids = np.argsort(key, axis=2, kind="stable")
    return ids, cnt


def simulate(
    X: npt.ArrayLike,
    V: npt.ArrayLike,
    J: npt.ArrayLike,
    params: FlockParams,
    n_frames: int,
    r0: npt.ArrayLike | None = None,
    *,
    rng: Rngs = None,
    driver: str = "auto",
    search: str = "auto",
) -> FrameRun:
    """Advance B flocks by `n_frames` frames in compiled code.

    The update scheme is `params.update` (docs/MODEL.md, "Update schemes");
    "synchronous" draws nothing, the other two draw one uniform number per agent
    and frame from each flock's generator (`update_plan`).

    Args:
        X: (B, N, 3) positions in m.
        V: (B, N, 3) velocities in m per frame.
        J: (B, K) or (B, N, K) interaction weights.
        params: MetricParams or TopologicalParams; chooses the model.
        n_frames: Frames to run (>= 0).
        r0: (B, N) per-agent separation radius base in m; topological model only.
        rng: The generators of the update scheme: None (each flock's from its
            state at the start of the call, `state_generators`), a Generator
            (B = 1) or a sequence of B Generators, one per flock (advanced by the
            call). Unused by the synchronous scheme.
        driver: How the work is split over numba's threads: "flocks" (each thread
            runs whole flocks), "agents" (every frame split over agents), "serial",
            or "auto" ("flocks" for B >= 2 with 2+ threads, else "serial"; threads
            at most min(numba threads, CPUs of the affinity mask, B)). All give
            bit-identical results; see docs/MODEL.md, "Kernels".
        search: How neighbours are found: "pairs" (all pairs), "grid" (cell lists
            and grid k-NN, `flock_env._grid`), or "auto" (the grid from
            `_grid.GRID_MIN_N` = 400 agents on). Both give the same neighbours; the
            sums may be added in another order (agreement to about 1e-14).

    Returns:
        FrameRun(X, V, min_nn (B, n_frames), radius (B, n_frames)). The inputs are
        not modified.
    """
    return _simulate(X, V, J, params, n_frames, r0, rng, driver, search, None)[0]


def simulate_measured(
    X: npt.ArrayLike,
    V: npt.ArrayLike,
    J: npt.ArrayLike,
    params: FlockParams,
    n_frames: int,
    r0: npt.ArrayLike | None,
    request: _measure.Request,
) -> tuple[FrameRun, tuple[Array, ...]]:
    """`simulate`, and a snapshot of the final state taken inside the same compiled call.

    Each flock is measured by the thread that ran its frames, right after them
    (`_kernels.run`'s measure): one parallel region per interval rather than
    two. For `flock_env.observation` and the envs, which build the request
    (`flock_env.measures.snapshot_request`) and wrap the outputs
    (`flock_env.measures.snapshot_of`).

    Returns:
        (the FrameRun, the outputs of `_measure.snapshot`).
    """
    run, measured = _simulate(X, V, J, params, n_frames, r0, None, "auto", "auto", request)
    if measured is None:  # unreachable: _kernels.run measures whenever asked
        raise RuntimeError("the kernel returned no measurement")
    return run, measured


def _simulate(
    X: npt.ArrayLike,
    V: npt.ArrayLike,
    J: npt.ArrayLike,
    params: FlockParams,
    n_frames: int,
    r0: npt.ArrayLike | None,
    rng: Rngs,
    driver: str,
    search: str,
    request: _measure.Request | None,
) -> tuple[FrameRun, tuple[Array, ...] | None]:
    """`simulate` with an optional measurement request (see `simulate_measured`)."""
    Xa, Va = _check_state(X, V)
    B, N, _ = Xa.shape
    if int(n_frames) != n_frames or n_frames < 0:
        raise ValueError(f"n_frames must be an integer >= 0, got {n_frames!r}")
    if driver not in _kernels.DRIVERS:
        raise ValueError(f"driver must be one of {_kernels.DRIVERS}, got {driver!r}")
    if search not in SEARCHES:
        raise ValueError(f"search must be one of {tuple(SEARCHES)}, got {search!r}")
    if isinstance(params, MetricParams):
        model, Ja, r = 0, _check_weights(J, B, N, 3), np.zeros((B, N))
        n_c, R = 0, params.R
    elif isinstance(params, TopologicalParams):
        model, Ja, r = 1, _check_weights(J, B, N, 4), _check_r0(r0, B, N)
        n_c, R = params.n_c, 0.0
        if n_c > N - 1:
            raise ValueError(f"n_c={n_c} needs at least n_c + 1 agents, got N={N}")
    else:
        raise TypeError(f"params must be MetricParams or TopologicalParams, got {type(params)}")
    nearest, speed_rule, separation = False, _kernels.SPEED_INSIDE_RN, _kernels.SEP_RAW
    if isinstance(params, TopologicalParams):
        nearest = bool(params.nearest_separation)
        speed_rule = _kernels.SPEED_RULES[str(params.speed_rule)]
        separation = _kernels.SEPARATIONS[str(params.separation)]
    plan = update_plan(params, Xa, Va, int(n_frames), rng)
    Xo, Vo, min_nn, radius, measured = _kernels.run(
        model, Xa, Va, Ja, r, R, params.R0, params.eta, n_c, nearest, int(n_frames), driver,
        speed_rule=speed_rule, separation=separation, use_grid=SEARCHES[search], plan=plan,
        sequential=params.update == "sequential", measure=request,
    )  # fmt: skip
    return FrameRun(Xo, Vo, min_nn, radius), measured


def metric_step(
    X: npt.ArrayLike, V: npt.ArrayLike, J: npt.ArrayLike, params: MetricParams, rng: Rngs = None
) -> tuple[Array, Array]:
    """One frame of the metric model (SPEC section 2) under params.update.

    Args:
        X: (B, N, 3) positions in m.
        V: (B, N, 3) velocities in m per frame.
        J: (B, 3) or (B, N, 3) weights of cohesion, alignment, separation.
        params: The metric model's parameters.
        rng: The update scheme's generators, as for `simulate`.

    Returns:
        (X, V) after the frame, shaped like the inputs.
    """
    if not isinstance(params, MetricParams):
        raise TypeError(f"metric_step needs MetricParams, got {type(params).__name__}")
    run = simulate(X, V, J, params, 1, rng=rng)
    return run.X, run.V


def topological_step(
    X: npt.ArrayLike,
    V: npt.ArrayLike,
    J: npt.ArrayLike,
    r0: npt.ArrayLike,
    params: TopologicalParams,
    rng: Rngs = None,
) -> tuple[Array, Array]:
    """One frame of the topological model (SPEC section 3) under params.update.

    Args:
        X: (B, N, 3) positions in m.
        V: (B, N, 3) velocities in m per frame.
        J: (B, 4) or (B, N, 4) weights of topological cohesion, alignment,
            modified separation and global cohesion.
        r0: (B, N) per-agent separation radius base in m.
        params: The topological model's parameters.
        rng: The update scheme's generators, as for `simulate`.

    Returns:
        (X, V) after the frame, shaped like the inputs.
    """
    if not isinstance(params, TopologicalParams):
        raise TypeError(f"topological_step needs TopologicalParams, got {type(params).__name__}")
    run = simulate(X, V, J, params, 1, r0=r0, rng=rng)
    return run.X, run.V
