"""What the recipes for other libraries share (examples/benchmark_{scipy_de,optuna,nevergrad}.py).

Each recipe builds a named problem whose callable seed stream starts at the
run's seed (`start`), lets the other library search with `objective.batch`,
and re-evaluates its recommendation on held-out trials the search never saw
(`finish`); `recipe_parser` has their common flags.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.evaluation.heldout import evaluate_heldout, heldout_seeds
from optimizers.evaluation.objective import FlockObjective

__all__ = ["finish", "recipe_parser", "start"]


def start(problem: str, trials: int, seed: int, **env_kwargs: Any) -> FlockObjective:
    """The problem's objective, its callable's call k drawing `trial_seeds(seed, k, trials)`."""
    from optimizers.problems import make_problem

    objective = make_problem(problem, trials, **env_kwargs)
    objective.reset_stream(seed)
    return objective


def finish(
    objective: FlockObjective,
    x: npt.ArrayLike,
    seed: int,
    heldout_trials: int,
    search_value: float | None = None,
) -> dict[str, Any]:
    """The recommendation `x` re-evaluated on `heldout_trials` held-out seeds of `seed`.

    Returns:
        {"x", "search_value" (if given), "heldout_gamma", "heldout_feasible",
        "episodes"}: episodes are those of the search (held-out ones apart).
    """
    held = evaluate_heldout(objective, x, heldout_seeds(seed, heldout_trials))
    out: dict[str, Any] = {"x": np.asarray(x, dtype=np.float64).tolist()}
    if search_value is not None:
        out["search_value"] = float(search_value)
    return out | {
        "heldout_gamma": held.gamma,
        "heldout_feasible": held.feasible,
        "episodes": objective.episodes - held.trials,
    }


def recipe_parser(description: str) -> argparse.ArgumentParser:
    """A parser with the recipes' common flags: --problem, --trials, --heldout-trials, --seed."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--problem", default="metric")
    ap.add_argument("--trials", type=int, default=8)
    ap.add_argument("--heldout-trials", type=int, default=32)
    ap.add_argument("--seed", type=int, default=0)
    return ap
