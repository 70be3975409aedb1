"""The GA's operators (Appendix A): quantisation, crossover, mutations, scaling, roulette."""

from __future__ import annotations

import numpy as np
import pytest

from optimizers.algorithms.ga.operators import (
    crossover,
    global_mutation,
    linear_scaling,
    local_mutation,
    quantize,
    roulette_probabilities,
)


def on_grid(X: np.ndarray) -> bool:
    return bool(np.allclose(X * 1000, np.round(X * 1000), atol=1e-9, rtol=0))


def test_quantize() -> None:
    x = np.array([0.12345, 0.0, 1.0, 0.0004, 0.9996, 0.5005])
    q = quantize(x)
    np.testing.assert_array_equal(q, [0.123, 0.001, 0.999, 0.001, 0.999, round(0.5005, 3)])
    assert on_grid(q)
    assert quantize(0.123) == 0.123  # the double nearest 0.123, not 123 * 0.001
    np.testing.assert_array_equal(quantize(q), q)  # idempotent


def test_crossover_swaps_exactly_one_gene() -> None:
    rng = np.random.default_rng(0)
    a, b = np.array([0.1, 0.2, 0.3]), np.array([0.7, 0.2, 0.9])
    loci = set()
    for _ in range(200):
        ca, cb, k = crossover(rng, a, b)
        loci.add(k)
        assert np.flatnonzero(ca != a).tolist() == [k]
        assert np.flatnonzero(cb != b).tolist() == [k]
        assert ca[k] == b[k] and cb[k] == a[k]
    assert loci == {0, 2}  # only loci where the parents differ
    same = crossover(rng, a, a)
    np.testing.assert_array_equal(same[0], a)


def test_local_mutation_step_and_clipping() -> None:
    rng = np.random.default_rng(1)
    x = np.array([0.5, 0.5, 0.5])
    steps, signs = [], set()
    for _ in range(1000):
        y, k, s = local_mutation(rng, x)
        others = np.delete(np.arange(3), k)
        np.testing.assert_array_equal(y[others], x[others])
        d = y[k] - x[k]
        assert abs(d - s) < 1e-12
        assert 0.001 - 1e-12 <= abs(d) <= 0.01 + 1e-12
        assert on_grid(y)
        steps.append(round(abs(d) * 1000))
        signs.add(np.sign(d))
    assert set(steps) == set(range(1, 11)) and signs == {-1.0, 1.0}
    # Clipped at the gene range.
    edge = np.array([0.999, 0.001, 0.999])
    for _ in range(200):
        y, _k, _s = local_mutation(rng, edge)
        assert np.all((y >= 0.001) & (y <= 0.999))
    assert any(local_mutation(rng, edge)[0].tolist() == edge.tolist() for _ in range(50))


def test_global_mutation_replaces_one_gene_uniformly() -> None:
    rng = np.random.default_rng(2)
    x = np.array([0.5, 0.5, 0.5])
    vals = []
    for _ in range(2000):
        y, k = global_mutation(rng, x)
        others = np.delete(np.arange(3), k)
        np.testing.assert_array_equal(y[others], x[others])
        assert 0.001 <= y[k] <= 0.999 and on_grid(y)
        vals.append(y[k])
    v = np.array(vals)
    # Uniform on [0.001, 0.999]: mean 0.5, sd 0.288; 2000 draws -> se 0.0064 (tolerance 4 se).
    assert abs(v.mean() - 0.5) < 0.026
    hist = np.histogram(v, bins=10, range=(0.0, 1.0))[0] / v.size
    assert np.all(np.abs(hist - 0.1) < 0.027)  # se of a bin share 0.0067, 4 se


def test_linear_scaling_goldberg() -> None:
    f = np.array([0.40, 0.45, 0.50, 0.55, 0.60])
    s = linear_scaling(f)
    assert s.mean() == pytest.approx(f.mean())
    assert s.max() == pytest.approx(2 * f.mean())
    assert np.all(s >= 0)
    assert np.all(np.diff(s) > 0)  # linear, increasing
    # Degenerate case: normal scaling would push the minimum below 0;
    # Goldberg then maps the minimum to 0 and keeps the mean.
    g = np.array([0.05, 0.6, 0.62, 0.64, 0.65])
    t = linear_scaling(g)
    assert t.min() == pytest.approx(0.0, abs=1e-12)
    assert t.mean() == pytest.approx(g.mean())
    assert t.max() <= 2 * g.mean() + 1e-12
    np.testing.assert_allclose(np.diff(t) / np.diff(g), (t[1] - t[0]) / (g[1] - g[0]))
    # All equal: unchanged.
    np.testing.assert_array_equal(linear_scaling([0.3, 0.3]), [0.3, 0.3])


def test_roulette_probabilities() -> None:
    p = roulette_probabilities([0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(p, [0.1, 0.2, 0.3, 0.4])
    q = roulette_probabilities([0.1, 0.2, 0.3, 0.4], [True, False, True, True])
    np.testing.assert_allclose(q, [0.125, 0.0, 0.375, 0.5])
    np.testing.assert_allclose(roulette_probabilities([0.0, 0.0, -1.0]), [1 / 3] * 3)
    with pytest.raises(ValueError):
        roulette_probabilities([0.1], [False])
