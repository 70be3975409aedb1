"""Tests of flock_env.measures: gamma, border methods and structure measures."""

from __future__ import annotations

import math
import warnings

import numpy as np
import numpy.typing as npt
import pytest
from scipy.spatial.transform import Rotation

from flock_env import measures as m

E_X = np.array([1.0, 0.0, 0.0])
E_Y = np.array([0.0, 1.0, 0.0])
E_Z = np.array([0.0, 0.0, 1.0])
BORDERS = ("none", "sphere", "sphere_only", "hanisch")


def uniform_ball(rng: np.random.Generator, shape: tuple[int, ...], radius: float = 1.0):
    """Points uniform in a ball, shape (*shape, 3)."""
    d = rng.normal(size=(*shape, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return radius * d * rng.uniform(size=(*shape, 1)) ** (1.0 / 3.0)


def uniform_ellipsoid(rng: np.random.Generator, shape: tuple[int, ...], axes) -> np.ndarray:
    return uniform_ball(rng, shape) * np.asarray(axes, dtype=float)


def pairs(directions: list[npt.ArrayLike], spacing: float = 100.0) -> np.ndarray:
    """Isolated pairs of agents: pair k is (c_k, c_k + d_k) with far-apart c_k.

    Every agent's nearest neighbour is its partner, so u_i = +-unit(d_k) and
    M = mean_k d_k d_k^T (for unit d_k) is known exactly.
    """
    pts = []
    for k, d in enumerate(directions):
        c = spacing * np.array([k, 2.0 * k, 3.0 * k])
        pts += [c, c + np.asarray(d, dtype=float)]
    return np.array(pts)


def heading(x: np.ndarray, h: npt.ArrayLike) -> np.ndarray:
    """Velocities all equal to h, shaped like x."""
    return np.broadcast_to(np.asarray(h, dtype=float), x.shape).copy()


def lattice(side: int, a: float = 1.0) -> np.ndarray:
    g = np.arange(side, dtype=float) * a
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)


def assert_one_third(g: np.ndarray, n_se: float = 4.0) -> None:
    """Mean of samples g (axis 0) is 1/3 within n_se standard errors, per column."""
    g = np.asarray(g)
    assert not np.any(np.isnan(g))
    mean = g.mean(axis=0)
    se = g.std(axis=0, ddof=1) / math.sqrt(g.shape[0])
    assert np.all(np.abs(mean - 1.0 / 3.0) < n_se * se), (mean, se)


# --------------------------------------------------------------------------- isotropy


def test_isotropic_ball_gives_one_third():
    # 2000 flocks of 100 agents uniform in a ball, all moving along e_z. For
    # rotation-invariant positions W is uniform on the sphere, so gamma_t is
    # distributed as cos^2 of a uniform direction: mean 1/3, variance 4/45
    # (sd 0.298), P(gamma_t < 1/4) = P(|cos| < 1/2) = 1/2. Tolerance 4 SE:
    # SE = 0.298 / sqrt(2000) = 0.0067 for the mean, 0.011 for the fraction.
    rng = np.random.default_rng(101)
    x = uniform_ball(rng, (2000, 100))
    g = m.gamma_profile(x, heading(x, E_Z), n_max=3)
    assert g.shape == (2000, 3)
    assert_one_third(g)
    assert np.all((g >= 0.0) & (g <= 1.0))
    sd = g.std(axis=0, ddof=1)
    assert np.all(np.abs(sd - math.sqrt(4.0 / 45.0)) < 0.02)  # SE of sd ~ 0.004
    frac = (g[:, 0] < 0.25).mean()
    assert abs(frac - 0.5) < 4.0 * math.sqrt(0.25 / 2000)


@pytest.mark.parametrize("border", ["sphere", "sphere_only", "hanisch"])
def test_isotropic_ball_border_methods_give_one_third(border):
    # A ball is symmetric, so no border method may create a bias either
    # (1000 flocks, 4 SE ~ 0.038).
    rng = np.random.default_rng(202)
    x = uniform_ball(rng, (1000, 100))
    g = m.gamma(x, heading(x, E_X), [1, 3], border=border)
    assert_one_third(g)


# --------------------------------------------------------------------------- exact cases


def random_rotation(seed: int) -> np.ndarray:
    return Rotation.random(random_state=seed).as_matrix()


@pytest.mark.parametrize("seed", [None, 1, 2])
def test_gamma_exactly_one_for_neighbours_perpendicular_to_heading(seed):
    # 3 pairs along y and 2 along z: M = diag(0, 0.6, 0.4), lambda_1 = 0 along
    # x = the heading, distinct from lambda_2 = 0.4, so W = +-Vhat, gamma = 1.
    x = pairs([E_Y, E_Y, E_Y, E_Z, E_Z])
    v = heading(x, 2.5 * E_X)
    if seed is not None:  # gamma is invariant under a rotation of X and V
        rot = random_rotation(seed)
        x, v = x @ rot.T, v @ rot.T
    assert m.gamma(x, v) == pytest.approx(1.0, abs=1e-12)
    assert m.gamma(x, v, [1, 1])[1] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("seed", [None, 3])
def test_gamma_exactly_zero_for_neighbours_in_plane_containing_heading(seed):
    # 3 pairs along x (the heading) and 2 along y: M = diag(0.6, 0.4, 0),
    # W = e_z is perpendicular to Vhat, gamma = 0.
    x = pairs([E_X, E_X, E_X, E_Y, E_Y])
    v = heading(x, E_X)
    if seed is not None:
        rot = random_rotation(seed)
        x, v = x @ rot.T, v @ rot.T
    assert m.gamma(x, v) == pytest.approx(0.0, abs=1e-12)


def test_gamma_equals_cos_squared_of_plane_normal():
    # Neighbour directions in the plane with normal w = (cos t, sin t, 0), with
    # distinct weights; then W = w and gamma = (w . e_x)^2 = cos^2 t.
    t = 0.7
    w = np.array([math.cos(t), math.sin(t), 0.0])
    p = np.array([-math.sin(t), math.cos(t), 0.0])  # in the plane, perpendicular to w
    x = pairs([p, p, p, E_Z, E_Z, (p + E_Z) / math.sqrt(2.0)])
    assert m.gamma(x, heading(x, E_X)) == pytest.approx(math.cos(t) ** 2, abs=1e-12)
    assert m.gamma(x, heading(x, w)) == pytest.approx(1.0, abs=1e-12)


def test_gamma_orders_from_one_neighbour_search_match_single_calls():
    rng = np.random.default_rng(5)
    x = uniform_ball(rng, (7, 60))
    v = rng.normal(size=x.shape)
    for border in BORDERS:
        g = m.gamma(x, v, [1, 4, 9], border=border)
        assert g.shape == (7, 3)
        for k, n in enumerate([1, 4, 9]):
            np.testing.assert_array_equal(g[:, k], m.gamma(x, v, n, border=border))
    np.testing.assert_array_equal(m.gamma_profile(x, v, 9), m.gamma(x, v, range(1, 10)))


def test_gamma_uses_velocity_direction_only():
    rng = np.random.default_rng(6)
    x = uniform_ball(rng, (4, 50))
    v = rng.normal(size=x.shape) + 3.0 * E_Y
    np.testing.assert_allclose(m.gamma(x, v, 2), m.gamma(x, 7.0 * v, 2), rtol=0, atol=1e-14)


# --------------------------------------------------------------------------- dropped samples


def test_dropped_when_fewer_than_three_centres():
    x = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])  # N = 2: only two centres
    assert np.isnan(m.gamma(x, heading(x, E_X)))
    # Two isolated pairs plus a coincident trio: only 4 + 0 directions defined...
    x = np.vstack([pairs([E_Y, E_Z]), np.zeros((3, 3)) + 500.0])
    # ... that is 4 >= 3 centres with a direction: not dropped for this reason.
    assert not np.isnan(m.gamma(x, heading(x, E_X)))
    # One pair plus a coincident trio: 2 defined directions < 3: dropped.
    x = np.vstack([pairs([E_Y]), np.zeros((3, 3)) + 500.0])
    assert np.isnan(m.gamma(x, heading(x, E_X)))


