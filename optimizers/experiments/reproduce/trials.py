"""Observed trials of one weight vector: every border measured on the same runs, in batches.

Seeds. Every experiment of a target draws its trials from its own stream,
`experiment_seeds(settings.seed, tag, M)`, the tagged stream
`optimizers.common.seeds.stream_seeds(seed, crc32(tag), M)`; trial t starts
from `optimizers.evaluation.batch.trial_states`, exactly the state
`reset(seed=seeds[t])` of the env draws. So a number depends on (seed, tag, M)
only, never on the batch size or on which other targets ran.
"""

from __future__ import annotations

import sys
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from flock_env import measures
from flock_env.observation import advance_interval
from flock_env.params import FlockParams, TopologicalParams
from optimizers.common.seeds import stream_seeds
from optimizers.evaluation.batch import trial_states
from optimizers.evaluation.stats import nan_mean_sem_sd
from optimizers.experiments.reproduce.settings import Settings

__all__ = [
    "BorderGamma",
    "Trials",
    "border_gamma",
    "experiment_seeds",
    "gamma_summary",
    "observe",
    "observe_batch",
    "progress_bar",
]

Array = npt.NDArray[np.float64]


def experiment_seeds(seed: int, tag: str, trials: int) -> list[int]:
    """Trial seeds of one experiment: the tagged stream SeedSequence([seed, crc32(tag)]).

    Args:
        seed: The run's root seed (>= 0).
        tag: A name unique to the experiment, e.g. "table3/crowded".
        trials: Number of seeds.

    Returns:
        Non-negative integers below 2**63 (`optimizers.common.seeds.stream_seeds`).
    """
    return stream_seeds(int(seed), zlib.crc32(tag.encode()), int(trials))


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


def progress_bar(total: int, desc: str, enabled: bool) -> Any:
    """A tqdm bar on stderr, or a no-op stand-in."""
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="ep", file=sys.stderr, dynamic_ncols=True, leave=False)


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def observe_batch(
    params: FlockParams,
    J: npt.ArrayLike,
    state: tuple[Array, ...],
    n_max: int,
    borders: Sequence[str],
    sample_events: bool = False,
) -> tuple[Any, ...]:
    """One observation of B flocks, gamma_t(n) measured under several borders.

    The same loop as `flock_env.observation.run_observation` (warm-up, then
    `params.n_samples` calls of `advance_interval`, which simulates and checks
    the events as `params.event_check` says), but each sample is measured under
    every border method of `borders` from the one simulated state, so that the
    borders are compared on identical runs.

    Args:
        params: Model parameters.
        J: (B, K) weights.
        state: (X, V) or (X, V, r0), leading dimension B.
        n_max: Largest rank n of gamma(n).
        borders: Border methods; the first is passed to advance_interval.
        sample_events: Also judge the events at the sample times only.

    Returns:
        ({border: gamma_t (B, T, n_max)}, collided (B,), broke_up (B,),
        collision_frame (B,), X (B, N, 3), V (B, N, 3), collided_at_samples
        (B,), broke_up_at_samples (B,)); the last two (None unless
        sample_events) judge the events at the sample times only (as
        event_check="samples" does), on the same runs.
    """
    X, V = state[0], state[1]
    r0 = state[2] if isinstance(params, TopologicalParams) else None
    Jb = np.asarray(J, dtype=np.float64)
    B = X.shape[0]
    if params.warmup_frames > 0:  # unobserved, as in run_observation
        iv = advance_interval(X, V, Jb, params, r0, n_frames=params.warmup_frames, n_max=1)
        X, V = iv.X, iv.V
    T, every = params.n_samples, params.sample_every
    first, *others = borders
    gamma_t = {b: np.empty((B, T, n_max)) for b in borders}
    collision = np.full(B, -1, dtype=np.int64)
    broke = np.zeros(B, dtype=bool)
    coll_s = np.zeros(B, dtype=bool)
    broke_s = np.zeros(B, dtype=bool)
    for t in range(T):
        iv = advance_interval(X, V, Jb, params, r0, n_max=n_max, border=first)
        X, V = iv.X, iv.V
        gamma_t[first][:, t] = iv.gamma
        for b in others:
            gamma_t[b][:, t] = measures.gamma_profile(X, V, n_max=n_max, border=b)
        new = (collision < 0) & iv.collided
        collision[new] = t * every + iv.collision_frame[new]
        broke |= iv.broke_up
        if sample_events:  # SPEC section 5's tests on the sample-time state
            coll_s |= measures.collided(X, params.body_length)
            broke_s |= measures.broke_up(X, params.break_radius)
    if not sample_events:
        return gamma_t, collision >= 0, broke, collision, X, V, None, None
    return gamma_t, collision >= 0, broke, collision, X, V, coll_s, broke_s


def observe(
    params: FlockParams,
    J: npt.ArrayLike,
    seeds: Sequence[int],
    settings: Settings,
    *,
    n_max: int | None = None,
    borders: Sequence[str] | None = None,
    desc: str = "",
    sample_events: bool = False,
) -> Trials:
    """Observe one weight vector on the given trial seeds, `settings.batch` flocks at a time.

    Args:
        params: Model parameters.
        J: (K,) weights (only their ratios matter).
        seeds: Trial seeds (one flock each).
        settings: The run's settings (batch size, progress bars, borders).
        n_max: Largest rank n of gamma(n); default settings.n_max capped at N - 1.
        borders: Border methods of gamma, all measured on the same runs;
            default settings.borders.
        desc: Progress-bar label.
        sample_events: Also judge the events at the sample times only
            (Trials.collided_at_samples, .broke_up_at_samples; else None).

    Returns:
        The Trials.
    """
    Jv = np.asarray(J, dtype=np.float64)
    nm = settings.n_max_for(params) if n_max is None else int(n_max)
    bs = tuple(settings.borders if borders is None else borders)
    seeds = [int(s) for s in seeds]
    parts: dict[str, list[Array]] = {b: [] for b in bs}
    coll, brk, cf, Xs, Vs, cs, bs_ = [], [], [], [], [], [], []
    bar = progress_bar(len(seeds), desc, settings.progress)
    try:
        for start in range(0, len(seeds), settings.batch):
            chunk = seeds[start : start + settings.batch]
            state = trial_states(params, chunk)
            Jb = np.broadcast_to(Jv, (len(chunk), Jv.shape[-1]))
            gt, c, b, f, X, V, c_s, b_s = observe_batch(params, Jb, state, nm, bs, sample_events)
            for k in bs:
                parts[k].append(gt[k])
            coll.append(c)
            brk.append(b)
            cf.append(f)
            Xs.append(X)
            Vs.append(V)
            cs.append(c_s)
            bs_.append(b_s)
            bar.update(len(chunk))
    finally:
        bar.close()
    return Trials(
        seeds=tuple(seeds),
        by_border={k: border_gamma(np.concatenate(parts[k])) for k in bs},
        collided=np.concatenate(coll),
        broke_up=np.concatenate(brk),
        collision_frame=np.concatenate(cf),
        X=np.concatenate(Xs),
        V=np.concatenate(Vs),
        collided_at_samples=np.concatenate(cs) if sample_events else None,
        broke_up_at_samples=np.concatenate(bs_) if sample_events else None,
    )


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
