"""Measurements of a flock snapshot: anisotropy gamma, border methods, structure.

Pure functions (no state, no RNG) shared by the environments, the optimisers
and the reproduction scripts (SPEC section 6). They validate their input and
call the compiled kernels of `flock_env._measure`, where each formula lives
once: the neighbour search, M, its smallest eigenvector and gamma_t(n) for a
batch of flocks in one numba call (no Python loop over flocks), the sphere
border, polarisation and radius. Only the Hanisch border's convex hull (Qhull,
per flock) and the structure functions Gamma(r), g(r) stay in numpy/scipy.

Conventions:
    * Positions ``X`` and velocities ``V`` are float arrays shaped ``(..., N, 3)``:
      any leading batch dimensions (flocks, samples, ...), then N agents, then
      the Cartesian components. Positions are in m; velocities in any unit (only
      their directions are used here), the simulation stores them in m per frame.
      Every function returns arrays with the same leading dimensions.
    * ``unit(v) = v / |v|`` and ``unit(0) = 0``. Coincident agents therefore give a
      zero neighbour direction, which adds nothing to the projection matrix M; no
      function ever divides by zero or returns inf. (M sums u u^T as
      d d^T / |d|^2 with d = X_j - X_i, so a pair closer than about 1e-154 m,
      whose |d|^2 underflows to 0, also counts as coincident.)
    * The n-th nearest neighbour ``j(n:i)`` of agent i is taken among all the other
      agents of the flock (i itself excluded, n = 1 is the nearest). Ties between
      equal distances are broken deterministically (same input, same output).
    * gamma_t(n) (paper eq:M, eq:defgamma): ``u_i = unit(X_j(n:i) - X_i)`` for the
      centres i in C, ``M = mean_{i in C} u_i u_i^T``, ``W`` the unit eigenvector of
      M's smallest eigenvalue, ``Vhat = unit(mean_i V_i)`` (mean over all agents),
      ``gamma_t = (W . Vhat)^2`` in [0, 1]; 1/3 for isotropic neighbour directions.
    * Dropped samples are NaN, and NaN never means anything else. A sample is
      dropped when M is "irregular" (the paper cancels such observations):
      fewer than 3 centres have a non-zero neighbour direction, or the two
      smallest eigenvalues of M are equal to rounding,
      ``lambda_2 - lambda_1 <= EIG_RTOL * max(lambda_3, tiny)`` (then W is not
      defined), or the mean velocity is exactly zero (then Vhat is not defined).
    * Border methods choose the centres C:
      ``"none"``: all agents.
      ``"sphere"`` (SPEC section 6): the agents strictly within
      ``r_s = sqrt(5 lambda_min(cov X))`` of the centre of mass (the smallest
      semi-axis of the ellipsoid with the flock's second moments, i.e. the sphere
      inscribed in the flock; paper appendix B.2); their neighbours are searched
      among all the agents.
      ``"sphere_only"``: the same sphere, but the agents outside it are removed
      altogether, so the neighbours are searched among the sphere's agents too
      (the other reading of "we take only agents who are in the sphere ... to
      calculate the gamma-value"). An order n needs at least n + 1 agents in the
      sphere, else the sample is dropped.
      ``"hanisch"``: the agents strictly farther from the boundary of the flock's
      convex hull than from their n-th nearest neighbour (Hanisch's correction,
      as Ballerini et al. used it on the starling data); neighbours among all.
      What they achieve on uniform test flocks (tests/test_border_bias.py): in a
      prolate ellipsoid moving along its major axis "none" drifts far below 1/3
      as n grows, "sphere" only halves the drift (centres at the sphere's rim
      still see the ellipsoid's border), "sphere_only" and "hanisch" stay at
      1/3 (hanisch dropping many samples at large n for N = 100). In a 7:3:1
      slab "sphere" and "sphere_only" leave a residual bias, because
      sqrt(5 lambda_min) = 0.645 x the thickness exceeds the half-thickness
      (the slab is not an ellipsoid); "hanisch" removes it.
    * Structure (paper section on R^3, Gamma and g): ``R^3(n) = (mean_i r_i,j(n))^3``;
      ``Gamma(r)`` counts the other agents (never i itself) with ``r_ij <= r``;
      ``g(r) = Gamma + (r/3) dGamma/dr`` with ``np.gradient`` on the given grid;
      ``principal_semi_axes`` gives the flock's shape (aspect ratios I1 : I2 : I3).
    * ``flock_frame`` is the flock's one frame (h, s, u): heading, side, up.
      ``angular_map`` gives the nearest-neighbour direction in it as latitude
      phi and longitude alpha (degrees), so that
      ``cos^2 phi cos^2 alpha = (u . Vhat)^2``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
import numpy.typing as npt
from scipy.spatial import ConvexHull, QhullError

from flock_env import _measure

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]

Border = Literal["none", "sphere", "sphere_only", "hanisch"]
"""A border method of gamma (see the module docstring)."""

BORDERS: tuple[Border, ...] = get_args(Border)
"""The accepted values of the ``border`` argument."""

ISOTROPIC: float = 1.0 / 3.0
"""gamma of isotropic neighbour directions, <(W . Vhat)^2> = 1/3; the value of a dropped gamma.

