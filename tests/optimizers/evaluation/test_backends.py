"""Backends: the same seed gives the same result locally, in worker processes and on Ray."""

from __future__ import annotations

import numpy as np
import pytest

from optimizers.evaluation.backends import BatchOutcome, BatchTask, make_backend, simulate_batch
from optimizers.evaluation.objective import FlockObjective

TINY = {"n_agents": 20, "n_samples": 5}
CANDIDATES = np.array([[0.190, 0.895, 0.999], [0.5, 0.2, 0.7], [0.999, 0.001, 0.001]])
SEEDS = [21, 22]


@pytest.fixture(scope="module")
def reference() -> list:
    obj = FlockObjective("Flock-Metric-v0", trials=2, **TINY)
    return obj.evaluate(CANDIDATES, SEEDS)


def _task(n: int = 5) -> BatchTask:
    obj = FlockObjective("Flock-Metric-v0", trials=n, **TINY)
    state = obj.initial_states(list(range(n)))
    J = np.tile(CANDIDATES[:1], (n, 1))
    return BatchTask(params=obj.params, J=J, state=state, n_max=3, keep_state=True)


def test_split_and_concatenate_preserve_every_flock():
    task = _task(5)
    chunks = task.split(3)
    assert [c.n_flocks for c in chunks] == [2, 1, 2]
    assert len(task.split(10)) == 5  # never an empty chunk
    whole = simulate_batch(task)
    parts = BatchOutcome.concatenate([simulate_batch(c) for c in chunks])
    for name in ("gamma", "collided", "broke_up", "collision_frame", "min_nn", "X", "V"):
        np.testing.assert_array_equal(getattr(parts, name), getattr(whole, name))


def test_process_backend_matches_local(reference):
    obj = FlockObjective("Flock-Metric-v0", trials=2, backend="process", workers=2, **TINY)
    try:
        assert obj.evaluate(CANDIDATES, SEEDS) == reference
        # A second call reuses the pool.
        assert obj.evaluate(CANDIDATES[1:], SEEDS) == reference[1:]
    finally:
        obj.close()


def test_ray_backend_matches_local(reference):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        obj = FlockObjective("Flock-Metric-v0", trials=2, backend="ray", workers=2, **TINY)
        assert obj.evaluate(CANDIDATES, SEEDS) == reference
    finally:
        ray.shutdown()


def test_unknown_backend():
    with pytest.raises(ValueError, match="unknown backend"):
        make_backend("gpu")
    with pytest.raises(ValueError, match="workers"):
        make_backend("process", workers=0)