def test_dropped_when_two_smallest_eigenvalues_equal():
    # All neighbours along the heading: M = diag(1, 0, 0), lambda_1 = lambda_2 = 0.
    line = np.arange(10.0)[:, None] * E_X
    assert np.isnan(m.gamma(line, heading(line, E_X)))
    # Isotropic degenerate M = I / 3 (two pairs along each axis).
    x = pairs([E_X, E_X, E_Y, E_Y, E_Z, E_Z])
    assert np.isnan(m.gamma(x, heading(x, E_X)))
    assert np.isnan(m.gamma(x, heading(x, E_X), border="sphere_only"))
    # Axially symmetric M = diag(0.5, 0.25, 0.25): lambda_1 = lambda_2, dropped.
    x = pairs([E_X, E_X, E_Y, E_Z])
    assert np.isnan(m.gamma(x, heading(x, E_X)))
    # ... but a small gap (about 6e-8, far above the tolerance 1e-10) is regular.
    eps = 1e-6
    d = np.array([math.sqrt(1 - eps), math.sqrt(eps), 0.0])
    x = pairs([E_X, E_X, E_Y, E_Z, d, E_Y, E_Z, E_X])
    assert not np.isnan(m.gamma(x, heading(x, E_X)))


def test_dropped_when_mean_velocity_zero():
    rng = np.random.default_rng(7)
    x = uniform_ball(rng, (30,))
    v = np.vstack([np.tile(E_X, (15, 1)), np.tile(-E_X, (15, 1))])
    assert np.isnan(m.gamma(x, v))
    assert np.isnan(m.gamma(x, np.zeros_like(x)))


def test_sphere_only_drops_orders_beyond_sphere_population():
    rng = np.random.default_rng(8)
    x = uniform_ellipsoid(rng, (5, 100), (3.0, 1.0, 1.0))
    n_in = m.sphere_centres(x).sum(axis=-1)
    g = m.gamma(x, heading(x, E_X), range(1, 60), border="sphere_only")
    orders = np.arange(1, 60)
    assert np.array_equal(np.isnan(g), orders[None, :] >= n_in[:, None])


def test_hanisch_degenerate_hull_dropped():
    rng = np.random.default_rng(9)
    flat = np.column_stack([rng.uniform(size=(40, 2)), np.zeros(40)])  # coplanar
    assert not m.hanisch_centres(flat, 1).any()
    assert np.isnan(m.gamma(flat, heading(flat, E_X), [1, 2], border="hanisch")).all()
    assert np.isnan(m.gamma(flat, heading(flat, E_X), [1, 2], border="sphere")).all()


# --------------------------------------------------------------------------- degenerate inputs


