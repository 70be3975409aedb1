"""Recipe: scipy's differential evolution on the flock, vectorised through `objective.batch`.

    python examples/benchmark_scipy_de.py --problem metric --maxiter 10 --popsize 5

scipy minimises and, with `vectorized=True`, calls the function once per
generation with the whole population as a (d, S) array; `objective.batch`
takes (S, d) and simulates all S x trials flocks in one batch (all members
of a generation share their trial seeds: common random numbers). The value
is the callable's constraint convention (`FlockObjective.value`): mean
gamma(1) when no trial collided or broke up, minus the share of violating
trials otherwise, so an infeasible J ranks below every feasible one. The
recommendation is re-evaluated on held-out trials the search never saw.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution

from optimizers.experiments.recipes import finish, recipe_parser, start


def run(
    problem: str = "metric",
    *,
    maxiter: int = 10,
    popsize: int = 5,
    trials: int = 8,
    heldout_trials: int = 32,
    seed: int = 0,
    **env_kwargs: Any,
) -> dict[str, Any]:
    """Run scipy's DE on a problem; return the recommendation and its held-out gamma."""
    objective = start(problem, trials, seed, **env_kwargs)  # call k: trial_seeds(seed, k, trials)
    bounds = list(zip(objective.lower, objective.upper, strict=True))
    result = differential_evolution(
        lambda X: -objective.batch(np.asarray(X).T),  # (d, S) -> (S,) losses
        bounds,
        vectorized=True,
        updating="deferred",  # required by vectorized=True
        popsize=popsize,
        maxiter=maxiter,
        polish=False,  # polishing would call L-BFGS-B on a noisy function
        seed=seed,
        tol=0.0,  # spend maxiter: the noisy fitness never "converges"
    )
    return finish(objective, result.x, seed, heldout_trials, search_value=float(-result.fun))


def main(argv: Sequence[str] | None = None) -> int:
    ap = recipe_parser(__doc__.splitlines()[0])
    ap.add_argument("--maxiter", type=int, default=10)
    ap.add_argument("--popsize", type=int, default=5)
    a = ap.parse_args(argv)
    out = run(a.problem, maxiter=a.maxiter, popsize=a.popsize, trials=a.trials,
              heldout_trials=a.heldout_trials, seed=a.seed)  # fmt: skip
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
