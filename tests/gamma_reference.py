"""Independent plain numpy/scipy measurements, the reference of the compiled ones.

This is the implementation `flock_env.measures` had before the measurements
were compiled (k-d trees per flock, `np.linalg.eigh` of the stacked M), kept
here on purpose as a second, independent computation of SPEC section 6: the
tests compare `flock_env.measures` (and the envs' features) against it on
random, degenerate and border-bias flocks. Shapes as in `flock_env.measures`:
X, V (..., N, 3); everything returns the leading dimensions.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.spatial import ConvexHull, QhullError, cKDTree

FloatArray = npt.NDArray[np.float64]
EIG_RTOL = 1e-10
_TINY = np.finfo(np.float64).tiny


def unit(a: FloatArray) -> FloatArray:
    """unit(v) along the last axis, unit(0) = 0 (scaled by the largest component)."""
    scale = np.max(np.abs(a), axis=-1, keepdims=True)
    nonzero = scale > 0.0
    w = a / np.where(nonzero, scale, 1.0)
    norm = np.sqrt(np.sum(w * w, axis=-1, keepdims=True))
    return w / np.where(nonzero, norm, 1.0)


def knn(
    x: FloatArray, n_max: int, subset: npt.NDArray[np.bool_] | None = None
) -> tuple[FloatArray, npt.NDArray[np.intp]]:
    """(dist, idx) (..., N, n_max) of the n_max nearest others by cKDTree.

    With a subset, only its agents are searched (and for); other rows and the
    ranks beyond the subset's size - 1 hold dist inf and idx = the agent itself.
    """
    lead, n = x.shape[:-2], x.shape[-2]
    flat = x.reshape((-1, n, 3))
    sub = None if subset is None else subset.reshape((-1, n))
    dist = np.full((flat.shape[0], n, n_max), np.inf)
    idx = np.broadcast_to(np.arange(n)[:, None], (flat.shape[0], n, n_max)).copy()
    for f in range(flat.shape[0]):
        members = np.arange(n) if sub is None else np.flatnonzero(sub[f])
        k = min(n_max, members.size - 1)
        if k < 1:
            continue
        pts = flat[f, members]
        d_f, i_f = cKDTree(pts).query(pts, k=k + 1)
        drop = i_f == np.arange(members.size)[:, None]
        drop[~drop.any(axis=1), -1] = True
        keep = ~drop
        dist[f, members, :k] = d_f[keep].reshape(members.size, k)
        idx[f, members, :k] = members[i_f[keep].reshape(members.size, k)]
    return dist.reshape((*lead, n, n_max)), idx.reshape((*lead, n, n_max))


def sphere_mask(x: FloatArray) -> npt.NDArray[np.bool_]:
    """Agents strictly within sqrt(5 lambda_min(cov X)) of the centre of mass."""
    d = x - x.mean(axis=-2, keepdims=True)
    cov = np.einsum("...ia,...ib->...ab", d, d) / x.shape[-2]
    r_s = np.sqrt(5.0 * np.maximum(np.linalg.eigvalsh(cov)[..., 0], 0.0))
    return np.sqrt(np.sum(d * d, axis=-1)) < r_s[..., None]


def hull_distance(x: FloatArray) -> FloatArray:
    """Distance of each agent to its flock's convex-hull boundary (0 if degenerate)."""
    lead, n = x.shape[:-2], x.shape[-2]
    flat = x.reshape((-1, n, 3))
    out = np.zeros(flat.shape[:2])
    for f in range(flat.shape[0]):
        try:
            hull = ConvexHull(flat[f])
        except (QhullError, ValueError):
            continue
        eq = hull.equations
        out[f] = np.maximum((-(flat[f] @ eq[:, :3].T + eq[:, 3])).min(axis=1), 0.0)
    return out.reshape((*lead, n))


def gamma_from_directions(
    u: FloatArray, centres: npt.NDArray[np.bool_], vhat: FloatArray
) -> FloatArray:
    """gamma_t from directions u (..., N, 3), centres (..., N), Vhat (..., 3); NaN if dropped."""
    w = centres & np.any(u != 0.0, axis=-1)
    count = np.sum(w, axis=-1)
    m = np.einsum("...i,...ia,...ib->...ab", w.astype(np.float64), u, u)
    m = m / np.maximum(count, 1)[..., None, None]
    lam, vec = np.linalg.eigh(m)
    g = np.minimum(np.sum(vec[..., :, 0] * vhat, axis=-1) ** 2, 1.0)
    regular = (lam[..., 1] - lam[..., 0]) > EIG_RTOL * np.maximum(lam[..., 2], _TINY)
    ok = (count >= 3) & regular & np.any(vhat != 0.0, axis=-1)
    return np.where(ok, g, np.nan)


def gamma(x: FloatArray, v: FloatArray, orders: Sequence[int], border: str = "none") -> FloatArray:
    """gamma_t(n) (..., len(orders)) of SPEC section 6 for the four border methods."""
    vhat = unit(v.mean(axis=-2))
    sphere = sphere_mask(x)
    if border == "sphere_only":
        dist, idx = knn(x, max(orders), subset=sphere)
        n_sphere = sphere.sum(axis=-1)
    else:
        dist, idx = knn(x, max(orders))
    hull_d = hull_distance(x) if border == "hanisch" else None
    out = np.empty((*x.shape[:-2], len(orders)))
    for k, n in enumerate(orders):
        xj = np.take_along_axis(x, idx[..., n - 1][..., None], axis=-2)
        u = unit(xj - x)
        if border == "none":
            centres = np.ones(x.shape[:-1], dtype=bool)
        elif border == "sphere":
            centres = sphere
        elif border == "sphere_only":
            centres = sphere & (n_sphere > n)[..., None]
        else:
            assert hull_d is not None
            centres = hull_d > dist[..., n - 1]
        out[..., k] = gamma_from_directions(u, centres, vhat)
    return out
