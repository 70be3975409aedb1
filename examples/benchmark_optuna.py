"""Recipe: optuna (TPE with constraints) on the flock, in batches through ask/tell.

    python examples/benchmark_optuna.py --problem metric --n-trials 100 --batch 8

Optuna's "trials" are candidate evaluations here (each one costs `--trials`
simulated flock trials). Each round asks `batch` optuna trials, evaluates
their J in one batched simulation (`objective.batch`) and tells optuna the
unpenalised gamma(1) (maximised); the constraint violation (share of flock
trials that collided or broke up, `FlockObjective.violation`; feasible iff
<= 0, optuna's convention) is set with `Trial.set_constraint`, which TPE's
constrained sampling reads (optuna >= 5; `constraints_func` before). The
recommendation is the best feasible optuna trial, re-evaluated on held-out
trials.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np
import optuna

from optimizers.evaluation.objective import FlockObjective
from optimizers.experiments.recipes import finish, recipe_parser, start


def run(
    problem: str = "metric",
    *,
    n_trials: int = 100,
    batch: int = 8,
    trials: int = 8,
    heldout_trials: int = 32,
    seed: int = 0,
    **env_kwargs: Any,
) -> dict[str, Any]:
    """Run TPE for `n_trials` candidate evaluations; held-out check of the best feasible one."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    objective = start(problem, trials, seed, **env_kwargs)
    sampler = optuna.samplers.TPESampler(seed=seed)
    study = optuna.create_study(direction="maximize", sampler=sampler)
    names = [f"x{i}" for i in range(objective.dim)]
    dists = {
        n: optuna.distributions.FloatDistribution(float(lo), float(hi))
        for n, lo, hi in zip(names, objective.lower, objective.upper, strict=True)
    }
    best: tuple[float, list[float]] | None = None
    done = 0
    while done < n_trials:
        asked = [study.ask(dists) for _ in range(min(batch, n_trials - done))]
        X = np.array([[t.params[n] for n in names] for t in asked])
        objective.batch(X)
        for t, x, r in zip(asked, X, objective.last_results, strict=True):
            t.set_user_attr("violation", FlockObjective.violation(r))
            t.set_constraint("violation", FlockObjective.violation(r))
            study.tell(t, r.fitness)
            if r.feasible and (best is None or r.fitness > best[0]):
                best = (r.fitness, x.tolist())
        done += len(asked)
    if best is None:  # nothing feasible: the trial with the fewest violations
        t = min(study.trials, key=lambda t: (t.user_attrs["violation"], -(t.value or 0.0)))
        best = (float(t.value or 0.0), [t.params[n] for n in names])
    return finish(objective, best[1], seed, heldout_trials, search_value=best[0])


def main(argv: Sequence[str] | None = None) -> int:
    ap = recipe_parser(__doc__.splitlines()[0])
    ap.add_argument("--n-trials", type=int, default=100, help="candidate evaluations")
    ap.add_argument("--batch", type=int, default=8)
    a = ap.parse_args(argv)
    out = run(a.problem, n_trials=a.n_trials, batch=a.batch, trials=a.trials,
              heldout_trials=a.heldout_trials, seed=a.seed)  # fmt: skip
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
