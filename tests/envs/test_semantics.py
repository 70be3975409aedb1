"""Episode semantics of the single env: reproducibility, rewards, events, arguments, state."""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import flock_env  # noqa: F401  (registers the ids)
from flock_env import measures
from flock_env.dynamics import simulate
from flock_env.envs import FlockEnv
from flock_env.observation import run_observation
from flock_env.params import MetricParams, TopologicalParams

CASE3 = np.array([0.190, 0.895, 1.0])
CROWDED = np.array([1.0, 0.0, 0.0])
INFO_KEYS = {
    "gamma",
    "collided",
    "broke_up",
    "min_nn_distance",
    "flock_radius",
    "polarization",
    "dropped",
}


def _rollout(env: gym.Env, seed: int, n_steps: int, action_seed: int = 7) -> list[Any]:
    """Reset with `seed`, then step with seeded random actions; record everything."""
    obs, info = env.reset(seed=seed)
    env.action_space.seed(action_seed)
    record: list[Any] = [(obs, info, env.unwrapped.positions)]
    for _ in range(n_steps):
        out = env.step(env.action_space.sample())
        record.append((*out, env.unwrapped.positions))
        if out[2] or out[3]:
            break
    return record


def _assert_same(a: Any, b: Any) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _assert_same(a[k], b[k])
    elif isinstance(a, tuple | list):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _assert_same(x, y)
    else:
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("env_id", ["Flock-Metric-v0", "Flock-Topological-PerAgent-v0"])
def test_seeded_rollout_is_exactly_reproducible(env_id: str) -> None:
    env = gym.make(env_id)
    first = _rollout(env, seed=11, n_steps=5)
    second = _rollout(env, seed=11, n_steps=5)
    _assert_same(first, second)
    other = _rollout(env, seed=12, n_steps=0)
    assert not np.array_equal(first[0][2], other[0][2])


def test_every_step_is_finite_in_bounds_and_has_the_info_keys() -> None:
    for env_id in ("Flock-Metric-v0", "Flock-Topological-v0", "Flock-Metric-PerAgent-v0"):
        env = gym.make(env_id)
        for step in _rollout(env, seed=3, n_steps=6):
            obs, info = step[0], step[-2]
            assert obs.dtype == np.float32 and env.observation_space.contains(obs)
            assert set(info) == INFO_KEYS
            assert info["gamma"].shape == (6,) and np.all(np.isfinite(info["gamma"]))
            assert info["dropped"].shape == (6,) and info["dropped"].dtype == np.int64
            if len(step) == 7:
                assert isinstance(step[1], float) and np.isfinite(step[1])


