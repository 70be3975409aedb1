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
from typing import Any

import numpy as np
import numpy.typing as npt

from flock_env import measures
from flock_env.observation import advance_interval
from flock_env.params import FlockParams, TopologicalParams
from optimizers.common.seeds import stream_seeds
from optimizers.evaluation.batch import trial_states
from optimizers.experiments.reproduce.settings import Settings
from optimizers.experiments.reproduce.trials import Trials, border_gamma

__all__ = ["experiment_seeds", "observe", "observe_batch", "progress_bar"]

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
