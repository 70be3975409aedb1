"""flock_env.field and the field problem against independent references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import special

from flock_env.dynamics import initial_state
from flock_env.field import (
    N_COEFFS,
    constant_coefficients,
    field_weights,
    real_harmonics,
    run_field_observation,
    squash,
)
from flock_env.observation import run_observation
from flock_env.params import MetricParams
from optimizers.objective import FlockObjective
from optimizers.problems import PROBLEMS, FieldObjective, make_problem
from optimizers.problems.field import axisymmetric_part

TINY = {"n_agents": 12, "n_samples": 3}


def _scipy_real_harmonics(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Unit-mean-square real harmonics from scipy's complex ones (independent reference)."""
    cols = []
    for l in range(3):  # noqa: E741
        for m in range(-l, l + 1):
            y = special.sph_harm_y(l, abs(m), theta, phi)
            if m > 0:
                r = math.sqrt(2) * y.real
            elif m < 0:
                r = math.sqrt(2) * y.imag
            else:
                r = y.real
            cols.append(math.sqrt(4 * math.pi) * r)
    return np.stack(cols, axis=-1)


def test_harmonics_equal_scipys_up_to_the_sign_convention() -> None:
    rng = np.random.default_rng(0)
    d = rng.standard_normal((500, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    theta = np.arccos(d[:, 2])  # polar from z, the heading
    phi = np.arctan2(d[:, 1], d[:, 0])
    ours, ref = real_harmonics(d), _scipy_real_harmonics(theta, phi)
    for c in range(N_COEFFS):
        sign = np.sign(ours[:, c] @ ref[:, c])
        np.testing.assert_allclose(ours[:, c], sign * ref[:, c], atol=1e-12)


def test_harmonics_have_unit_mean_square_and_are_orthogonal() -> None:
    rng = np.random.default_rng(1)
    d = rng.standard_normal((400_000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    Y = real_harmonics(d)
    gram = Y.T @ Y / len(d)
    np.testing.assert_allclose(gram, np.eye(N_COEFFS), atol=0.02)


def test_squash_and_constant_coefficients_invert() -> None:
    J = np.array([0.255, 0.763, 0.98])
    a = constant_coefficients(J)
    assert a.shape == (N_COEFFS, 3) and not a[1:].any()
    np.testing.assert_allclose(squash(a[0]), J, rtol=1e-12)
    assert 0.001 <= squash(-50.0) < squash(0.0) == 0.5 < squash(50.0) <= 0.999
    with pytest.raises(ValueError, match="constant J"):
        constant_coefficients([0.5, 1.0, 0.5])


def test_field_weights_follow_the_polar_angle_from_the_heading() -> None:
    rng = np.random.default_rng(2)
    X = rng.standard_normal((1, 30, 3))
    h = np.array([0.6, 0.8, 0.0])  # horizontal heading
    V = np.tile(h, (1, 30, 1)) + 0.01 * rng.standard_normal((1, 30, 3))
    a = np.zeros((N_COEFFS, 3))
    a[0] = [0.1, -0.2, 0.3]
    a[2, 0] = 1.5  # Y_10 on cohesion: front agents weigh cohesion more
    J = field_weights(a, X, V)[0]
    heading = V[0].mean(axis=0) / np.linalg.norm(V[0].mean(axis=0))
    rel = X[0] - X[0].mean(axis=0)
    cos_t = rel @ heading / np.linalg.norm(rel, axis=1)
    expect = 0.001 + 0.998 / (1 + np.exp(-(0.1 + 1.5 * math.sqrt(3) * cos_t)))
    np.testing.assert_allclose(J[:, 0], expect, rtol=1e-10)
    np.testing.assert_allclose(J[:, 1:], squash(a[0, 1:]) * np.ones((30, 2)), rtol=1e-12)


def test_field_weights_are_invariant_under_a_rotation_about_the_lab_vertical() -> None:
    rng = np.random.default_rng(3)
    X = rng.standard_normal((2, 20, 3))
    V = rng.standard_normal((2, 20, 3)) + np.array([1.0, 0.3, 0.2])
    a = rng.uniform(-1, 1, (2, N_COEFFS, 3))
    c, s = math.cos(0.7), math.sin(0.7)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(field_weights(a, X @ R.T, V @ R.T), field_weights(a, X, V),
                               rtol=1e-10)  # fmt: skip


def test_a_constant_field_flies_like_the_constant_weights() -> None:
    p = MetricParams(**TINY)
    state = initial_state(p, 2, np.random.default_rng(4))
    J = np.array([0.255, 0.763, 0.98])
    ref = run_observation(p, np.tile(J, (2, 1)), 2, None, state=state)
    got = run_field_observation(p, constant_coefficients(J), state)
    np.testing.assert_allclose(got.gamma_t, ref.gamma_t, atol=1e-8)
    np.testing.assert_array_equal(got.collided, ref.collided)


def test_field_objective_box_and_constant_candidate() -> None:
    obj = make_problem("field-metric", 2, **TINY)
    assert isinstance(obj, FieldObjective) and obj.dim == 27
    # (9, 3) row-major: the first K entries are a_00,k.
    assert np.all(obj.upper[:3] == 4) and np.all(obj.upper[3:] == 2)
    np.testing.assert_array_equal(obj.lower, -obj.upper)
    J = np.array([0.255, 0.763, 0.98])
    flat = FlockObjective("Flock-Metric-v0", 2, **TINY)
    a = obj.evaluate(obj.constant(J)[None], [7, 8])[0]
    b = flat.evaluate(J[None], [7, 8])[0]
    np.testing.assert_allclose(a.gammas, b.gammas, atol=1e-8)
    assert a.feasible == b.feasible and obj.episodes == 2
    # The callable works on the field too (negative coefficients allowed).
    assert np.isfinite(obj(obj.lower))


def test_problems_registry() -> None:
    dims = {"metric": 3, "topological-cf": 4, "field-metric": 27, "field-metric-axi": 9,
            "peragent-metric": 36}  # fmt: skip
    for name, d in dims.items():
        assert make_problem(name, 2, **TINY).dim == d, name
        assert PROBLEMS[name].difficulty
    with pytest.raises(ValueError, match="unknown problem"):
        make_problem("nope")
    with pytest.raises(ValueError, match="shared-J"):
        FieldObjective("Flock-Metric-PerAgent-v0")


def test_a_constant_field_with_warmup_frames_flies_like_the_constant_weights() -> None:
    # Warm-up is simulated in intervals of sample_every frames (the field re-read at
    # each), 50 = 20 + 20 + 10 frames here; a constant field must not notice.
    p = MetricParams(warmup_frames=50, **TINY)
    state = initial_state(p, 2, np.random.default_rng(5))
    J = np.array([0.3, 0.7, 0.9])
    ref = run_observation(p, np.tile(J, (2, 1)), 2, None, state=state)
    got = run_field_observation(p, constant_coefficients(J), state)
    np.testing.assert_allclose(got.gamma_t, ref.gamma_t, atol=1e-8)
    np.testing.assert_allclose(got.X, ref.X, atol=1e-8)


def test_the_axisymmetric_part_does_not_depend_on_the_azimuth() -> None:
    # Rotating every direction about the heading (the polar axis z) changes phi
    # only: the weights of the axisymmetric part must not change, the full field's do.
    rng = np.random.default_rng(6)
    x = rng.uniform(-1, 1, N_COEFFS * 3)
    d = rng.standard_normal((200, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    c, s = math.cos(1.1), math.sin(1.1)
    rot = d @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    a_full, a_axi = x.reshape(N_COEFFS, 3), axisymmetric_part(x).reshape(N_COEFFS, 3)
    np.testing.assert_allclose(real_harmonics(rot) @ a_axi, real_harmonics(d) @ a_axi,
                               atol=1e-12)  # fmt: skip
    assert not np.allclose(real_harmonics(rot) @ a_full, real_harmonics(d) @ a_full)
    # It keeps the m = 0 rows (Y_00, Y_10, Y_20) as they were.
    np.testing.assert_array_equal(a_axi[[0, 2, 6]], a_full[[0, 2, 6]])


def test_axisymmetric_problem_is_the_full_field_with_m_nonzero_zero() -> None:
    axi = make_problem("field-metric-axi", 2, **TINY)
    full = make_problem("field-metric", 2, **TINY)
    assert axi.dim == 9 and axi.rows == (0, 2, 6)
    assert np.all(axi.upper[:3] == 4) and np.all(axi.upper[3:] == 2)
    rng = np.random.default_rng(7)
    x = axi.constant([0.255, 0.763, 0.98]) + rng.uniform(-0.5, 0.5, 9)
    a = axi.coefficients(x)[0]
    assert a.shape == (N_COEFFS, 3) and not a[[1, 3, 4, 5, 7, 8]].any()
    r_axi = axi.evaluate(x[None], [3, 4])[0]
    r_full = full.evaluate(a.reshape(1, -1), [3, 4])[0]
    np.testing.assert_array_equal(r_axi.gammas, r_full.gammas)
    np.testing.assert_array_equal(r_axi.collided, r_full.collided)
    with pytest.raises(ValueError, match="harmonics"):
        FieldObjective("Flock-Metric-v0", harmonics="odd")
    with pytest.raises(ValueError, match=r"shape \(n, 9\)"):
        axi.evaluate(np.zeros((1, 27)), [3])


def test_field_backend_keeps_the_final_state_only_when_asked() -> None:
    obj = make_problem("field-metric", 1, **TINY)
    x = obj.constant([0.3, 0.7, 0.9])[None]
    kept = obj.simulate(x, [5], keep_state=True)
    assert kept.X is not None and kept.X.shape == (1, TINY["n_agents"], 3)
    plain = obj.simulate(x, [5])
    assert plain.X is None and plain.V is None
    np.testing.assert_array_equal(plain.gamma, kept.gamma)
