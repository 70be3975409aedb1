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
from flock_env.observation import Interval, sample_intervals, warm_up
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


#: From this largest rank n_max on, `observe_batch` measures the sphere border
#: from the neighbours each interval's snapshot kept (`measures.gamma_sphere_of`)
#: instead of searching them again; the numbers are the same bit for bit.
#: `python -m benchmarks.sphere_kept --model M --n-max N` (128 trials, borders
#: none, sphere, sphere_only, both paths alternated 4 times in one process, best
#: of 4; 21 December, quiet machine), time kept / searched: metric 0.97 at
#: n_max = 1, 0.995 at 5, 0.825 at 25; topological 0.948 at 25. An earlier A/B
#: of the same kind gave 1.06-1.26 at n_max = 1, hence no keeping below 5.
SPHERE_FROM_KEPT_N: int = 5


def observe_batch(
    params: FlockParams,
    J: npt.ArrayLike,
    state: tuple[Array, ...],
    n_max: int,
    borders: Sequence[str],
    sample_events: bool = False,
) -> tuple[Any, ...]:
    """One observation of B flocks, gamma_t(n) measured under several borders.

    The observation loop of `flock_env.observation` (its warm-up, then its
    `sample_intervals` under the first border, which simulates and checks the
    events as `params.event_check` says); each sample is also measured under
    the other border methods of `borders` from the one simulated state, so
    that the borders are compared on identical runs.

    Args:
        params: Model parameters.
        J: (B, K) weights.
        state: (X, V) or (X, V, r0), leading dimension B.
        n_max: Largest rank n of gamma(n).
        borders: Border methods; the first is passed to sample_intervals.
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
    B, T = X.shape[0], params.n_samples
    X, V = warm_up(X, V, Jb, params, r0)  # unobserved, as in run_observation
    first, *others = borders
    extra = {b: np.empty((B, T, n_max)) for b in others}
    coll_s = np.zeros(B, dtype=bool)
    broke_s = np.zeros(B, dtype=bool)

    # The sphere border ranks the whole flock's neighbours, as "none" does: the
    # interval's own snapshot keeps them, so that border needs no second search
    # (from SPHERE_FROM_KEPT_N ranks on, where that is faster).
    keep = n_max if "sphere" in others and n_max >= SPHERE_FROM_KEPT_N else 0

    def measure_more(t: int, iv: Interval) -> None:
        # The other borders, and SPEC section 5's tests on the sample-time state,
        # from the state the first border was measured on.
        for b in others:
            if b == "sphere" and keep:
                extra[b][:, t] = measures.gamma_sphere_of(iv.measured, iv.X, iv.V, n_max)
            else:
                extra[b][:, t] = measures.gamma_profile(iv.X, iv.V, n_max=n_max, border=b)
        if sample_events:
            np.logical_or(coll_s, measures.collided(iv.X, params.body_length), out=coll_s)
            np.logical_or(broke_s, measures.broke_up(iv.X, params.break_radius), out=broke_s)

    obs = sample_intervals(
        X, V, lambda _X, _V: Jb, params, r0, n_max=n_max, border=first, on_sample=measure_more,
        n_neighbours=keep,
    )  # fmt: skip
    gamma_t = {b: obs.gamma_t if b == first else extra[b] for b in borders}
    collided, broke, collision = obs.collided, obs.broke_up, obs.collision_frame
    if not sample_events:
        return gamma_t, collided, broke, collision, obs.X, obs.V, None, None
    return gamma_t, collided, broke, collision, obs.X, obs.V, coll_s, broke_s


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
