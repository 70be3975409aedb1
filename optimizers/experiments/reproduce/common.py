"""What every reproduction target shares: settings, batched trials, statistics, JSON, figures.

A target is a module with `NAME` (the command-line name), `FILE` (the stem of its
JSON and figure files) and `run(settings) -> dict`, which simulates, writes
`<out>/<FILE>.json` and its PNG figures and returns the JSON payload.

Seeds. Every experiment of a target draws its trials from its own stream,
`experiment_seeds(settings.seed, tag, M)` = M integers from
`np.random.SeedSequence([seed, crc32(tag)])`; trial t starts from
`initial_state(params, 1, np.random.default_rng(seeds[t]))`, exactly the state
`reset(seed=seeds[t])` of the env draws. So a number depends on (seed, tag, M)
only, never on the batch size or on which other targets ran.
"""

from __future__ import annotations

import json
import math
import platform
import re
import subprocess
import sys
import time
import zlib
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, never a window (CI has no display)

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from flock_env import measures
from flock_env.dynamics import initial_state
from flock_env.observation import advance_interval
from flock_env.params import FlockParams, MetricParams, TopologicalParams

Array = npt.NDArray[np.float64]

#: Border methods measured by default on every simulated run (SPEC section 6 and
#: docs/MODEL.md): the plain gamma, SPEC's sphere extraction, and the reading
#: that removes the agents outside the sphere.
DEFAULT_BORDERS: tuple[str, ...] = ("none", "sphere", "sphere_only")

#: Separates a target's file stem from the suffix of its env kwargs and tag.
STEM_SEP = "__"

#: gamma of isotropic neighbour directions.
ISOTROPIC = 1.0 / 3.0

#: The paper's optimal metric weights (GA Case 3, the one the paper analyses
#: further: Fig. N_Gamma_Result, R^3(n), Gamma(r)), scaled to max J_k = 1.
PAPER_OPTIMAL_METRIC_J: tuple[float, float, float] = (0.190, 0.895, 1.0)

#: Empirical starling behaviour (Ballerini et al. 2008, SPEC section 7).
STARLING = {
    "gamma1_min": 0.8,  # gamma(1) above 0.8
    "anisotropic_up_to": 6,  # gamma > 1/3 up to n = 6, about 1/3 beyond
    "n_c": 6.5,  # topological range
    "n_c_sd": 0.9,
    "aspect": (1.0, 2.8, 5.6),
}


