"""Random search with quasi-random designs from `scipy.stats.qmc` (the baseline).

Each ask draws the next `batch_size` points of one seeded design on [0, 1)^d
and scales them to the box, x = lower + (upper - lower) * u:
    "sobol": a scrambled Sobol' sequence (successive batches continue one
             sequence, so any prefix of 2**m points is balanced);
    "lhs":   Latin hypercube; each batch is an independent Latin hypercube
             of batch_size points.
No update rule: the recommendation is the best feasible candidate seen
(biased upwards under noise, like every best-of-n; the held-out evaluation
corrects the headline).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.stats import qmc

from optimizers.common.base import Optimizer
from optimizers.common.eval_result import EvalResult
from optimizers.common.params import Params
from optimizers.common.validation import check_positive_int

__all__ = ["RandomSearch", "RandomSearchParams", "RandomSearchState"]

METHODS = ("sobol", "lhs")


@dataclass(frozen=True)
class RandomSearchParams(Params):
    """Random search's hyperparameters.

    Attributes:
        method: "sobol" (default) or "lhs".
        batch_size: Points per ask (16; a power of 2 keeps Sobol' balanced).
        n_samples: Stop after this many points (the last batch is cut to
            fit); None = never stop by itself (a budget is then required).
    """

    method: str = "sobol"
    batch_size: int = 16
    n_samples: int | None = None

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        self._set("batch_size", check_positive_int("batch_size", self.batch_size))
        if self.n_samples is not None:
            self._set("n_samples", check_positive_int("n_samples", self.n_samples))


@dataclass
class RandomSearchState:
    """The design: its seed and the batch sizes drawn (replayed on load).

    Attributes:
        engine_seed: Seed of the scipy QMC engine.
        drawn: Points drawn per ask so far.
        method: The design's method (not saved: it is a hyperparameter).
        dim: Dimension of the design (not saved).
        engine: The QMC engine, positioned after `drawn` points.
    """

    engine_seed: int
    drawn: list[int] = field(default_factory=list)
    method: str = "sobol"
    dim: int = 1
    engine: qmc.QMCEngine = field(init=False, repr=False)

    def __post_init__(self) -> None:
        rng = np.random.default_rng(self.engine_seed)
        cls = qmc.Sobol if self.method == "sobol" else qmc.LatinHypercube
        try:
            self.engine = cls(self.dim, scramble=True, rng=rng)
        except TypeError:  # scipy < 1.15 calls it `seed`
            self.engine = cls(self.dim, scramble=True, seed=rng)
        for n in self.drawn:  # replay the batches drawn so far
            self._random(n)

    def draw(self, n: int) -> npt.NDArray[np.float64]:
        """The next n points of the design, (n, dim) in [0, 1)."""
        self.drawn.append(n)
        return self._random(n)

    def _random(self, n: int) -> npt.NDArray[np.float64]:
        with warnings.catch_warnings():
            # Sobol' warns when a batch is not a power of 2; the sequence as a
            # whole is still the seeded Sobol' sequence.
            warnings.filterwarnings("ignore", message=".*balance properties.*")
            return self.engine.random(n)

    def to_dict(self) -> dict[str, Any]:
        """{"engine_seed", "drawn"} (the engine is rebuilt from them)."""
        return {"engine_seed": self.engine_seed, "drawn": list(self.drawn)}


class RandomSearch(Optimizer):
    """Sobol' or Latin-hypercube sampling of the box, in batches.

    Args:
        dim: Number of genes.
        lower, upper: Box, default [0.001, 0.999].
        seed: Seed of the design.
        **hyperparameters: The fields of `RandomSearchParams` (unknown: TypeError).
    """

    name = "random"

    Params = RandomSearchParams

    def _init(self) -> RandomSearchState:
        self.phase = self.params.method
        engine_seed = int(self.rng.integers(2**63))
        return RandomSearchState(engine_seed, method=self.params.method, dim=self.dim)

    @property
    def terminates(self) -> bool:
        """True iff n_samples is set."""
        return self.params.n_samples is not None

    def _stop(self) -> dict[str, Any]:
        if self.params.n_samples is not None and sum(self.state.drawn) >= self.params.n_samples:
            return {"n_samples": self.params.n_samples}
        return {}

    def _ask(self) -> npt.NDArray[np.float64]:
        # x = lower + (upper - lower) u, u the next batch of the design (cut to n_samples).
        n = self.params.batch_size
        if self.params.n_samples is not None:
            n = min(n, self.params.n_samples - sum(self.state.drawn))
        return self.lower + (self.upper - self.lower) * self.state.draw(n)

    def _tell(self, candidates: npt.NDArray[np.float64], results: list[EvalResult]) -> None:
        # No update rule: the incumbent (the base's bookkeeping) is the recommendation.
        self.generation += 1

    def _load_state_dict(self, state: dict[str, Any]) -> None:
        self.state = RandomSearchState(
            int(state["engine_seed"]),
            [int(n) for n in state["drawn"]],
            method=self.params.method,
            dim=self.dim,
        )
