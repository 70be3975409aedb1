"""The incumbent: best feasible by fitness, else fewest violations then fitness."""

from __future__ import annotations

import json

import numpy as np

from optimizers import EvalResult
from optimizers.common.incumbent import Incumbent


def res(fitness: float, violations: int, trials: int = 4) -> EvalResult:
    bad = [i < violations for i in range(trials)]
    return EvalResult.from_trials([fitness] * trials, bad, [False] * trials, range(trials))


def test_feasible_beats_infeasible_and_ties_keep_the_first() -> None:
    inc = Incumbent()
    assert inc.best() is None
    inc.update(np.array([0.1, 0.1]), res(0.9, 2))
    inc.update(np.array([0.2, 0.2]), res(0.5, 1))
    # Nothing feasible: fewest violations wins, whatever the fitness.
    np.testing.assert_array_equal(inc.best(), [0.2, 0.2])
    assert inc.x is None
    inc.update(np.array([0.3, 0.3]), res(0.4, 0))
    inc.update(np.array([0.4, 0.4]), res(0.4, 0))  # equal fitness: the first stays
    inc.update(np.array([0.5, 0.5]), res(0.95, 1))  # higher, but infeasible
    np.testing.assert_array_equal(inc.best(), [0.3, 0.3])
    assert inc.result is not None and inc.result.fitness == 0.4


def test_round_trip_through_json() -> None:
    inc = Incumbent()
    x = np.array([0.25, 0.75])
    inc.update(x, res(0.6, 0))
    x[0] = 0.0  # the incumbent holds a copy
    back = Incumbent.from_dict(json.loads(json.dumps(inc.to_dict())))
    np.testing.assert_array_equal(back.x, [0.25, 0.75])
    assert back.result == inc.result and back.any_result == inc.any_result
