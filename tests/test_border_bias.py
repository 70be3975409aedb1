"""The border-bias set-ups of the paper's appendix B (SPEC section 7).

Agents are placed uniformly by hand and all move along one heading, so the
true gamma is 1/3 at every order n; any other value is border bias.

(a) "Multiple trial method" (appendix B.1): 1200 agents uniform in a 7:3:1 box.
    Plain gamma(n) is far above 1/3 when the heading is along the shortest side
    and far below when it is along the longest side (the paper's circles and
    boxes); random headings averaged over trials give 1/3 (its diamonds).
    Beyond the paper: Hanisch's correction removes the bias for a fixed
    heading; the sphere of SPEC ("sphere", centres within sqrt(5 lambda_min))
    does not, because for a slab sqrt(5 lambda_min) = sqrt(5/12) = 0.645 x the
    thickness exceeds the half-thickness 0.5, so the centres reach the faces.
(b) "Sphere extraction method" (appendix B.2): 100 agents uniform in a prolate
    ellipsoid moving along its major axis. The paper does not give the axes;
    we use 2:1:1 (the sphere then holds about 42 agents, enough for n = 25).
    Plain gamma(n) drifts below 1/3 as n grows to 25. Sphere extraction stays
    at 1/3 only when the agents outside the sphere are removed altogether
    ("sphere_only"); with SPEC's reading ("sphere": the sphere's agents are the
    centres, their neighbours are searched among all agents) the drift is
    only about halved, because centres at the rim of the sphere still see the
    ellipsoid's border.

Every tolerance is a multiple of the standard error (SE) of the mean over the
independent trials, computed from the sample; the comments quote the values
measured with larger runs (seeds differ) so a reader can see the margins.
The fast tests use 100-400 trials; the slow ones repeat them with the paper's
1000 trials.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flock_env import measures as m

THIRD = 1.0 / 3.0
BOX_SIDES = np.array([7.0, 3.0, 1.0])  # x longest, z shortest
SHORT = np.array([0.0, 0.0, 1.0])
LONG = np.array([1.0, 0.0, 0.0])
BOX_ORDERS = [1, 5, 10]
ELLIPSOID_AXES = np.array([2.0, 1.0, 1.0])  # major axis along x = the heading
ELLIPSOID_ORDERS = list(range(1, 26))


def boxes(n_boxes: int, seed: int) -> np.ndarray:
    """n_boxes flocks of 1200 agents uniform in a 7 x 3 x 1 m box, (B, 1200, 3)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-0.5, 0.5, size=(n_boxes, 1200, 3)) * BOX_SIDES


def ellipsoids(n_flocks: int, seed: int) -> np.ndarray:
    """n_flocks flocks of 100 agents uniform in the 2:1:1 ellipsoid, (B, 100, 3)."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n_flocks, 100, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return d * rng.uniform(size=(n_flocks, 100, 1)) ** (1.0 / 3.0) * ELLIPSOID_AXES


def along(x: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Velocities (B, N, 3): every agent of flock b moves along h (3,) or h[b] (B, 3)."""
    h = np.asarray(h, dtype=float)
    return np.broadcast_to(h[..., None, :] if h.ndim == 2 else h, x.shape)


