"""The kernel's three thread drivers give bit-identical results, whatever the batch."""

from __future__ import annotations

import numpy as np
import pytest

from flock_env import MetricParams, TopologicalParams
from flock_env._kernels import choose_driver
from flock_env.dynamics import initial_state, simulate


@pytest.mark.parametrize(
    "params",
    [
        MetricParams(n_agents=40),
        TopologicalParams(n_agents=40, r0_std=0.3, nearest_separation=True),
    ],
    ids=["metric", "topological"],
)
def test_drivers_agree_bit_for_bit(params: MetricParams | TopologicalParams) -> None:
    state = initial_state(params, 3, np.random.default_rng(4))
    r0 = state[2] if len(state) == 3 else None
    J = np.random.default_rng(5).uniform(size=(3, params.n_agents, params.n_weights))
    runs = [
        simulate(state[0], state[1], J, params, 25, r0, driver=d)
        for d in ("serial", "flocks", "agents")
    ]
    for other in runs[1:]:
        for a, b in zip(runs[0], other, strict=True):
            np.testing.assert_array_equal(a, b)
    # Flock 1 simulated alone equals flock 1 of the batch.
    alone = simulate(
        state[0][1:2], state[1][1:2], J[1:2], params, 25, None if r0 is None else r0[1:2]
    )
    np.testing.assert_array_equal(alone.X[0], runs[1].X[1])
    np.testing.assert_array_equal(alone.min_nn[0], runs[1].min_nn[1])


def test_auto_choice() -> None:
    assert choose_driver(64, 100, 1) == "serial"
    assert choose_driver(64, 100, 2) == "flocks"
    assert choose_driver(1, 100, 2) == "serial"
    assert choose_driver(1, 3000, 2) == "agents"


def test_unknown_driver_raises() -> None:
    p = MetricParams(n_agents=10)
    X, V = initial_state(p, 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="driver"):
        simulate(X, V, np.ones((1, 3)), p, 1, driver="gpu")
