"""optimizers/experiments/recipes.py: the recipes' shared start, held-out finish and flags."""

from __future__ import annotations

import numpy as np

from optimizers.common.seeds import heldout_seeds, trial_seeds
from optimizers.evaluation.heldout import evaluate_heldout
from optimizers.experiments.recipes import finish, recipe_parser, start

TINY = {"n_agents": 12, "n_samples": 2}


def test_start_streams_the_drivers_seeds_and_finish_reports_the_heldout_check():
    objective = start("metric", 2, 5, **TINY)
    assert objective.next_seeds() == trial_seeds(5, 0, 2)  # call 0 of stream 5
    objective.reset_stream(5)
    x = np.array([0.2, 0.9, 1.0])
    objective.batch(x[None, :])  # the search: one call of 2 trials
    out = finish(objective, x, 5, 3, search_value=0.5)
    assert list(out) == ["x", "search_value", "heldout_gamma", "heldout_feasible", "episodes"]
    assert out["episodes"] == 2  # the search's episodes; the 3 held-out ones apart
    ref = evaluate_heldout(start("metric", 2, 5, **TINY), x, heldout_seeds(5, 3))
    assert out["heldout_gamma"] == ref.gamma and out["heldout_feasible"] == ref.feasible
    assert "search_value" not in finish(objective, x, 5, 3)


def test_recipe_parser_has_the_common_flags():
    a = recipe_parser("x").parse_args(["--problem", "topological-cf", "--heldout-trials", "4"])
    assert (a.problem, a.trials, a.heldout_trials, a.seed) == ("topological-cf", 8, 4, 0)