The project's one definition: the envs' fill before any valid sample and the
optimisers' score of a trial whose every sample was dropped (`fill_dropped`).
"""

EIG_RTOL: float = _measure.EIG_RTOL
"""Relative gap below which M's two smallest eigenvalues count as equal.

M has trace 1, so its largest eigenvalue is at least 1/3 and the test is in
effect ``lambda_2 - lambda_1 <= 1e-10``: far above the rounding of eigh
(about 1e-16) and far below any gap a non-degenerate flock produces.
"""


# --------------------------------------------------------------------------- checks


def _as_points(X: npt.ArrayLike, name: str = "X", min_agents: int = 1) -> FloatArray:
    """Return X as float64 (..., N, 3), raising ValueError on a bad shape or value."""
    arr = np.asarray(X, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., N, 3) (last dimension 3); got {arr.shape}")
    if arr.shape[-2] < min_agents:
        raise ValueError(
            f"{name} must hold at least {min_agents} agent(s) along axis -2; got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains non-finite values (NaN or inf)")
    return arr


def _as_xv(X: npt.ArrayLike, V: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Check positions and velocities together: same shape (..., N, 3), N >= 2."""
    x = _as_points(X, "X", min_agents=2)
    v = _as_points(V, "V", min_agents=2)
    if x.shape != v.shape:
        raise ValueError(f"X and V must have the same shape; got X {x.shape} and V {v.shape}")
    return x, v


def check_border(border: object, name: str = "border") -> Border:
    """Return border if it is one of BORDERS, else raise ValueError naming it and the choices."""
    if not isinstance(border, str) or border not in BORDERS:
        raise ValueError(f"unknown border method {name}={border!r}; expected one of {BORDERS}")
    return border  # type: ignore[return-value]  (checked against the Literal's values)


def _check_order(n: object, n_agents: int, name: str = "n") -> int:
    """Validate one neighbour order 1 <= n <= N - 1 and return it as int."""
    if isinstance(n, bool) or not isinstance(n, int | np.integer):
        raise ValueError(f"{name} must be an integer; got {n!r}")
    k = int(n)
    if k < 1:
        raise ValueError(f"{name} must be >= 1; got {k}")
    if k > n_agents - 1:
        raise ValueError(f"{name} = {k} exceeds N - 1 = {n_agents - 1} (N = {n_agents} agents)")
    return k


def _check_orders(n: int | Sequence[int] | npt.ArrayLike, n_agents: int) -> tuple[list[int], bool]:
    """Return (orders, is_scalar) for an int or a 1-D sequence of ints."""
    if isinstance(n, int | np.integer) and not isinstance(n, bool):
        return [_check_order(n, n_agents)], True
    arr = np.asarray(n)
    if arr.ndim == 0:  # a float, a bool, ...: reported as "must be an integer"
        return [_check_order(n, n_agents)], True
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"n must be an int or a non-empty 1-D sequence of ints; got {n!r}")
    return [_check_order(k, n_agents) for k in arr.tolist()], False


def _check_radii(r: npt.ArrayLike, increasing: bool = False) -> FloatArray:
    """Validate a 1-D grid of positive, finite radii (in m)."""
    arr = np.asarray(r, dtype=np.float64)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"r must be a non-empty 1-D array of radii; got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ValueError("r must hold finite radii > 0")
    if increasing:
        if arr.size < 2:
            raise ValueError("r must hold at least 2 radii to differentiate Gamma(r)")
        if np.any(np.diff(arr) <= 0.0):
            raise ValueError("r must be strictly increasing to differentiate Gamma(r)")
    return arr


def _check_length(value: float, name: str) -> float:
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be a finite length > 0; got {value!r}")
    return v


# --------------------------------------------------------------------------- helpers


