"""Held-out rollouts of a per-agent controller: the same flocks as FlockObjective for a seed."""

from __future__ import annotations

import numpy as np

from optimizers.objective import FlockObjective
from optimizers.rl.rollout import constant_controller, rollout


def test_same_seed_same_flock_for_constant_j() -> None:
    kw = {"n_agents": 12, "n_samples": 4}
    J = [0.19, 0.895, 1.0]
    ro = rollout("Flock-Metric-PerAgent-v0", [5, 9], constant_controller(J, 12), {**kw, "n_max": 5})
    obj = FlockObjective("Flock-Metric-PerAgent-v0", trials=2, n_max=5, **kw)
    stats = obj.evaluate_weights(np.tile(0.999 * np.asarray(J), (12, 1)), seeds=[5, 9])
    np.testing.assert_allclose(ro.gamma.mean(axis=0), stats.gamma, atol=1e-9)
    assert ro.collided.mean() == stats.fc and ro.broke_up.mean() == stats.breakup_rate
    st = ro.stats()
    assert st["trials"] == 2 and len(st["gamma"]) == 5
    # The standard error over the two trials, std(ddof=1) / sqrt(2), per rank.
    np.testing.assert_allclose(st["gamma_sem"], ro.gamma.std(axis=0, ddof=1) / np.sqrt(2))


def test_constant_controller_scales_into_the_box() -> None:
    ctrl = constant_controller([1.0, 2.0, 4.0], n_agents=5)
    a = np.asarray(ctrl(np.zeros((3, 5, 7), dtype=np.float32)))
    assert a.shape == (3, 5, 3)
    np.testing.assert_allclose(a[1, 2], [0.999 / 4, 0.999 / 2, 0.999])