def every_measure(x: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
    n_max = min(3, x.shape[-2] - 1)
    out: dict[str, np.ndarray] = {
        f"gamma_{b}": m.gamma(x, v, list(range(1, n_max + 1)), border=b) for b in BORDERS
    }
    out["pairwise"] = m.pairwise_distances(x)
    out["nn"] = m.nearest_neighbours(x, n_max)[0]
    out["sphere"] = m.sphere_centres(x)
    out["hanisch"] = m.hanisch_centres(x, 1)
    out["polarization"] = m.polarization(v)
    out["min_nn"] = m.min_nn_distance(x)
    out["radius"] = m.flock_radius(x)
    out["collided"] = m.collided(x, 0.2)
    out["broke_up"] = m.broke_up(x, 10.0)
    out["phi"], out["alpha"] = m.angular_map(x, v)
    out["r3"] = m.r3(x, n_max)
    r = np.array([0.1, 0.5, 1.0, 2.0])
    out["Gamma"] = m.gamma_r(x, r)
    out["g"] = m.g_r(x, r)
    return out


def degenerate_flocks() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(10)
    cluster = uniform_ball(rng, (20,))
    partly = np.vstack([cluster, cluster[:5]])  # 5 agents doubled
    isolated = np.vstack([cluster, [[1e6, -1e6, 3e5]]])
    v20 = rng.normal(size=(20, 3))
    return {
        "all_coincident": (np.full((10, 3), 2.5), np.tile(E_X, (10, 1))),
        "partly_coincident": (partly, np.vstack([v20, v20[:5]])),
        "isolated_agent": (isolated, np.vstack([v20, [[0.0, 0.0, 0.0]]])),
        "two_agents": (np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.0]]), np.tile(E_Y, (2, 1))),
        "agents_at_rest": (cluster, np.zeros((20, 3))),
    }


@pytest.mark.parametrize("name", list(degenerate_flocks()))
def test_degenerate_inputs_are_finite_and_nan_only_as_dropped(name):
    x, v = degenerate_flocks()[name]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no divide-by-zero or invalid-value warning
        out = every_measure(x, v)
    for key, val in out.items():
        arr = np.asarray(val, dtype=float)
        if key.startswith("gamma_"):
            ok = arr[~np.isnan(arr)]
            assert np.all((ok >= 0.0) & (ok <= 1.0)), key
        else:
            assert np.all(np.isfinite(arr)), key


def test_degenerate_values():
    flocks = degenerate_flocks()
    x, v = flocks["all_coincident"]
    for b in BORDERS:
        assert np.isnan(m.gamma(x, v, border=b))
    assert m.min_nn_distance(x) == 0.0 and m.collided(x, 0.2)
    assert m.flock_radius(x) == 0.0 and not m.broke_up(x, 1.0)
    np.testing.assert_array_equal(m.r3(x, 3), 0.0)
    assert not m.sphere_centres(x).any()
    x, v = flocks["two_agents"]
    assert np.isnan(m.gamma(x, v))
    assert m.min_nn_distance(x) == pytest.approx(0.5)
    x, v = flocks["partly_coincident"]
    assert m.min_nn_distance(x) == 0.0
    assert not np.isnan(m.gamma(x, v))  # 15 agents still have a direction
    x, v = flocks["isolated_agent"]
    assert m.broke_up(x, 1e5) and not np.isnan(m.gamma(x, v))


# --------------------------------------------------------------------------- neighbours


def brute_neighbours(x: np.ndarray, n_max: int) -> tuple[np.ndarray, np.ndarray]:
    n = x.shape[0]
    dist = np.empty((n, n_max))
    idx = np.empty((n, n_max), dtype=int)
    for i in range(n):
        d = [(float(np.linalg.norm(x[j] - x[i])), j) for j in range(n) if j != i]
        d.sort()
        dist[i] = [p[0] for p in d[:n_max]]
        idx[i] = [p[1] for p in d[:n_max]]
    return dist, idx


@pytest.mark.parametrize("n_max", [1, 6, 7, 39])
def test_nearest_neighbours_match_brute_force(n_max):
    rng = np.random.default_rng(11)
    x = rng.uniform(-1, 1, size=(3, 40, 3))
    dist, idx = m.nearest_neighbours(x, n_max)
    assert dist.shape == idx.shape == (3, 40, n_max)
    for b in range(3):
        bd, bi = brute_neighbours(x[b], n_max)
        np.testing.assert_allclose(dist[b], bd, rtol=1e-14, atol=1e-15)
        np.testing.assert_array_equal(idx[b], bi)
    np.testing.assert_allclose(
        m.pairwise_distances(x)[1], np.linalg.norm(x[1][:, None] - x[1][None], axis=-1)
    )


def test_nearest_neighbours_exclude_self_with_coincident_agents():
    rng = np.random.default_rng(12)
    base = rng.uniform(size=(6, 3))
    x = np.vstack([base, base, base])  # every point three times
    dist, idx = m.nearest_neighbours(x, 4)
    own = np.arange(18)[:, None]
    assert not np.any(idx == own)
    np.testing.assert_array_equal(dist[:, :2], 0.0)  # the two copies come first
    assert np.all(dist[:, 2] > 0.0)
    assert np.all(np.diff(dist, axis=-1) >= 0.0)
    # All agents at one point: n_max > the number of other copies is still fine.
    same = np.zeros((5, 3))
    dist, idx = m.nearest_neighbours(same, 4)
    assert not np.any(idx == np.arange(5)[:, None])
    np.testing.assert_array_equal(
        np.sort(idx, axis=1), [[j for j in range(5) if j != i] for i in range(5)]
    )


# --------------------------------------------------------------------------- lattice and Poisson


