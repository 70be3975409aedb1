"""Simulated annealing: schedule, reflection, Metropolis on feasible proposals, re-evaluation."""

from __future__ import annotations

import numpy as np

from optimizers import make_optimizer, optimize
from optimizers.common.testing import QuadraticObjective


def test_sa_schedule_and_reflection() -> None:
    from optimizers.algorithms.sa import reflect

    opt = make_optimizer("sa", 3, n_steps=11, T0=0.1, T_final=0.001)
    T = [opt.temperature(k) for k in range(11)]
    np.testing.assert_allclose(T[0], 0.1)
    np.testing.assert_allclose(T[-1], 0.001)
    np.testing.assert_allclose(np.diff(np.log(T)), np.log(0.01) / 10)  # geometric
    assert opt.step_size(0) > opt.step_size(10) >= opt.params.step_min
    y = reflect(np.array([1.3, -0.2, 0.5, 2.6]), 0.0, 1.0)
    np.testing.assert_allclose(y, [0.7, 0.2, 0.5, 0.6])


def test_sa_rejects_infeasible_proposals() -> None:
    obj = QuadraticObjective(optimum=np.array([0.9, 0.9, 0.5]), limit=1.5)
    opt = make_optimizer("sa", 3, seed=3, n_steps=40)
    optimize(opt, obj, None, 0)
    x, _f, started = opt.states
    assert started.all()
    assert np.all(x[:, 0] + x[:, 1] <= 1.5)  # chains never enter the infeasible region


def test_sa_reevaluate_doubles_batch() -> None:
    opt = make_optimizer("sa", 3, seed=0, n_chains=4, n_steps=5, reevaluate=True)
    obj = QuadraticObjective(noise=0.1)
    sizes = []
    optimize(opt, obj, None, 0, callbacks=[lambda b: sizes.append(len(b.results))])
    assert sizes[0] == 4 and all(s == 8 for s in sizes[1:])


def test_sa_x0_is_every_chains_first_proposal_then_it_walks_from_there() -> None:
    import pytest

    x0 = np.array([0.2, 0.3, 0.4])
    opt = make_optimizer("sa", 3, seed=1, n_chains=4, n_steps=6, step0=0.05, x0=x0.tolist())
    batches: list[np.ndarray] = []
    optimize(opt, QuadraticObjective(), None, 0,
             callbacks=[lambda b: batches.append(np.asarray(b.candidates))])  # fmt: skip
    np.testing.assert_array_equal(batches[0], np.tile(x0, (4, 1)))
    # Every chain started at x0 (feasible everywhere), so later proposals are small
    # steps about the chains' states, not uniform draws over the box.
    assert np.abs(batches[1] - x0).max() < 0.05 * 0.998 * 6
    plain = make_optimizer("sa", 3, seed=1, n_chains=4, n_steps=6)
    assert not np.allclose(plain.ask(), x0)
    with pytest.raises(ValueError, match="x0 must have shape"):
        make_optimizer("sa", 3, x0=[0.2, 0.3]).ask()
    with pytest.raises(ValueError, match="x0 must have shape"):
        make_optimizer("sa", 3, x0=[0.2, 0.3, 1.5]).ask()
    with pytest.raises(ValueError, match="finite"):
        make_optimizer("sa", 3, x0=[0.2, float("nan"), 0.4])
