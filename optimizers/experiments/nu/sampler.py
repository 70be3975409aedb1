"""Quasi-random weight vectors J for nu(gamma): scrambled Sobol points mapped onto a support.

Only the ratios of J matter (b is normalised, SPEC section 2), so a sample of J
is really a sample of rays J/|J|. Three supports are offered; each draws its
points from `scipy.stats.qmc.Sobol` (scrambled, seeded) and maps them smoothly
and one to one, so the low-discrepancy balance of the Sobol net carries over:

    cube     J uniform in [0, 1]^K (K Sobol coordinates; the paper's box of nu
             with j_k = 1).
    simplex  J uniform on {J_k >= 0, sum_k J_k = 1} (K - 1 coordinates, stick
             breaking: V_k ~ Beta(1, K - k), J_k = V_k prod_{j<k} (1 - V_j)).
    sphere   J uniform on the positive unit sphere {J_k >= 0, |J|_2 = 1}
             (K - 1 coordinates: J^2 componentwise is Dirichlet(1/2, ..., 1/2),
             drawn by stick breaking with V_k ~ Beta(1/2, (K - k)/2)).

How the densities relate (the ray measure each support puts on ratio space),
written on the simplex point s = J / sum_k J_k, relative to the uniform
(Lebesgue) measure d sigma on the simplex:

    cube:    p(s) proportional to (max_k s_k)^(-K)
    sphere:  p(s) proportional to |s|_2^(-K)
    simplex: p(s) = 1 (by definition)

Derivation: with J = t s, t = sum_k J_k, the volume element is
dJ = K^(-1/2) t^(K-1) dt d sigma(s); the cube allows t up to 1 / max_k s_k, so
integrating t gives (max_k s_k)^(-K) / K. With J = r q, r = |J|_2, q on the
sphere, dJ = r^(K-1) dr d Omega(q), and d Omega = d sigma / (sqrt(K) |s|_2^K)
(the cosine between the ray and the simplex normal is 1 / (sqrt(K) |s|_2), and
areas scale with the squared distance |s|_2^(K-1)). So the cube weights the
balanced centre s = (1/K, ..., 1/K) K^K times more than a vertex (27 for
K = 3), the sphere K^(K/2) times more (5.2 for K = 3). `ray_density` gives
these (unnormalised) densities, so that a sample of one support can be
re-weighted to another (importance weights p_target / p_source).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy import special
from scipy.stats import qmc

SUPPORTS: tuple[str, ...] = ("cube", "simplex", "sphere")

_SOBOL_TAG = 0x5080_1

__all__ = ["SUPPORTS", "ray_density", "sample_weights", "sobol_points"]


def _check_support(support: str) -> None:
    if support not in SUPPORTS:
        raise ValueError(f"support must be one of {', '.join(SUPPORTS)}, got {support!r}")


def sobol_points(n: int, d: int, seed: int) -> npt.NDArray[np.float64]:
    """The first n points of a scrambled, seeded Sobol sequence in [0, 1)^d.

    Args:
        n: Number of points (>= 1; a power of 2 keeps the net's balance).
        d: Dimension (>= 1).
        seed: Seed of the scrambling (>= 0); the same seed gives the same points.

    Returns:
        (n, d) points. The first n of a longer draw with the same seed are these.
    """
    for name, v, lo in (("n", n, 1), ("d", d, 1), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
            raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
    # A spawn key of its own keeps the scrambling apart from the trial-seed
    # streams SeedSequence([seed, k]) of optimizers.driver.trial_seeds.
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(_SOBOL_TAG,)))
    try:
        engine = qmc.Sobol(int(d), scramble=True, rng=rng)
    except TypeError:  # scipy < 1.15 names it `seed`
        engine = qmc.Sobol(int(d), scramble=True, seed=rng)
    # Drawing 2^m points at once avoids scipy's balance warning; cut to n.
    m = max(0, math.ceil(math.log2(n)))
    return np.asarray(engine.random_base2(m)[:n], dtype=np.float64)


def _stick_breaking(u: npt.NDArray[np.float64], alpha: float) -> npt.NDArray[np.float64]:
    """Map (n, K-1) uniforms onto Dirichlet(alpha, ..., alpha) points (n, K), one to one.

    V_k ~ Beta(alpha, (K - k) alpha) by its inverse CDF; D_k = V_k prod_{j<k} (1 - V_j);
    the last component takes what is left.
    """
    n, km1 = u.shape
    K = km1 + 1
    out = np.empty((n, K))
    left = np.ones(n)
    for k in range(km1):
        v = special.betaincinv(alpha, (K - 1 - k) * alpha, u[:, k])
        out[:, k] = left * v
        left = left * (1.0 - v)
    out[:, K - 1] = left
    return out


def sample_weights(n: int, K: int, seed: int, support: str = "cube") -> npt.NDArray[np.float64]:
    """Draw n quasi-random weight vectors on a support (module docstring).

    Args:
        n: Number of vectors M.
        K: Number of weights (3 metric, 4 topological).
        seed: Seed of the Sobol scrambling.
        support: "cube", "simplex" or "sphere".

    Returns:
        (n, K) non-negative weights; the first n' rows of a draw of n > n' rows
        with the same seed equal a draw of n' rows.
    """
    _check_support(support)
    if isinstance(K, bool) or not isinstance(K, int | np.integer) or K < 2:
        raise ValueError(f"K must be an integer >= 2, got {K!r}")
    if support == "cube":
        return sobol_points(n, K, seed)
    u = sobol_points(n, K - 1, seed)
    if support == "simplex":
        return _stick_breaking(u, 1.0)
    return np.sqrt(_stick_breaking(u, 0.5))


def ray_density(J: npt.ArrayLike, support: str) -> npt.NDArray[np.float64]:
    """Unnormalised density of the rays of J under a support, relative to the uniform simplex.

    Args:
        J: (n, K) non-negative weights (any scale: only J / sum J is used).
        support: "cube", "simplex" or "sphere".

    Returns:
        (n,) (max_k s_k)^(-K) for the cube, |s|_2^(-K) for the sphere, 1 for the
        simplex, with s = J / sum_k J_k. The importance weight that turns a sample
        of support A into one of support B is ray_density(J, B) / ray_density(J, A),
        normalised over the sample.
    """
    _check_support(support)
    A = np.atleast_2d(np.asarray(J, dtype=np.float64))
    if np.any(A < 0) or np.any(A.sum(axis=1) <= 0):
        raise ValueError("weights must be >= 0 with a positive sum")
    s = A / A.sum(axis=1, keepdims=True)
    K = A.shape[1]
    if support == "cube":
        return np.max(s, axis=1) ** (-K)
    if support == "sphere":
        return np.linalg.norm(s, axis=1) ** (-K)
    return np.ones(A.shape[0])
