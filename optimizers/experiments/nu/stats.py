"""Statistics of nu(gamma): feasible fraction, nu(>= gamma), its density, gamma_c, bootstraps.

Definitions (docs/BEYOND.md). M weight vectors J are drawn on a support
(optimizers.experiments.nu.sampler); each is run on T trials. J is feasible iff none of its
T trials collided or broke up (SPEC section 8); gamma_J is the mean over its
trials of the trial's gamma(1) (a trial whose samples were all dropped counts
1/3, the rule of `FlockObjective.evaluate`). Following the paper's eq. of nu,
which divides by the volume of the whole box of J,

    nu(>= g) = (1/M) #{J : J feasible and gamma_J >= g},
    nu(g)    = its density: a histogram of gamma_J over the feasible J divided
               by M x bin width, so that it integrates to the feasible fraction,
    gamma_c(r) = the largest g with nu(>= g) > r, r the stated resolution
               = the (floor(r M) + 1)-th largest gamma_J of the feasible J
               (None when fewer feasible J than that).

Uncertainties:
- Wilson 95% interval of the feasible fraction (`optimizers.evaluation.stats.wilson_rate`).
- Bootstrap over J: the J of one seed block (one call of the objective, which
  shares its trial seeds, common random numbers) are resampled together, blocks
  with replacement (a block bootstrap; for Sobol points it is conservative, a
  scrambled net being better balanced than an i.i.d. sample).
- Finite trials, noise of gamma_J: the trials of each J are resampled with
  replacement, J and their feasibility held fixed.
- Finite trials, feasibility: a J clean on T trials may collide on trial T + 1,
  so nu and gamma_c are biased upwards at finite T. It is measured, not
  modelled: the same statistics on the first T' = 4, 8, 16, 32 trials of the
  same J and seeds (`by_trials`), and the share of J clean on T' trials that
  fail in trials T' + 1..T (`late_failure`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.evaluation.stats import nan_mean_sem_sd as mean_sem
from optimizers.evaluation.stats import wilson_rate as rate

Array = npt.NDArray[np.float64]

#: T' of the trials study (prefixes of each J's trials).
TRIAL_PREFIXES: tuple[int, ...] = (4, 8, 16, 32)
#: Default resolutions r of gamma_c.
RESOLUTIONS: tuple[float, ...] = (0.01, 0.001)

__all__ = [
    "RESOLUTIONS",
    "TRIAL_PREFIXES",
    "Samples",
    "analyse",
    "gamma_c",
    "reweighted",
    "survival",
]


@dataclass(frozen=True)
class Samples:
    """The per-trial outcomes of M weight vectors.

    Attributes:
        J: (M, K) weights as run.
        block: (M,) int, the seed block of each J (J of one block share trial seeds).
        gammas: (M, T) per-trial gamma(1) (all-dropped trials already 1/3).
        collided: (M, T) bool.
        broke_up: (M, T) bool.
    """

    J: Array
    block: npt.NDArray[np.int64]
    gammas: Array
    collided: npt.NDArray[np.bool_]
    broke_up: npt.NDArray[np.bool_]

    @property
    def M(self) -> int:
        """Number of weight vectors."""
        return int(self.J.shape[0])

    @property
    def T(self) -> int:
        """Trials per weight vector."""
        return int(self.gammas.shape[1])

    def prefix(self, trials: int) -> Samples:
        """The same J with only their first `trials` trials."""
        if not 1 <= trials <= self.T:
            raise ValueError(f"trials must be in [1, {self.T}], got {trials}")
        return Samples(
            self.J,
            self.block,
            self.gammas[:, :trials],
            self.collided[:, :trials],
            self.broke_up[:, :trials],
        )

    @property
    def feasible(self) -> npt.NDArray[np.bool_]:
        """(M,) no trial collided or broke up."""
        return ~(self.collided.any(axis=1) | self.broke_up.any(axis=1))

    def gamma_stats(self) -> tuple[Array, Array]:
        """Mean and SEM of gamma(1) over each J's trials, (M,) each (SEM NaN for T = 1)."""
        mean, sem, _ = mean_sem(self.gammas, axis=1)
        return mean, sem

    def per_j(self) -> dict[str, Any]:
        """Per-J columns: feasible, gamma mean and SEM, FC and breaking-up rate."""
        mean, sem = self.gamma_stats()
        return {
            "feasible": self.feasible,
            "gamma": mean,
            "gamma_sem": sem,
            "fc": self.collided.mean(axis=1),
            "breakup_rate": self.broke_up.mean(axis=1),
        }