@dataclass(frozen=True)
class Settings:
    """The options of one `reproduce` invocation (shared by every target).

    Attributes:
        out: Output directory; each target writes `<FILE>.json` and PNGs into it.
        trials: M, trials per weight vector of the headline numbers (the paper: 1000).
        seed: Root seed of every trial stream and of the GA runs.
        params: Overrides applied to BOTH models' parameters (e.g. n_samples=4,
            n_agents=30 for a smoke test). Empty = the paper's Tables 1 and 5.
        generations: GA generations G; None = the paper's 25.
        ga_runs: Independent GA runs of the metric model (the paper: 3).
        ga_trials: Trials per GA fitness evaluation (the paper: 8).
        side_trials: Trials of the secondary numbers (GA held-out check,
            structure, secondary topological readings); None = min(trials, 200).
        survey_weights: Random weight vectors per reading in the topological
            feasibility survey.
        n_max: Largest neighbour rank n of gamma(n) and R^3(n) (the paper: 25);
            capped at N - 1.
        batch: Flocks simulated per call of the batched simulation.
        progress: Show tqdm progress bars on stderr.
        command: The command line, recorded in every JSON file.
        env_kwargs: Overrides applied to each model whose parameters accept
            them (`--env-kwarg`, e.g. reading=paper reaches the metric model
            only, reading=collision-free the topological one); a key no model
            accepts is an error. A target run with env kwargs writes its files
            under a stem with a suffix naming them (`stem`), so that the runs
            of several readings sit side by side in one directory.
        borders: Border methods of gamma measured on the same simulated runs;
            the first is the headline (and the GA's fitness border unless
            `fitness_border` says otherwise).
        fitness_border: Border of the GA fitness; None = borders[0].
        tag: Extra file-stem suffix (e.g. to keep GA runs of other seeds apart).
        baselines: Optimisers run at the GA's budget beside the topological GA.
        ga_from: A topological_ga JSON of an earlier run: topological-ga runs
            only the baselines, beside that file's GA runs (their seeds and
            episodes); None = run the GA.
    """

    out: Path
    trials: int = 1000
    seed: int = 0
    params: dict[str, Any] = field(default_factory=dict)
    generations: int | None = None
    ga_runs: int = 3
    ga_trials: int = 8
    side_trials: int | None = None
    survey_weights: int = 48
    n_max: int = 25
    batch: int = 128
    progress: bool = True
    command: str = ""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    borders: tuple[str, ...] = DEFAULT_BORDERS
    fitness_border: str | None = None
    tag: str = ""
    baselines: tuple[str, ...] = ("cmaes", "sa")
    ga_from: Path | None = None

    def __post_init__(self) -> None:
        """Check the values and name the wrong one."""
        for name, low in (
            ("trials", 2),
            ("ga_runs", 1),
            ("ga_trials", 1),
            ("survey_weights", 1),
            ("n_max", 1),
            ("batch", 1),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
        for name in ("seed",):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
        for name in ("generations", "side_trials"):
            value = getattr(self, name)
            if value is not None and (
                isinstance(value, bool) or not isinstance(value, int) or value < 1
            ):
                raise ValueError(f"{name} must be None or an integer >= 1, got {value!r}")
        object.__setattr__(self, "out", Path(self.out))
        if self.ga_from is not None:
            object.__setattr__(self, "ga_from", Path(self.ga_from))
            if not self.ga_from.is_file():
                raise ValueError(f"ga_from must be an existing JSON file, got {self.ga_from}")
        object.__setattr__(self, "borders", tuple(self.borders))
        from flock_env.measures import BORDERS

        if not self.borders:
            raise ValueError("borders must name at least one border method")
        for b in (*self.borders, *([self.fitness_border] if self.fitness_border else [])):
            if b not in BORDERS:
                raise ValueError(f"border must be one of {BORDERS}, got {b!r}")
        if len(set(self.borders)) != len(self.borders):
            raise ValueError(f"borders must not repeat, got {self.borders!r}")
        if self.tag and not re.fullmatch(r"[A-Za-z0-9.=+-]+", self.tag):
            raise ValueError(f"tag must be letters, digits and . = + -, got {self.tag!r}")
        # Which model takes which env kwarg: each key goes to every model that
        # accepts it (name and value); a key no model accepts is an error.
        routed: dict[str, dict[str, Any]] = {"metric": {}, "topological": {}}
        for key, value in self.env_kwargs.items():
            errors = []
            for model in routed:
                try:
                    model_params(model, self, **{key: value})
                except ValueError as exc:
                    errors.append(f"{model}: {exc}")
                else:
                    routed[model][key] = value
            if not any(key in r for r in routed.values()):
                raise ValueError(f"--env-kwarg {key}={value!r} fits no model ({'; '.join(errors)})")
        object.__setattr__(self, "_routed", routed)
        # Fail now, not an hour later, on a bad parameter override.
        model_params("metric", self, **routed["metric"])
        model_params("topological", self, **routed["topological"])

    def model_kwargs(self, model: str) -> dict[str, Any]:
        """The env kwargs that reach `model` ("metric" or "topological")."""
        return dict(self._routed[model])  # type: ignore[attr-defined]

    def stem(self, file: str) -> str:
        """A target's file stem with the suffix of the env kwargs and the tag.

        E.g. "table3" with reading=paper -> "table3__reading-paper"; no env kwargs
        and no tag -> "table3" (the SPEC reading's files keep their names).
        """
        parts = [f"{k}-{v}" for k, v in sorted(self.env_kwargs.items())]
        if self.tag:
            parts.append(self.tag)
        clean = [re.sub(r"[^A-Za-z0-9._=+-]", "", p) for p in parts]
        return f"{file}{STEM_SEP}{'_'.join(clean)}" if clean else file

    @property
    def reading_label(self) -> str:
        """Human label of the env kwargs, e.g. "reading=paper" ("defaults" if none)."""
        return ", ".join(f"{k}={v}" for k, v in sorted(self.env_kwargs.items())) or "defaults"

    @property
    def side(self) -> int:
        """Trials of the secondary numbers."""
        return self.side_trials if self.side_trials is not None else min(self.trials, 200)

    def n_max_for(self, params: FlockParams) -> int:
        """n_max capped at N - 1 (a smoke test may use fewer agents)."""
        return min(self.n_max, params.n_agents - 1)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the settings."""
        d = asdict(self)
        d["out"] = str(self.out)
        d["ga_from"] = None if self.ga_from is None else str(self.ga_from)
        d["side_trials"] = self.side
        d["routed_env_kwargs"] = self._routed  # type: ignore[attr-defined]
        return d


def model_params(model: str, settings: Settings, **extra: Any) -> FlockParams:
    """The model's parameters: the paper's defaults, settings.params, the env kwargs, extra.

    The env kwargs are those of `settings.env_kwargs` that this model accepts.

    Args:
        model: "metric" or "topological".
        settings: The run's settings (its `params` overrides apply to both models).
        **extra: Further overrides of this experiment (e.g. a topological reading).

    Returns:
        MetricParams or TopologicalParams.

    Raises:
        ValueError: Unknown model, or a bad override (the message names it).
    """
    cls = {"metric": MetricParams, "topological": TopologicalParams}.get(model)
    if cls is None:
        raise ValueError(f"model must be 'metric' or 'topological', got {model!r}")
    routed = getattr(settings, "_routed", {}).get(model, {})
    try:
        return cls().replace(**{**settings.params, **routed, **extra})
    except TypeError as exc:
        raise ValueError(str(exc)) from exc


def params_dict(params: FlockParams) -> dict[str, Any]:
    """The resolved parameters as a JSON-ready dict (what a run really used)."""
    return asdict(params)


def experiment_seeds(seed: int, tag: str, trials: int) -> list[int]:
    """Trial seeds of one experiment: `trials` integers of SeedSequence([seed, crc32(tag)]).

    Args:
        seed: The run's root seed (>= 0).
        tag: A name unique to the experiment, e.g. "table3/crowded".
        trials: Number of seeds.

    Returns:
        Non-negative integers below 2**63.
    """
    state = np.random.SeedSequence([int(seed), zlib.crc32(tag.encode())]).generate_state(
        int(trials), np.uint64
    )
    return [int(s) >> 1 for s in state]


def initial_states(params: FlockParams, seeds: Sequence[int]) -> tuple[Array, ...]:
    """Initial states of the trials, one flock per seed (as the env's reset(seed=s)).

    Args:
        params: Model parameters.
        seeds: Trial seeds.

    Returns:
        (X, V) or (X, V, r0) with leading dimension len(seeds).
    """
    parts = [initial_state(params, 1, np.random.default_rng(int(s))) for s in seeds]
    return tuple(np.concatenate(a, axis=0) for a in zip(*parts, strict=True))


# --------------------------------------------------------------------------- trials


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
            state = initial_states(params, chunk)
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


# --------------------------------------------------------------------------- statistics


def mean_sem(values: npt.ArrayLike, axis: int = 0) -> tuple[Array, Array, Array]:
    """NaN-aware mean, standard error and standard deviation along an axis.

    Args:
        values: Array of samples (NaN = missing).
        axis: The axis of the samples.

    Returns:
        (mean, sem, sd), sd with ddof=1; sem = sd / sqrt(count); NaN where
        fewer than 2 valid values (mean NaN where none).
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
    sd = np.sqrt(var)
    sem = np.divide(sd, np.sqrt(n), out=np.full(np.shape(total), np.nan), where=n > 1)
    return mean, sem, sd


def rate(flags: npt.ArrayLike) -> dict[str, float]:
    """A share of trials with its binomial standard error and 95% Wilson interval.

    Args:
        flags: (M,) booleans.

    Returns:
        {"p", "se", "ci_low", "ci_high", "count", "trials"}.
    """
    f = np.asarray(flags, dtype=bool)
    m = f.size
    k = int(f.sum())
    p = k / m
    z = 1.96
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


def gamma_summary(tr: Trials, border: str | None = None) -> dict[str, Any]:
    """gamma(n) over the trials: per-n mean, sem and sd over trials, and the samples' sd.

    Args:
        tr: The trials.
        border: Which of the measured borders; None = the first.

    Returns:
        {"n", "gamma", "gamma_sem", "gamma_sd_trials", "gamma_sd_samples", "dropped"}.
    """
    bg = tr.headline if border is None else tr.by_border[border]
    mean, sem, sd = mean_sem(bg.gamma, axis=0)
    return {
        "n": list(range(1, bg.gamma.shape[1] + 1)),
        "gamma": mean.tolist(),
        "gamma_sem": sem.tolist(),
        "gamma_sd_trials": sd.tolist(),
        "gamma_sd_samples": bg.sample_sd.tolist(),
        "dropped": bg.dropped.tolist(),
    }


def scaled(J: npt.ArrayLike) -> list[float]:
    """Weights scaled so that max_k J_k = 1 (how the paper reports them)."""
    j = np.asarray(J, dtype=np.float64)
    m = float(j.max())
    return (j / m if m > 0 else j).tolist()


# --------------------------------------------------------------------------- output


def _clean(value: Any) -> Any:
    """JSON-ready copy: numpy -> python, NaN/inf -> None, tuples -> lists, paths -> str."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, Path):
        return str(value)
    return value


def _git_commit() -> str | None:
    """HEAD of the package's repository, "+dirty" if its code differs from it; None if unknown."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            cwd=Path(__file__).resolve().parent,
            timeout=10,
        )
        head = out.stdout.strip() or None
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "flock_env", "optimizers"],
            capture_output=True,
            text=True,
            check=True,
            cwd=Path(__file__).resolve().parents[3],  # the repository root
            timeout=10,
        ).stdout.strip()
        return f"{head}+dirty" if head and dirty else head
    except (OSError, subprocess.SubprocessError):
        return None