def unit(v: npt.ArrayLike) -> FloatArray:
    """Unit vectors along the last axis; the zero vector maps to zero.

    Args:
        v: Vectors, shape (..., 3), any unit.

    Returns:
        Dimensionless unit vectors, shape (..., 3); exactly zero where v is zero.
        The norm is computed after scaling by the largest component, so it neither
        overflows nor underflows for finite input.
    """
    a = np.asarray(v, dtype=np.float64)
    scale = np.max(np.abs(a), axis=-1, keepdims=True)
    nonzero = scale > 0.0
    safe_scale = np.where(nonzero, scale, 1.0)
    w = a / safe_scale
    norm = np.sqrt(np.sum(w * w, axis=-1, keepdims=True))
    # For a non-zero vector the scaled norm is in [1, sqrt(3)]; for a zero one w is 0.
    return w / np.where(nonzero, norm, 1.0)


def fill_dropped(gamma: npt.ArrayLike) -> FloatArray:
    """Replace every dropped gamma (NaN) by ISOTROPIC = 1/3.

    The project's rule for a gamma that has no valid sample: the envs' value of a
    sample before the episode has a valid one, and the optimisers' score of a
    trial whose every sample was dropped count as isotropic, neither rewarded
    nor punished.

    Args:
        gamma: gamma_t(n) or gamma(n), any shape, NaN where dropped.

    Returns:
        float64 array of the same shape, finite.
    """
    g = np.asarray(gamma, dtype=np.float64)
    return np.where(np.isfinite(g), g, ISOTROPIC)


def flock_frame(V: npt.ArrayLike) -> FloatArray:
    """The flock's own right-handed orthonormal frame (h, s, u), per flock.

    h = unit(mean_i V_i) the heading (e_x if the mean velocity is zero); u the
    lab z axis made orthogonal to h and normalised, "up" (the lab x axis instead
    if h is vertical to 1e-9); s = u x h, "side". The per-agent observation and
    `angular_map` both use this frame; h . (X_j - X_i) is what gamma projects on.

    Args:
        V: Velocities, shape (..., N, 3), any unit.

    Returns:
        (..., 3, 3) dimensionless, rows h, s, u.
    """
    v = np.asarray(V, dtype=np.float64)
    h = unit(v.mean(axis=-2))
    zero = ~np.any(h != 0.0, axis=-1, keepdims=True)
    h = np.where(zero, np.array([1.0, 0.0, 0.0]), h)
    ez = np.array([0.0, 0.0, 1.0])
    up = ez - (h @ ez)[..., None] * h
    vertical = np.linalg.norm(up, axis=-1, keepdims=True) < 1e-9
    ex = np.array([1.0, 0.0, 0.0])
    up = np.where(vertical, ex - (h @ ex)[..., None] * h, up)
    u = unit(up)
    s = np.cross(u, h)
    return np.stack([h, s, u], axis=-2)


def _squared_distances(x: FloatArray) -> FloatArray:
    """Squared pair distances (F, N, N) of flocks (F, N, 3), exact zero for equal points."""
    d2 = np.zeros((*x.shape[:-1], x.shape[-2]), dtype=np.float64)
    for k in range(3):  # component by component: no (F, N, N, 3) temporary
        c = x[..., k]
        diff = c[..., :, None] - c[..., None, :]
        d2 += diff * diff
    return d2


def _flat(x: FloatArray) -> FloatArray:
    """Checked (..., N, 3) as a C-contiguous (F, N, 3) batch of flocks."""
    return np.ascontiguousarray(x.reshape((-1, *x.shape[-2:])))


def _knn(x: FloatArray, n_max: int) -> tuple[FloatArray, IntArray]:
    """Distances and indices of the n_max nearest neighbours, self excluded.

    Compiled (`_measure.snapshot`): per agent the squared distances to all the
    others, row by row (memory O(N) per flock, no N x N matrix), and a sorted
    insertion buffer of the n_max smallest; ties keep the lower index first.

    Args:
        x: Checked positions (..., N, 3) in m, 1 <= n_max <= N - 1.
        n_max: Number of neighbours.

    Returns:
        dist (..., N, n_max) in m, ascending, and idx (..., N, n_max).
    """
    flat = _flat(x)
    _, _, dist, idx, _, _ = _measure.snapshot(flat, flat, _NO_ORDERS, n_keep=n_max)
    shape = (*x.shape[:-1], n_max)
    return dist.reshape(shape), idx.reshape(shape).astype(np.intp, copy=False)


_NO_ORDERS = np.zeros(0, dtype=np.int64)


def _neighbour_directions(x: FloatArray, idx_n: IntArray) -> FloatArray:
    """u_i = unit(X_j - X_i) for neighbour indices idx_n (..., N); returns (..., N, 3)."""
    xj = np.take_along_axis(x, idx_n[..., None], axis=-2)
    return unit(xj - x)