def test_r3_on_simple_cubic_lattice():
    # 4x4x4 lattice, spacing a: 8 corners have 3 neighbours at a then 3 at
    # a sqrt 2; 24 edge agents have 4 at a, then sqrt 2; 24 face agents 5 at a,
    # then sqrt 2; 8 interior agents 6 at a.
    a = 0.5
    x = lattice(4, a)
    s2 = math.sqrt(2.0)
    mean_r = np.array([1.0, 1.0, 1.0, (56 + 8 * s2) / 64, (32 + 32 * s2) / 64, (8 + 56 * s2) / 64])
    np.testing.assert_allclose(m.r3(x, 6), (a * mean_r) ** 3, rtol=1e-13)
    np.testing.assert_allclose(m.r3(np.stack([x, 2 * x]), 2)[1], (2 * a) ** 3, rtol=1e-13)


def test_gamma_r_on_simple_cubic_lattice():
    # Interior agents of a 5x5x5 lattice (spacing 1) see 6 agents at 1, 12 at
    # sqrt 2, 8 at sqrt 3. Self is not counted; r_ij <= r is counted (r = 1).
    x = lattice(5)
    interior = np.all((x >= 1) & (x <= 3), axis=-1)
    r = np.array([0.9, 1.0, 1.2, 1.5, 1.8])
    expected = np.array([0, 6, 6, 18, 26]) / (4.0 * math.pi * r**3 / 3.0)
    np.testing.assert_allclose(m.gamma_r(x, r, centres=interior), expected, rtol=1e-13)
    # All 125 agents as centres at r = 1.2: mean number of lattice neighbours at
    # distance 1 is 6 - 6 * 25 / 125 (each of the 6 faces misses 25 links).
    np.testing.assert_allclose(m.gamma_r(x, [1.2]), (6 - 150 / 125) / (4 * math.pi * 1.2**3 / 3))


def test_gamma_r_and_g_r_of_poisson_process_equal_density():
    # 20 boxes of side 10 with 1000 uniform agents. For a centre i whose ball of
    # radius r lies in the box, E N_i(r) = (N - 1) ball / L^3, so E Gamma(r) =
    # E g(r) = (N - 1) / L^3 = 0.999 m^-3 (g by np.gradient, which is exact for a
    # constant). Centres: agents farther than r_max from every face. Tolerance
    # 4 SE from the spread over the 20 boxes.
    rng = np.random.default_rng(13)
    n, side, b = 1000, 10.0, 20
    x = rng.uniform(0.0, side, size=(b, n, 3))
    r = np.linspace(0.6, 1.6, 6)
    inner = np.all((x > r[-1]) & (x < side - r[-1]), axis=-1)
    rho = (n - 1) / side**3
    for values in (m.gamma_r(x, r, centres=inner), m.g_r(x, r, centres=inner)):
        assert values.shape == (b, r.size)
        mean = values.mean(axis=0)
        se = values.std(axis=0, ddof=1) / math.sqrt(b)
        assert np.all(se < 0.05 * rho)  # the test can see a 20 % error
        assert np.all(np.abs(mean - rho) < 4.0 * se), (mean, se)


def test_g_r_derivative_of_known_gamma():
    # Lattice interior, r between sqrt 2 and sqrt 3: Gamma = 18 / (4 pi r^3 / 3),
    # so g = Gamma + (r / 3) dGamma/dr = 0 analytically; np.gradient is
    # second-order inside the grid, so check the interior points only.
    x = lattice(5)
    interior = np.all((x >= 1) & (x <= 3), axis=-1)
    r = np.linspace(1.45, 1.7, 51)
    g = m.g_r(x, r, centres=interior)
    big = m.gamma_r(x, r, centres=interior)
    assert np.all(np.abs(g[1:-1]) < 1e-3 * big[1:-1])


# --------------------------------------------------------------------------- angular map


def test_angular_map_consistent_with_gamma_identity():
    rng = np.random.default_rng(14)
    x = uniform_ball(rng, (5, 50))
    v = rng.normal(size=x.shape) + rng.normal(size=(5, 1, 3))
    phi, alpha = m.angular_map(x, v)
    assert phi.shape == alpha.shape == (5, 50)
    assert np.all((phi >= -90) & (phi <= 90) & (alpha >= -180) & (alpha <= 180))
    _, idx = m.nearest_neighbours(x, 1)
    u = m.unit(np.take_along_axis(x, idx, axis=-2) - x)
    vhat = m.unit(v.mean(axis=-2))
    ux2 = np.einsum("bia,ba->bi", u, vhat) ** 2
    p, a = np.radians(phi), np.radians(alpha)
    np.testing.assert_allclose(np.cos(p) ** 2 * np.cos(a) ** 2, ux2, atol=1e-12)


def test_angular_map_known_directions():
    # Heading e_x: a neighbour along +-e_x is at (0, 0) / (0, +-180); along the
    # frame's z axis at latitude +-90; along its y axis at longitude +-90.
    x = pairs([E_X, E_Y, E_Z])
    phi, alpha = m.angular_map(x, heading(x, E_X))
    np.testing.assert_allclose(np.abs(phi), [0, 0, 0, 0, 90, 90], atol=1e-12)
    np.testing.assert_allclose(np.abs(alpha[:2]), [0, 180], atol=1e-12)
    np.testing.assert_allclose(np.abs(alpha[2:4]), [90, 90], atol=1e-12)


# --------------------------------------------------------------------------- small measures


