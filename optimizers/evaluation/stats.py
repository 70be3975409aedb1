"""Statistics over trials, written once: the dropped-sample rule, mean / SEM, the 95% intervals.

Dropped samples (SPEC section 6): a trial whose gamma samples were all dropped
has no measurable anisotropy; wherever a per-trial gamma enters a fitness or
a held-out mean it counts as 1/3, the isotropic value (`ISOTROPIC`, defined
once in flock_env.measures), so a fitness is never NaN.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from flock_env.envs.settings import ISOTROPIC

__all__ = [
    "ISOTROPIC",
    "Z95",
    "dropped_as_isotropic",
    "mean_sem",
    "nan_mean_sem",
    "nan_mean_sem_sd",
    "nan_moments",
    "normal_ci",
    "wilson_rate",
]

#: The two-sided 95% quantile of the normal distribution.
Z95 = 1.96


def dropped_as_isotropic(gammas: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Per-trial gammas with every NaN (all samples dropped) replaced by 1/3."""
    g = np.asarray(gammas, dtype=np.float64)
    return np.where(np.isfinite(g), g, ISOTROPIC)


def mean_sem(values: npt.ArrayLike) -> tuple[float, float]:
    """(mean, standard error std(ddof=1) / sqrt(n)) of finite values; SEM 0 for n = 1.

    Raises:
        ValueError: For no values or a NaN among them.
    """
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.size == 0 or not np.all(np.isfinite(v)):
        raise ValueError(f"mean_sem needs finite values, got {v.tolist()}")
    n = v.size
    sem = float(np.std(v, ddof=1) / math.sqrt(n)) if n > 1 else 0.0
    return float(np.mean(v)), sem


def nan_moments(
    values: npt.ArrayLike, axis: int = 0
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """NaN-aware mean and standard deviation (ddof=1) along an axis.

    Returns:
        (mean, NaN where no value is finite; sd, NaN where fewer than 2 are;
        count of finite values), each of the shape of `values` without `axis`.
    """
    v = np.asarray(values, dtype=np.float64)
    valid = np.isfinite(v)
    n = valid.sum(axis=axis)
    total = np.where(valid, v, 0.0).sum(axis=axis)
    mean = np.divide(total, n, out=np.full(np.shape(total), np.nan), where=n > 0)
    dev = np.where(valid, v - np.expand_dims(mean, axis), 0.0)
    var = np.divide(
        (dev**2).sum(axis=axis), n - 1, out=np.full(np.shape(total), np.nan), where=n > 1
    )
    return mean, np.sqrt(var), n


def nan_mean_sem(
    values: npt.ArrayLike,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Per-column mean and SEM of (M, k) values over the rows where they are finite.

    Returns:
        (mean (k,), NaN where no row is finite; sem (k,), 0 where fewer than
        2 rows are finite; count (k,) of finite rows).
    """
    mean, sd, cnt = nan_moments(values, axis=0)
    sem = np.where(cnt > 1, sd / np.sqrt(np.maximum(cnt, 1)), 0.0)
    return mean, sem, cnt


def nan_mean_sem_sd(
    values: npt.ArrayLike, axis: int = 0
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """NaN-aware mean, standard error and standard deviation along an axis (reproduce's tables).

    Returns:
        (mean, sem, sd), sd with ddof=1, sem = sd / sqrt(count); NaN where
        fewer than 2 values are finite (mean NaN where none), unlike
        `nan_mean_sem`'s SEM of 0: a table shows "no error bar" as missing.
    """
    mean, sd, n = nan_moments(values, axis)
    sem = np.divide(sd, np.sqrt(n), out=np.full(np.shape(sd), np.nan), where=n > 1)
    return mean, sem, sd


def wilson_rate(flags: npt.ArrayLike) -> dict[str, float]:
    """A share of trials with its binomial standard error and 95% Wilson interval.

    Args:
        flags: (M,) booleans, M >= 1.

    Returns:
        {"p", "se", "ci_low", "ci_high", "count", "trials"}.
    """
    f = np.asarray(flags, dtype=bool)
    m = f.size
    k = int(f.sum())
    p = k / m
    z = Z95
    centre = (p + z * z / (2 * m)) / (1 + z * z / m)
    half = z * math.sqrt(p * (1 - p) / m + z * z / (4 * m * m)) / (1 + z * z / m)
    return {
        "p": p,
        "se": math.sqrt(p * (1 - p) / m),
        "ci_low": max(0.0, centre - half),
        "ci_high": min(1.0, centre + half),
        "count": k,
        "trials": m,
    }


def normal_ci(
    mean: npt.ArrayLike, sem: npt.ArrayLike
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The 95% normal confidence interval mean -/+ 1.96 sem."""
    m = np.asarray(mean, dtype=np.float64)
    s = np.asarray(sem, dtype=np.float64)
    return m - Z95 * s, m + Z95 * s