def _hull_distance(x: FloatArray) -> FloatArray:
    """Distance (..., N) in m of each agent to the boundary of its flock's convex hull.

    Zero for flocks whose hull is degenerate (fewer than 4 points, or all points
    coplanar), so that no agent of such a flock is a Hanisch centre.
    """
    lead = x.shape[:-2]
    n_agents = x.shape[-2]
    flat = x.reshape((-1, n_agents, 3))
    out = np.zeros(flat.shape[:2], dtype=np.float64)
    for f in range(flat.shape[0]):  # Qhull is not batched
        pts = flat[f]
        try:
            hull = ConvexHull(pts)
        except (QhullError, ValueError):
            continue
        eq = hull.equations  # outward normals: n . x + d <= 0 inside the hull
        depth = -(pts @ eq[:, :3].T + eq[:, 3])  # (N, facets) distance to each facet plane
        out[f] = np.maximum(depth.min(axis=1), 0.0)
    return out.reshape((*lead, n_agents))


# --------------------------------------------------------------------------- public API


@dataclass(frozen=True)
class Snapshot:
    """What `snapshot` measures on B flocks in one compiled call.

    Attributes:
        gamma: (B, n_max) gamma_t(n) for n = 1..n_max, NaN where dropped.
        polarization: (B,) |mean_i unit(V_i)|.
        min_nn: (B,) smallest nearest-neighbour distance in m (collided iff < BL).
        mean_nn: (B,) mean over agents of the nearest-neighbour distance in m.
        radius: (B,) flock radius max_i |X_i - mean X| in m.
        mean_speed: (B,) mean_i |V_i|, in the unit of V.
        nn_dist: (B, N, n_neighbours) distances in m to the n-th nearest neighbours.
        nn_idx: (B, N, n_neighbours) their agent indices.
        count: (B, N) other agents closer than count_radius (zeros without one).
    """

    gamma: FloatArray
    polarization: FloatArray
    min_nn: FloatArray
    mean_nn: FloatArray
    radius: FloatArray
    mean_speed: FloatArray
    nn_dist: FloatArray
    nn_idx: npt.NDArray[np.int64]
    count: npt.NDArray[np.int64]

    def rows(self, sel: npt.NDArray[np.intp] | slice) -> Snapshot:
        """The Snapshot of the flocks sel (indices or a slice along the batch axis)."""
        return Snapshot(**{f: getattr(self, f)[sel] for f in self.__dataclass_fields__})


def snapshot_of(outputs: tuple[np.ndarray, ...]) -> Snapshot:
    """The Snapshot of the compiled measurement's outputs (gamma, axes, dist, idx, count, stats).

    Every Snapshot is made here, whether measured by `snapshot` or inside the
    frame kernel (`flock_env.dynamics.simulate_measured`).
    """
    gamma, _, dist, idx, count, stats = outputs
    return Snapshot(
        gamma=gamma,
        polarization=stats[:, _measure.STAT_POLARIZATION],
        min_nn=stats[:, _measure.STAT_MIN_NN],
        mean_nn=stats[:, _measure.STAT_MEAN_NN],
        radius=stats[:, _measure.STAT_RADIUS],
        mean_speed=stats[:, _measure.STAT_MEAN_SPEED],
        nn_dist=dist,
        nn_idx=idx,
        count=count,
    )


def snapshot_request(
    n_agents: int,
    n_max: int = 10,
    border: str = "none",
    *,
    n_neighbours: int = 0,
    count_radius: float | None = None,
) -> _measure.Request:
    """The checked arguments of `snapshot` for flocks of n_agents, as the kernels take them.

    `flock_env.dynamics.simulate_measured` measures with it inside the frame
    kernel. The arguments are those of `snapshot`; the border "hanisch" is
    accepted here, but only `snapshot` can measure it (its hull distances are
    computed in numpy from the final state).
    """
    if n_max != 0:
        _check_order(n_max, n_agents, "n_max")
    if n_neighbours != 0:
        _check_order(n_neighbours, n_agents, "n_neighbours")
    border = check_border(border)
    if count_radius is not None:
        _check_length(count_radius, "count_radius")
    orders = _ORDERS[:n_max] if n_max <= _ORDERS.size else np.arange(1, n_max + 1, dtype=np.int64)
    return _measure.Request(
        orders=orders,
        border=_measure.BORDER_CODES[border],
        n_keep=int(n_neighbours),
        want_nn=True,
        R=0.0 if count_radius is None else float(count_radius),
    )


