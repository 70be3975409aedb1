"""Tests of flock_env.dynamics against the plain-numpy reference (tests/reference.py).

The reference is written from SPEC sections 2-3 independently of the package; here the
package's one-frame steps must agree with it to 1e-10, `simulate` must agree with the
steps, and the initial state must have the properties of SPEC section 4.
"""

from __future__ import annotations

import zlib

import numpy as np
import numpy.typing as npt
import pytest

from flock_env import dynamics
from flock_env.params import MetricParams, TopologicalParams
from tests.reference import reference_metric_step, reference_topological_step, unit

FloatArray = npt.NDArray[np.float64]
Params = MetricParams | TopologicalParams

ATOL = 1e-10
MODELS = ("metric", "topological", "topological_nearest")


# --------------------------------------------------------------------------- helpers


def _params(model: str, n_agents: int = 100, **kw: object) -> Params:
    if model == "metric":
        return MetricParams(n_agents=n_agents, **kw)
    nearest = model == "topological_nearest"
    return TopologicalParams(n_agents=n_agents, nearest_separation=nearest, **kw)


def _is_topo(params: Params) -> bool:
    return isinstance(params, TopologicalParams)


def _initial(
    params: Params, n_flocks: int, rng: np.random.Generator, heading: object = None
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    out = dynamics.initial_state(params, n_flocks, rng, heading=heading)
    if _is_topo(params):
        X, V, r0 = out
        return X, V, r0
    X, V = out
    return X, V, None


def _hand_made_state(
    params: Params, n_flocks: int, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """Positions uniform in a cube of volume N/rho, velocities in random directions."""
    N = params.n_agents
    side = (N / params.density) ** (1.0 / 3.0)
    X = rng.uniform(-side / 2, side / 2, size=(n_flocks, N, 3)) + rng.normal(size=(n_flocks, 1, 3))
    directions = unit(rng.normal(size=(n_flocks, N, 3)))
    speeds = rng.uniform(0.3, 1.7, size=(n_flocks, N, 1)) * params.speed / params.frame_rate
    V = directions * speeds
    r0 = None
    if _is_topo(params):
        r0 = rng.normal(params.R0, params.r0_std, size=(n_flocks, N))
    return X, V, r0


def _weights(rng: np.random.Generator, params: Params, B: int, per_agent: bool) -> FloatArray:
    K = params.n_weights
    shape = (B, params.n_agents, K) if per_agent else (B, K)
    return rng.uniform(0.0, 1.0, size=shape)


def _step(X: FloatArray, V: FloatArray, J: FloatArray, r0: FloatArray | None, params: Params):
    if _is_topo(params):
        return dynamics.topological_step(X, V, J, r0, params)
    return dynamics.metric_step(X, V, J, params)


def _ref_step(X: FloatArray, V: FloatArray, J: FloatArray, r0: FloatArray | None, params: Params):
    if _is_topo(params):
        return reference_topological_step(X, V, J, r0, params)
    return reference_metric_step(X, V, J, params)


def _dist(X: FloatArray) -> FloatArray:
    """Pair distances (B, N, N) with +inf on the diagonal."""
    d = np.linalg.norm(X[:, :, None, :] - X[:, None, :, :], axis=-1)
    idx = np.arange(X.shape[1])
    d[:, idx, idx] = np.inf
    return d


def _min_nn(X: FloatArray) -> FloatArray:
    return _dist(X).min(axis=(1, 2))


def _radius(X: FloatArray) -> FloatArray:
    return np.linalg.norm(X - X.mean(axis=1, keepdims=True), axis=-1).max(axis=1)


def _assert_close(a: FloatArray, b: FloatArray, what: str, atol: float = ATOL) -> None:
    np.testing.assert_allclose(a, b, rtol=0.0, atol=atol, err_msg=what)


# ------------------------------------------------- the reference against a plain loop


def _loop_metric(X, V, J, p):  # one flock, (N, 3); J (N, 3). A literal reading of SPEC 2.
    N = len(X)
    Xn, Vn = np.zeros_like(X), np.zeros_like(V)
    for i in range(N):
        nb = [j for j in range(N) if np.linalg.norm(X[j] - X[i]) < p.R]
        v_c = unit(np.mean([X[j] for j in nb], axis=0) - X[i])
        v_a = unit(np.sum([V[j] for j in nb], axis=0))
        others = sorted((np.linalg.norm(X[j] - X[i]), j) for j in range(N) if j != i)
        r1, j1 = others[0]
        v_s = -unit(X[j1] - X[i]) if r1 < p.R0 else np.zeros(3)
        b = J[i, 0] * v_c + J[i, 1] * v_a + J[i, 2] * v_s
        e = unit(unit(b) + p.eta * unit(V[i]))
        Vn[i] = np.mean([np.linalg.norm(V[j]) for j in nb]) * e
        Xn[i] = X[i] + Vn[i]
    return Xn, Vn


def _loop_topo(X, V, J, r0, p):  # one flock; a literal reading of SPEC 3.
    N = len(X)
    Xn, Vn = np.zeros_like(X), np.zeros_like(V)
    for i in range(N):
        others = sorted((np.linalg.norm(X[j] - X[i]), j) for j in range(N) if j != i)
        T = others[: p.n_c]
        v_tc = unit(np.mean([X[j] for _, j in T], axis=0) - X[i])
        v_ta = unit(np.sum([V[j] for _, j in T], axis=0))

        def term(r: float, j: int, i: int = i) -> FloatArray:  # the weighted term
            if p.separation == "raw":
                return X[j] - X[i]
            if r == 0.0:
                return np.zeros(3)
            return (X[j] - X[i]) / (r if p.separation == "unit" else r * r)

        push, speeds = np.zeros(3), []
        for n, (r, j) in enumerate(T, start=1):
            if r < abs(r0[i]) * n ** (1.0 / 3.0):
                push += term(r, j)
                speeds.append(np.linalg.norm(V[j]))
        if p.speed_rule == "all_nc":
            speeds = [np.linalg.norm(V[j]) for _, j in T]
        if p.nearest_separation and T[0][0] < p.R0:
            push += term(*T[0])
        v_ms = -unit(push)
        v_gc = unit(X.mean(axis=0) - X[i])
        b = J[i, 0] * v_tc + J[i, 1] * v_ta + J[i, 2] * v_ms + J[i, 3] * v_gc
        e = unit(unit(b) + p.eta * unit(V[i]))
        speed = np.mean(speeds) if speeds else np.linalg.norm(V[i])
        Vn[i] = speed * e
        Xn[i] = X[i] + Vn[i]
    return Xn, Vn


#: Every combination of the topological switches (SPEC section 3, docs/MODEL.md).
SWITCHES = [
    {"speed_rule": s, "separation": w, "nearest_separation": n}
    for s in ("inside_Rn", "all_nc")
    for w in ("raw", "unit", "inverse_distance")
    for n in (False, True)
]
SWITCH_IDS = [
    f"{d['speed_rule']}-{d['separation']}-{'near' if d['nearest_separation'] else 'plain'}"
    for d in SWITCHES
]


@pytest.mark.parametrize("switches", SWITCHES, ids=SWITCH_IDS)
def test_reference_switches_match_literal_loop(switches: dict[str, object]) -> None:
    """The reference's speed and separation switches agree with a per-agent loop."""
    rng = np.random.default_rng(zlib.crc32(repr(switches).encode()))
    p = TopologicalParams(n_agents=14, r0_std=0.4, **switches)
    X, V, r0 = _hand_made_state(p, 2, rng)
    X[0, 3] = X[0, 2]  # a coincident pair: no direction, no separation term
    J = _weights(rng, p, 2, per_agent=True)
    Xr, Vr = reference_topological_step(X, V, J, r0, p)
    for b in range(2):
        Xl, Vl = _loop_topo(X[b], V[b], J[b], r0[b], p)
        _assert_close(Xr[b], Xl, "X", atol=1e-13)
        _assert_close(Vr[b], Vl, "V", atol=1e-13)


@pytest.mark.parametrize("switches", SWITCHES, ids=SWITCH_IDS)
@pytest.mark.parametrize("r0_std", [1.0, 0.0])
def test_topological_switches_match_reference(switches: dict[str, object], r0_std: float) -> None:
    """Every switch combination: several frames of the kernel agree with the reference."""
    seed = zlib.crc32(f"{switches}-{r0_std}".encode())
    rng = np.random.default_rng(seed)
    N = int(rng.integers(40, 101))
    p = TopologicalParams(n_agents=N, r0_std=r0_std, **switches)
    B = 3
    if seed % 2:
        X, V, r0 = _initial(p, B, rng)
    else:
        X, V, r0 = _hand_made_state(p, B, rng)
    X[1, 5] = X[1, 4]  # coincident agents
    _check_interactions_are_exercised(X, r0, p)
    J = _weights(rng, p, B, per_agent=bool(seed % 3))
    for frame in range(4):
        X_pkg, V_pkg = _step(X, V, J, r0, p)
        X_ref, V_ref = _ref_step(X, V, J, r0, p)
        assert np.isfinite(X_pkg).all() and np.isfinite(V_pkg).all()
        _assert_close(V_pkg, V_ref, f"V after frame {frame}")
        _assert_close(X_pkg, X_ref, f"X after frame {frame}")
        X, V = X_pkg, V_pkg


@pytest.mark.parametrize("n_c", [1, 3, 6, 7, 12])
def test_topological_any_n_c_matches_reference(n_c: int) -> None:
    """The unrolled (n_c = 6) and the generic neighbour selection, with ties."""
    rng = np.random.default_rng(100 + n_c)
    p = TopologicalParams(n_agents=45, n_c=n_c, r0_std=0.5, separation="unit")
    X, V, r0 = _hand_made_state(p, 3, rng)
    X[0, 7] = X[0, 3]
    X[2, 10:13] = X[2, 20]  # three agents coincident with a fourth
    J = _weights(rng, p, 3, per_agent=False)
    for frame in range(3):
        X_pkg, V_pkg = _step(X, V, J, r0, p)
        X_ref, V_ref = _ref_step(X, V, J, r0, p)
        _assert_close(V_pkg, V_ref, f"V after frame {frame}")
        _assert_close(X_pkg, X_ref, f"X after frame {frame}")
        X, V = X_pkg, V_pkg


def test_collision_free_reading_reaches_the_kernel() -> None:
    """reading="collision-free" gives the kernel all_nc + inverse_distance (not faithful)."""
    rng = np.random.default_rng(17)
    p = TopologicalParams(n_agents=60, reading="collision-free", r0_std=0.5)
    X, V, r0 = _hand_made_state(p, 2, rng)
    J = _weights(rng, p, 2, per_agent=False)
    _, V_pkg = _step(X, V, J, r0, p)
    _, V_ref = _ref_step(X, V, J, r0, p)
    _assert_close(V_pkg, V_ref, "collision-free V")
    _, V_faithful = _ref_step(X, V, J, r0, p.replace(reading="faithful", r0_std=0.5))
    assert np.abs(V_faithful - V_pkg).max() > 1e-6


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("seed", [0, 1])
def test_reference_matches_literal_loop(model: str, seed: int) -> None:
    """The vectorised reference itself agrees with a per-agent loop (small N)."""
    rng = np.random.default_rng(seed)
    p = _params(model, n_agents=12)
    X, V, r0 = _hand_made_state(p, 2, rng)
    J = _weights(rng, p, 2, per_agent=True)
    Xr, Vr = _ref_step(X, V, J, r0, p)
    for b in range(2):
        if _is_topo(p):
            Xl, Vl = _loop_topo(X[b], V[b], J[b], r0[b], p)
        else:
            Xl, Vl = _loop_metric(X[b], V[b], J[b], p)
        _assert_close(Xr[b], Xl, "X", atol=1e-13)
        _assert_close(Vr[b], Vl, "V", atol=1e-13)


# ------------------------------------------------------ one frame against the reference


def _check_interactions_are_exercised(X: FloatArray, r0: FloatArray | None, p: Params) -> None:
    """Guard: the state has agents both inside and outside each separation range."""
    d = np.sort(_dist(X), axis=-1)
    if _is_topo(p):
        n = np.arange(1, p.n_c + 1) ** (1.0 / 3.0)
        inside = d[..., : p.n_c] < np.abs(r0)[..., None] * n
        share = inside.any(axis=-1).mean()
    else:
        share = (d[..., 0] < p.R0).mean()
    assert 0.02 < share < 0.98, f"separation active for a share {share:.2f} of agents"


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("source", ["initial_state", "hand_made"])
@pytest.mark.parametrize("per_agent", [False, True], ids=["J_shared", "J_per_agent"])
def test_step_matches_reference(model: str, source: str, per_agent: bool) -> None:
    """Each of several frames, computed from the same input, agrees to 1e-10."""
    seed = zlib.crc32(f"{model}-{source}-{per_agent}".encode())
    rng = np.random.default_rng(seed)
    N = int(rng.integers(50, 101))
    p = _params(model, n_agents=N)
    B = 3
    if source == "initial_state":
        X, V, r0 = _initial(p, B, rng)
    else:
        X, V, r0 = _hand_made_state(p, B, rng)
    _check_interactions_are_exercised(X, r0, p)
    J = _weights(rng, p, B, per_agent)
    for frame in range(6):
        X_pkg, V_pkg = _step(X, V, J, r0, p)
        X_ref, V_ref = _ref_step(X, V, J, r0, p)
        assert X_pkg.shape == X.shape and V_pkg.shape == V.shape
        _assert_close(V_pkg, V_ref, f"V after frame {frame}")
        _assert_close(X_pkg, X_ref, f"X after frame {frame}")
        X, V = X_pkg, V_pkg


@pytest.mark.parametrize("model", MODELS)
def test_step_matches_reference_dense_and_tight_r0(model: str) -> None:
    """A denser flock, and for the topological model a small r0 spread (other regime)."""
    rng = np.random.default_rng(7)
    kw = {"density": 1.0} if model == "metric" else {"density": 1.5, "r0_std": 0.3}
    p = _params(model, n_agents=80, **kw)
    X, V, r0 = _hand_made_state(p, 3, rng)
    J = _weights(rng, p, 3, per_agent=False)
    for frame in range(4):
        X_pkg, V_pkg = _step(X, V, J, r0, p)
        X_ref, V_ref = _ref_step(X, V, J, r0, p)
        _assert_close(V_pkg, V_ref, f"V after frame {frame}")
        _assert_close(X_pkg, X_ref, f"X after frame {frame}")
        X, V = X_pkg, V_pkg


@pytest.mark.parametrize("model", MODELS)
def test_step_does_not_modify_inputs(model: str) -> None:
    rng = np.random.default_rng(3)
    p = _params(model, n_agents=30)
    X, V, r0 = _hand_made_state(p, 2, rng)
    J = _weights(rng, p, 2, per_agent=False)
    copies = [a.copy() for a in (X, V, J)] + ([r0.copy()] if r0 is not None else [])
    _step(X, V, J, r0, p)
    for a, c in zip((X, V, J, r0), copies, strict=False):
        assert np.array_equal(a, c)


def test_strict_comparisons_at_the_radii() -> None:
    """An agent exactly at R (metric), R0 (metric separation) or R_1 = |r0| is outside."""
    p = MetricParams(n_agents=4)
    X = np.zeros((1, 4, 3))
    X[0, 1] = (p.R, 0.0, 0.0)  # exactly at R from agent 0: not in N_0
    X[0, 2] = (0.0, p.R0, 0.0)  # exactly at R0 from agent 0: no separation
    X[0, 3] = (0.0, 0.0, -10 * p.R)  # far away
    V = np.array([[[0.05, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.04], [0.03, 0.0, 0.03]]])
    J = np.array([[0.4, 0.7, 0.9]])
    X_pkg, V_pkg = dynamics.metric_step(X, V, J, p)
    X_ref, V_ref = reference_metric_step(X, V, J, p)
    _assert_close(V_pkg, V_ref, "metric V")
    _assert_close(X_pkg, X_ref, "metric X")

    tp = TopologicalParams(n_agents=4, n_c=2)
    r0 = np.array([[0.5, 0.8, 0.8, 0.8]])
    Xt = np.zeros((1, 4, 3))
    Xt[0, 1] = (0.5, 0.0, 0.0)  # exactly at R_1 = |r0_0| from agent 0: outside
    Xt[0, 2] = (0.0, 3.0, 0.0)
    Xt[0, 3] = (0.0, 0.0, 4.0)
    Jt = np.array([[0.3, 0.5, 0.9, 0.2]])
    X_pkg, V_pkg = dynamics.topological_step(Xt, V, Jt, r0, tp)
    X_ref, V_ref = reference_topological_step(Xt, V, Jt, r0, tp)
    _assert_close(V_pkg, V_ref, "topological V")
    _assert_close(X_pkg, X_ref, "topological X")
    # Agent 0 has no neighbour strictly inside R_n, so it keeps its own speed.
    assert np.linalg.norm(V_pkg[0, 0]) == pytest.approx(np.linalg.norm(V[0, 0]), abs=1e-15)


@pytest.mark.parametrize("search", ["pairs", "grid"])
def test_ties_go_to_the_lower_index(search: str) -> None:
    """Equidistant neighbours: j1 and T_i take the lower indices (stable sort), on
    both neighbour searches (the grid's candidates are labelled, not in index order)."""
    X = np.zeros((1, 8, 3))
    X[0, 1:5] = [(0.5, 0, 0), (0, 0.5, 0), (-0.5, 0, 0), (0, 0, 0.5)]  # all at 0.5 from 0
    X[0, 5:] = [(20.0, 0, 0), (0, 20.0, 0), (0, 0, 20.0)]
    rng = np.random.default_rng(2)
    V = unit(rng.normal(size=(1, 8, 3))) * rng.uniform(0.03, 0.07, size=(1, 8, 1))
    p = MetricParams(n_agents=8)
    J = np.array([[0.0, 0.0, 1.0]])  # separation only: e_0 depends on which j1 is chosen
    V_pkg = dynamics.simulate(X, V, J, p, 1, search=search).V
    _, V_ref = reference_metric_step(X, V, J, p)
    _assert_close(V_pkg, V_ref, "metric, tie for j1")

    tp = TopologicalParams(n_agents=8, n_c=2)
    r0 = np.full((1, 8), 0.1)
    Jt = np.array([[0.0, 1.0, 0.0, 0.0]])  # alignment only: e_0 depends on T_0
    V_pkg = dynamics.simulate(X, V, Jt, tp, 1, r0, search=search).V
    _, V_ref = reference_topological_step(X, V, Jt, r0, tp)
    _assert_close(V_pkg, V_ref, "topological, tie for T_i")


# ------------------------------------------------------------------------ initial state


@pytest.mark.parametrize("model", ["metric", "topological"])
def test_initial_state_properties(model: str) -> None:
    p = _params(model)
    B = 20
    X, V, r0 = _initial(p, B, np.random.default_rng(11))
    N = p.n_agents
    assert X.shape == (B, N, 3) and V.shape == (B, N, 3)
    assert X.dtype == np.float64 and V.dtype == np.float64
    assert np.isfinite(X).all() and np.isfinite(V).all()

    # Inside the ball of volume N / rho (SPEC 4).
    assert p.ball_radius == pytest.approx((3 * N / (4 * np.pi * p.density)) ** (1 / 3))
    centre = _ball_centre(X)
    dist = np.linalg.norm(X - centre, axis=-1)
    assert dist.max() <= p.ball_radius * (1 + 1e-12)
    # ... and filling it (uniform in the ball: (|x|/R)^3 ~ U(0, 1), mean 1/2).
    assert np.mean((dist / p.ball_radius) ** 3) == pytest.approx(0.5, abs=0.05)
    # No pair closer than the wing span.
    assert _min_nn(X).min() >= p.wing_span

    # Speeds > 0, mean ~ V'/FR, spread ~ the SPEC's sd (in m per frame).
    speeds = np.linalg.norm(V, axis=-1)
    assert (speeds > 0).all()
    assert speeds.mean() == pytest.approx(p.speed / p.frame_rate, rel=0.03)
    assert speeds.std() == pytest.approx(p.initial_speed_sd / p.frame_rate, rel=0.15)

    # One common heading per flock when heading_noise = 0.
    assert p.heading_noise == 0.0
    u = unit(V)
    _assert_close(u, np.broadcast_to(u[:, :1, :], u.shape), "all headings parallel", 1e-12)
    # Headings differ between flocks (uniform on the sphere): not all the same.
    assert np.linalg.norm(u[:, 0, :].mean(axis=0)) < 0.6

    if _is_topo(p):
        assert r0 is not None and r0.shape == (B, N) and r0.dtype == np.float64
        assert r0.mean() == pytest.approx(p.R0, abs=0.1)
        assert r0.std() == pytest.approx(p.r0_std, rel=0.1)


@pytest.mark.parametrize("model", ["metric", "topological"])
def test_initial_spacing_uniform_has_close_pairs(model: str) -> None:
    """initial_spacing="uniform": plain uniform in the ball, so close pairs occur.

    At N = 100 the expected number of pairs closer than WS is about
    4950 x (4/3) pi WS^3 / (N / rho): 1.7 (metric), 7.2 (topological), so most
    flocks have one; with the hard core none has.
    """
    B = 40
    uniform = _params(model, initial_spacing="uniform")
    hard = _params(model)
    Xu, Vu, _ = _initial(uniform, B, np.random.default_rng(12))
    Xh, _, _ = _initial(hard, B, np.random.default_rng(12))
    close = _min_nn(Xu) < uniform.wing_span
    assert 0.5 < close.mean() <= 1.0
    assert (_min_nn(Xh) >= hard.wing_span).all()
    # Still uniform in the ball of volume N / rho, and the speeds as before.
    dist = np.linalg.norm(Xu, axis=-1)
    assert dist.max() <= uniform.ball_radius * (1 + 1e-12)
    assert np.mean((dist / uniform.ball_radius) ** 3) == pytest.approx(0.5, abs=0.05)
    speeds = np.linalg.norm(Vu, axis=-1)
    assert speeds.mean() == pytest.approx(uniform.speed / uniform.frame_rate, rel=0.03)


def test_initial_spacing_uniform_share_below_body_length() -> None:
    """Metric, N = 100: about 1 - exp(-4950 (4/3) pi BL^3 rho / N) = 19% of flocks
    start with a pair closer than BL (a little less, for the border)."""
    p = MetricParams(initial_spacing="uniform")
    X, _ = dynamics.initial_state(p, 300, np.random.default_rng(5))
    share = (_min_nn(X) < p.body_length).mean()
    expected = 1 - np.exp(-4950 * 4 / 3 * np.pi * p.body_length**3 * p.density / p.n_agents)
    assert 0.5 * expected < share < expected + 0.06


@pytest.mark.parametrize("spacing", ["hard-core", "uniform"])
def test_initial_spacing_keeps_the_draw_order(spacing: str) -> None:
    """Flock 0 of a batch equals a flock drawn alone, for both spacings; the paper
    reading's preset reaches initial_state."""
    p = MetricParams(n_agents=50, initial_spacing=spacing)
    a = dynamics.initial_state(p, 3, np.random.default_rng(8))
    rng = np.random.default_rng(8)
    one = dynamics.initial_state(p, 1, rng)
    two = dynamics.initial_state(p, 1, rng)
    for x, y, z in zip(a, one, two, strict=True):
        assert np.array_equal(x[:1], y) and np.array_equal(x[1:2], z)
    paper = MetricParams(n_agents=50, reading="paper")
    b = dynamics.initial_state(paper, 3, np.random.default_rng(8))
    c = dynamics.initial_state(p.replace(initial_spacing="uniform"), 3, np.random.default_rng(8))
    for x, y in zip(b, c, strict=True):
        assert np.array_equal(x, y)


def _ball_centre(X: FloatArray) -> FloatArray:
    """The centre of the initial ball: the origin (see dynamics.initial_state)."""
    return np.zeros((X.shape[0], 1, 3))


@pytest.mark.parametrize("model", ["metric", "topological"])
def test_initial_state_heading(model: str) -> None:
    p = _params(model, n_agents=40)
    # One heading (3,), not normalised: it is normalised internally.
    _, V, _ = _initial(p, 3, np.random.default_rng(0), heading=np.array([0.0, 2.0, 0.0]))
    _assert_close(unit(V), np.broadcast_to([0.0, 1.0, 0.0], V.shape), "heading (3,)", 1e-12)
    # One heading per flock, (B, 3).
    h = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -3.0], [1.0, 1.0, 1.0]])
    _, V, _ = _initial(p, 3, np.random.default_rng(0), heading=h)
    expected = np.broadcast_to(unit(h)[:, None, :], V.shape)
    _assert_close(unit(V), expected, "heading (B, 3)", 1e-12)
    # heading_noise > 0 scatters the agents about the common heading.
    pn = p.replace(heading_noise=0.1)
    _, V, _ = _initial(pn, 3, np.random.default_rng(0), heading=h)
    cosines = np.einsum("bik,bk->bi", unit(V), unit(h))
    assert cosines.min() < 1 - 1e-6
    assert cosines.mean() > np.cos(0.3)


