"""CMA-ES: Deb's penalty, infeasible batches, restarts before the budget is spent."""

from __future__ import annotations

import numpy as np

from optimizers import EvalResult, make_optimizer, optimize
from optimizers.algorithms.cmaes import penalized_losses
from optimizers.common.testing import QuadraticObjective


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


def test_cmaes_never_sees_nan_with_infeasible_batches() -> None:
    # Everything infeasible: the run still proceeds and CMA-ES moves (sigma finite).
    obj = QuadraticObjective(limit=-1.0)
    opt = make_optimizer("cmaes", 3, seed=0)
    res = optimize(opt, obj, 400, seed=0)
    assert not res.feasible
    assert np.isfinite(opt.es.sigma) and np.all(np.isfinite(opt.es.mean))
    assert np.all((res.x >= 0.001) & (res.x <= 0.999))
    # Nothing feasible: no gamma for x, and the reason says so (no 0.0 placeholder).
    assert np.isnan(res.gamma) and "no feasible candidate" in str(res.gamma_reason)
    assert res.heldout is not None  # x, the least violating candidate, is still measured


def test_cmaes_restarts_instead_of_stopping_before_the_budget() -> None:
    # Every candidate infeasible: flat losses make pycma stop at once; the run
    # must still spend its budget (restarts from new x0), and the state round-trips.
    obj = QuadraticObjective(limit=-1.0)
    opt = make_optimizer("cmaes", 3, seed=0)
    res = optimize(opt, obj, 392, seed=0, heldout_trials=0)
    assert res.episodes == 392 and res.stop == {"budget": 392}  # 7 asks x 7 x 8 trials
    assert opt.restarts >= 1
    from optimizers.common.registry import optimizer_from_state_dict

    twin = optimizer_from_state_dict(opt.state_dict())
    assert twin.restarts == opt.restarts
    np.testing.assert_array_equal(twin.ask(), opt.ask())