def snapshot(
    X: npt.ArrayLike,
    V: npt.ArrayLike,
    n_max: int = 10,
    border: str = "none",
    *,
    n_neighbours: int = 0,
    count_radius: float | None = None,
    check: bool = True,
) -> Snapshot:
    """Measure B flocks at once: gamma_t(1..n_max), the events' distances and the env features.

    One compiled call (one neighbour search per agent) gives everything a step
    of the envs needs; the values are those of `gamma_profile`, `polarization`,
    `min_nn_distance`, `flock_radius` and `nearest_neighbours`.

    Args:
        X: Positions, shape (B, N, 3), in m, N >= 2.
        V: Velocities, shape (B, N, 3).
        n_max: Largest rank of gamma_t(n), 0 <= n_max <= N - 1 (0: no gamma).
        border: "none", "sphere", "sphere_only" or "hanisch".
        n_neighbours: Neighbour distances and indices to return per agent,
            0 <= n_neighbours <= N - 1.
        count_radius: If given (m, > 0), count per agent the other agents closer
            than it (the metric model's neighbourhood size).
        check: Validate X and V. False skips it, for callers that pass the
            C-contiguous finite float64 output of `flock_env.dynamics.simulate`
            (the scalar arguments are checked either way).

    Returns:
        The Snapshot.
    """
    if check:
        x, v = _as_xv(X, V)
        if x.ndim != 3:
            raise ValueError(f"X must have shape (B, N, 3); got {x.shape}")
        x, v = np.ascontiguousarray(x), np.ascontiguousarray(v)
    else:
        x, v = X, V  # type: ignore[assignment]
    # The scalar arguments are always checked (cheap, and the kernel trusts them).
    req = snapshot_request(
        x.shape[1], n_max, border, n_neighbours=n_neighbours, count_radius=count_radius
    )
    hanisch = req.border == _measure.BORDER_CODES["hanisch"]
    hull_d = _hull_distance(x) if hanisch and n_max > 0 else None
    return snapshot_of(
        _measure.snapshot(x, v, req.orders, req.border, hull_d, req.n_keep, req.want_nn, req.R)
    )


_ORDERS = np.arange(1, 65, dtype=np.int64)


def pairwise_distances(X: npt.ArrayLike) -> FloatArray:
    """All pair distances of each flock.

    Args:
        X: Positions, shape (..., N, 3), in m.

    Returns:
        Distances |X_i - X_j|, shape (..., N, N), in m; symmetric with a zero diagonal.

    Raises:
        ValueError: If X is not shaped (..., N, 3) or is not finite.
    """
    x = _as_points(X)
    flat = x.reshape((-1, *x.shape[-2:]))
    return np.sqrt(_squared_distances(flat)).reshape((*x.shape[:-1], x.shape[-2]))


def nearest_neighbours(X: npt.ArrayLike, n_max: int) -> tuple[FloatArray, IntArray]:
    """The n_max nearest neighbours of every agent (self excluded).

    Args:
        X: Positions, shape (..., N, 3), in m.
        n_max: Number of neighbours, 1 <= n_max <= N - 1.

    Returns:
        (dist, idx): dist (..., N, n_max) in m, sorted ascending along the last
        axis (dist[..., i, n - 1] = r_{i, j(n)}); idx (..., N, n_max) int, the
        agent index j(n:i) along axis -2 of X. Ties are broken deterministically.

    Raises:
        ValueError: On a bad shape, non-finite X, or n_max outside [1, N - 1].
    """
    x = _as_points(X, min_agents=2)
    k = _check_order(n_max, x.shape[-2], "n_max")
    return _knn(x, k)


def sphere_centres(X: npt.ArrayLike) -> BoolArray:
    """Centres of the sphere-extraction border method (paper appendix B.2).

    The agents strictly within r_s = sqrt(5 lambda_min) of the centre of mass,
    lambda_min the smallest eigenvalue of the position covariance (1/N moment):
    r_s is the smallest semi-axis of the uniform ellipsoid with the flock's
    second moments, the radius of the sphere inscribed in the flock. A planar
    flock has r_s = 0 and no centre.

    Args:
        X: Positions, shape (..., N, 3), in m.

    Returns:
        Boolean mask, shape (..., N).
    """
    x = _as_points(X)
    return _measure.sphere_mask(_flat(x)).reshape(x.shape[:-1])


def hanisch_centres(X: npt.ArrayLike, n: int) -> BoolArray:
    """Centres of Hanisch's border correction for neighbour order n.

    Agent i is a centre when its distance to the boundary of the flock's convex
    hull (min over the hull facets of -(normal . X_i + offset)) is strictly
    larger than its distance to its n-th nearest neighbour, so the ball that
    holds its n nearest neighbours lies inside the flock. A flock whose hull is
    degenerate (fewer than 4 agents, or coplanar agents) has no centre.

    Args:
        X: Positions, shape (..., N, 3), in m.
        n: Neighbour order, 1 <= n <= N - 1.

    Returns:
        Boolean mask, shape (..., N). Loops over flocks (Qhull is not batched).
    """
    x = _as_points(X, min_agents=2)
    k = _check_order(n, x.shape[-2])
    dist, _ = _knn(x, k)
    return _hull_distance(x) > dist[..., k - 1]


