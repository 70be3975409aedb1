"""Recipe: nevergrad's ask/tell on the flock, with constraint violations for its penalties.

    python examples/benchmark_nevergrad.py --problem metric --budget 100 --batch 8

Each round asks `batch` candidates, evaluates them in one batched simulation
(`objective.batch`, common trial seeds within the round) and tells nevergrad
the loss -gamma(1) (the unpenalised fitness, `EvalResult.fitness`) with the
constraint violation (share of trials that collided or broke up,
`FlockObjective.violation`), which nevergrad's constraint handling turns into
its own penalty. The recommendation is re-evaluated on held-out trials.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import nevergrad as ng
import numpy as np

from optimizers.evaluation.objective import FlockObjective
from optimizers.experiments.recipes import finish, recipe_parser, start


def run(
    problem: str = "metric",
    *,
    budget: int = 100,
    batch: int = 8,
    optimizer: str = "NGOpt",
    trials: int = 8,
    heldout_trials: int = 32,
    seed: int = 0,
    **env_kwargs: Any,
) -> dict[str, Any]:
    """Run a nevergrad optimiser for `budget` candidate evaluations; held-out check at the end."""
    objective = start(problem, trials, seed, **env_kwargs)
    param = ng.p.Array(shape=(objective.dim,), lower=objective.lower, upper=objective.upper)
    param.random_state = np.random.RandomState(seed)  # nevergrad's own stream, not the global one
    opt = ng.optimizers.registry[optimizer](parametrization=param, budget=budget, num_workers=batch)
    told = 0
    while told < budget:
        cands = [opt.ask() for _ in range(min(batch, budget - told))]
        objective.batch(np.stack([c.value for c in cands]))
        for c, r in zip(cands, objective.last_results, strict=True):
            opt.tell(c, -r.fitness, constraint_violation=[FlockObjective.violation(r)])
        told += len(cands)
    x = np.asarray(opt.provide_recommendation().value, dtype=np.float64)
    return finish(objective, x, seed, heldout_trials)


def main(argv: Sequence[str] | None = None) -> int:
    ap = recipe_parser(__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=100, help="candidate evaluations")
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--optimizer", default="NGOpt")
    a = ap.parse_args(argv)
    out = run(a.problem, budget=a.budget, batch=a.batch, optimizer=a.optimizer, trials=a.trials,
              heldout_trials=a.heldout_trials, seed=a.seed)  # fmt: skip
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