def survival(gamma: Array, feasible: npt.NDArray[np.bool_], grid: Array) -> Array:
    """nu(>= g) on a grid: the share of all M vectors that are feasible with gamma_J >= g.

    Args:
        gamma: (M,) gamma_J.
        feasible: (M,) bool.
        grid: (G,) values g.

    Returns:
        (G,) nu(>= g).
    """
    g = np.sort(gamma[feasible])
    above = g.size - np.searchsorted(g, grid, side="left")
    return above / max(1, gamma.size)


def gamma_c(gamma: Array, feasible: npt.NDArray[np.bool_], resolution: float) -> float | None:
    """The largest g with nu(>= g) > resolution (module docstring); None if none.

    Args:
        gamma: (M,) gamma_J.
        feasible: (M,) bool.
        resolution: r in (0, 1).

    Returns:
        The (floor(r M) + 1)-th largest feasible gamma_J, or None.
    """
    k = math.floor(resolution * gamma.size) + 1
    g = gamma[feasible]
    if g.size < k:
        return None
    return float(np.partition(g, g.size - k)[g.size - k])


def _interval(values: Sequence[float | None]) -> dict[str, Any]:
    """Percentile 95% interval and SD of bootstrap replicates (None replicates counted)."""
    v = np.array([x for x in values if x is not None], dtype=np.float64)
    missing = len(values) - v.size
    if v.size < 2:
        return {"ci_low": None, "ci_high": None, "sd": None, "mean": None, "undefined": missing}
    lo, hi = np.percentile(v, [2.5, 97.5])
    return {
        "ci_low": float(lo),
        "ci_high": float(hi),
        "sd": float(np.std(v, ddof=1)),
        "mean": float(np.mean(v)),
        "undefined": missing,
    }


def _bands(reps: Array) -> tuple[list[float], list[float]]:
    lo, hi = np.percentile(reps, [2.5, 97.5], axis=0)
    return lo.tolist(), hi.tolist()


def _replicate(
    s: Samples,
    rng: np.random.Generator,
    members: list[npt.NDArray[np.int64]] | None,
    over_trials: bool,
    mean: Array,
    feasible: npt.NDArray[np.bool_],
) -> tuple[Array, npt.NDArray[np.bool_]]:
    """One bootstrap replicate: (gamma_J, feasible) of a resampled set of J.

    `members` lists the J indices of each seed block (None: keep every J).
    """
    if members is not None:
        pick = rng.integers(0, len(members), size=len(members))
        idx = np.concatenate([members[b] for b in pick])
    else:
        idx = np.arange(s.M)
    if over_trials:
        t = rng.integers(0, s.T, size=(idx.size, s.T))
        g = np.take_along_axis(s.gammas[idx], t, axis=1).mean(axis=1)
    else:
        g = mean[idx]
    return g, feasible[idx]


