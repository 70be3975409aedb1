"""nu statistics: Wilson interval against known binomial cases, nu(>= g), gamma_c, bootstraps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binomtest

from optimizers.experiments.nu.stats import Samples, analyse, gamma_c, reweighted, survival
from optimizers.experiments.reproduce.common import rate

Z = 1.96  # the z of rate(); scipy uses norm.ppf(0.975) = 1.959964


@pytest.mark.parametrize(("k", "n"), [(0, 10), (3, 10), (10, 10), (1, 50), (25, 50), (7, 4096)])
def test_wilson_interval_matches_scipy(k, n):
    r = rate(np.arange(n) < k)
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    # 1.96 against 1.959964 moves the ends by < 1e-4.
    assert r["ci_low"] == pytest.approx(ci.low, abs=1e-4)
    assert r["ci_high"] == pytest.approx(ci.high, abs=1e-4)
    assert r["count"] == k and r["p"] == k / n


@pytest.mark.parametrize("n", [10, 40])
def test_wilson_interval_closed_forms_at_zero_and_all(n):
    # Textbook closed forms: 0 successes -> [0, z^2 / (n + z^2)]; n -> [n / (n + z^2), 1].
    zero = rate(np.zeros(n, dtype=bool))
    assert zero["ci_low"] == 0.0
    assert zero["ci_high"] == pytest.approx(Z**2 / (n + Z**2), rel=1e-12)
    full = rate(np.ones(n, dtype=bool))
    assert full["ci_low"] == pytest.approx(n / (n + Z**2), rel=1e-12)
    assert full["ci_high"] == 1.0


def _synthetic(M=400, T=8, seed=0, blocks=20) -> Samples:
    rng = np.random.default_rng(seed)
    J = rng.uniform(size=(M, 3))
    centre = rng.uniform(0.3, 0.9, size=M)
    gammas = np.clip(centre[:, None] + 0.05 * rng.standard_normal((M, T)), 0, 1)
    p_fail = np.where(J[:, 0] > 0.5, 0.3, 0.01)
    collided = rng.uniform(size=(M, T)) < p_fail[:, None]
    broke = rng.uniform(size=(M, T)) < 0.005
    block = np.repeat(np.arange(blocks), M // blocks)
    return Samples(J, block.astype(np.int64), gammas, collided, broke)


def test_survival_counts_over_the_whole_support():
    s = _synthetic()
    g, _ = s.gamma_stats()
    grid = np.linspace(0, 1, 51)
    nu = survival(g, s.feasible, grid)
    brute = [np.sum(s.feasible & (g >= x)) / s.M for x in grid]
    np.testing.assert_allclose(nu, brute)
    assert nu[0] == pytest.approx(s.feasible.mean())
    assert np.all(np.diff(nu) <= 0)


@pytest.mark.parametrize("r", [0.005, 0.01, 0.1, 0.3])
def test_gamma_c_is_the_largest_gamma_above_the_resolution(r):
    s = _synthetic(seed=1)
    g, _ = s.gamma_stats()
    feas = s.feasible
    value = gamma_c(g, feas, r)
    # Brute force over the candidate values: the largest g with nu(>= g) > r.
    ok = [x for x in g[feas] if np.sum(feas & (g >= x)) / s.M > r]
    assert value == max(ok)
    assert gamma_c(g, np.zeros(s.M, dtype=bool), r) is None


def test_prefix_feasibility_is_monotone_and_prefix_is_exact():
    s = _synthetic(seed=2)
    p4 = s.prefix(4)
    assert np.all(p4.feasible >= s.feasible)  # clean on 8 trials -> clean on the first 4
    np.testing.assert_array_equal(p4.gammas, s.gammas[:, :4])
    with pytest.raises(ValueError, match="trials"):
        s.prefix(9)


def test_analysis_density_integrates_to_the_feasible_fraction_and_bands_bracket():
    s = _synthetic(seed=3)
    a = analyse(s, n_boot=60, seed=4)
    width = np.diff(a.edges)
    assert float(np.sum(np.asarray(a.density) * width)) == pytest.approx(a.feasible["p"])
    assert np.all(np.asarray(a.nu_ge_low) <= np.asarray(a.nu_ge) + 1e-12)
    assert np.all(np.asarray(a.nu_ge_high) >= np.asarray(a.nu_ge) - 1e-12)
    gc = a.gamma_c["0.01"]
    assert gc["bootstrap_j"]["ci_low"] <= gc["value"] <= gc["bootstrap_j"]["ci_high"]
    assert [r["trials"] for r in a.by_trials] == [4, 8]
    late = a.by_trials[0]["late_failure"]
    assert late["fail_later"] == int(np.sum(s.prefix(4).feasible & ~s.feasible))
    # The same data and seed give the same bands.
    assert analyse(s, n_boot=60, seed=4).to_dict() == a.to_dict()


def test_trial_bootstrap_vanishes_without_trial_noise():
    s = _synthetic(seed=5)
    flat = Samples(s.J, s.block, np.repeat(s.gammas[:, :1], s.T, axis=1), s.collided, s.broke_up)
    a = analyse(flat, n_boot=20)
    b = a.gamma_c["0.01"]["bootstrap_trials"]
    value = a.gamma_c["0.01"]["value"]
    assert b["ci_low"] == pytest.approx(value, abs=1e-12)
    assert b["ci_high"] == pytest.approx(value, abs=1e-12)
    assert b["sd"] == pytest.approx(0.0, abs=1e-12)


def test_unresolved_resolution_is_reported_not_invented():
    s = _synthetic(M=40, blocks=4)
    a = analyse(s, resolutions=(0.01,), n_boot=10)
    assert a.gamma_c["0.01"]["value"] is None and not a.gamma_c["0.01"]["resolvable"]
    assert not math.isnan(a.feasible["p"])
    with pytest.raises(ValueError, match="resolutions"):
        analyse(s, resolutions=(1.5,), n_boot=10)


def test_reweighting_to_the_own_support_changes_nothing():
    s = _synthetic(seed=6)
    g, _ = s.gamma_stats()
    out = reweighted(s, "cube", (0.01, 0.1))
    assert out["cube"]["feasible"] == pytest.approx(s.feasible.mean())
    assert out["cube"]["ess"] == pytest.approx(s.M)
    for r in (0.01, 0.1):
        assert out["cube"]["gamma_c"][repr(r)] == gamma_c(g, s.feasible, r)
    # The synthetic feasibility depends on J1 only; the simplex measure moves it.
    assert out["simplex"]["feasible"] != pytest.approx(s.feasible.mean(), abs=1e-3)
