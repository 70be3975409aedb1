"""CMA-ES: infeasible batches (never a NaN told), restarts before the budget is spent."""

from __future__ import annotations

import numpy as np

from optimizers import make_optimizer, optimize
from optimizers.common.testing import QuadraticObjective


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
