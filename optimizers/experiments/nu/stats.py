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

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.evaluation.stats import wilson_rate as rate
from optimizers.experiments.nu.bootstrap import bands, gamma_c_block, reweighted
from optimizers.experiments.nu.samples import Samples, gamma_c, survival

Array = npt.NDArray[np.float64]

#: T' of the trials study (prefixes of each J's trials).
TRIAL_PREFIXES: tuple[int, ...] = (4, 8, 16, 32)
#: Default resolutions r of gamma_c.
RESOLUTIONS: tuple[float, ...] = (0.01, 0.001)

__all__ = [
    "RESOLUTIONS",
    "TRIAL_PREFIXES",
    "Analysis",
    "Samples",
    "analyse",
    "gamma_c",
    "reweighted",
    "survival",
]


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

    gc, reps = gamma_c_block(s, resolutions, n_boot, rng)
    both = reps["bootstrap_both"]
    nu_reps = np.array([survival(g, f, grid) for g, f in both])
    de_reps = np.array([density(g, f) for g, f in both])
    nu_lo, nu_hi = bands(nu_reps)
    de_lo, de_hi = bands(de_reps)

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
        gcp, _ = gamma_c_block(sp, resolutions, max(10, n_boot // 5), rng)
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
