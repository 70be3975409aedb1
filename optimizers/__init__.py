"""Black-box optimisers of the flock's interaction weights J.

The suite MAXIMISES the fitness, the mean gamma(1) over the trials of a
candidate, subject to feasibility (no trial collided or broke up). Every
optimiser follows one batch ask/tell contract (`Optimizer`), spends one budget
currency (simulated episodes) through one loop (`optimize`), and is built by
name (`make_optimizer`: "ga", "cmaes", "sa", "random", plus registered ones).
One run, as `flock-opt optimize` does it: `run(RunConfig(...)) -> RunResult`.
"""

from optimizers.algorithms.cmaes import CMAES
from optimizers.algorithms.ga import GA
from optimizers.algorithms.random_search import RandomSearch
from optimizers.algorithms.sa import SimulatedAnnealing
from optimizers.common.base import Optimizer
from optimizers.common.registry import (
    REGISTRY,
    available,
    get_optimizer_class,
    make_optimizer,
    optimizer_from_state_dict,
    register,
)
from optimizers.common.types import EvalResult, Evaluation, Objective, Result
from optimizers.evaluation.objective import FlockObjective
from optimizers.runs import RunConfig, RunResult, run
from optimizers.runs.driver import Batch, heldout_seeds, optimize, trial_seeds

__all__ = [
    "CMAES",
    "GA",
    "REGISTRY",
    "Batch",
    "EvalResult",
    "Evaluation",
    "FlockObjective",
    "Objective",
    "Optimizer",
    "RandomSearch",
    "Result",
    "RunConfig",
    "RunResult",
    "SimulatedAnnealing",
    "available",
    "get_optimizer_class",
    "heldout_seeds",
    "make_optimizer",
    "optimize",
    "optimizer_from_state_dict",
    "register",
    "run",
    "trial_seeds",
]
