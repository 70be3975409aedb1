"""Full per-rank statistics of one weight vector over many trials (`flock-opt evaluate`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.evaluation.backends import BatchOutcome
from optimizers.evaluation.stats import nan_mean_sem, normal_ci

__all__ = ["WeightStats", "weight_stats"]


@dataclass(frozen=True)
class WeightStats:
    """Full statistics of one weight vector over many trials (`flock-opt evaluate`).

    Attributes:
        J: The weights as given, (K,) or (N, K).
        trials: Number of trials M.
        seeds: Their seeds.
        n: Neighbour ranks 1..n_max, int (n_max,).
        gamma: gamma(n): mean over trials of the trial's gamma(n), (n_max,).
        gamma_sem: Its standard error, std(ddof=1)/sqrt(M'), M' the trials with a
            valid gamma(n), (n_max,).
        gamma_ci_low, gamma_ci_high: 95% normal confidence interval,
            gamma -/+ 1.96 sem, (n_max,).
        gamma_trials: Per-trial gamma(n), NaN where every sample was dropped, (M, n_max).
        fc: Frequency of collisions: share of trials with a collision.
        breakup_rate: Share of trials that broke up.
        feasible: No trial collided or broke up.
        r3: R^3(n) = (mean_i r_{i,j(n)})^3 in m^3 of each trial's final state,
            averaged over trials, (n_max,).
        dropped: Dropped samples summed over trials, int (n_max,).
        min_nn: Smallest nearest-neighbour distance per trial in m, (M,).
        X, V: Final states (M, N, 3) in m and m per frame (for the angular map).
    """

    J: npt.NDArray[np.float64]
    trials: int
    seeds: tuple[int, ...]
    n: npt.NDArray[np.int64]
    gamma: npt.NDArray[np.float64]
    gamma_sem: npt.NDArray[np.float64]
    gamma_ci_low: npt.NDArray[np.float64]
    gamma_ci_high: npt.NDArray[np.float64]
    gamma_trials: npt.NDArray[np.float64]
    fc: float
    breakup_rate: float
    feasible: bool
    r3: npt.NDArray[np.float64]
    dropped: npt.NDArray[np.int64]
    min_nn: npt.NDArray[np.float64]
    X: npt.NDArray[np.float64] = field(repr=False)
    V: npt.NDArray[np.float64] = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (NaN -> None) without the final states."""

        def clean(a: npt.ArrayLike) -> list[Any]:
            return [None if not math.isfinite(v) else float(v) for v in np.ravel(a)]

        return {
            "weights": np.asarray(self.J).tolist(),
            "trials": self.trials,
            "seeds": list(self.seeds),
            "n": self.n.tolist(),
            "gamma": clean(self.gamma),
            "gamma_sem": clean(self.gamma_sem),
            "gamma_ci_low": clean(self.gamma_ci_low),
            "gamma_ci_high": clean(self.gamma_ci_high),
            "fc": self.fc,
            "breakup_rate": self.breakup_rate,
            "feasible": self.feasible,
            "r3": clean(self.r3),
            "dropped": self.dropped.tolist(),
        }


def weight_stats(
    out: BatchOutcome, J: npt.ArrayLike, seeds: Sequence[int], n_max: int
) -> WeightStats:
    """The WeightStats of one weight vector from the outcome of its M trials.

    Args:
        out: Outcome of the M flocks, final states kept (`keep_state=True`).
        J: The weights as given, (K,) or (N, K).
        seeds: The M trial seeds.
        n_max: Largest rank n of the statistics (<= the outcome's).

    Returns:
        The WeightStats (gamma over trials: NaN-aware mean, SEM, 95% interval).
    """
    from flock_env import measures

    gt = out.gamma[:, :n_max]  # (M, n_max)
    mean, sem, _ = nan_mean_sem(gt)
    low, high = normal_ci(mean, sem)
    assert out.X is not None and out.V is not None
    r3 = measures.r3(out.X, n_max).mean(axis=0)
    return WeightStats(
        J=np.asarray(J, dtype=np.float64),
        trials=len(seeds),
        seeds=tuple(int(s) for s in seeds),
        n=np.arange(1, n_max + 1, dtype=np.int64),
        gamma=mean,
        gamma_sem=sem,
        gamma_ci_low=low,
        gamma_ci_high=high,
        gamma_trials=gt.copy(),
        fc=float(out.collided.mean()),
        breakup_rate=float(out.broke_up.mean()),
        feasible=not bool(out.collided.any() or out.broke_up.any()),
        r3=r3,
        dropped=out.dropped[:, :n_max].sum(axis=0).astype(np.int64),
        min_nn=out.min_nn.copy(),
        X=out.X,
        V=out.V,
    )
