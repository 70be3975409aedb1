"""The Optimizer contract (optimizers.common.base) for every ask/tell optimiser: state_dict
round trips, determinism, and the bad-input errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from optimizers import (
    EvalResult,
    Optimizer,
    make_optimizer,
    optimize,
    optimizer_from_state_dict,
    trial_seeds,
)
from optimizers.common.testing import QuadraticObjective

NAMES = ["ga", "cmaes", "sa", "random"]
OBJ = QuadraticObjective(noise=0.05, constraint_noise=0.05)


def one_step(opt: Optimizer, seed: int = 0) -> np.ndarray:
    k = opt.n_asks
    X = opt.ask()
    opt.tell(X, OBJ.evaluate(X, trial_seeds(seed, k, 8)))
    return X


def json_round_trip(state: dict) -> dict:
    return json.loads(json.dumps(state))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("steps", [0, 3, 40])
def test_state_dict_round_trip_gives_identical_asks(name: str, steps: int) -> None:
    opt = make_optimizer(name, 3, seed=7)
    for _ in range(steps):
        if opt.stop():
            break
        one_step(opt)
    clone = optimizer_from_state_dict(json_round_trip(opt.state_dict()))
    assert type(clone) is type(opt) and clone.n_asks == opt.n_asks
    for _ in range(12):
        if opt.stop():
            assert clone.stop() == opt.stop()
            break
        a, b = one_step(opt), one_step(clone)
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(opt.recommend(), clone.recommend())
    assert opt.best_fitness == clone.best_fitness and opt.episodes == clone.episodes


@pytest.mark.parametrize("name", NAMES)
def test_state_dict_with_pending_ask(name: str) -> None:
    opt = make_optimizer(name, 3, seed=3)
    for _ in range(4):
        one_step(opt)
    X = opt.ask()
    clone = make_optimizer(name, 3, seed=3)
    clone.load_state_dict(json_round_trip(opt.state_dict()))
    assert clone.pending
    r = OBJ.evaluate(X, trial_seeds(0, 4, 8))
    opt.tell(X, r)
    clone.tell(X, r)
    for _ in range(5):
        np.testing.assert_array_equal(one_step(opt), one_step(clone))


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_run_other_seed_other_run(name: str) -> None:
    def run(opt_seed: int, run_seed: int) -> list:
        res = optimize(make_optimizer(name, 3, seed=opt_seed), OBJ, 300, run_seed)
        return [(e.x, e.result.fitness, e.result.seeds) for e in res.history]

    assert run(1, 2) == run(1, 2)
    assert run(1, 2) != run(5, 2)
    assert run(1, 2) != run(1, 6)


def test_load_state_dict_refuses_another_optimizer() -> None:
    state = make_optimizer("ga", 3, seed=0).state_dict()
    with pytest.raises(ValueError, match="seed"):
        make_optimizer("ga", 3, seed=1).load_state_dict(state)
    with pytest.raises(ValueError, match="hyperparameters"):
        make_optimizer("ga", 3, seed=0, population=12).load_state_dict(state)
    with pytest.raises(ValueError, match="name"):
        make_optimizer("sa", 3, seed=0).load_state_dict(state)


@pytest.mark.parametrize("name", NAMES)
def test_tell_rejects_bad_candidates_and_results(name: str) -> None:
    opt = make_optimizer(name, 3, seed=0)
    X = opt.ask()
    r = OBJ.evaluate(X, [1, 2])
    outside = X.copy()
    outside[0, 0] = 1.5
    with pytest.raises(ValueError, match="outside the bounds"):
        opt.tell(outside, r)
    other = X.copy()
    other[0, 0] = 0.5 if X[0, 0] != 0.5 else 0.6
    with pytest.raises(ValueError, match="differ"):
        opt.tell(other, r)
    with pytest.raises(ValueError, match="shape"):
        opt.tell(X[:-1] if len(X) > 1 else np.vstack([X, X]), r)
    with pytest.raises(ValueError, match="results"):
        opt.tell(X, r[:-1])
    with pytest.raises(ValueError, match="EvalResult"):
        opt.tell(X, [0.5] * len(X))  # type: ignore[list-item]
    nan = X.copy()
    nan[0, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        opt.tell(nan, r)
    with pytest.raises(RuntimeError, match="tell"):
        opt.ask()  # still pending: the failed tells changed nothing
    opt.tell(X, r)
    with pytest.raises(RuntimeError, match="pending"):
        opt.tell(X, r)
    assert opt.evaluations == len(X)


@pytest.mark.parametrize("name", NAMES)
def test_asks_are_inside_bounds(name: str) -> None:
    opt = make_optimizer(name, 2, lower=[0.2, 0.4], upper=[0.3, 0.9], seed=0)
    obj = QuadraticObjective(dim=2, lower=np.array([0.2, 0.4]), upper=np.array([0.3, 0.9]))
    for _ in range(10):
        X = opt.ask()
        assert X.shape[1] == 2
        assert np.all((X >= [0.2, 0.4]) & (X <= [0.3, 0.9]))
        opt.tell(X, obj.evaluate(X, [0, 1]))
    assert np.all((opt.recommend() >= [0.2, 0.4]) & (opt.recommend() <= [0.3, 0.9]))


def test_ask_clips_subclass_output_into_bounds() -> None:
    class Wild(Optimizer):
        name = "wild"

        def _ask(self) -> np.ndarray:
            return np.array([[-1.0, 0.5], [0.5, 2.0]])

        def _tell(self, candidates: np.ndarray, results: list[EvalResult]) -> None:
            pass

    X = Wild(2).ask()
    np.testing.assert_array_equal(X, [[0.001, 0.5], [0.5, 0.999]])


@pytest.mark.parametrize("name", NAMES)
def test_unknown_hyperparameter_is_a_type_error(name: str) -> None:
    with pytest.raises(TypeError):
        make_optimizer(name, 3, learning_rate=0.1)


@pytest.mark.parametrize(
    ("name", "kw"),
    [
        ("cmaes", {"sigma0": -1.0}),
        ("cmaes", {"options": {"seed": 3}}),
        ("sa", {"T0": 0.0}),
        ("sa", {"T_final": 1.0, "T0": 0.1}),
        ("random", {"method": "halton"}),
        ("random", {"batch_size": 0}),
        ("ga", {"generations": 0}),
    ],
)
def test_bad_hyperparameter_value_is_a_value_error(name: str, kw: dict) -> None:
    with pytest.raises(ValueError):
        make_optimizer(name, 3, **kw)


def test_bad_constructor_arguments() -> None:
    with pytest.raises(ValueError, match="dim"):
        make_optimizer("ga", 0)
    with pytest.raises(ValueError, match="lower must be < upper"):
        make_optimizer("ga", 2, lower=0.5, upper=0.5)
    with pytest.raises(ValueError, match="shape"):
        make_optimizer("ga", 3, lower=[0.1, 0.2])
    with pytest.raises(ValueError, match="seed"):
        make_optimizer("ga", 3, seed=-2)
    with pytest.raises(ValueError, match="unknown optimizer 'nope'"):
        make_optimizer("nope", 3)
    with pytest.raises(RuntimeError, match="before any result"):
        make_optimizer("sa", 3).recommend()
