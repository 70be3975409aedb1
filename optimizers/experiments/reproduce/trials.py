"""M observed trials of one weight vector and their statistics: gamma(n) under each border."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.evaluation.stats import nan_mean_sem_sd

__all__ = ["BorderGamma", "Trials", "border_gamma", "gamma_summary"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class BorderGamma:
    """gamma(n) of M trials under one border method.

    Attributes:
        gamma: (M, n_max) each trial's gamma(n), the mean of its valid samples
            (NaN where every sample was dropped).
        sample_mean: (n_max,) mean of gamma_t(n) over every valid sample of every trial.
        sample_sd: (n_max,) standard deviation (ddof=1) of those samples.
        dropped: (n_max,) dropped samples summed over trials.
    """

    gamma: Array
    sample_mean: Array
    sample_sd: Array
    dropped: npt.NDArray[np.int64]


@dataclass(frozen=True)
class Trials:
    """M observed trials (flocks) of one weight vector.

    Attributes:
        seeds: The M trial seeds.
        by_border: gamma(n) per border method, all measured on the same runs;
            the first is the headline (`gamma`, `sample_mean`, ...).
        collided: (M,) at least one collision (checked as params.event_check says).
        broke_up: (M,) at least one breaking-up.
        collision_frame: (M,) first colliding frame of the observation, -1 if none.
        X: (M, N, 3) final positions in m.
        V: (M, N, 3) final velocities in m per frame.
        collided_at_samples: (M,) a collision at some sample time (the state
            after the last frame of an interval): the events of
            `event_check="samples"` read from the same runs, whatever
            params.event_check is.
        broke_up_at_samples: (M,) likewise for breaking-up.
    """

    seeds: tuple[int, ...]
    by_border: dict[str, BorderGamma]
    collided: npt.NDArray[np.bool_]
    broke_up: npt.NDArray[np.bool_]
    collision_frame: npt.NDArray[np.int64]
    X: Array = field(repr=False)
    V: Array = field(repr=False)
    collided_at_samples: npt.NDArray[np.bool_] = field(repr=False, default=None)  # type: ignore[assignment]
    broke_up_at_samples: npt.NDArray[np.bool_] = field(repr=False, default=None)  # type: ignore[assignment]

    @property
    def m(self) -> int:
        """Number of trials."""
        return len(self.seeds)

    @property
    def headline(self) -> BorderGamma:
        """gamma(n) of the first border method."""
        return next(iter(self.by_border.values()))

    @property
    def gamma(self) -> Array:
        """Per-trial gamma of every rank n, (M, n_max), under the first border method."""
        return self.headline.gamma

    @property
    def sample_sd(self) -> Array:
        """SD of the pooled gamma_t(n) samples, (n_max,), of the first border method."""
        return self.headline.sample_sd

    @property
    def dropped(self) -> npt.NDArray[np.int64]:
        """Dropped samples, (n_max,), of the first border method."""
        return self.headline.dropped


def border_gamma(gamma_t: Array) -> BorderGamma:
    """Trial means, pooled-sample mean and SD, and dropped counts of (M, T, n_max) samples."""
    valid = np.isfinite(gamma_t)
    g0 = np.where(valid, gamma_t, 0.0)
    n_valid = valid.sum(axis=1)  # (M, n_max)
    trial = np.divide(
        g0.sum(axis=1), n_valid, out=np.full(n_valid.shape, np.nan), where=n_valid > 0
    )
    cnt = valid.sum(axis=(0, 1))
    s1 = g0.sum(axis=(0, 1))
    s2 = (g0 * g0).sum(axis=(0, 1))
    nm = cnt.shape[0]
    mean = np.divide(s1, cnt, out=np.full(nm, np.nan), where=cnt > 0)
    var = np.divide(s2 - cnt * mean**2, cnt - 1, out=np.full(nm, np.nan), where=cnt > 1)
    return BorderGamma(
        gamma=trial,
        sample_mean=mean,
        sample_sd=np.sqrt(np.maximum(var, 0.0)),
        dropped=(gamma_t.shape[1] - n_valid).sum(axis=0).astype(np.int64),
    )


def gamma_summary(tr: Trials, border: str | None = None) -> dict[str, Any]:
    """gamma(n) over the trials: per-n mean, sem and sd over trials, and the samples' sd.

    Args:
        tr: The trials.
        border: Which of the measured borders; None = the first.

    Returns:
        {"n", "gamma", "gamma_sem", "gamma_sd_trials", "gamma_sd_samples", "dropped"}.
    """
    bg = tr.headline if border is None else tr.by_border[border]
    mean, sem, sd = nan_mean_sem_sd(bg.gamma, axis=0)
    return {
        "n": list(range(1, bg.gamma.shape[1] + 1)),
        "gamma": mean.tolist(),
        "gamma_sem": sem.tolist(),
        "gamma_sd_trials": sd.tolist(),
        "gamma_sd_samples": bg.sample_sd.tolist(),
        "dropped": bg.dropped.tolist(),
    }
