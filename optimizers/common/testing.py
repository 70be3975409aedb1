"""A cheap analytic stand-in for the flock objective, for tests and examples.

`QuadraticObjective` mimics the flock's interface and its two hard parts,
noise and a feasibility constraint, in microseconds:

    f(x)        = max(0, 1 - |x - x*|^2)                 the noise-free fitness
    gamma_t(x)  = f(x) + noise * z_t,                    z_t ~ N(0, 1) drawn from seeds[t]
    violated_t  = x_0 + x_1 + constraint_noise * e_t > limit,   e_t ~ N(0, 1) from seeds[t]

gamma_t is not clipped to [0, 1], so that the noise is unbiased (the
best-seen fitness then shows the winner's curse the held-out evaluation
corrects). A violated trial is reported as "collided". The per-trial perturbations
depend on the seed only, so candidates of one batch see the same z_t
(common random numbers): under CRN the ranking of a batch is exact. The
default optimum x* = (0.7, 0.7, 0.5) sits near the constraint
x_0 + x_1 <= 1.5, as the flock's optimum sits near the collision boundary.
It is picklable, so the process and Ray backends can carry it too.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from optimizers.common.eval_result import EvalResult

__all__ = ["QuadraticObjective"]


@dataclass
class QuadraticObjective:
    """Noisy constrained quadratic on the box (module docstring).

    Attributes:
        dim: Number of genes (>= 2).
        optimum: (dim,) x*; default (0.7, 0.7, 0.5, 0.5, ...).
        noise: Std of the per-trial additive noise on gamma.
        constraint_noise: Std of the per-trial noise on the constraint.
        limit: Constraint x_0 + x_1 <= limit.
        trials: Trials per search evaluation.
        lower, upper: (dim,) box, default [0.001, 0.999].
        calls: Number of evaluate() calls so far; episodes: trials simulated.
    """

    dim: int = 3
    optimum: npt.NDArray[np.float64] | None = None
    noise: float = 0.0
    constraint_noise: float = 0.0
    limit: float = 1.5
    trials: int = 8
    lower: npt.NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    upper: npt.NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    calls: int = 0
    episodes: int = 0

    def __post_init__(self) -> None:
        if self.dim < 2:
            raise ValueError(f"dim must be >= 2, got {self.dim}")
        if self.optimum is None:
            self.optimum = np.array([0.7, 0.7] + [0.5] * (self.dim - 2))
        self.optimum = np.asarray(self.optimum, dtype=np.float64)
        if self.optimum.shape != (self.dim,):
            raise ValueError(f"optimum must have shape ({self.dim},), got {self.optimum.shape}")
        self.lower = np.full(self.dim, 0.001) if self.lower is None else np.asarray(self.lower)
        self.upper = np.full(self.dim, 0.999) if self.upper is None else np.asarray(self.upper)

    def true_fitness(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Noise-free f(x) for x (..., dim)."""
        x = np.asarray(x, dtype=np.float64)
        return np.maximum(0.0, 1.0 - np.sum((x - self.optimum) ** 2, axis=-1))

    def evaluate(self, candidates: npt.ArrayLike, seeds: Sequence[int]) -> list[EvalResult]:
        """One EvalResult per row of candidates (n, dim), trials = len(seeds)."""
        X = np.atleast_2d(np.asarray(candidates, dtype=np.float64))
        if X.shape[1] != self.dim:
            raise ValueError(f"candidates must have shape (n, {self.dim}), got {X.shape}")
        if len(seeds) < 1:
            raise ValueError("at least one trial seed is needed")
        draws = np.array([np.random.default_rng(int(s)).standard_normal(2) for s in seeds])
        z, e = draws[:, 0], draws[:, 1]
        f = self.true_fitness(X)  # (n,)
        gam = f[:, None] + self.noise * z[None, :]  # (n, trials)
        viol = (X[:, 0:1] + X[:, 1:2] + self.constraint_noise * e[None, :]) > self.limit
        no_break = np.zeros(len(seeds), dtype=bool)
        self.calls += 1
        self.episodes += X.shape[0] * len(seeds)
        return [
            EvalResult.from_trials(gam[i], viol[i], no_break, list(seeds))
            for i in range(X.shape[0])
        ]
