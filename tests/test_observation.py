"""The observation driver: events, their frames, gamma samples and reproducibility."""

from __future__ import annotations

import numpy as np
import pytest

from flock_env import MetricParams, TopologicalParams, measures
from flock_env.dynamics import initial_state, simulate
from flock_env.observation import advance_interval, run_observation

SHORT = {"n_samples": 4, "sample_every": 5}


def test_interval_events_match_a_frame_by_frame_recomputation() -> None:
    # Crowded weights collide quickly; recompute every frame with numpy measures.
    p = MetricParams(n_agents=40, **SHORT)
    X, V = initial_state(p, 3, np.random.default_rng(3))
    J = np.tile([1.0, 0.0, 0.0], (3, 1))
    iv = advance_interval(X, V, J, p, n_frames=60, n_max=3)
    x, v = X, V
    dmin, rad = [], []
    for _ in range(60):
        run = simulate(x, v, J, p, 1)
        x, v = run.X, run.V
        dmin.append(measures.min_nn_distance(x))
        rad.append(measures.flock_radius(x))
    dmin_a, rad_a = np.array(dmin).T, np.array(rad).T  # (B, frames)
    np.testing.assert_allclose(iv.min_nn, dmin_a.min(axis=1), rtol=1e-12)
    np.testing.assert_allclose(iv.radius, rad_a.max(axis=1), rtol=1e-12)
    coll = dmin_a < p.body_length
    expected = np.where(coll.any(axis=1), np.argmax(coll, axis=1) + 1, -1)
    np.testing.assert_array_equal(iv.collision_frame, expected)
    np.testing.assert_array_equal(iv.collided, coll.any(axis=1))
    np.testing.assert_allclose(iv.gamma, measures.gamma_profile(x, v, n_max=3), rtol=1e-12)


def test_breakup_is_flagged_with_a_small_radius() -> None:
    p = MetricParams(n_agents=30, breakup_radius=3.0, **SHORT)
    obs = run_observation(p, (0.0, 0.0, 1.0), 2, 0, n_max=2)
    # The initial ball of 30 agents has radius ~3.8 m > 3 m: broken up at frame 1.
    assert p.ball_radius > 3.0
    np.testing.assert_array_equal(obs.breakup_frame, [1, 1])
    assert obs.broke_up.all()


def test_observation_shapes_and_sample_count() -> None:
    p = MetricParams(n_agents=30, **SHORT)
    obs = run_observation(p, (0.2, 0.9, 1.0), 3, 1, n_max=4)
    assert obs.gamma_t.shape == (3, 4, 4)
    assert obs.gamma.shape == (3, 4)
    np.testing.assert_allclose(obs.gamma, np.nanmean(obs.gamma_t, axis=1))
    assert obs.X.shape == (3, 30, 3)
    assert np.all((obs.collision_frame == -1) | (obs.collision_frame >= 1))
    assert np.all(obs.collision_frame <= p.frames_per_observation)


def test_same_seed_bit_identical_and_given_state_equivalent() -> None:
    p = TopologicalParams(n_agents=30, r0_std=0.3, **SHORT)
    a = run_observation(p, (0.2, 0.9, 0.5, 0.3), 2, 7, n_max=3)
    b = run_observation(p, (0.2, 0.9, 0.5, 0.3), 2, 7, n_max=3)
    state = initial_state(p, 2, np.random.default_rng(7))
    c = run_observation(p, (0.2, 0.9, 0.5, 0.3), 2, None, n_max=3, state=state)
    for other in (b, c):
        np.testing.assert_array_equal(a.X, other.X)
        np.testing.assert_array_equal(a.gamma_t, other.gamma_t)
        np.testing.assert_array_equal(a.collision_frame, other.collision_frame)


def test_warmup_frames_are_not_observed() -> None:
    p = MetricParams(n_agents=30, **SHORT)
    warm = p.replace(warmup_frames=10)
    J = (0.2, 0.9, 1.0)
    X, V = initial_state(p, 1, np.random.default_rng(5))
    pre = simulate(X, V, np.array([J]), p, 10)
    a = run_observation(warm, J, 1, None, state=(X, V), n_max=2)
    b = run_observation(p, J, 1, None, state=(pre.X, pre.V), n_max=2)
    np.testing.assert_array_equal(a.gamma_t, b.gamma_t)


