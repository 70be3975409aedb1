"""Observations that stop each flock at its first event (`stop_at_event`), against whole ones.

The reference is the same batch flown for the whole observation: the kernels
compute each flock independently of the others, so a flock that never had an
event must come out bit-identical, and a stopped flock must hold the whole
run's samples and first event up to its stop and nothing after it.
"""

from __future__ import annotations

import numpy as np
import pytest

from flock_env import MetricParams, TopologicalParams
from flock_env.dynamics import initial_state
from flock_env.observation import advance_interval, run_observation, sample_intervals

SHORT = {"n_samples": 6, "sample_every": 5}

# Per flock: crowded (collides early), the paper's optimum, spread (never collides).
WEIGHTS = {
    "metric": [(1.0, 0.0, 0.0), (0.6, 0.1, 0.05), (0.19, 0.895, 1.0), (0.0, 0.0, 1.0)],
    "topological": [(1.0, 0.0, 0.0, 0.0), (0.6, 0.1, 0.05, 0.0), (0.3, 0.9, 0.6, 0.2),
                    (0.1, 0.2, 1.0, 0.0)],
}  # fmt: skip


def _params(model: str, **kw: object) -> MetricParams | TopologicalParams:
    if model == "metric":
        return MetricParams(n_agents=40, **{**SHORT, **kw})
    return TopologicalParams(n_agents=40, r0_std=0.3, **{**SHORT, **kw})


def _first_event_sample(full, every: int) -> np.ndarray:
    """(B,) the 1-based sample whose interval held the flock's first event, 0 if none."""
    frames = np.stack([full.collision_frame, full.breakup_frame])
    first = np.where(frames > 0, frames, np.iinfo(np.int64).max).min(axis=0)
    return np.where(first < np.iinfo(np.int64).max, -(-first // every), 0)


@pytest.mark.parametrize("model", ["metric", "topological"])
@pytest.mark.parametrize("breakup_radius", [None, 4.6])
def test_stopped_flocks_keep_the_whole_runs_numbers_up_to_their_stop(
    model: str, breakup_radius: float | None
) -> None:
    kw = {} if breakup_radius is None else {"breakup_radius": breakup_radius}
    p = _params(model, **kw)
    J = np.repeat(np.array(WEIGHTS[model]), 2, axis=0)  # two trials of each
    state = initial_state(p, J.shape[0], np.random.default_rng(11))
    full = run_observation(p, J, J.shape[0], None, n_max=3, state=state)
    stop = run_observation(p, J, J.shape[0], None, n_max=3, state=state, stop_at_event=True)
    k = _first_event_sample(full, p.sample_every)
    never, stopped = np.flatnonzero(k == 0), np.flatnonzero(k > 0)
    # The batch must hold both kinds, and a stop before the last sample.
    assert never.size and stopped.size and (k[stopped] < p.n_samples).any()
    for f in ("gamma_t", "gamma", "dropped", "collided", "broke_up", "collision_frame",
              "breakup_frame", "min_nn", "X", "V", "samples"):  # fmt: skip
        np.testing.assert_array_equal(getattr(stop, f)[never], getattr(full, f)[never], err_msg=f)
    np.testing.assert_array_equal(stop.samples, np.where(k > 0, k, p.n_samples))
    for b in stopped:
        kb = int(k[b])
        np.testing.assert_array_equal(stop.gamma_t[b, :kb], full.gamma_t[b, :kb])
        assert np.isnan(stop.gamma_t[b, kb:]).all()
        taken = np.isfinite(full.gamma_t[b, :kb])
        np.testing.assert_array_equal(stop.dropped[b], kb - taken.sum(axis=0))
        np.testing.assert_allclose(stop.gamma[b], np.nanmean(full.gamma_t[b, :kb], axis=0))
        assert stop.collided[b] or stop.broke_up[b]
        for got, whole in ((stop.collision_frame[b], full.collision_frame[b]),
                           (stop.breakup_frame[b], full.breakup_frame[b])):  # fmt: skip
            # An event inside the stop's interval is kept; a later one never happened.
            expected = whole if 0 < whole <= kb * p.sample_every else -1
            assert got == expected
    # min_nn: the minimum over the intervals flown, from a loop of single intervals.
    X, V, r0 = state[0], state[1], state[2] if model == "topological" else None
    per_interval = []
    for _ in range(p.n_samples):
        iv = advance_interval(X, V, J, p, r0, n_max=3)
        X, V = iv.X, iv.V
        per_interval.append(iv.min_nn)
    lows = np.minimum.accumulate(np.array(per_interval), axis=0)  # (T, B)
    np.testing.assert_array_equal(full.min_nn, lows[-1])
    np.testing.assert_array_equal(stop.min_nn, lows[stop.samples - 1, np.arange(J.shape[0])])
    # A stopped flock's final state is its state at the stop: a lone run of kb samples.
    for b in stopped[:2]:
        kb = int(k[b])
        lone = run_observation(
            _params(model, **{**kw, "n_samples": kb}), J[b : b + 1], 1, None, n_max=3,
            state=tuple(s[b : b + 1] for s in state),
        )  # fmt: skip
        np.testing.assert_array_equal(stop.X[b], lone.X[0])
        np.testing.assert_array_equal(stop.V[b], lone.V[0])
        np.testing.assert_array_equal(stop.min_nn[b], lone.min_nn[0])


def test_a_batch_that_all_stops_ends_early_and_leaves_the_input_alone() -> None:
    p = _params("metric", n_samples=40)
    J = np.tile([1.0, 0.0, 0.0], (3, 1))  # crowded: all collide
    X, V = initial_state(p, 3, np.random.default_rng(2))
    X0, V0 = X.copy(), V.copy()
    calls = []

    def weights(x: np.ndarray, v: np.ndarray) -> np.ndarray:
        calls.append(1)
        return J

    obs = sample_intervals(X, V, weights, p, None, n_max=2, stop_at_event=True)
    assert obs.collided.all() and (obs.samples < p.n_samples).all()
    assert len(calls) == obs.samples.max()  # no interval after the last flock stopped
    np.testing.assert_array_equal(X, X0)
    np.testing.assert_array_equal(V, V0)


def test_on_sample_cannot_be_combined_with_stops() -> None:
    p = _params("metric")
    X, V = initial_state(p, 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="on_sample"):
        sample_intervals(
            X, V, lambda x, v: np.ones((1, 3)), p, None,
            on_sample=lambda t, iv: None, stop_at_event=True,
        )  # fmt: skip