def reweighted(s: Samples, source: str, resolutions: Sequence[float]) -> dict[str, dict[str, Any]]:
    """The feasible fraction and gamma_c under the other supports' ray measures.

    Self-normalised importance weights w = ray_density(J, target) /
    ray_density(J, source) (optimizers.experiments.nu.sampler) turn the sample of `source`
    into one of `target`; no new simulation. ess is the effective sample size
    (sum w)^2 / sum w^2.

    Args:
        s: The samples, drawn on `source`.
        source: Their support.
        resolutions: Resolutions r of gamma_c.

    Returns:
        Per target support {"feasible", "ess", "gamma_c": {r: value}}.
    """
    from optimizers.experiments.nu.sampler import SUPPORTS, ray_density

    mean, _ = s.gamma_stats()
    feas = s.feasible
    out: dict[str, dict[str, Any]] = {}
    order = np.argsort(-mean)
    for target in SUPPORTS:
        w = ray_density(s.J, target) / ray_density(s.J, source)
        w = w / w.sum()
        ess = float(1.0 / np.sum(w**2))
        # nu_w(>= g) over the J sorted by gamma, descending: the weight of the
        # feasible J with gamma_J >= g.
        cum = np.cumsum(np.where(feas[order], w[order], 0.0))
        gcs: dict[str, float | None] = {}
        for r in resolutions:
            # The 1e-12 keeps summed weights of exactly r (e.g. 4 x 1/400) below r.
            above = np.flatnonzero((cum > r + 1e-12) & feas[order])
            gcs[repr(r)] = float(mean[order][above[0]]) if above.size and r * ess >= 1 else None
        out[target] = {"feasible": float(np.sum(w[feas])), "ess": ess, "gamma_c": gcs}
    return out


@dataclass(frozen=True)
class Analysis:
    """Everything `flock-opt nu` reports about one set of samples (JSON via `to_dict`).

    Attributes:
        M, T: Weight vectors and trials per vector.
        feasible: Wilson summary of the feasible fraction
            {"p", "se", "ci_low", "ci_high", "count", "trials"}.
        grid: (G,) gamma values of the survival function.
        nu_ge: (G,) nu(>= g); nu_ge_low, nu_ge_high: 95% bootstrap band (J and trials).
        edges: (H + 1,) histogram edges; density: (H,) nu(g), normalised to the
            feasible fraction; density_low, density_high: its 95% band.
        gamma_c: per resolution r (as a string key) {"value", "bootstrap_j",
            "bootstrap_trials", "bootstrap_both"} (intervals of `_interval`).
        by_trials: per prefix T' <= T: {"trials", "feasible", "gamma_c", "late_failure"}.
        feasible_gamma: mean, SD and max of gamma_J over the feasible J.
        bootstrap: Number of bootstrap replicates.
        supports: The feasible fraction and gamma_c re-weighted to each support
            (`reweighted`), an estimate without new simulations.
    """

    M: int
    T: int
    feasible: dict[str, Any]
    grid: list[float]
    nu_ge: list[float]
    nu_ge_low: list[float]
    nu_ge_high: list[float]
    edges: list[float]
    density: list[float]
    density_low: list[float]
    density_high: list[float]
    gamma_c: dict[str, dict[str, Any]]
    by_trials: list[dict[str, Any]]
    feasible_gamma: dict[str, float | None]
    bootstrap: int
    supports: dict[str, dict[str, Any]]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _gamma_c_block(
    s: Samples,
    resolutions: Sequence[float],
    n_boot: int,
    rng: np.random.Generator,
) -> tuple[dict[str, dict[str, Any]], dict[str, Array]]:
    """gamma_c per resolution with its three bootstraps, and the survival/density replicates."""
    mean, _ = s.gamma_stats()
    feas = s.feasible
    # Below r = 1/M nu(>= g) > r only says "some J reaches g": gamma_c would be the
    # sample maximum, which is not resolved; it is reported as None.
    ok = [r for r in resolutions if r * s.M >= 1]
    out: dict[str, dict[str, Any]] = {
        repr(r): {
            "value": gamma_c(mean, feas, r) if r in ok else None,
            "resolution": r,
            "resolvable": r in ok,
        }
        for r in resolutions
    }
    members = [np.flatnonzero(s.block == b) for b in np.unique(s.block)]
    reps: dict[str, list[Any]] = {}
    for kind, over_j, over_t in (
        ("bootstrap_j", True, False),
        ("bootstrap_trials", False, True),
        ("bootstrap_both", True, True),
    ):
        vals: dict[float, list[float | None]] = {r: [] for r in ok}
        store = []
        for _ in range(n_boot):
            g, f = _replicate(s, rng, members if over_j else None, over_t, mean, feas)
            for r in ok:
                vals[r].append(gamma_c(g, f, r))
            store.append((g, f))
        for r in resolutions:
            out[repr(r)][kind] = _interval(vals.get(r, []))
        reps[kind] = store
    return out, reps  # type: ignore[return-value]


