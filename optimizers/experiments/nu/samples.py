"""The per-trial outcomes of a nu run (`Samples`) and the definitions of nu(>= g) and gamma_c.

See `optimizers.experiments.nu.stats` for the definitions and their uncertainties.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.evaluation.stats import nan_mean_sem_sd as mean_sem

__all__ = ["Samples", "gamma_c", "survival"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Samples:
    """The per-trial outcomes of M weight vectors.

    Attributes:
        J: (M, K) weights as run.
        block: (M,) int, the seed block of each J (J of one block share trial seeds).
        gammas: (M, T) per-trial gamma(1) (all-dropped trials already 1/3).
        collided: (M, T) bool.
        broke_up: (M, T) bool.
    """

    J: Array
    block: npt.NDArray[np.int64]
    gammas: Array
    collided: npt.NDArray[np.bool_]
    broke_up: npt.NDArray[np.bool_]

    @property
    def M(self) -> int:
        """Number of weight vectors."""
        return int(self.J.shape[0])

    @property
    def T(self) -> int:
        """Trials per weight vector."""
        return int(self.gammas.shape[1])

    def prefix(self, trials: int) -> Samples:
        """The same J with only their first `trials` trials."""
        if not 1 <= trials <= self.T:
            raise ValueError(f"trials must be in [1, {self.T}], got {trials}")
        return Samples(
            self.J,
            self.block,
            self.gammas[:, :trials],
            self.collided[:, :trials],
            self.broke_up[:, :trials],
        )

    @property
    def feasible(self) -> npt.NDArray[np.bool_]:
        """(M,) no trial collided or broke up."""
        return ~(self.collided.any(axis=1) | self.broke_up.any(axis=1))

    def gamma_stats(self) -> tuple[Array, Array]:
        """Mean and SEM of gamma(1) over each J's trials, (M,) each (SEM NaN for T = 1)."""
        mean, sem, _ = mean_sem(self.gammas, axis=1)
        return mean, sem

    def per_j(self) -> dict[str, Any]:
        """Per-J columns: feasible, gamma mean and SEM, FC and breaking-up rate."""
        mean, sem = self.gamma_stats()
        return {
            "feasible": self.feasible,
            "gamma": mean,
            "gamma_sem": sem,
            "fc": self.collided.mean(axis=1),
            "breakup_rate": self.broke_up.mean(axis=1),
        }


def survival(gamma: Array, feasible: npt.NDArray[np.bool_], grid: Array) -> Array:
    """nu(>= g) on a grid: the share of all M vectors that are feasible with gamma_J >= g.

    Args:
        gamma: (M,) gamma_J.
        feasible: (M,) bool.
        grid: (G,) values g.

    Returns:
        (G,) nu(>= g).
    """
    g = np.sort(gamma[feasible])
    above = g.size - np.searchsorted(g, grid, side="left")
    return above / max(1, gamma.size)


def gamma_c(gamma: Array, feasible: npt.NDArray[np.bool_], resolution: float) -> float | None:
    """The largest g with nu(>= g) > resolution (module docstring); None if none.

    Args:
        gamma: (M,) gamma_J.
        feasible: (M,) bool.
        resolution: r in (0, 1).

    Returns:
        The (floor(r M) + 1)-th largest feasible gamma_J, or None.
    """
    k = math.floor(resolution * gamma.size) + 1
    g = gamma[feasible]
    if g.size < k:
        return None
    return float(np.partition(g, g.size - k)[g.size - k])
