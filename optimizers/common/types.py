"""What the optimisation loop passes around: the objective protocol, a history row, the result.

`EvalResult` (one evaluation's outcome) lives in `optimizers.common.eval_result`
and is re-exported here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from optimizers.common.eval_result import EvalResult
from optimizers.evaluation.stats import ISOTROPIC

if TYPE_CHECKING:
    from optimizers.evaluation.heldout import HeldOutResult

__all__ = ["ISOTROPIC", "EvalResult", "Evaluation", "Objective", "Result"]


@runtime_checkable
class Objective(Protocol):
    """A batched, seeded black-box objective (to be MAXIMISED).

    Attributes:
        dim: Number of genes d.
        lower: (d,) lower bounds of the genes.
        upper: (d,) upper bounds of the genes.

    An objective may also have an integer attribute `trials` (trials per
    search evaluation); `optimize` uses it unless given `trials=` explicitly.
    """

    dim: int
    lower: npt.NDArray[np.float64]
    upper: npt.NDArray[np.float64]

    def evaluate(
        self, candidates: npt.NDArray[np.float64], seeds: Sequence[int]
    ) -> list[EvalResult]:
        """Evaluate candidates (n, d) on the trials `seeds`; one result per candidate.

        Every candidate of one call sees the same trial seeds (common random
        numbers): trial t of every candidate starts from the state drawn from
        seeds[t]. len(seeds) is the number of trials, so the same objective
        evaluates 8 search trials or 64 held-out trials.
        """
        ...


@dataclass(frozen=True)
class Evaluation:
    """One row of the history: a candidate, its result, and when it was evaluated.

    Attributes:
        index: 0-based evaluation number within the run.
        ask: Index k of the ask (batch) it belongs to; its trial seeds came
            from SeedSequence([seed, k]).
        generation: The optimiser's generation at ask time (GA: g, 0 for the
            initialisation; others: their own iteration counter).
        phase: The optimiser's phase at ask time (GA: "init", "crossover",
            "local", "global", "select"; others: "" or their own label).
        x: (d,) the candidate J.
        result: Its EvalResult.
        episodes: Simulated episodes spent so far, this evaluation included.
        wall_seconds: Wall time since the start of the run when its batch
            finished, in s.
    """

    index: int
    ask: int
    generation: int
    phase: str
    x: tuple[float, ...]
    result: EvalResult
    episodes: int
    wall_seconds: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable flat-ish dict (the result nested under "result")."""
        return {
            "index": self.index,
            "ask": self.ask,
            "generation": self.generation,
            "phase": self.phase,
            "x": list(self.x),
            "result": self.result.to_dict(),
            "episodes": self.episodes,
            "wall_seconds": self.wall_seconds,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Evaluation:
        """Inverse of `to_dict`."""
        return cls(
            index=int(d["index"]),
            ask=int(d["ask"]),
            generation=int(d["generation"]),
            phase=str(d["phase"]),
            x=tuple(float(v) for v in d["x"]),
            result=EvalResult.from_dict(d["result"]),
            episodes=int(d["episodes"]),
            wall_seconds=float(d["wall_seconds"]),
        )


@dataclass(frozen=True)
class Result:
    """What `optimize` returns.

    Attributes:
        optimizer: Registry name of the optimiser.
        x: (d,) the recommendation, `optimizer.recommend()` at the end: the
            incumbent (best feasible candidate evaluated), or the least
            violating one when nothing feasible was found.
        gamma: The gamma(1) of `x`: its held-out mean when held-out trials
            were run (gamma_source == "heldout", the default), otherwise its
            search fitness (gamma_source == "search"; biased upwards under
            noise, as the paper warns). NaN when the search found nothing
            feasible (`gamma_reason` says so).
        gamma_sem: Standard error of the held-out mean (std ddof=1 / sqrt(m)),
            None without held-out trials.
        feasible: The search found a feasible candidate and, with held-out
            trials, no held-out trial of x collided or broke up.
        evaluations: Candidate evaluations of the search (held-out excluded).
        episodes: Simulated episodes of the search (the budget currency;
            held-out excluded).
        history: Every evaluation of the search, in order.
        wall_seconds: Wall time of the search plus held-out evaluation, in s.
        gamma_source: "heldout" or "search".
        best_seen_x: (d,) best feasible candidate seen, None if none.
        best_seen_gamma: Its fitness, None if none.
        heldout: The held-out statistics of `x` (optimizers.evaluation.heldout.HeldOutResult),
            None without held-out trials.
        heldout_episodes: Episodes spent on the held-out evaluation.
        stop: Why the search stopped, e.g. {"budget": 800} or the optimiser's
            own stop() dict.
        seed: The run's seed.
        budget: The budget in episodes (None = until the optimiser stops).
        gamma_reason: Why `gamma` is NaN, None when it is not.
    """

    optimizer: str
    x: npt.NDArray[np.float64]
    gamma: float
    gamma_sem: float | None
    feasible: bool
    evaluations: int
    episodes: int
    history: tuple[Evaluation, ...]
    wall_seconds: float
    gamma_source: str = "search"
    best_seen_x: npt.NDArray[np.float64] | None = None
    best_seen_gamma: float | None = None
    heldout: HeldOutResult | None = None
    heldout_episodes: int = 0
    stop: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    budget: int | None = None
    gamma_reason: str | None = None