@pytest.mark.parametrize("model", ["metric", "topological"])
def test_initial_state_is_reproducible_and_flock_by_flock(model: str) -> None:
    p = _params(model, n_agents=60)
    a = dynamics.initial_state(p, 4, np.random.default_rng(42))
    b = dynamics.initial_state(p, 4, np.random.default_rng(42))
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)
    # Flock 0 of a batch equals a single flock drawn from the same generator state.
    one = dynamics.initial_state(p, 1, np.random.default_rng(42))
    for x, y in zip(a, one, strict=True):
        assert np.array_equal(x[:1], y)
    # Flock 1 of the batch is what the generator gives next.
    rng = np.random.default_rng(42)
    dynamics.initial_state(p, 1, rng)
    second = dynamics.initial_state(p, 1, rng)
    for x, y in zip(a, second, strict=True):
        assert np.array_equal(x[1:2], y)
    c = dynamics.initial_state(p, 4, np.random.default_rng(43))
    assert not np.array_equal(a[0], c[0])


# ------------------------------------------------------------------------------ simulate


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("per_agent", [False, True], ids=["J_shared", "J_per_agent"])
def test_simulate_equals_repeated_steps(model: str, per_agent: bool) -> None:
    rng = np.random.default_rng(5)
    p = _params(model, n_agents=60)
    B, n_frames = 3, 12
    X0, V0, r0 = _initial(p, B, rng)
    J = _weights(rng, p, B, per_agent)
    run = dynamics.simulate(X0, V0, J, p, n_frames, r0=r0)
    assert run.X.shape == (B, p.n_agents, 3) and run.V.shape == (B, p.n_agents, 3)
    assert run.min_nn.shape == (B, n_frames) and run.radius.shape == (B, n_frames)
    X, V = X0, V0
    min_nn = np.empty((B, n_frames))
    radius = np.empty((B, n_frames))
    for k in range(n_frames):
        X, V = _step(X, V, J, r0, p)
        min_nn[:, k] = _min_nn(X)
        radius[:, k] = _radius(X)
    _assert_close(run.X, X, "final X")
    _assert_close(run.V, V, "final V")
    _assert_close(run.min_nn, min_nn, "min_nn per frame")
    _assert_close(run.radius, radius, "radius per frame")
    # The inputs are not modified.
    X1, V1, _ = _initial(p, B, np.random.default_rng(5))
    assert np.array_equal(X0, X1) and np.array_equal(V0, V1)