def gamma(
    X: npt.ArrayLike,
    V: npt.ArrayLike,
    n: int | Sequence[int] | npt.ArrayLike = 1,
    border: str = "none",
) -> FloatArray:
    """Anisotropy gamma_t(n) of flock snapshots (paper eq:defgamma, SPEC section 6).

    The neighbour search is done once for all the orders in n.

    Args:
        X: Positions, shape (..., N, 3), in m.
        V: Velocities, shape (..., N, 3) (same as X), any unit; only the direction
            of their mean is used.
        n: Neighbour order (int) or a 1-D sequence of orders, each in [1, N - 1].
        border: "none", "sphere", "sphere_only" or "hanisch" (see the module
            docstring).

    Returns:
        gamma_t in [0, 1], dimensionless: shape (...) for an int n, (..., len(n))
        for a sequence. NaN marks a dropped sample (irregular M: fewer than 3
        centres with a defined direction, or equal two smallest eigenvalues;
        or zero mean velocity; for "sphere_only" also n >= the number of agents
        in the sphere) and nothing else.

    Raises:
        ValueError: On bad shapes, X and V shapes that differ, non-finite input,
            an order outside [1, N - 1], or an unknown border method.
    """
    x, v = _as_xv(X, V)
    orders, scalar = _check_orders(n, x.shape[-2])
    border = check_border(border)
    hull_d = _hull_distance(x).reshape((-1, x.shape[-2])) if border == "hanisch" else None
    g = _measure.snapshot(
        _flat(x),
        _flat(v),
        np.asarray(orders, dtype=np.int64),
        _measure.BORDER_CODES[border],
        hull_d,
    )[0]
    out = g.reshape((*x.shape[:-2], len(orders)))
    return out[..., 0] if scalar else out


def gamma_profile(
    X: npt.ArrayLike, V: npt.ArrayLike, n_max: int = 10, border: str = "none"
) -> FloatArray:
    """gamma_t(n) for n = 1..n_max; see `gamma`.

    Args:
        X: Positions, shape (..., N, 3), in m.
        V: Velocities, shape (..., N, 3).
        n_max: Largest neighbour order, 1 <= n_max <= N - 1.
        border: "none", "sphere", "sphere_only" or "hanisch".

    Returns:
        Shape (..., n_max), entry n - 1 for order n; NaN where dropped.
    """
    x, v = _as_xv(X, V)
    k = _check_order(n_max, x.shape[-2], "n_max")
    return gamma(x, v, list(range(1, k + 1)), border)


def gamma_sphere_of(snap: Snapshot, X: npt.ArrayLike, V: npt.ArrayLike, n_max: int) -> FloatArray:
    """gamma_t(n), n = 1..n_max, under border "sphere" from a snapshot that kept neighbours.

    The same values as `gamma_profile(X, V, n_max, "sphere")`, bit for bit,
    without a second neighbour search: the sphere border's neighbour lists are
    the whole flock's, which a snapshot of the same state with `n_neighbours >=
    n_max` holds (`snap.nn_idx`; e.g. the one the frame kernel measured,
    `flock_env.observation.advance_interval(..., n_neighbours=n_max)`).

    Args:
        snap: The Snapshot of the state (X, V).
        X: (B, N, 3) positions in m.
        V: (B, N, 3) velocities.
        n_max: Largest rank, 1 <= n_max <= the snapshot's kept neighbours.

    Returns:
        (B, n_max) gamma_t(n); NaN where dropped.

    Raises:
        ValueError: On bad shapes or non-finite input, or too few kept neighbours.
    """
    x, v = _as_xv(X, V)
    k = _check_order(n_max, x.shape[-2], "n_max")
    idx = np.ascontiguousarray(snap.nn_idx, dtype=np.int64)
    if idx.ndim != 3 or idx.shape[:2] != x.shape[:2] or idx.shape[2] < k:
        raise ValueError(
            f"the snapshot keeps neighbour indices of shape {idx.shape}; n_max = {k} "
            f"needs (B, N, >= {k}) for X of shape {x.shape}"
        )
    orders = np.arange(1, k + 1, dtype=np.int64)
    return _measure.sphere_on_neighbours(_flat(x), _flat(v), idx, orders)[0]


