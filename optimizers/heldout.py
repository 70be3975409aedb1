"""The headline number of a run: its recommendation re-evaluated on held-out seeds.

The best fitness seen during a search is biased upwards: it is the maximum of
many noisy estimates (the paper warns about it). So at the end every run
re-evaluates its recommendation x on `trials` fresh trial seeds (64 by default)
that no search evaluation used, and reports their mean gamma(1) with its
standard error.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.types import ISOTROPIC

#: Default number of held-out trials.
HELDOUT_TRIALS = 64

# A tag that separates the held-out seed stream from the search's (seed, k) streams.
_HELDOUT_TAG = 0x4E1D_0075


@dataclass(frozen=True)
class HeldOutResult:
    """A recommendation re-evaluated on held-out seeds.

    Attributes:
        gamma: Mean over trials of gamma(1) (the headline).
        gamma_sem: Its standard error, std(ddof=1) / sqrt(trials); 0 for one trial.
        feasible: True iff no held-out trial collided or broke up.
        fc: Share of trials that collided (frequency of collisions).
        breakup_rate: Share of trials that broke up.
        trials: Number of held-out trials.
        seeds: Their seeds.
        gammas: Per-trial gamma(1).
    """

    gamma: float
    gamma_sem: float
    feasible: bool
    fc: float
    breakup_rate: float
    trials: int
    seeds: tuple[int, ...]
    gammas: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-ready dict of the fields."""
        return {
            "gamma": self.gamma,
            "gamma_sem": self.gamma_sem,
            "feasible": self.feasible,
            "fc": self.fc,
            "breakup_rate": self.breakup_rate,
            "trials": self.trials,
            "seeds": list(self.seeds),
            "gammas": list(self.gammas),
        }


def heldout_seeds(
    seed: int, trials: int = HELDOUT_TRIALS, exclude: Iterable[int] = ()
) -> list[int]:
    """Trial seeds for the held-out evaluation of the run with the given seed.

    They come from a SeedSequence stream of their own (entropy `seed`, a spawn
    key no search stream uses) and skip every seed in `exclude` (the seeds the
    search used), so "never seen in the search" holds by construction.

    Args:
        seed: The run's seed (>= 0).
        trials: Number of seeds (>= 1).
        exclude: Seeds that must not be returned.

    Returns:
        `trials` distinct non-negative integer seeds below 2**63.
    """
    if trials < 1:
        raise ValueError(f"held-out trials must be >= 1, got {trials}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    banned = {int(s) for s in exclude}
    out: list[int] = []
    block = 0
    while len(out) < trials:
        ss = np.random.SeedSequence(entropy=int(seed), spawn_key=(_HELDOUT_TAG, block))
        for s in ss.generate_state(2 * trials, dtype=np.uint64):
            v = int(s) >> 1  # below 2**63: fits a signed 64-bit CSV/JSON integer
            if v not in banned and v not in out:
                out.append(v)
                if len(out) == trials:
                    break
        block += 1
    return out


def evaluate_heldout(objective: Any, x: npt.ArrayLike, seeds: list[int]) -> HeldOutResult:
    """Re-evaluate one candidate on the given seeds.

    Args:
        objective: An Objective (optimizers.types); `objective.evaluate` gets one
            candidate and all seeds in one call.
        x: The candidate, shape (d,).
        seeds: Held-out trial seeds (see `heldout_seeds`).

    Returns:
        The held-out statistics of x.
    """
    cand = np.asarray(x, dtype=np.float64).reshape(1, -1)
    res = objective.evaluate(cand, list(seeds))[0]
    # A trial whose samples were all dropped counts as isotropic, as in the fitness.
    g = np.asarray(res.gammas, dtype=np.float64)
    g = np.where(np.isfinite(g), g, ISOTROPIC)
    n = g.size
    sem = float(np.std(g, ddof=1) / math.sqrt(n)) if n > 1 else 0.0
    return HeldOutResult(
        gamma=float(res.fitness),
        gamma_sem=sem,
        feasible=bool(res.feasible),
        fc=float(np.mean(res.collided)),
        breakup_rate=float(np.mean(res.broke_up)),
        trials=n,
        seeds=tuple(int(s) for s in seeds),
        gammas=tuple(float(v) for v in g),
    )