def mean_se(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and SE over axis 0, ignoring dropped (NaN) samples."""
    ok = ~np.isnan(g)
    count = ok.sum(axis=0)
    assert np.all(count >= 30), "too few non-dropped samples for a standard error"
    mean = np.nanmean(g, axis=0)
    se = np.nanstd(g, axis=0, ddof=1) / np.sqrt(count)
    return mean, se


def assert_third(g: np.ndarray, n_se: float = 4.0) -> None:
    mean, se = mean_se(g)
    assert np.all(np.abs(mean - THIRD) < n_se * se), (mean, se)


# --------------------------------------------------------------------------- (a) 7:3:1 box


@pytest.fixture(scope="module")
def box_gammas() -> dict[tuple[str, str], np.ndarray]:
    """gamma(n), n in BOX_ORDERS, of 100 boxes for two headings and the border methods."""
    x = boxes(100, seed=2024)
    out = {}
    for name, h in (("short", SHORT), ("long", LONG)):
        for border in ("none", "hanisch"):
            out[name, border] = m.gamma(x, along(x, h), BOX_ORDERS, border=border)
    out["short", "sphere"] = m.gamma(x, along(x, SHORT), BOX_ORDERS, border="sphere")
    return out


def test_box_plain_gamma_biased_for_fixed_headings(box_gammas):
    # 1000 boxes gave, for n = 1, 5, 10 (SE in brackets):
    #   heading along the shortest side: 0.626 0.837 0.921 (0.016 0.010 0.006)
    #   heading along the longest side:  0.153 0.059 0.024 (0.010 0.005 0.002)
    # i.e. fake anisotropy / anti-anisotropy as in the paper's Fig. border1,
    # growing with n. With 100 boxes 4 SE is at most 0.13 < every bias.
    mean, se = mean_se(box_gammas["short", "none"])
    assert np.all(mean > THIRD + 4.0 * se), (mean, se)
    assert np.all(np.diff(mean) > 0.0)  # the bias grows with n
    mean, se = mean_se(box_gammas["long", "none"])
    assert np.all(mean < THIRD - 4.0 * se), (mean, se)
    assert np.all(np.diff(mean) < 0.0)


def test_box_random_headings_give_one_third():
    # Multiple trial method: one uniform random heading per box. Whatever W is,
    # E (W . Vhat)^2 = 1/3 over headings; the sd of gamma_t is then
    # sqrt(4/45) = 0.298, SE = 0.021 with 200 boxes, tolerance 4 SE = 0.084,
    # well below the fixed-heading biases above (0.18 to 0.59).
    rng = np.random.default_rng(7)
    h = rng.normal(size=(200, 3))
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    x = boxes(200, seed=77)
    g = m.gamma(x, along(x, h), BOX_ORDERS)
    _, se = mean_se(g)
    assert np.all(se < 0.025)
    assert_third(g)


def test_box_hanisch_removes_bias_for_fixed_headings(box_gammas):
    # Hanisch's correction: only agents whose n-th neighbour is closer than the
    # hull boundary are centres. 1000 boxes gave (see the slow test)
    #   shortest side: 0.306 0.299 0.362 (SE 0.015) for n = 1, 5, 10 (400 boxes)
    #   longest side:  0.338 0.358 0.315 (SE 0.015)
    # With 100 boxes SE ~ 0.03; tolerance 4 SE ~ 0.12, below the plain bias.
    for name in ("short", "long"):
        assert_third(box_gammas[name, "hanisch"])


def test_box_sphere_reduces_but_does_not_remove_bias(box_gammas):
    # SPEC's sphere in a slab: r_s = 0.645 thickness > half-thickness, so the
    # centres touch the faces. Heading along the shortest side, 400 boxes:
    #   n = 1, 5, 10: 0.383 0.480 0.536 (SE 0.016) against plain 0.626 0.837 0.921.
    # Asserted: less biased than plain at every n, still biased at n = 10.
    plain, _ = mean_se(box_gammas["short", "none"])
    mean, se = mean_se(box_gammas["short", "sphere"])
    assert np.all(np.abs(mean - THIRD) < np.abs(plain - THIRD))
    assert mean[-1] > THIRD + 4.0 * se[-1], (mean, se)


@pytest.mark.slow
def test_box_slow_1000_trials():
    # The paper's 1000 trials: random headings 1/3 within 4 SE = 0.038; Hanisch
    # within 4 SE = 0.06 for both fixed headings; "sphere_only" within 4 SE at
    # n = 1 (it keeps a residual bias at larger n, e.g. 0.378 (0.016) at n = 10
    # for the shortest side in 400 boxes, because the extracted ball is cut by
    # the slab's faces).
    x = boxes(1000, seed=99)
    rng = np.random.default_rng(8)
    h = rng.normal(size=(1000, 3))
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    assert_third(m.gamma(x, along(x, h), BOX_ORDERS))
    for head in (SHORT, LONG):
        assert_third(m.gamma(x, along(x, head), BOX_ORDERS, border="hanisch"))
        assert_third(m.gamma(x, along(x, head), [1], border="sphere_only"))


# --------------------------------------------------------------------------- (b) ellipsoid


@pytest.fixture(scope="module")
def ellipsoid_gammas() -> dict[str, np.ndarray]:
    """gamma(n), n = 1..25, of 400 ellipsoid flocks moving along the major axis."""
    x = ellipsoids(400, seed=4242)
    v = along(x, LONG)
    return {b: m.gamma(x, v, ELLIPSOID_ORDERS, border=b) for b in m.BORDERS}


def test_ellipsoid_plain_gamma_drifts_below_one_third(ellipsoid_gammas):
    # 1000 flocks gave plain gamma(n) = 0.270 (n = 1), 0.149 (n = 10),
    # 0.060 (n = 25), SE 0.009 to 0.003: neighbours lie along the major axis,
    # more so as n grows ("anti-anisotropy" from the border alone).
    g = ellipsoid_gammas["none"]
    mean, se = mean_se(g)
    assert np.all(mean < THIRD - 4.0 * se), (mean, se)
    drift = g[:, :5].mean(axis=1) - g[:, 20:].mean(axis=1)  # paired per flock
    assert drift.mean() > 4.0 * drift.std(ddof=1) / math.sqrt(drift.size)


def test_ellipsoid_sphere_only_stays_at_one_third(ellipsoid_gammas):
    # The paper's claim, with the agents outside the inscribed sphere removed:
    # 1000 flocks gave 0.31..0.35 for all n = 1..25 (|z| <= 2.6). With 400
    # flocks SE ~ 0.015, tolerance 4 SE ~ 0.06 at every order; the plain drift
    # at n = 25 (0.27) is 18 SE.
    g = ellipsoid_gammas["sphere_only"]
    assert np.isnan(g).mean() < 0.01  # the sphere nearly always holds > 26 agents
    assert_third(g)


def test_ellipsoid_spec_sphere_only_halves_drift(ellipsoid_gammas):
    # SPEC's "sphere" (centres in the sphere, neighbours among all agents):
    # 1000 flocks gave 0.304 (n = 1), 0.198 (n = 10), 0.155 (n = 25): better
    # than plain (0.060 at n = 25) but clearly below 1/3 -- it does NOT
    # reproduce the paper's "stays at 1/3".
    mean, se = mean_se(ellipsoid_gammas["sphere"])
    plain, plain_se = mean_se(ellipsoid_gammas["none"])
    assert mean[-1] < THIRD - 4.0 * se[-1], (mean, se)
    assert mean[-1] > plain[-1] + 4.0 * math.hypot(se[-1], plain_se[-1])


def test_ellipsoid_hanisch_unbiased_but_drops_large_orders(ellipsoid_gammas):
    # Hanisch's centres are unbiased where they exist (1000 flocks: 0.31..0.35
    # for n <= 10), but with 100 agents few agents are farther from the hull
    # than from their n-th neighbour: at n = 10 about half of the samples have
    # fewer than 3 centres, at n = 25 all of them (the paper: this correction
    # needs more than about 400 agents).
    g = ellipsoid_gammas["hanisch"]
    assert_third(g[:, :5])
    assert np.isnan(g[:, 24]).mean() > 0.9


@pytest.mark.slow
def test_ellipsoid_slow_1000_runs():
    # The paper's 1000 runs, n up to 25: sphere_only within 4 SE (~0.038) of
    # 1/3 at every order; plain and SPEC's sphere below 1/3 - 4 SE at n = 25.
    x = ellipsoids(1000, seed=777)
    v = along(x, LONG)
    assert_third(m.gamma(x, v, ELLIPSOID_ORDERS, border="sphere_only"))
    for border in ("none", "sphere"):
        mean, se = mean_se(m.gamma(x, v, [25], border=border))
        assert mean[0] < THIRD - 4.0 * se[0]