def anisotropy_axis(X: npt.ArrayLike, n: int = 1) -> FloatArray:
    """W of gamma_t(n) with every agent a centre (border "none"), for drawing the flock's frame.

    W is the unit eigenvector of the smallest eigenvalue of M (paper eq:M), so
    ``gamma(X, V, n) == (W . unit(mean V))**2``. Its sign is arbitrary (W is an axis).

    Args:
        X: Positions, shape (..., N, 3), in m.
        n: Neighbour order, 1 <= n <= N - 1.

    Returns:
        Dimensionless unit vectors, shape (..., 3); NaN where M is irregular (the
        samples `gamma` drops for that reason).
    """
    x = _as_points(X, min_agents=2)
    k = _check_order(n, x.shape[-2])
    flat = _flat(x)
    axes = _measure.snapshot(flat, flat, np.array([k], dtype=np.int64))[1]
    return axes[:, 0].reshape((*x.shape[:-2], 3))


def polarization(V: npt.ArrayLike) -> FloatArray:
    """Polarization |mean_i unit(V_i)| in [0, 1] (agents at rest count as zero vectors).

    Args:
        V: Velocities, shape (..., N, 3), any unit.

    Returns:
        Dimensionless, shape (...).
    """
    v = _as_points(V, "V")
    return _measure.polarization(_flat(v)).reshape(v.shape[:-2])


def min_nn_distance(X: npt.ArrayLike) -> FloatArray:
    """Minimum over agents of the nearest-neighbour distance (the closest pair).

    Args:
        X: Positions, shape (..., N, 3), in m, N >= 2.

    Returns:
        Distance in m, shape (...).
    """
    x = _as_points(X, min_agents=2)
    return _knn(x, 1)[0][..., 0].min(axis=-1)


def flock_radius(X: npt.ArrayLike) -> FloatArray:
    """Flock radius max_i |X_i - mean_j X_j|.

    Args:
        X: Positions, shape (..., N, 3), in m.

    Returns:
        Radius in m, shape (...).
    """
    x = _as_points(X)
    return _measure.radius(_flat(x)).reshape(x.shape[:-2])


def principal_semi_axes(X: npt.ArrayLike) -> FloatArray:
    """Semi-axes of the uniform ellipsoid with the flock's second moments.

    sqrt(5 lambda_k), lambda_k the eigenvalues of the covariance
    mean_i (X_i - mean X)(X_i - mean X)^T (a uniform ellipsoid of semi-axes a_k
    has variance a_k^2 / 5 along axis k; the "sphere" border uses the smallest).
    Their ratios are the flock's aspect ratios, I1 : I2 : I3 of Ballerini et al.
    2008 (starlings: about 1 : 2.8 : 5.6, SPEC section 7).

    Args:
        X: Positions, shape (..., N, 3), in m.

    Returns:
        Semi-axes in m, ascending, shape (..., 3); zeros for coincident agents.
    """
    x = _as_points(X)
    return _measure.semi_axes(_flat(x)).reshape((*x.shape[:-2], 3))


def collided(X: npt.ArrayLike, body_length: float) -> BoolArray:
    """Collision test of SPEC section 5: some nearest-neighbour distance < BL.

    Args:
        X: Positions, shape (..., N, 3), in m.
        body_length: BL in m, > 0.

    Returns:
        Boolean, shape (...).
    """
    bl = _check_length(body_length, "body_length")
    return min_nn_distance(X) < bl


def broke_up(X: npt.ArrayLike, breakup_radius: float) -> BoolArray:
    """Breaking-up test of SPEC section 5: flock_radius(X) > R_break.

    Args:
        X: Positions, shape (..., N, 3), in m.
        breakup_radius: R_break in m, > 0.

    Returns:
        Boolean, shape (...).
    """
    rb = _check_length(breakup_radius, "breakup_radius")
    return flock_radius(X) > rb


