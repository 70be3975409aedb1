"""Deb's feasibility rules as losses: feasible first, then by violations only; always finite."""

from __future__ import annotations

import numpy as np

from optimizers import EvalResult
from optimizers.algorithms.feasibility import penalized_losses


def test_cmaes_penalty_is_rank_preserving_and_finite() -> None:
    def r(fit: float, viol: int) -> EvalResult:
        c = [True] * viol + [False] * (8 - viol)
        return EvalResult.from_trials([fit] * 8, c, [False] * 8, range(8))

    results = [r(0.9, 0), r(0.5, 0), r(0.95, 1), r(0.2, 1), r(0.99, 8), r(0.0, 0)]
    loss = penalized_losses(results)
    assert np.all(np.isfinite(loss))
    # Deb's rules: feasible by fitness, then 1 violation, then 8 violations ...
    assert list(np.argsort(loss, kind="stable")) == [0, 1, 5, 2, 3, 4]
    assert loss[5] < loss[2]  # every feasible candidate before every infeasible one
    # ... and among equal violations the fitness does not count (it would pull
    # CMA-ES towards the collisions: a higher gamma with every trial colliding).
    assert loss[2] == loss[3]
    only_bad = penalized_losses([r(0.3, 2), r(0.4, 2), r(0.9, 3)])
    assert np.all(np.isfinite(only_bad)) and only_bad[0] == only_bad[1] < only_bad[2]
