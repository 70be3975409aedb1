"""The J sampler: supports, seeding, Sobol balance, and the density relations between supports."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from optimizers.experiments.nu.sampler import SUPPORTS, ray_density, sample_weights, sobol_points


@pytest.mark.parametrize("K", [3, 4])
def test_each_support_lies_where_it_should(K):
    cube = sample_weights(256, K, 3, "cube")
    assert cube.shape == (256, K) and np.all((cube >= 0) & (cube <= 1))
    simplex = sample_weights(256, K, 3, "simplex")
    assert np.all(simplex >= 0)
    np.testing.assert_allclose(simplex.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    sphere = sample_weights(256, K, 3, "sphere")
    assert np.all(sphere >= 0)
    np.testing.assert_allclose(np.linalg.norm(sphere, axis=1), 1.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("support", SUPPORTS)
def test_seeding_reproduces_and_prefixes(support):
    a = sample_weights(128, 3, 7, support)
    np.testing.assert_array_equal(a, sample_weights(128, 3, 7, support))
    np.testing.assert_array_equal(a[:32], sample_weights(32, 3, 7, support))
    # A draw that is not a power of two is still the prefix of the longer draw.
    np.testing.assert_array_equal(a[:50], sample_weights(50, 3, 7, support))
    assert not np.allclose(a, sample_weights(128, 3, 8, support))


def _one_per_bin(u: np.ndarray, bins: int) -> bool:
    counts = np.bincount(np.floor(u * bins).astype(int).clip(0, bins - 1), minlength=bins)
    return bool(np.all(counts == 1))


def test_sobol_points_are_a_balanced_net():
    m = 8
    P = sobol_points(2**m, 3, 11)
    for k in range(3):  # every 1-D projection: one point per interval of length 2^-m
        assert _one_per_bin(P[:, k], 2**m)
    # The 2-D projection on the first two coordinates: one point per elementary box
    # of 2^a x 2^(m-a) cells (a (0, m, 2)-net in base 2).
    for a in range(m + 1):
        cell = np.floor(P[:, 0] * 2**a) * 2 ** (m - a) + np.floor(P[:, 1] * 2 ** (m - a))
        assert np.unique(cell).size == 2**m


@pytest.mark.parametrize("K", [3, 4])
def test_simplex_and_sphere_keep_the_balance_through_independent_marginals(K):
    # Uniform on the simplex: J1 ~ Beta(1, K-1). Uniform on the positive sphere:
    # J1^2 ~ Beta(1/2, (K-1)/2). Pushed through these CDFs (scipy.stats, not the
    # sampler's betaincinv), the first Sobol coordinate must come back exactly:
    # one point per bin.
    n = 512
    s = sample_weights(n, K, 5, "simplex")
    assert _one_per_bin(stats.beta(1, K - 1).cdf(s[:, 0]), n)
    q = sample_weights(n, K, 5, "sphere")
    assert _one_per_bin(stats.beta(0.5, (K - 1) / 2).cdf(q[:, 0] ** 2), n)
    # And each coordinate is exchangeable: every J_k has the same marginal.
    for k in range(1, K):
        assert stats.ks_2samp(s[:, 0], s[:, k]).pvalue > 1e-3


@pytest.mark.parametrize("K", [3, 4])
def test_ray_density_reweights_one_support_into_another(K):
    n = 2**15
    cube = sample_weights(n, K, 1, "cube")
    s = cube / cube.sum(axis=1, keepdims=True)
    f = s[:, 0] ** 2  # any function of the ray

    def reweighted(target: str) -> float:
        w = ray_density(cube, target) / ray_density(cube, "cube")
        return float(np.sum(w * f) / np.sum(w))

    # Uniform simplex: E[s1^2] = 2 / (K (K + 1)) (Dirichlet(1, ..., 1)).
    assert reweighted("simplex") == pytest.approx(2 / (K * (K + 1)), rel=5e-3)
    q = sample_weights(n, K, 1, "sphere")
    sq = q / q.sum(axis=1, keepdims=True)
    assert reweighted("sphere") == pytest.approx(float(np.mean(sq[:, 0] ** 2)), rel=5e-3)
    # Without the weights the cube is visibly not the simplex (the check can fail).
    assert abs(float(np.mean(f)) - 2 / (K * (K + 1))) > 0.01


def test_bad_input_names_the_problem():
    with pytest.raises(ValueError, match="support"):
        sample_weights(8, 3, 0, "ball")
    with pytest.raises(ValueError, match="n must"):
        sobol_points(0, 3, 0)
    with pytest.raises(ValueError, match="seed"):
        sobol_points(8, 3, -1)
    with pytest.raises(ValueError, match="K must"):
        sample_weights(8, 1, 0)
    with pytest.raises(ValueError, match=">= 0"):
        ray_density([[-1.0, 1.0, 1.0]], "cube")