#: The commit when this process first imported the module: a run records the
#: code it started with, not a commit made while it ran.
START_COMMIT: str | None = _git_commit()


def write_json(settings: Settings, stem: str, payload: dict[str, Any], wall: float) -> Path:
    """Write `<out>/<stem>.json` = payload plus a "meta" block (command, seeds, timing).

    Args:
        settings: The run's settings.
        stem: File stem (the target's FILE).
        payload: The target's numbers.
        wall: Wall time of the target in s.

    Returns:
        The path written.
    """
    settings.out.mkdir(parents=True, exist_ok=True)
    meta = {
        "command": settings.command,
        "settings": settings.to_dict(),
        "wall_seconds": wall,
        "git_commit": START_COMMIT,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    path = settings.out / f"{stem}.json"
    path.write_text(dumps({**payload, "meta": meta}) + "\n")
    return path


def dumps(payload: Any) -> str:
    """JSON text of a payload: indented, but each list of numbers on one line."""
    text = json.dumps(_clean(payload), indent=1)
    return re.sub(
        r"\[\s+([^\[\]{}\"]*?)\s+\]", lambda m: "[" + " ".join(m.group(1).split()) + "]", text
    )


@contextmanager
def figure(
    settings: Settings, name: str, *args: Any, written: list[str] | None = None, **kwargs: Any
) -> Iterator[tuple[Figure, Any]]:
    """Context manager: a new figure (plt.subplots(*args, **kwargs)), saved as `<out>/<name>.png`.

    Args:
        settings: The run's settings (output directory).
        name: File stem of the PNG.
        *args: Passed to plt.subplots.
        written: If given, the file name is appended to it.
        **kwargs: Passed to plt.subplots.

    Yields:
        (fig, axes).
    """
    settings.out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(*args, **kwargs)
    try:
        yield fig, axes
        fig.savefig(settings.out / f"{name}.png", dpi=110, bbox_inches="tight")
        if written is not None:
            written.append(f"{name}.png")
    finally:
        plt.close(fig)


def mollweide(ax: Axes, phi: npt.ArrayLike, alpha: npt.ArrayLike, title: str) -> None:
    """Draw nearest-neighbour directions as a density map on a Mollweide axes.

    Args:
        ax: An axes made with projection="mollweide".
        phi: Latitudes in degrees (any shape).
        alpha: Longitudes in degrees, (phi, alpha) = (0, 0) the direction of motion.
        title: Axes title.
    """
    p = np.radians(np.ravel(phi))
    a = np.radians(np.ravel(alpha))
    # Equal-area bins (uniform in sin phi), so a uniform sphere gives a flat map.
    lon_edges = np.linspace(-np.pi, np.pi, 37)
    lat_edges = np.arcsin(np.linspace(-1.0, 1.0, 19))
    h, _, _ = np.histogram2d(a, p, bins=(lon_edges, lat_edges))
    density = h / max(h.mean(), 1e-300)  # 1 = isotropic
    mesh = ax.pcolormesh(lon_edges, lat_edges, density.T, cmap="viridis", shading="flat")
    ax.grid(True, alpha=0.3)
    # pad: clear of the 75-degree latitude label drawn above the map's top.
    ax.set_title(title, fontsize=9, pad=16)
    ax.tick_params(labelsize=6)
    plt.colorbar(mesh, ax=ax, shrink=0.6, pad=0.02, label="density / isotropic")


def mark_starlings(ax: Axes) -> None:
    """Mark the empirical starling behaviour (SPEC section 7) on a gamma(n) plot."""
    n_c, sd = STARLING["n_c"], STARLING["n_c_sd"]
    ax.axvspan(n_c - sd, n_c + sd, color="tab:orange", alpha=0.12, lw=0)
    ax.plot(
        [1],
        [STARLING["gamma1_min"]],
        marker="^",
        color="tab:orange",
        ls="none",
        label="starlings: gamma(1) > 0.8; > 1/3 up to n = 6; n_c = 6.5 +- 0.9 (band)",
    )


def plot_gamma_n(ax: Axes, n: Sequence[int], curves: Sequence[tuple[str, Any, Any]]) -> None:
    """gamma(n) curves with error bars, the isotropic 1/3 line and the starling marks.

    Args:
        ax: Target axes.
        n: Ranks.
        curves: (label, gamma (len(n),), sem (len(n),)) per curve.
    """
    for label, g, e in curves:
        ax.errorbar(n, g, yerr=e, marker="o", ms=3, capsize=2, label=label)
    ax.axhline(ISOTROPIC, color="k", ls="--", lw=1, label="isotropic 1/3")
    mark_starlings(ax)
    ax.set_xlabel("neighbour rank n")
    ax.set_ylabel("gamma(n)")
    ax.legend(fontsize=7)


class Timer:
    """Wall-clock timer of a target."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()

    @property
    def seconds(self) -> float:
        """Seconds since construction."""
        return time.perf_counter() - self.t0