def angular_map(X: npt.ArrayLike, V: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Direction of each agent's nearest neighbour in the flock's frame (`flock_frame`).

    For u = unit(X_j(1:i) - X_i) with components (u_h, u_s, u_u) along the
    heading h = Vhat, the side s and the up axis u of `flock_frame`:
    phi = arcsin(u_u) (latitude, the elevation above the flock's horizontal
    plane), alpha = atan2(u_s, u_h) (longitude), so that
    cos^2(phi) cos^2(alpha) = u_h^2 = (u . Vhat)^2, the paper's identity, and
    (phi, alpha) = (0, 0) is the direction of motion. If the mean velocity is
    zero the lab frame is used; a coincident nearest neighbour (u = 0) gives
    (0, 0). All outputs are finite.

    Args:
        X: Positions, shape (..., N, 3), in m.
        V: Velocities, shape (..., N, 3).

    Returns:
        (phi, alpha): each shape (..., N), in degrees; phi in [-90, 90], alpha in
        [-180, 180].
    """
    x, v = _as_xv(X, V)
    _, idx = _knn(x, 1)
    u = _neighbour_directions(x, idx[..., 0])
    c = np.einsum("...ia,...ca->...ic", u, flock_frame(v))  # (..., N, 3) along h, s, u
    phi = np.degrees(np.arcsin(np.clip(c[..., 2], -1.0, 1.0)))
    alpha = np.degrees(np.arctan2(c[..., 1], c[..., 0]))
    return phi, alpha


def r3(X: npt.ArrayLike, n_max: int) -> FloatArray:
    """Cube of the mean n-th neighbour distance, R^3(n) = (mean_i r_{i,j(n)})^3.

    Args:
        X: Positions, shape (..., N, 3), in m.
        n_max: Largest order, 1 <= n_max <= N - 1.

    Returns:
        R^3(n) for n = 1..n_max, shape (..., n_max), in m^3.
    """
    dist, _ = nearest_neighbours(X, n_max)
    return dist.mean(axis=-2) ** 3


def gamma_r(X: npt.ArrayLike, r: npt.ArrayLike, centres: npt.ArrayLike | None = None) -> FloatArray:
    """Integrated conditional density Gamma(r) (Cavagna et al. 2008).

    Gamma(r) = mean over centres i of N_i(r) / (4 pi r^3 / 3), with N_i(r) the
    number of OTHER agents j != i with r_ij <= r (i itself is not counted, so a
    homogeneous flock of density rho gives Gamma -> rho, not rho + 1/volume).
    No border correction is applied beyond the choice of centres.

    Args:
        X: Positions, shape (..., N, 3), in m.
        r: Radii, shape (R,), in m, each > 0.
        centres: Optional boolean mask (..., N) of the centre agents; default all.
            Every flock needs at least one centre.

    Returns:
        Gamma(r), shape (..., R), in m^-3.

    Raises:
        ValueError: On bad shapes, bad radii, or a flock without centres.
    """
    x = _as_points(X, min_agents=2)
    radii = _check_radii(r)
    n_agents = x.shape[-2]
    if centres is None:
        mask = np.ones(x.shape[:-1], dtype=bool)
    else:
        mask = np.asarray(centres)
        if mask.dtype != np.bool_ or mask.shape != x.shape[:-1]:
            raise ValueError(
                f"centres must be a bool array of shape {x.shape[:-1]}; "
                f"got {mask.dtype} {mask.shape}"
            )
    flat = x.reshape((-1, n_agents, 3))
    flat_mask = mask.reshape((-1, n_agents))
    n_centres = flat_mask.sum(axis=-1)
    if np.any(n_centres == 0):
        raise ValueError("centres selects no agent in at least one flock")
    off_diagonal = ~np.eye(n_agents, dtype=bool)
    counts = np.empty((flat.shape[0], radii.size), dtype=np.float64)
    for f in range(flat.shape[0]):  # one flock at a time: memory stays O(N^2)
        d = np.sqrt(_squared_distances(flat[f]))
        pairs = np.sort(d[flat_mask[f][:, None] & off_diagonal])
        counts[f] = np.searchsorted(pairs, radii, side="right")  # pairs with r_ij <= r
    ball = 4.0 * np.pi * radii**3 / 3.0
    out = counts / n_centres[:, None] / ball
    return out.reshape((*x.shape[:-2], radii.size))


def g_r(X: npt.ArrayLike, r: npt.ArrayLike, centres: npt.ArrayLike | None = None) -> FloatArray:
    """Pair distribution function from Gamma: g(r) = Gamma(r) + (r / 3) dGamma/dr.

    The derivative is np.gradient of Gamma over the given grid r (second-order
    central differences inside, first-order one-sided at the two ends, valid
    for a non-uniform grid), so g is only as smooth as the grid and the sample
    allow. Same normalisation as `gamma_r` (density units, not divided by rho).

    Args:
        X: Positions, shape (..., N, 3), in m.
        r: Strictly increasing radii, shape (R,), R >= 2, in m.
        centres: Optional boolean mask (..., N) of the centre agents; default all.

    Returns:
        g(r), shape (..., R), in m^-3.
    """
    radii = _check_radii(r, increasing=True)
    big_gamma = gamma_r(X, radii, centres)
    return big_gamma + (radii / 3.0) * np.gradient(big_gamma, radii, axis=-1)