def test_polarization_radius_and_events():
    v = np.array([[1.0, 0, 0], [3.0, 0, 0], [0.0, 0, 0], [0.0, 2, 0]])
    assert m.polarization(v) == pytest.approx(math.sqrt(2**2 + 1) / 4)
    assert m.polarization(np.array([E_X, -E_X])) == pytest.approx(0.0)
    assert m.polarization(np.tile(E_Z, (2, 5, 1))) == pytest.approx(np.ones(2))
    x = np.array([[0.0, 0, 0], [0.15, 0, 0], [2.0, 0, 0], [0.0, 3.0, 0]])
    assert m.flock_radius(x) == pytest.approx(np.linalg.norm(x - x.mean(0), axis=1).max())
    assert m.min_nn_distance(x) == pytest.approx(0.15)
    assert m.collided(x, 0.2) and not m.collided(x, 0.15)  # strict "<"
    radius = float(m.flock_radius(x))
    assert m.broke_up(x, radius - 1e-9) and not m.broke_up(x, radius)  # strict ">"
    batch = np.stack([x, 10 * x, x])
    np.testing.assert_array_equal(m.collided(batch, 0.2), [True, False, True])


def test_sphere_centres_of_uniform_ellipsoid():
    # Uniform ellipsoid with semi-axes 3, 2, 1: sqrt(5 lambda_min) estimates the
    # smallest semi-axis 1, so C is the unit ball, 1/6 of the volume. 20000
    # agents: binomial SE 0.0026, plus the error of r_s (about 0.5 % relative,
    # 1.5 % in volume, 0.0025): tolerance 0.015.
    rng = np.random.default_rng(15)
    x = uniform_ellipsoid(rng, (20000,), (3.0, 2.0, 1.0))
    c = m.sphere_centres(x)
    assert abs(c.mean() - 1.0 / 6.0) < 0.015
    r = np.linalg.norm(x - x.mean(0), axis=1)
    assert r[c].max() == pytest.approx(1.0, abs=0.02)


def test_hanisch_centres_on_lattice():
    # 6x6x6 lattice (0..5), hull = the cube. The 7th neighbour is at sqrt 2 and
    # the 19th at sqrt 3; distances to the boundary are 0, 1 or 2, so the
    # centres are the 8 agents with all coordinates in {2, 3} (no ties).
    x = lattice(6)
    inner = np.all((x >= 2) & (x <= 3), axis=-1)
    for n in (7, 19):
        np.testing.assert_array_equal(m.hanisch_centres(x, n), inner)
    assert not m.hanisch_centres(x, 1)[~np.all((x >= 1) & (x <= 4), axis=-1)].any()


# ------------------------------------------------------------------ validation, determinism


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda x, v: m.gamma(x[:, :2], v[:, :2]), "last dimension 3"),
        (lambda x, v: m.gamma(x[0], v[0]), r"\(\.\.\., N, 3\)"),
        (lambda x, v: m.gamma(x, v[:-1]), "same shape"),
        (lambda x, v: m.gamma(x, v, border="convex"), "unknown border"),
        (lambda x, v: m.gamma(x, v, n=0), ">= 1"),
        (lambda x, v: m.gamma(x, v, n=10), "exceeds N - 1"),
        (lambda x, v: m.gamma(x, v, n=[1, 10]), "exceeds N - 1"),
        (lambda x, v: m.gamma(x, v, n=1.5), "integer"),
        (lambda x, v: m.gamma(x, v, n=[]), "non-empty"),
        (lambda x, v: m.gamma(x + np.nan, v), "non-finite"),
        (lambda x, v: m.gamma_profile(x, v, n_max=10), "n_max"),
        (lambda x, v: m.nearest_neighbours(x, 0), "n_max"),
        (lambda x, v: m.nearest_neighbours(x[:1], 1), "at least 2"),
        (lambda x, v: m.hanisch_centres(x, 10), "exceeds"),
        (lambda x, v: m.r3(x, 12), "exceeds"),
        (lambda x, v: m.gamma_r(x, [-1.0, 1.0]), "r must"),
        (lambda x, v: m.gamma_r(x, [[1.0]]), "1-D"),
        (lambda x, v: m.gamma_r(x, [1.0], centres=np.ones(3, bool)), "centres"),
        (lambda x, v: m.gamma_r(x, [1.0], centres=np.zeros(10, bool)), "no agent"),
        (lambda x, v: m.g_r(x, [1.0, 0.5]), "increasing"),
        (lambda x, v: m.g_r(x, [1.0]), "at least 2"),
        (lambda x, v: m.collided(x, 0.0), "body_length"),
        (lambda x, v: m.broke_up(x, float("nan")), "breakup_radius"),
        (lambda x, v: m.polarization(v[..., :2]), "V must"),
    ],
)
def test_bad_inputs_raise_value_error(call, match):
    rng = np.random.default_rng(16)
    x = rng.normal(size=(10, 3))
    v = rng.normal(size=(10, 3))
    with pytest.raises(ValueError, match=match):
        call(x, v)


def test_repeated_calls_bit_identical_and_batch_independent():
    rng = np.random.default_rng(17)
    x = uniform_ellipsoid(rng, (6, 80), (2.0, 1.0, 1.0))
    v = rng.normal(size=x.shape) + E_X
    for border in BORDERS:
        first = m.gamma_profile(x, v, 8, border=border)
        again = m.gamma_profile(x.copy(), v.copy(), 8, border=border)
        np.testing.assert_array_equal(first, again)  # NaN == NaN here
        single = m.gamma_profile(x[2], v[2], 8, border=border)
        np.testing.assert_array_equal(first[2], single)
        nested = m.gamma_profile(x.reshape(2, 3, 80, 3), v.reshape(2, 3, 80, 3), 8, border)
        np.testing.assert_array_equal(nested.reshape(6, 8), first)
    phi1, alpha1 = m.angular_map(x, v)
    phi2, alpha2 = m.angular_map(x, v)
    np.testing.assert_array_equal(phi1, phi2)
    np.testing.assert_array_equal(alpha1, alpha2)


