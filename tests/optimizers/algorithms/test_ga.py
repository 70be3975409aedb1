"""The GA (SPEC section 8): its state machine, selection with elitism, records, parameters."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from optimizers import GA, EvalResult, optimize
from optimizers.common.testing import QuadraticObjective

Judge = Callable[[np.ndarray, GA], tuple[float, bool]]


def res(fitness: float, feasible: bool, trials: int = 8) -> EvalResult:
    return EvalResult.from_trials(
        [fitness] * trials, [not feasible] * trials, [False] * trials, range(trials)
    )


def step(ga: GA, judge: Judge) -> np.ndarray:
    X = ga.ask()
    ga.tell(X, [res(*judge(x, ga)) for x in X])
    return X


def run_until(ga: GA, judge: Judge, phase: str, generation: int | None = None) -> None:
    for _ in range(10_000):
        if ga.phase == phase and (generation is None or ga.generation == generation):
            return
        step(ga, judge)
    raise AssertionError("phase never reached")


def smooth(x: np.ndarray, ga: GA) -> tuple[float, bool]:
    return float(1.0 - np.sum((x - 0.6) ** 2)) * 0.45, True


def on_grid(X: np.ndarray) -> bool:
    return bool(np.allclose(X * 1000, np.round(X * 1000), atol=1e-9, rtol=0))


# --------------------------------------------------------------- the machine
def test_elitism_keeps_reevaluated_elite_if_feasible() -> None:
    ga = GA(3, seed=1)
    run_until(ga, smooth, "select", 1)
    fit = [f for _, f in ga.state.I]
    elite = ga.state.I[int(np.argmax(fit))][0]
    X = ga.ask()
    np.testing.assert_array_equal(X[0], elite)  # the elite is re-evaluated first
    rs = [res(0.123, True) if list(x) == elite else res(0.3, True) for x in X]
    ga.tell(X, rs)
    while ga.phase == "select":
        step(ga, lambda x, g: (0.3, True))
    U, f = ga.population
    hits = [i for i, x in enumerate(U) if x.tolist() == elite]
    assert hits, "the feasible elite must survive"
    assert all(f[i] == pytest.approx(0.123) for i in hits)  # with its new fitness
    assert ga.generations[-1]["generation"] == 1


def test_elitism_drops_elite_infeasible_on_reevaluation() -> None:
    ga = GA(3, seed=1)
    run_until(ga, smooth, "select", 1)
    fit = [f for _, f in ga.state.I]
    elite = ga.state.I[int(np.argmax(fit))][0]

    def judge(x: np.ndarray, g: GA) -> tuple[float, bool]:
        return 0.3, x.tolist() != elite

    while ga.phase == "select":
        step(ga, judge)
    U, _ = ga.population
    assert len(U) == 10
    assert all(x.tolist() != elite for x in U)


def test_initialisation_respects_gamma_max0_and_feasibility() -> None:
    ga = GA(3, seed=3, gamma_max0=0.5)
    asked = []

    def judge(x: np.ndarray, g: GA) -> tuple[float, bool]:
        asked.append(x.copy())
        return float(x[0]), bool(x[1] < 0.5)  # fitness = x0, feasible iff x1 < 0.5

    run_until(ga, judge, "crossover")
    U, f = ga.population
    assert len(U) == 10
    assert np.all(f <= 0.5) and np.all(U[:, 1] < 0.5)
    assert ga.generations[0]["generation"] == 0
    assert on_grid(np.array(asked))


def test_initialisation_fallback_and_failure() -> None:
    # Feasible only above gamma_max0: U is filled from those after init_rounds.
    ga = GA(3, seed=0, init_rounds=3)
    run_until(ga, lambda x, g: (0.9, bool(x[0] < 0.5)), "crossover")
    assert len(ga.population[1]) == 10 and ga.n_asks == 3
    # Nothing feasible: a bounded number of asks, then stop with a reason.
    ga = GA(3, seed=0, init_rounds=4)
    for _ in range(4):
        step(ga, lambda x, g: (0.3, False))
    assert "init_failed" in ga.stop()
    with pytest.raises(RuntimeError):
        ga.ask()


def test_bounded_tries_when_everything_becomes_infeasible() -> None:
    ga = GA(3, seed=0, max_rounds=5)
    run_until(ga, smooth, "crossover", 1)
    n = 0
    while not ga.stop():
        step(ga, lambda x, g: (0.3, False))
        n += 1
    assert ga.stop() == {"population_extinct": 1}
    assert n <= 5 * 4  # crossover, local, global, selection: at most max_rounds asks each


def test_paper_defaults_and_records() -> None:
    ga = GA(3, seed=4)
    hp = ga.hyperparameters
    assert (hp["generations"], hp["population"], hp["gamma_max0"]) == (25, 10, 0.5)
    assert (hp["n_crossover"], hp["n_local"], hp["n_global"]) == (1, 2, 1)
    obj = QuadraticObjective(noise=0.02)
    batches = []
    res = optimize(ga, obj, None, seed=0, callbacks=[batches.append])
    assert res.stop == {"generations": 25}
    assert [r["generation"] for r in ga.generations] == list(range(26))
    for r in ga.generations:
        assert r["min"] <= r["mean"] <= r["max"] == r["best_fitness"]
        assert max(r["best_J"]) == pytest.approx(1.0)
        np.testing.assert_allclose(np.array(r["best_J"]) * max(r["best_x"]), r["best_x"])
        assert r["population"] == 10
    assert ga.generations[-1]["evaluations"] == res.evaluations
    assert ga.generations[-1]["episodes"] == res.episodes
    assert ga.generations[-1]["max"] > ga.generations[0]["max"] + 0.3
    X = np.vstack([b.candidates for b in batches])
    assert on_grid(X) and X.min() >= 0.001 and X.max() <= 0.999
    # Phases and batch sizes of one generation: crossover 1 pair, 2 local, 1 global.
    gen3 = [(b.phase, len(b.results)) for b in batches if b.generation == 3]
    assert gen3[0] == ("crossover", 2)
    assert ("local", 2) in gen3 and ("global", 1) in gen3
    assert gen3[-1][0] == "select"
    assert all(n <= 10 for p, n in gen3 if p == "select")


def test_recommend_is_the_incumbent_also_during_the_initialisation() -> None:
    # Cut short during the initialisation, U holds only members with fitness <=
    # gamma_max0; the GA must still recommend the best feasible candidate it found.
    ga = GA(3, seed=5, generations=3)
    res = optimize(ga, QuadraticObjective(), 48, 0, heldout_trials=0)
    assert ga.phase == "init" and ga.best_fitness is not None and ga.best_fitness > 0.5
    _, f = ga.population
    assert f.size == 0 or f.max() <= 0.5
    np.testing.assert_array_equal(res.x, ga.best_x)
    assert res.gamma == ga.best_fitness
    # After whole generations too: the incumbent, not U's elite.
    ga = GA(3, seed=5, generations=3)
    optimize(ga, QuadraticObjective(), None, 0, heldout_trials=0)
    np.testing.assert_array_equal(ga.recommend(), ga.best_x)


def test_bad_hyperparameters() -> None:
    with pytest.raises(TypeError):
        GA(3, mutation_rate=0.1)  # type: ignore[call-arg]
    with pytest.raises(ValueError, match="population"):
        GA(3, population=1)
    with pytest.raises(ValueError, match="local_step"):
        GA(3, local_step=(0.0001, 0.01))