@pytest.mark.parametrize("model", MODELS)
def test_simulate_is_bit_reproducible(model: str) -> None:
    p = _params(model, n_agents=50)
    runs = []
    for _ in range(2):
        rng = np.random.default_rng(9)
        X, V, r0 = _initial(p, 3, rng)
        J = _weights(rng, p, 3, per_agent=False)
        runs.append(dynamics.simulate(X, V, J, p, 30, r0=r0))
    for field in ("X", "V", "min_nn", "radius"):
        assert np.array_equal(getattr(runs[0], field), getattr(runs[1], field)), field


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("per_agent", [False, True], ids=["J_shared", "J_per_agent"])
def test_batch_independence(model: str, per_agent: bool) -> None:
    """Flock b of a batch evolves exactly as the same flock alone (B = 1)."""
    rng = np.random.default_rng(21)
    p = _params(model, n_agents=50)
    B = 3
    X, V, r0 = _hand_made_state(p, B, rng)
    J = _weights(rng, p, B, per_agent)
    run = dynamics.simulate(X, V, J, p, 25, r0=r0)
    Xs, Vs = _step(X, V, J, r0, p)
    for b in range(B):
        sl = slice(b, b + 1)
        r0_b = None if r0 is None else r0[sl]
        alone = dynamics.simulate(X[sl], V[sl], J[sl], p, 25, r0=r0_b)
        for field in ("X", "V", "min_nn", "radius"):
            _assert_close(getattr(run, field)[sl], getattr(alone, field), field, atol=1e-12)
        Xa, Va = _step(X[sl], V[sl], J[sl], r0_b, p)
        _assert_close(Xs[sl], Xa, "step X", atol=1e-12)
        _assert_close(Vs[sl], Va, "step V", atol=1e-12)


