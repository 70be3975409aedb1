"""EvalResult: validation, the dropped-trial rule, the JSON round trip."""

from __future__ import annotations

import json

import numpy as np
import pytest

from optimizers import EvalResult


def test_eval_result_validation() -> None:
    with pytest.raises(ValueError, match="finite"):
        EvalResult(fitness=float("nan"), feasible=True)
    with pytest.raises(ValueError, match="length"):
        EvalResult(0.5, True, (0.5, 0.5), (False,), (False, False), (1, 2), 2)
    with pytest.raises(ValueError, match="feasible"):
        EvalResult(0.5, True, (0.5,), (True,), (False,), (1,), 1)
    r = EvalResult.from_trials([0.4, np.nan, 0.6], [0, 0, 0], [0, 1, 0], [5, 6, 7])
    # The all-dropped trial counts as 1/3 (isotropy), as in FlockObjective.
    assert r.fitness == pytest.approx((0.4 + 1 / 3 + 0.6) / 3)
    assert not r.feasible and r.violations == 1
    assert r.episodes == 3 and r.seeds == (5, 6, 7)
    back = EvalResult.from_dict(json.loads(json.dumps(r.to_dict())))
    assert back.fitness == r.fitness and back.seeds == r.seeds and np.isnan(back.gammas[1])
    assert EvalResult.from_trials([np.nan], [0], [0], [1]).fitness == pytest.approx(1 / 3)
