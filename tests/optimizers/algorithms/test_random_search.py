"""Random search: the designs fill the box, n_samples cuts the last batch."""

from __future__ import annotations

import numpy as np

from optimizers import make_optimizer, optimize
from optimizers.common.testing import QuadraticObjective


def test_random_search_designs_fill_the_box() -> None:
    for method in ("sobol", "lhs"):
        opt = make_optimizer("random", 2, seed=1, method=method, batch_size=32, n_samples=64)
        X = np.vstack([opt.ask() for _ in range(1) if True])
        opt.tell(X, QuadraticObjective(dim=2).evaluate(X, [0]))
        # Latin hypercube / Sobol': each of the 32 strata of each axis holds exactly one point
        u = (X - 0.001) / 0.998
        for j in range(2):
            assert sorted(np.floor(u[:, j] * 32).astype(int).tolist()) == list(range(32))


def test_random_search_n_samples_cuts_last_batch() -> None:
    opt = make_optimizer("random", 3, seed=1, batch_size=16, n_samples=40)
    res = optimize(opt, QuadraticObjective(), None, 0)
    assert res.evaluations == 40 and res.stop == {"n_samples": 40}