# ------------------------------------------------------------------------ degenerate input


def _degenerate(case: str, model: str):
    rng = np.random.default_rng(zlib.crc32(f"{case}-{model}".encode()))
    N = 2 if case == "two_agents" else 30
    kw = {"n_c": 1} if (case == "two_agents" and model != "metric") else {}
    p = _params(model, n_agents=N, **kw)
    X, V, r0 = _hand_made_state(p, 2, rng)
    J = _weights(rng, p, 2, per_agent=False)
    if case == "coincident":
        X[:, 1] = X[:, 0]  # agents 0 and 1 at the same point, different velocities
    elif case == "isolated":
        X[:, 0] = X[:, 1:].mean(axis=1) + np.array([1e3, -2e3, 5e2])
    elif case == "J_zero":
        J[:] = 0.0
    elif case == "zero_velocity":
        V[:, 0] = 0.0
    elif case == "two_agents":
        X[:, 1] = X[:, 0] + np.array([0.3, 0.1, -0.2])  # inside R0 and inside |r0| often
    return p, X, V, J, r0


DEGENERATE = ("coincident", "isolated", "J_zero", "zero_velocity", "two_agents")


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("case", DEGENERATE)
def test_degenerate_inputs_are_finite(model: str, case: str) -> None:
    p, X, V, J, r0 = _degenerate(case, model)
    X1, V1 = _step(X, V, J, r0, p)
    assert np.isfinite(X1).all() and np.isfinite(V1).all()
    X_ref, V_ref = _ref_step(X, V, J, r0, p)
    _assert_close(V1, V_ref, f"{case}: V")
    _assert_close(X1, X_ref, f"{case}: X")
    run = dynamics.simulate(X, V, J, p, 20, r0=r0)
    for field in ("X", "V", "min_nn", "radius"):
        assert np.isfinite(getattr(run, field)).all(), field