@pytest.mark.parametrize(
    ("model", "J", "kwargs"),
    [
        ("metric", CASE3, {"n_samples": 20}),
        ("metric", CASE3, {"n_samples": 10, "warmup_frames": 30, "n_max": 4}),
        ("topological", np.array([0.2, 1.0, 0.6, 0.1]), {"n_samples": 10}),
    ],
)
def test_constant_j_mean_reward_is_the_trials_gamma(
    model: str, J: np.ndarray, kwargs: dict[str, Any]
) -> None:
    """Holding J over a completed episode: mean reward = run_observation's gamma(1)."""
    seed = 5
    env = gym.make(f"Flock-{model.capitalize()}-v0", check_collision=False, check_breakup=False,
                   **kwargs)  # fmt: skip
    env.reset(seed=seed)
    rewards, gammas = [], []
    truncated = False
    while not truncated:
        _, reward, terminated, truncated, info = env.step(J)
        assert not terminated
        rewards.append(reward)
        gammas.append(info["gamma"])
    params = env.unwrapped.params
    assert len(rewards) == params.n_samples
    ob = run_observation(params, J, 1, seed, n_max=env.unwrapped.settings.n_max)
    assert np.all(ob.dropped == 0)  # else the env's fill would differ from nanmean
    np.testing.assert_allclose(np.mean(rewards), ob.gamma[0, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(gammas), ob.gamma_t[0], rtol=0, atol=1e-12)


def test_collision_terminates_with_the_default_termination_reward() -> None:
    env = gym.make("Flock-Metric-v0")
    env.reset(seed=0)
    total, k = 0.0, 0
    while True:
        _, reward, terminated, truncated, info = env.step(CROWDED)
        total += reward
        k += 1
        if terminated or truncated:
            break
    assert terminated and info["collided"]
    assert info["min_nn_distance"] < env.unwrapped.params.body_length
    assert reward == -80.0
    assert total <= (k - 1) - 80.0 < 0.0  # below any completed episode's return


def test_switched_off_checks_and_custom_termination_reward() -> None:
    ref = gym.make("Flock-Metric-v0", termination_reward=-3.5)
    off = gym.make("Flock-Metric-v0", check_collision=False)
    ref.reset(seed=0)
    off.reset(seed=0)
    for _ in range(80):
        _, r_ref, t_ref, _, info_ref = ref.step(CROWDED)
        _, r_off, t_off, _, info_off = off.step(CROWDED)
        if t_ref:
            break
    assert t_ref and r_ref == -3.5 and info_ref["collided"]
    assert not t_off and info_off["collided"] and 0.0 <= r_off <= 1.0


def test_breakup_terminates() -> None:
    # A small R_break: the initial ball (radius ~5.7 m) already spans it in its first step.
    env = gym.make("Flock-Metric-v0", breakup_radius=5.0, check_collision=False)
    env.reset(seed=1)
    _, reward, terminated, _, info = env.step(CASE3)
    assert terminated and info["broke_up"] and reward == -80.0
    assert info["flock_radius"] > 5.0


def test_heading_option_is_used_and_reproducible() -> None:
    env = gym.make("Flock-Metric-v0")
    heading = np.array([0.0, 3.0, 4.0])
    env.reset(seed=2, options={"heading": heading})
    V = env.unwrapped.velocities
    np.testing.assert_allclose(measures.unit(V), np.tile(heading / 5.0, (100, 1)), atol=1e-12)
    X = env.unwrapped.positions
    env.reset(seed=2, options={"heading": tuple(heading)})
    np.testing.assert_array_equal(env.unwrapped.positions, X)
    # Fixing the heading leaves the other draws unchanged.
    env.reset(seed=2)
    np.testing.assert_array_equal(env.unwrapped.positions, X)


def test_kwargs_override_model_parameters() -> None:
    env = gym.make("Flock-Metric-v0", n_agents=30, eta=1.5, R0=1.2, breakup_radius=20.0)
    p = env.unwrapped.params
    assert isinstance(p, MetricParams)
    assert (p.n_agents, p.eta, p.R0, p.break_radius) == (30, 1.5, 1.2, 20.0)
    env.reset(seed=0)
    assert env.unwrapped.positions.shape == (30, 3)
    topo = gym.make("Flock-Topological-PerAgent-v0", n_agents=40, n_c=4, r0_std=0.3)
    q = topo.unwrapped.params
    assert isinstance(q, TopologicalParams) and (q.n_agents, q.n_c, q.r0_std) == (40, 4, 0.3)
    obs, _ = topo.reset(seed=0)
    assert obs.shape == (40, 17) and topo.unwrapped.r0.shape == (40,)
    full = FlockEnv("topological", params=TopologicalParams(density=0.3), eta=1.0)
    assert full.params.density == 0.3 and full.params.eta == 1.0


@pytest.mark.parametrize("bad", ["n_agent", "J", "reward"])
def test_unknown_kwarg_raises_naming_it(bad: str) -> None:
    with pytest.raises(TypeError, match=bad):
        gym.make("Flock-Metric-v0", **{bad: 1})


def test_topological_parameter_is_unknown_to_the_metric_model() -> None:
    with pytest.raises(TypeError, match="n_c"):
        FlockEnv("metric", n_c=6)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"reward_n": 0}, "reward_n"),
        ({"reward_n": 100}, "reward_n"),
        ({"n_max": 2.5}, "n_max"),
        ({"border": "box"}, "border"),
        ({"termination_reward": float("nan")}, "termination_reward"),
        ({"check_collision": "yes"}, "check_collision"),
        ({"eta": -1.0}, "eta"),
        ({"render_mode": "ansi"}, "render_mode"),
    ],
)
def test_bad_kwarg_values_raise(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        FlockEnv("metric", **kwargs)


def test_unknown_model_raises() -> None:
    with pytest.raises(ValueError, match="model"):
        FlockEnv("vicsek")
    with pytest.raises(ValueError, match="TopologicalParams"):
        FlockEnv("topological", params=MetricParams())


def test_positions_and_velocities_are_read_only_snapshots() -> None:
    env = gym.make("Flock-Metric-v0")
    env.reset(seed=4)
    base = env.unwrapped
    X, V = base.positions, base.velocities
    assert X.shape == V.shape == (100, 3)
    with pytest.raises(ValueError):
        X[0, 0] = 1.0
    with pytest.raises(AttributeError):
        base.positions = X  # type: ignore[misc]
    speed = np.linalg.norm(V, axis=1) * base.params.frame_rate
    assert 0 < speed.min() and abs(speed.mean() - base.params.speed) < 1.0  # m/s
    env.step(CASE3)
    assert not np.array_equal(base.positions, X)
    np.testing.assert_allclose(base.positions - X, 0.0, atol=20 * speed.max() / 200 + 1e-9)


def test_n_max_asks_for_more_ranks_without_changing_the_others() -> None:
    """Default info["gamma"]: n = 1..6 (the observation's ranks); n_max=10 adds 7..10."""
    six, ten = gym.make("Flock-Metric-v0"), gym.make("Flock-Metric-v0", n_max=10)
    for out_six, out_ten in zip(_rollout(six, seed=4, n_steps=3), _rollout(ten, seed=4, n_steps=3),
                                strict=True):  # fmt: skip
        info_six, info_ten = out_six[-2], out_ten[-2]
        assert info_six["gamma"].shape == (6,) and info_ten["gamma"].shape == (10,)
        np.testing.assert_array_equal(info_ten["gamma"][:6], info_six["gamma"])
        np.testing.assert_array_equal(out_ten[0], out_six[0])  # the same observation
    base = ten.unwrapped
    g = measures.gamma(base.positions, base.velocities, [7, 10])
    np.testing.assert_allclose(info_ten["gamma"][[6, 9]], g, rtol=0, atol=1e-12)


def test_reward_n_and_border_choose_the_measurement() -> None:
    env = gym.make("Flock-Metric-v0", reward_n=3, border="sphere", n_max=5)
    env.reset(seed=8)
    _, reward, _, _, info = env.step(CASE3)
    base = env.unwrapped
    g = measures.gamma(base.positions, base.velocities, 3, border="sphere")
    assert np.isfinite(g) and reward == pytest.approx(float(g), abs=1e-12)
    assert info["gamma"].shape == (5,) and info["gamma"][2] == reward


def test_dropped_samples_are_filled_and_counted(monkeypatch: pytest.MonkeyPatch) -> None:
    """A NaN sample gets the mean of the episode's earlier valid samples (1/3 if none)."""
    real = measures.snapshot_of  # every Snapshot, whichever call measured it
    drop_at = {1, 3, 4}  # step numbers whose gamma_t(1) is dropped
    calls = {"n": -1}  # the reset's measurement is call 0

    def fake(*args: Any, **kwargs: Any) -> measures.Snapshot:
        out = real(*args, **kwargs)
        calls["n"] += 1
        if calls["n"] in drop_at:
            g = out.gamma.copy()
            g[..., 0] = np.nan
            out = dataclasses.replace(out, gamma=g)
        return out

    monkeypatch.setattr(measures, "snapshot_of", fake)
    env = gym.make("Flock-Metric-v0")
    obs, _ = env.reset(seed=0)
    rewards, raw = [], []
    for step in range(1, 6):
        obs, reward, terminated, _, info = env.step(CASE3)
        assert not terminated and np.isfinite(obs).all() and np.isfinite(info["gamma"]).all()
        rewards.append(reward)
        raw.append(np.nan if step in drop_at else reward)
        assert info["dropped"][0] == sum(1 for s in drop_at if s <= step)
        assert info["dropped"][1:].sum() == 0
        assert obs[0] == np.float32(reward)
    assert rewards[0] == pytest.approx(1.0 / 3.0)  # no valid sample yet
    assert rewards[2] == pytest.approx(raw[1])  # the mean of the one valid sample
    assert rewards[3] == pytest.approx(raw[1])


@pytest.mark.parametrize("env_id", ["Flock-Metric-v0", "Flock-Metric-PerAgent-v0"])
@pytest.mark.parametrize("n_agents", [2, 3])
def test_small_flocks_work_with_the_default_n_max(env_id: str, n_agents: int) -> None:
    # n_max defaults to min(6, N - 1): no argument the user did not set can fail.
    env = gym.make(env_id, n_agents=n_agents, check_collision=False, check_breakup=False)
    obs, info = env.reset(seed=1)
    assert info["gamma"].shape == (n_agents - 1,)
    for _ in range(3):
        obs, reward, _, _, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and np.isfinite(reward)
    if n_agents == 2:  # 2 directions < 3: every sample dropped, shown and rewarded 1/3
        assert reward == pytest.approx(1.0 / 3.0) and info["dropped"][0] == 3
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point",
                       n_agents=n_agents)  # fmt: skip
    vec.reset(seed=0)
    vec.step(vec.action_space.sample())


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"n_agents": 2, "n_max": 10},
            r"n_max = 10 needs n_agents >= 11, got n_agents = 2; "
            r"pass n_max <= 1",
        ),
        ({"n_agents": 3, "reward_n": 3}, r"reward_n = 3 needs n_agents >= 4.*reward_n <= 2"),
    ],
)
def test_a_rank_too_large_for_the_flock_names_n_agents(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gym.make("Flock-Metric-v0", **kwargs)


def test_topological_flock_smaller_than_the_default_n_c_names_n_agents() -> None:
    with pytest.raises(ValueError, match=r"n_agents = 4 is too small .* n_c = 6 .* pass n_c <= 3"):
        gym.make("Flock-Topological-v0", n_agents=4)
    env = gym.make("Flock-Topological-v0", n_agents=4, n_c=3)
    env.reset(seed=0)
    assert np.isfinite(env.step(env.action_space.sample())[1])


@pytest.mark.parametrize("reading", ["spec", "paper"])
def test_episode_end_follows_the_event_check_of_the_reading(reading: str) -> None:
    # Crowded weights collide within a few steps; each step's termination is
    # the reading's event test on the frames flown from the step's start state.
    env = gym.make("Flock-Metric-v0", reading=reading, n_agents=40, check_breakup=False)
    base = env.unwrapped
    assert base.params.event_check == ("samples" if reading == "paper" else "every-frame")
    env.reset(seed=3)
    for _ in range(40):
        X, V = base.positions[None], base.velocities[None]
        run = simulate(X, V, CROWDED[None], base.params, base.params.sample_every)
        contact = run.min_nn[0] < base.params.body_length
        expected = contact[-1] if reading == "paper" else contact.any()
        _, _, terminated, truncated, info = env.step(CROWDED)
        assert terminated == expected == info["collided"]
        if terminated or truncated:
            break
    assert terminated


@pytest.mark.parametrize("env_id", ["Flock-Metric-PerAgent-v0", "Flock-Topological-PerAgent-v0"])
def test_large_flocks_step_without_n_by_n_matrices(env_id: str) -> None:
    # 5,000 agents: one N x N float64 matrix would be 200 MB. The step (one
    # frame here) and its features must stay far below that in numpy memory.
    import tracemalloc

    small = gym.make(env_id, n_agents=20, sample_every=1)  # compile first
    small.reset(seed=0)
    small.step(small.action_space.sample())
    env = gym.make(env_id, n_agents=5000, sample_every=1, n_samples=2)
    env.reset(seed=0)
    action = np.full(env.action_space.shape, 0.5, dtype=np.float32)
    tracemalloc.start()
    obs, reward, _, _, _ = env.step(action)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert obs.shape[0] == 5000 and env.observation_space.contains(obs) and np.isfinite(reward)
    assert peak < 20e6, f"peak numpy memory of a step {peak / 1e6:.0f} MB"


@pytest.mark.parametrize(
    "env_id", ["Flock-Metric-v0", "Flock-Metric-PerAgent-v0", "Flock-Topological-PerAgent-v0"]
)
def test_observation_equals_a_plain_numpy_recomputation(env_id: str) -> None:
    # The features come from the step's one compiled measurement; recompute them
    # here from the state with numpy and the reference gamma (tests/gamma_reference.py).
    from tests import gamma_reference as ref

    env = gym.make(env_id, n_agents=40)
    base = env.unwrapped
    p = base.params
    env.reset(seed=4)
    action = np.full(env.action_space.shape, 0.6, dtype=np.float32)
    for _ in range(3):
        obs, *_ = env.step(action)
    X, V = base.positions, base.velocities
    d = np.linalg.norm(X[:, None] - X[None], axis=-1)
    others = d + np.diag(np.full(len(X), np.inf))
    nn = np.sort(others, axis=-1)
    speed = np.linalg.norm(V, axis=-1) * p.frame_rate / p.speed
    if not base.settings.per_agent:
        g = ref.gamma(X[None], V[None], list(range(1, 7)))[0]
        polar = np.linalg.norm(ref.unit(V).mean(axis=0))
        radius = np.linalg.norm(X - X.mean(axis=0), axis=-1).max()
        want = np.concatenate([g, [polar, nn[:, 0].min() / p.body_length,
                               nn[:, 0].mean() / p.body_length, radius / p.break_radius,
                               speed.mean(), 3 / p.n_samples], action])  # fmt: skip
        np.testing.assert_allclose(obs, want.astype(np.float32), rtol=1e-6, atol=1e-7)
        return
    np.testing.assert_allclose(obs[:, 3:9], nn[:, :6] / p.R0, rtol=1e-6)
    if isinstance(p, MetricParams):
        count = ((d < p.R).sum(axis=-1) - 1) / (p.n_agents - 1)
    else:
        inside = nn[:, : p.n_c] < np.abs(base.r0)[:, None] * np.arange(1, p.n_c + 1) ** (1 / 3)
        count = inside.sum(axis=-1) / p.n_c
    np.testing.assert_allclose(obs[:, 9], count, rtol=1e-6)
    np.testing.assert_allclose(obs[:, 10], speed, rtol=1e-6)
    j1 = np.argmin(others, axis=-1)
    u = ref.unit(X[j1] - X)
    h = ref.unit(V.mean(axis=0))
    np.testing.assert_allclose(obs[:, 11], u @ h, atol=1e-6)  # heading component
