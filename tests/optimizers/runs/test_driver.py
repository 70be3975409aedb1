"""Each optimiser on the cheap analytic objective; the driver's budget, seeds and records."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pytest

from optimizers import (
    Batch,
    EvalResult,
    heldout_seeds,
    make_optimizer,
    optimize,
    trial_seeds,
)
from optimizers.common.testing import QuadraticObjective

X_STAR = np.array([0.7, 0.7, 0.5])

# name, hyperparameters, budget (episodes; None = until the optimiser stops)
CASES = [
    ("ga", {}, None),
    ("cmaes", {}, 3000),
    ("sa", {"n_steps": 60}, None),
    ("random", {"batch_size": 64}, 4096),
]


class Recording:
    """Wraps an objective and records every (candidates, seeds) call."""

    def __init__(self, inner: QuadraticObjective) -> None:
        self.inner = inner
        self.dim, self.lower, self.upper, self.trials = (
            inner.dim,
            inner.lower,
            inner.upper,
            inner.trials,
        )
        self.calls: list[tuple[npt.NDArray[np.float64], list[int]]] = []

    def evaluate(
        self, candidates: npt.NDArray[np.float64], seeds: Sequence[int]
    ) -> list[EvalResult]:
        self.calls.append((np.array(candidates), list(seeds)))
        return self.inner.evaluate(candidates, seeds)


@pytest.mark.parametrize(("name", "kw", "budget"), CASES, ids=[c[0] for c in CASES])
def test_finds_constrained_optimum(name: str, kw: dict, budget: int | None) -> None:
    obj = QuadraticObjective()
    res = optimize(make_optimizer(name, 3, seed=2, **kw), obj, budget, seed=5)
    assert res.feasible
    assert res.x[0] + res.x[1] <= obj.limit
    assert obj.true_fitness(res.x) > 0.97, res.x
    assert np.linalg.norm(res.x - X_STAR) < 0.18
    assert res.best_seen_gamma is not None and res.best_seen_gamma > 0.97
    # Nothing infeasible is ever the best seen.
    assert res.best_seen_x is not None and res.best_seen_x[0] + res.best_seen_x[1] <= obj.limit


@pytest.mark.parametrize(("name", "kw", "budget"), CASES, ids=[c[0] for c in CASES])
def test_noisy_heldout_and_records(name: str, kw: dict, budget: int | None) -> None:
    obj = QuadraticObjective(noise=0.1, constraint_noise=0.02)
    res = optimize(make_optimizer(name, 3, seed=0, **kw), obj, budget, seed=1, heldout_trials=64)
    assert res.gamma_source == "heldout" and res.heldout is not None
    assert res.heldout.trials == 64 and res.heldout_episodes == 64
    assert res.gamma_sem is not None and 0 < res.gamma_sem < 0.05
    assert obj.true_fitness(res.x) > 0.9, res.x
    assert len(res.history) == res.evaluations
    eps = [e.episodes for e in res.history]
    assert eps == sorted(eps) and eps[-1] == res.episodes
    assert [e.index for e in res.history] == list(range(res.evaluations))
    # Held-out seeds were never used by the search.
    seen = {s for e in res.history for s in e.result.seeds}
    assert seen.isdisjoint(res.heldout.seeds)


def test_crn_seeds_per_ask() -> None:
    obj = Recording(QuadraticObjective(noise=0.2))
    res = optimize(make_optimizer("cmaes", 3, seed=0), obj, 200, seed=9, heldout_trials=0)
    for k, (X, seeds) in enumerate(obj.calls):
        assert seeds == trial_seeds(9, k, 8)
        # every candidate of the batch was evaluated on the same seeds
        assert all(e.result.seeds == tuple(seeds) for e in res.history if e.ask == k)
        assert len({e.ask for e in res.history if e.ask == k}) == 1
        assert X.shape[0] == sum(e.ask == k for e in res.history)
    assert len({tuple(s) for _, s in obj.calls}) == len(obj.calls)  # fresh seeds per ask


def test_crn_makes_batch_ranking_exact() -> None:
    # Additive per-seed noise cancels between candidates of one ask: the
    # fitness differences within a batch are the noise-free ones.
    obj = QuadraticObjective(noise=0.05)
    X = np.array([[0.4, 0.5, 0.5], [0.3, 0.7, 0.3], [0.5, 0.3, 0.6]])
    r = obj.evaluate(X, trial_seeds(0, 0, 8))
    f = np.array([x.fitness for x in r])
    true = obj.true_fitness(X)
    np.testing.assert_allclose(f - f[0], true - true[0], atol=1e-12)
    assert not np.allclose(f, true)  # but each estimate is noisy


def test_trial_and_heldout_seeds() -> None:
    a = trial_seeds(3, 0, 8)
    assert a == trial_seeds(3, 0, 8)
    assert a != trial_seeds(3, 1, 8) and a != trial_seeds(4, 0, 8)
    assert all(0 <= s < 2**63 for s in a)
    h = heldout_seeds(3, 64)
    assert len(set(h)) == 64
    search = {s for k in range(200) for s in trial_seeds(3, k, 8)}
    assert search.isdisjoint(h)
    with pytest.raises(ValueError, match="trials"):
        trial_seeds(3, 0, 0)


@pytest.mark.parametrize("budget", [48, 100, 203, 400])
@pytest.mark.parametrize("name", ["ga", "cmaes", "sa", "random"])
def test_every_optimizer_spends_95_to_100_percent_of_the_budget(name: str, budget: int) -> None:
    obj = QuadraticObjective()
    batches: list[Batch] = []
    opt = make_optimizer(name, 3, seed=0)
    res = optimize(opt, obj, budget, seed=0, callbacks=[batches.append], heldout_trials=0)
    # The largest multiple of the 8 trials not above the budget: the last batch is trimmed.
    assert res.episodes == budget - budget % 8
    assert 0.95 * budget <= res.episodes <= budget
    assert res.stop == {"budget": budget}
    assert obj.episodes == res.episodes  # the driver counted what the objective spent
    assert batches[-1].episodes == res.episodes
    assert sum(len(b.results) for b in batches) == res.evaluations == len(res.history)
    # A trimmed batch is counted (and may hold the incumbent) but not told to the algorithm.
    sizes = [len(b.results) for b in batches]
    if sizes[-1] < max(sizes):
        assert opt.stop() == {"truncated": sizes[-1]}


def test_heldout_is_reported_apart_from_the_budget() -> None:
    obj = QuadraticObjective(noise=0.1)
    res = optimize(make_optimizer("random", 3, seed=0), obj, 96, seed=0)  # held-out by default
    assert res.episodes == 96 and res.heldout is not None and res.heldout_episodes == 64
    assert obj.episodes == 96 + 64


def test_budget_below_one_evaluation_is_refused() -> None:
    with pytest.raises(ValueError, match="cannot pay for one evaluation"):
        optimize(make_optimizer("random", 3), QuadraticObjective(), 7, 0)


def test_callback_can_stop_the_run() -> None:
    seen: list[int] = []

    def cb(batch: Batch) -> bool:
        seen.append(batch.ask)
        return batch.ask == 2

    res = optimize(make_optimizer("random", 3, seed=0), QuadraticObjective(), 10_000, 0, [cb])
    assert seen == [0, 1, 2]
    assert res.stop == {"callback": 0}
    assert res.evaluations == 3 * 16


def test_driver_rejects_bad_arguments() -> None:
    obj = QuadraticObjective()
    with pytest.raises(ValueError, match="budget"):
        optimize(make_optimizer("ga", 3), obj, -5, 0)
    with pytest.raises(ValueError, match="budget"):
        optimize(make_optimizer("ga", 3), obj, 0, 0)
    with pytest.raises(ValueError, match="stops by itself"):
        optimize(make_optimizer("random", 3), obj, None, 0)
    with pytest.raises(ValueError, match="seed"):
        optimize(make_optimizer("ga", 3), obj, 100, -1)
    with pytest.raises(ValueError, match="dim"):
        optimize(make_optimizer("ga", 4), obj, 100, 0)

    class Short(Recording):
        def evaluate(self, candidates, seeds):  # type: ignore[no-untyped-def]
            return super().evaluate(candidates, seeds)[:-1]

    with pytest.raises(ValueError, match="results"):
        optimize(make_optimizer("random", 3), Short(obj), 100, 0)


@pytest.mark.parametrize(("name", "kw", "budget"), CASES, ids=[c[0] for c in CASES])
def test_the_recommendation_is_the_incumbent_and_gamma_is_its_gamma(
    name: str, kw: dict, budget: int | None
) -> None:
    obj = QuadraticObjective(noise=0.2)
    opt = make_optimizer(name, 3, seed=4, **kw)
    res = optimize(opt, obj, budget, seed=2)
    # The incumbent: the best feasible candidate the run evaluated.
    assert res.best_seen_x is not None
    np.testing.assert_array_equal(res.x, res.best_seen_x)
    assert any(np.array_equal(e.x, res.x) for e in res.history)
    # The headline is the gamma of x on held-out trials, not the (biased) search fitness.
    assert res.heldout is not None and res.gamma == res.heldout.gamma
    held = obj.evaluate(res.x[None, :], list(res.heldout.seeds))[0]
    assert res.gamma == held.fitness
    # Without held-out trials gamma is the search fitness of x.
    plain = optimize(make_optimizer(name, 3, seed=4, **kw), obj, budget, seed=2, heldout_trials=0)
    assert plain.gamma_source == "search" and plain.gamma == plain.best_seen_gamma