def test_degenerate_cases_behave_as_spec() -> None:
    """A few exact consequences of SPEC 2 on the degenerate states."""
    p, X, V, J, _ = _degenerate("J_zero", "metric")
    _, V1 = dynamics.metric_step(X, V, J, p)
    # b = 0 -> e = unit(V_i): every agent keeps its heading.
    _assert_close(unit(V1), unit(V), "J = 0 keeps the headings", 1e-12)

    p, X, V, J, _ = _degenerate("isolated", "metric")
    _, V1 = dynamics.metric_step(X, V, J, p)
    # An agent alone in its R-ball: N_i = {i}, v_C = v_S = 0, v_A = unit(V_i).
    _assert_close(V1[:, 0], V[:, 0], "isolated agent flies straight on", 1e-12)


# ------------------------------------------------------------------------------ bad input


@pytest.mark.parametrize("model", ["metric", "topological"])
def test_wrong_J_shape_raises(model: str) -> None:
    p = _params(model, n_agents=20)
    X, V, r0 = _hand_made_state(p, 2, np.random.default_rng(0))
    K = p.n_weights
    bad_shapes = [(2, K + 1), (2, K - 1), (3, K), (2, 21, K), (2, 20, K + 1), (2, 20, K, 1)]
    for shape in bad_shapes:
        J = np.full(shape, 0.5)
        with pytest.raises(ValueError):
            _step(X, V, J, r0, p)
        with pytest.raises(ValueError):
            dynamics.simulate(X, V, J, p, 2, r0=r0)


def test_other_bad_input_raises() -> None:
    tp = TopologicalParams(n_agents=20)
    X, V, r0 = _hand_made_state(tp, 2, np.random.default_rng(0))
    J = np.full((2, 4), 0.5)
    with pytest.raises(ValueError):
        dynamics.simulate(X, V, J, tp, 2)  # the topological model needs r0
    with pytest.raises(ValueError):
        dynamics.topological_step(X, V, J, r0[:, :-1], tp)  # r0 of the wrong shape
    with pytest.raises(ValueError):
        dynamics.topological_step(X, V[:, :-1], J, r0, tp)  # X and V disagree