def test_sphere_only_equals_plain_gamma_of_the_extracted_subflock():
    # "sphere_only" removes the agents outside the sphere altogether; with all
    # velocities equal, Vhat is the same for the flock and the sub-flock.
    rng = np.random.default_rng(18)
    x = uniform_ellipsoid(rng, (4, 100), (2.0, 1.0, 1.0))
    v = heading(x, [0.3, -1.0, 0.2])
    ns = [1, 2, 5, 10]
    g = m.gamma(x, v, ns, border="sphere_only")
    s = m.sphere_centres(x)
    for b in range(4):
        sub = m.gamma(x[b][s[b]], v[b][s[b]], ns)
        np.testing.assert_allclose(g[b], sub, rtol=0, atol=1e-14)
    # "sphere" keeps all agents as neighbours, so it differs from it.
    assert not np.allclose(g, m.gamma(x, v, ns, border="sphere"))


def test_principal_semi_axes_of_a_uniform_ellipsoid():
    # Uniform points in an ellipsoid of semi-axes (1, 2.8, 5.6) m, rotated: the
    # moment estimate recovers the semi-axes (ascending) to sampling accuracy,
    # and the ratios are Ballerini et al.'s I1 : I2 : I3.
    rng = np.random.default_rng(3)
    a = np.array([5.6, 1.0, 2.8])
    p = rng.normal(size=(200_000, 3))
    p *= (rng.random(200_000) ** (1 / 3) / np.linalg.norm(p, axis=1))[:, None]
    x = Rotation.random(random_state=4).apply(p * a)
    axes = m.principal_semi_axes(x)
    np.testing.assert_allclose(axes, np.sort(a), rtol=0.01)
    np.testing.assert_allclose(axes / axes[0], [1.0, 2.8, 5.6], rtol=0.02)


def test_principal_semi_axes_batch_and_degenerate():
    # A 2-agent flock along x at distance 2: variance 1 along x, 0 elsewhere.
    x = np.array([[[-1.0, 0, 0], [1.0, 0, 0]], [[0.0, 0, 0], [0.0, 0, 0]]])
    axes = m.principal_semi_axes(x)
    np.testing.assert_allclose(axes, [[0, 0, math.sqrt(5)], [0, 0, 0]], atol=1e-15)
    assert np.all(np.isfinite(axes))
    with pytest.raises(ValueError, match="X"):
        m.principal_semi_axes(np.zeros((3, 2)))


# ------------------------------------------------------------------ against the numpy reference