def test_crowded_collides_and_flies_on() -> None:
    # Table 3's Crowded J = (1, 0, 0) collides in every trial; the flock keeps
    # flying after the collision so that every sample is still measured.
    p = MetricParams(n_samples=20)
    obs = run_observation(p, (1.0, 0.0, 0.0), 4, 11, n_max=1)
    assert obs.collided.all()
    assert np.isfinite(obs.gamma_t).sum() > 0.9 * obs.gamma_t.size


@pytest.mark.parametrize("bad", [(0.1, 0.2), (np.nan, 0.1, 0.1)])
def test_bad_weights_raise(bad: tuple[float, ...]) -> None:
    with pytest.raises(ValueError, match="J"):
        run_observation(MetricParams(n_agents=10, **SHORT), bad, 1, 0)


# --------------------------------------------------------------------------- event check


def with_event_check(p: MetricParams, rule: str) -> MetricParams:
    """p with `event_check = rule`."""
    return p.replace(event_check=rule)


def crossing_pair(offset: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two agents flying head-on past each other at closest distance `offset`.

    With J = 0 each keeps its heading and (equal speeds) its speed: they start
    1 m apart along x at 0.05 m per frame each, meet at frame 10 and are 1 m
    apart again after frame 20.
    """
    X = np.array([[[0.0, 0.0, 0.0], [1.0, offset, 0.0]]])
    V = np.array([[[0.05, 0.0, 0.0], [-0.05, 0.0, 0.0]]])
    return X, V, np.zeros((1, 3))


def test_samples_rule_ignores_a_contact_inside_the_interval() -> None:
    p = MetricParams(n_agents=2, sample_every=20)
    X, V, J = crossing_pair(0.05)
    every = advance_interval(X, V, J, with_event_check(p, "every-frame"), n_max=1)
    at_samples = advance_interval(X, V, J, with_event_check(p, "samples"), n_max=1)
    run = simulate(X, V, J, p, 20)
    contact = run.min_nn[0] < p.body_length
    assert contact.any() and not contact[-1]  # the set-up: a contact mid-interval only
    assert every.collided[0] and every.collision_frame[0] == np.argmax(contact) + 1
    assert not at_samples.collided[0] and at_samples.collision_frame[0] == -1
    # The measurement is the same under both rules; only the event differs.
    np.testing.assert_array_equal(every.min_nn, at_samples.min_nn)
    np.testing.assert_array_equal(every.X, at_samples.X)


@pytest.mark.parametrize("rule", ["every-frame", "samples"])
def test_events_match_the_rule_frame_by_frame(rule: str) -> None:
    # Crowded weights collide; R_break between the flocks' final radii makes
    # some of them break up at the last frame and not the others.
    base = MetricParams(n_agents=40, **SHORT)
    X, V = initial_state(base, 6, np.random.default_rng(4))
    J = np.tile([1.0, 0.0, 0.3], (6, 1))
    run = simulate(X, V, J, base, 30)  # R_break does not change the flight
    p = with_event_check(base.replace(breakup_radius=float(np.median(run.radius[:, -1]))), rule)
    iv = advance_interval(X, V, J, p, n_frames=30, n_max=2)
    coll = run.min_nn < p.body_length
    brk = run.radius > p.break_radius
    if rule == "samples":  # judged from the last frame only, dated to it
        coll[:, :-1] = False
        brk[:, :-1] = False
    for flag, frame, events in ((iv.collided, iv.collision_frame, coll),
                                (iv.broke_up, iv.breakup_frame, brk)):  # fmt: skip
        np.testing.assert_array_equal(flag, events.any(axis=1))
        expected = np.where(events.any(axis=1), np.argmax(events, axis=1) + 1, -1)
        np.testing.assert_array_equal(frame, expected)
    assert iv.collided.any() and iv.broke_up.any()
    if rule == "samples":  # the median splits the final radii
        assert not iv.broke_up.all()


def test_an_interval_of_no_frames_is_refused_by_name() -> None:
    p = MetricParams(n_agents=10, **SHORT)
    X, V = initial_state(p, 2, np.random.default_rng(0))
    with pytest.raises(ValueError, match="at least one frame"):
        advance_interval(X, V, np.tile([0.2, 0.9, 1.0], (2, 1)), p, n_frames=0, n_max=1)


def test_run_observation_dates_sample_events_to_sample_times() -> None:
    p = with_event_check(MetricParams(n_agents=40, n_samples=6, sample_every=10), "samples")
    obs = run_observation(p, (1.0, 0.0, 0.0), 4, 2, n_max=1)
    assert obs.collided.any()
    hit = obs.collision_frame[obs.collided]
    np.testing.assert_array_equal(hit % p.sample_every, 0)
    assert np.all(obs.collision_frame[~obs.collided] == -1)


@pytest.mark.parametrize("n_agents", [2, 3])
def test_small_flocks_observe_with_the_default_n_max(n_agents: int) -> None:
    p = MetricParams(n_agents=n_agents, **SHORT)
    obs = run_observation(p, (0.0, 1.0, 0.0), 2, 0)
    assert obs.gamma.shape == (2, n_agents - 1)  # min(10, N - 1) ranks
    if n_agents == 2:  # 2 directions < 3: every sample dropped
        np.testing.assert_array_equal(obs.dropped, SHORT["n_samples"])
    with pytest.raises(ValueError, match="n_max"):
        run_observation(p, (0.0, 1.0, 0.0), 2, 0, n_max=n_agents)


@pytest.mark.parametrize("model", ["metric", "topological"])
@pytest.mark.parametrize("border", ["none", "sphere", "sphere_only"])
@pytest.mark.parametrize("B", [1, 5])
def test_measured_in_the_kernel_equals_measured_after(
    model: str, border: str, B: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """advance_interval measures inside the frame kernel (`simulate_measured`): the
    same state and the same measurement, bit for bit, as `simulate` followed by
    `measures.snapshot`, serial (B = 1) and parallel, with per-agent outputs."""
    from flock_env import _threads

    monkeypatch.setattr(_threads, "LOAD_AWARE", False)  # B = 5: two threads, whatever the load
    p = (MetricParams if model == "metric" else TopologicalParams)(n_agents=30, **SHORT)
    state = initial_state(p, B, np.random.default_rng(11))
    X, V = state[0], state[1]
    r0 = state[2] if model == "topological" else None
    J = np.random.default_rng(12).uniform(0.0, 1.0, (B, p.n_weights))
    iv = advance_interval(X, V, J, p, r0, n_max=5, border=border, n_neighbours=3,
                          count_radius=1.5)  # fmt: skip
    run = simulate(X, V, J, p, p.sample_every, r0=r0)
    snap = measures.snapshot(run.X, run.V, 5, border, n_neighbours=3, count_radius=1.5)
    np.testing.assert_array_equal(iv.X, run.X)
    np.testing.assert_array_equal(iv.V, run.V)
    for field in snap.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(iv.measured, field), getattr(snap, field))
    assert np.isfinite(iv.gamma).any()


def test_measured_in_the_kernel_handles_two_agents_and_coincident_ones() -> None:
    """N = 2 (one rank) and a flock with two agents at one place: the same as measured after."""
    p = MetricParams(n_agents=2, **SHORT)
    X = np.array([[[0.0, 0.0, 0.0], [0.5, 0.1, 0.0]]])
    V = np.array([[[0.05, 0.0, 0.0], [0.05, 0.01, 0.0]]])
    J = np.array([[0.2, 0.9, 1.0]])
    iv = advance_interval(X, V, J, p, n_max=1, n_neighbours=1)
    run = simulate(X, V, J, p, p.sample_every)
    snap = measures.snapshot(run.X, run.V, 1, n_neighbours=1)
    np.testing.assert_array_equal(iv.measured.gamma, snap.gamma)  # NaN: < 3 directions
    np.testing.assert_array_equal(iv.measured.min_nn, snap.min_nn)
    p = MetricParams(n_agents=12, **SHORT)
    X, V = initial_state(p, 2, np.random.default_rng(5))
    X[:, 1] = X[:, 0]  # agents 0 and 1 coincide
    V[:, 1] = V[:, 0]  # ... and fly on together
    J = np.tile([0.2, 0.9, 1.0], (2, 1))
    iv = advance_interval(X, V, J, p, n_max=4, n_frames=1)
    run = simulate(X, V, J, p, 1)
    snap = measures.snapshot(run.X, run.V, 4)
    for field in snap.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(iv.measured, field), getattr(snap, field))
    assert (iv.measured.min_nn == 0.0).all()
