"""The objective as a plain callable for other suites (scipy, Optuna, Nevergrad, ...).

Seed stream. Call k of `__call__` / `batch` (k = 0, 1, ... counted per object,
both methods together) draws `trials` fresh trial seeds
`optimizers.common.seeds.trial_seeds(stream_seed, k, trials)`, the seeds the
driver gives the k-th ask of a run with seed `stream_seed`. All candidates of
one `batch` call share them (common random numbers within a batch); two calls
never do. `reset_stream(seed)` restarts the stream (stream_seed = seed,
k = 0); for common random numbers across calls pass `seeds=` explicitly.

Constraint convention (the value to MAXIMISE):

    value = fitness (mean gamma(1), in [0, 1])   if no trial collided or broke up
    value = -violations / trials  (in [-1, 0))   otherwise

so every infeasible J ranks below every feasible one (the GA's and CMA-ES's
rule, Deb 2000) and fewer violating trials rank higher. The full results of
the last call are kept in `last_results`: for penalty methods the constraint
violation is `violation(result)` = violations / trials, and the unpenalised
gamma is `result.fitness`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from optimizers.common.seeds import trial_seeds
from optimizers.common.types import EvalResult

__all__ = ["PlainCallable"]


class PlainCallable:
    """Mixin of `FlockObjective`: `batch`, `__call__` and their seed stream.

    The class it is mixed into provides `env_id`, `dim`, `trials` and
    `evaluate(candidates, seeds) -> list[EvalResult]`.
    """

    env_id: str
    dim: int
    trials: int

    evaluate: Callable[[npt.ArrayLike, Sequence[int]], list[EvalResult]]

    @staticmethod
    def value(result: EvalResult) -> float:
        """The callable's value of one EvalResult (the constraint convention above)."""
        if result.feasible:
            return float(result.fitness)
        return -PlainCallable.violation(result)

    @staticmethod
    def violation(result: EvalResult) -> float:
        """Constraint violation of one EvalResult: share of trials that collided or broke up."""
        return result.violations / max(result.trials, 1)

    def reset_stream(self, seed: int = 0) -> None:
        """Restart the callable's seed stream: the next call is call 0 of stream `seed`."""
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"stream seed must be an integer >= 0, got {seed!r}")
        self._stream = (int(seed), 0)

    @property
    def stream_seed(self) -> int:
        """Seed of the callable's trial-seed stream (0 until `reset_stream`)."""
        return getattr(self, "_stream", (0, 0))[0]

    @property
    def stream_calls(self) -> int:
        """Calls made on the stream so far (k of the next call)."""
        return getattr(self, "_stream", (0, 0))[1]

    def next_seeds(self) -> list[int]:
        """The trial seeds of the next call (and advance the stream)."""
        seed, k = self.stream_seed, self.stream_calls
        self._stream = (seed, k + 1)
        return trial_seeds(seed, k, self.trials)

    def batch(
        self, candidates: npt.ArrayLike, seeds: Sequence[int] | None = None
    ) -> npt.NDArray[np.float64]:
        """Values of n candidates on shared trial seeds, in one batched simulation.

        Args:
            candidates: (n, d) weights (or (d,) for one); d = `dim`.
            seeds: Trial seeds shared by all candidates; None draws the next
                `trials` seeds of the stream.

        Returns:
            (n,) float64 values to MAXIMISE (the constraint convention above);
            `last_results` holds the n EvalResults.
        """
        C = np.asarray(candidates, dtype=np.float64)
        C = C.reshape(1, -1) if C.ndim == 1 else C
        use = self.next_seeds() if seeds is None else [int(s) for s in seeds]
        results = self.evaluate(C, use)
        self.last_results: tuple[EvalResult, ...] = tuple(results)
        return np.array([self.value(r) for r in results], dtype=np.float64)

    def __call__(self, J: npt.ArrayLike, seeds: Sequence[int] | None = None) -> float:
        """Value of one weight vector J (d,) on fresh trials (see `batch`)."""
        Jarr = np.asarray(J, dtype=np.float64)
        if Jarr.size != self.dim:
            raise ValueError(f"{self.env_id} needs J of size {self.dim}, got shape {Jarr.shape}")
        return float(self.batch(Jarr.reshape(1, -1), seeds)[0])