def reference_flocks() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Random and degenerate batches (B, N, 3) for the compiled-vs-reference checks."""
    rng = np.random.default_rng(19)
    ball = uniform_ball(rng, (9, 100), radius=5.7)
    prolate = uniform_ellipsoid(rng, (5, 120), (4.0, 2.0, 1.5))
    small = uniform_ball(rng, (4, 12))
    doubled = np.concatenate([small, small[:, :4]], axis=1)  # coincident agents
    isolated = np.concatenate([small, np.full((4, 1, 3), 1e4)], axis=1)
    out = {}
    for name, x in (("ball", ball), ("prolate", prolate), ("doubled", doubled),
                    ("isolated", isolated)):  # fmt: skip
        v = rng.normal(size=x.shape) * 0.2 + rng.normal(size=(x.shape[0], 1, 3))
        out[name] = (x, v)
    out["two_agents"] = (rng.normal(size=(3, 2, 3)), rng.normal(size=(3, 2, 3)))
    return out


@pytest.mark.parametrize("name", list(reference_flocks()))
@pytest.mark.parametrize("border", BORDERS)
def test_compiled_gamma_matches_the_numpy_reference(name, border):
    from tests import gamma_reference as ref

    x, v = reference_flocks()[name]
    orders = list(range(1, min(10, x.shape[-2] - 1) + 1))
    got = m.gamma(x, v, orders, border=border)
    want = ref.gamma(x, v, orders, border=border)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))  # the same dropped samples
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    if name in ("ball", "prolate"):
        assert np.isfinite(got).mean() > 0.5  # the comparison is not all NaN


@pytest.mark.parametrize("name", list(reference_flocks()))
def test_compiled_neighbours_and_stats_match_the_numpy_reference(name):
    from tests import gamma_reference as ref

    x, v = reference_flocks()[name]
    k = min(7, x.shape[-2] - 1)
    dist, idx = m.nearest_neighbours(x, k)
    rdist, ridx = ref.knn(x, k)
    np.testing.assert_allclose(dist, rdist, rtol=1e-14, atol=0)
    # Indices agree wherever the distance is not tied (ties: the lower index first).
    full = np.linalg.norm(x[..., :, None, :] - x[..., None, :, :], axis=-1)
    tied = (full[..., None, :] == dist[..., :, None]).sum(-1) > 1 + (dist == 0.0)  # self is at 0
    np.testing.assert_array_equal(idx[~tied], ridx[~tied])
    np.testing.assert_array_equal(m.sphere_centres(x), ref.sphere_mask(x))
    d = x - x.mean(axis=-2, keepdims=True)
    np.testing.assert_allclose(m.flock_radius(x), np.sqrt((d * d).sum(-1).max(-1)), rtol=1e-14)
    mv = ref.unit(v).mean(axis=-2)
    np.testing.assert_allclose(m.polarization(v), np.linalg.norm(mv, axis=-1), rtol=1e-14)


def test_parallel_and_serial_batches_are_bit_identical():
    from flock_env import _measure

    x, v = reference_flocks()["ball"]
    orders = np.arange(1, 9, dtype=np.int64)
    for border in (0, 1, 2):
        args = (x, v, orders, border, np.zeros(x.shape[:2]), 6, True, 3.27)
        grid = -1
        outs = []
        for run in (_measure._snapshot_serial, _measure._snapshot_parallel):
            res = (np.empty((9, 8)), np.empty((9, 8, 3)), np.empty((9, 100, 6)),
                   np.empty((9, 100, 6), np.int64), np.zeros((9, 100), np.int64),
                   np.zeros((9, 5)))  # fmt: skip
            run(*args, *res, grid)
            outs.append(res)
        for a, b in zip(*outs, strict=True):
            np.testing.assert_array_equal(a, b)


def test_snapshot_count_and_stats_match_plain_numpy():
    from flock_env import _measure

    x, v = reference_flocks()["ball"]
    R = 3.27
    _, _, dist, idx, count, stats = _measure.snapshot(
        x, v, np.zeros(0, np.int64), 0, None, 3, True, R
    )
    d = np.linalg.norm(x[:, :, None] - x[:, None], axis=-1)
    np.testing.assert_array_equal(count, (d < R).sum(-1) - 1)
    others = d + np.diag(np.full(100, np.inf))
    nn = np.sort(others, axis=-1)[..., :3]
    np.testing.assert_allclose(dist, nn, rtol=1e-14)
    np.testing.assert_array_equal(idx, np.argsort(others, axis=-1, kind="stable")[..., :3])
    np.testing.assert_allclose(stats[:, _measure.STAT_MIN_NN], nn[..., 0].min(-1), rtol=1e-14)
    np.testing.assert_allclose(stats[:, _measure.STAT_MEAN_NN], nn[..., 0].mean(-1), rtol=1e-13)
    np.testing.assert_allclose(
        stats[:, _measure.STAT_MEAN_SPEED], np.linalg.norm(v, axis=-1).mean(-1), rtol=1e-13
    )


def test_anisotropy_axis_gives_gamma_and_is_nan_where_m_is_irregular():
    rng = np.random.default_rng(20)
    x = uniform_ellipsoid(rng, (6, 80), (2.0, 1.0, 1.0))
    v = rng.normal(size=x.shape) + E_Y
    for n in (1, 4):
        w = m.anisotropy_axis(x, n)
        np.testing.assert_allclose(np.linalg.norm(w, axis=-1), 1.0, rtol=1e-14)
        vhat = m.unit(v.mean(axis=-2))
        np.testing.assert_allclose((w * vhat).sum(-1) ** 2, m.gamma(x, v, n), atol=1e-14)
    # Neighbours in the x-y plane only: W = +-e_z; isotropic M = I / 3: irregular.
    planar = pairs([E_X, E_X, E_Y, E_X, E_Y])
    np.testing.assert_allclose(np.abs(m.anisotropy_axis(planar)), E_Z, atol=1e-14)
    assert np.isnan(m.anisotropy_axis(pairs([E_X, E_X, E_Y, E_Y, E_Z, E_Z]))).all()


@pytest.mark.parametrize("seed", range(5))
def test_compiled_gamma_matches_the_reference_over_seeds(seed):
    from tests import gamma_reference as ref

    rng = np.random.default_rng(1000 + seed)
    x = uniform_ellipsoid(rng, (8, 100), rng.uniform(1.0, 4.0, size=3))
    v = rng.normal(size=x.shape) * 0.3 + rng.normal(size=(8, 1, 3))
    orders = [1, 2, 3, 5, 8, 13]
    for border in BORDERS:
        got, want = m.gamma(x, v, orders, border), ref.gamma(x, v, orders, border)
        np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("border", ["none", "sphere", "sphere_only", "hanisch"])
def test_grid_search_equals_all_pairs(border):
    # From GRID_FROM_N agents on the measurements search on flock_env._grid; the
    # results must be those of the all-pairs rows (same neighbours, same order).
    from flock_env import _measure

    rng = np.random.default_rng(21)
    x = uniform_ellipsoid(rng, (3, 450), (12.0, 8.0, 6.0))
    x[1, :5] = x[1, 5:10]  # coincident agents: ties at distance 0
    x[2, 0] = [400.0, 0.0, 0.0]  # an isolated agent stretches the grid
    v = rng.normal(size=x.shape) * 0.2 + E_X
    orders = np.array([1, 2, 6, 10], dtype=np.int64)
    code = _measure.BORDER_CODES[border]
    hull = np.full(x.shape[:2], 3.0)  # any fixed hull distances
    grid = _measure.snapshot(x, v, orders, code, hull, 6, True, 1.5, use_grid=1)
    pairs = _measure.snapshot(x, v, orders, code, hull, 6, True, 1.5, use_grid=0)
    for a, b in zip(grid, pairs, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.isfinite(grid[0]).sum() >= 6


# --------------------------------------------------------------------------- frame, fill, borders


def test_flock_frame_is_heading_side_up():
    rng = np.random.default_rng(21)
    v = rng.normal(size=(4, 30, 3)) + np.array([2.0, -1.0, 0.5])
    v[3] = np.array([0.0, 0.0, 3.0])  # a vertical heading: up is the lab x axis made orthogonal
    frame = m.flock_frame(v)
    assert frame.shape == (4, 3, 3)
    gram = frame @ frame.transpose(0, 2, 1)
    np.testing.assert_allclose(gram, np.broadcast_to(np.eye(3), (4, 3, 3)), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(frame), 1.0, atol=1e-14)  # right-handed
    vhat = v.mean(axis=1) / np.linalg.norm(v.mean(axis=1), axis=1, keepdims=True)
    np.testing.assert_allclose(frame[:, 0], vhat, atol=1e-14)
    # up lies in the plane of h and the lab z axis, on z's side (x for the vertical one).
    lab_up = np.array([E_Z, E_Z, E_Z, E_X])
    normal = np.cross(vhat, lab_up)
    np.testing.assert_allclose(np.einsum("ba,ba->b", frame[:, 2], normal), 0.0, atol=1e-14)
    assert np.all(np.einsum("ba,ba->b", frame[:, 2], lab_up) > 0)
    np.testing.assert_array_equal(m.flock_frame(np.zeros((5, 3)))[0], E_X)  # no mean velocity


def test_angular_map_is_the_direction_in_the_flock_frame():
    # A neighbour straight above (lab z) a flock heading along a horizontal
    # direction has latitude 90; one to its left (s = u x h) longitude 90.
    h = np.array([math.cos(0.7), math.sin(0.7), 0.0])
    side = np.cross(E_Z, h)
    x = pairs([E_Z, side])
    phi, alpha = m.angular_map(x, heading(x, h))
    np.testing.assert_allclose(phi[:2], [90.0, -90.0], atol=1e-12)
    np.testing.assert_allclose(np.abs(alpha[2:]), [90.0, 90.0], atol=1e-12)
    np.testing.assert_allclose(phi[2:], 0.0, atol=1e-12)


def test_fill_dropped_gives_isotropic_for_nan_only():
    g = np.array([[0.7, np.nan], [np.nan, 0.2]])
    np.testing.assert_array_equal(m.fill_dropped(g), [[0.7, m.ISOTROPIC], [m.ISOTROPIC, 0.2]])
    assert m.ISOTROPIC == 1.0 / 3.0
    assert not np.isnan(m.fill_dropped(g)).any() and np.isnan(g).sum() == 2  # input kept


@pytest.mark.parametrize("bad", ["convex", "", None, 3])
def test_check_border_names_the_bad_value_and_the_choices(bad):
    with pytest.raises(ValueError, match=r"unknown border method border=.*expected one of"):
        m.check_border(bad)
    assert [m.check_border(b) for b in m.BORDERS] == list(m.BORDERS)


def test_closed_form_axis_agrees_with_eigh_and_declines_near_equal_eigenvalues():
    from flock_env import _measure

    rng = np.random.default_rng(22)
    out = np.empty(3)
    used = 0
    for _ in range(300):
        u = rng.normal(size=(3, 3))
        a = u @ u.T
        a /= np.trace(a)  # M has trace 1
        lam, vec = np.linalg.eigh(a)
        ok = _measure._smallest_eigvec(a[0, 0], a[0, 1], a[0, 2], a[1, 1], a[1, 2], a[2, 2], out)
        if ok:  # only well-separated smallest eigenvalues, W as eigh's to rounding
            used += 1
            assert lam[1] - lam[0] > 0.999 * _measure.ANALYTIC_MIN_GAP
            assert abs(abs(out @ vec[:, 0]) - 1.0) < 1e-13
    assert used > 250
    # Two equal smallest eigenvalues (W undefined): left to eigh, which drops it.
    q = Rotation.from_rotvec([0.3, -0.2, 0.9]).as_matrix()
    a = q @ np.diag([0.25, 0.25, 0.5]) @ q.T
    assert not _measure._smallest_eigvec(a[0, 0], a[0, 1], a[0, 2], a[1, 1], a[1, 2], a[2, 2], out)


def test_a_read_only_state_is_measured_without_another_compiled_version() -> None:
    """Read-only inputs (the envs' positions) give the same values and no read-only version.

    numba types a read-only array as another type: without the copy in
    `_measure`'s wrappers, each first measurement of a read-only state compiled
    the whole measurement again (about 40 s on a cold cache).
    """
    from numba import types

    from flock_env import MetricParams, _kernels, _measure
    from flock_env.dynamics import initial_state, simulate

    p = MetricParams(n_agents=12)
    X0, V0 = initial_state(p, 2, np.random.default_rng(3))
    run = simulate(X0, V0, np.ones((2, 3)), p, 5)
    X, V = np.ascontiguousarray(run.X), np.ascontiguousarray(run.V)
    orders = np.array([1, 2], dtype=np.int64)
    want = _measure.snapshot(X, V, orders, n_keep=2, want_nn=True)
    Xr, Vr = X.copy(), V.copy()
    Xr.flags.writeable = False
    Vr.flags.writeable = False
    got = _measure.snapshot(Xr, Vr, orders, n_keep=2, want_nn=True)
    for a, b in zip(want, got, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(_measure.radius(Xr), _measure.radius(X))
    # The frame kernel's inputs too: read-only per-agent weights (which the checks
    # pass on without a copy; so are r0 and a plan) are copied.
    Jr = np.ones((2, 12, 3))
    Jr.flags.writeable = False
    moved = simulate(X0, V0, Jr, p, 5)
    np.testing.assert_array_equal(moved.X, run.X)
    drivers = (_kernels._run_serial, _kernels._run_by_flock, _kernels._run_by_agent)
    for fn in (_measure._snapshot_serial, _measure._radius_batch, *drivers):
        for sig in fn.signatures:
            assert all(a.mutable for a in sig if isinstance(a, types.Array)), sig