def analyse(
    s: Samples,
    *,
    resolutions: Sequence[float] = RESOLUTIONS,
    n_boot: int = 500,
    seed: int = 0,
    bin_width: float = 0.02,
    prefixes: Sequence[int] = TRIAL_PREFIXES,
    support: str = "cube",
) -> Analysis:
    """The full report of `flock-opt nu` on a set of samples.

    Args:
        s: The per-trial outcomes.
        resolutions: Resolutions r of gamma_c, each in (0, 1).
        n_boot: Bootstrap replicates (>= 10).
        seed: Seed of the bootstrap's generator (the run's seed: same data, same
            bands).
        bin_width: Width of the density's bins in gamma.
        prefixes: T' of the trials study (those <= T are used).
        support: The support the J were drawn on (for `reweighted`).

    Returns:
        The Analysis.
    """
    for r in resolutions:
        if not 0 < r < 1:
            raise ValueError(f"resolutions must be in (0, 1), got {r!r}")
    if n_boot < 10:
        raise ValueError(f"n_boot must be >= 10, got {n_boot}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x6E75]))
    mean, _ = s.gamma_stats()
    feas = s.feasible
    grid = np.round(np.linspace(0.0, 1.0, 201), 6)
    edges = np.round(np.arange(0.0, 1.0 + bin_width / 2, bin_width), 6)
    width = np.diff(edges)

    def density(g: Array, f: npt.NDArray[np.bool_]) -> Array:
        h, _ = np.histogram(g[f], bins=edges)
        return h / (max(1, g.size) * width)

    gc, reps = _gamma_c_block(s, resolutions, n_boot, rng)
    both = reps["bootstrap_both"]
    nu_reps = np.array([survival(g, f, grid) for g, f in both])
    de_reps = np.array([density(g, f) for g, f in both])
    nu_lo, nu_hi = _bands(nu_reps)
    de_lo, de_hi = _bands(de_reps)

    by_trials = _by_trials(s, prefixes, resolutions, n_boot, rng)
    gf = mean[feas]
    return Analysis(
        M=s.M,
        T=s.T,
        feasible=rate(feas),
        grid=grid.tolist(),
        nu_ge=survival(mean, feas, grid).tolist(),
        nu_ge_low=nu_lo,
        nu_ge_high=nu_hi,
        edges=edges.tolist(),
        density=density(mean, feas).tolist(),
        density_low=de_lo,
        density_high=de_hi,
        gamma_c=gc,
        by_trials=by_trials,
        feasible_gamma={
            "mean": float(gf.mean()) if gf.size else None,
            "sd": float(gf.std(ddof=1)) if gf.size > 1 else None,
            "max": float(gf.max()) if gf.size else None,
        },
        bootstrap=int(n_boot),
        supports=reweighted(s, support, resolutions),
    )


def _by_trials(
    s: Samples,
    prefixes: Sequence[int],
    resolutions: Sequence[float],
    n_boot: int,
    rng: np.random.Generator,
) -> list[dict[str, Any]]:
    """The trials study: feasible fraction, gamma_c and late failures on the first T' trials.

    Draws from `rng` after the full sample's bootstrap (the order fixes the bands).
    """
    by_trials = []
    for tp in [p for p in prefixes if p <= s.T]:
        sp = s.prefix(tp)
        gcp, _ = _gamma_c_block(sp, resolutions, max(10, n_boot // 5), rng)
        clean = sp.feasible
        later = s.feasible
        late = (
            {
                "clean_on_prefix": int(clean.sum()),
                "fail_later": int((clean & ~later).sum()),
                "share": float((clean & ~later).sum() / clean.sum()) if clean.any() else None,
                "of_trials": s.T,
            }
            if tp < s.T
            else None
        )
        by_trials.append(
            {
                "trials": tp,
                "feasible": rate(clean),
                "gamma_c": gcp,
                "late_failure": late,
            }
        )
    return by_trials
