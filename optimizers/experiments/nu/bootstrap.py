"""Bootstraps of nu: over seed blocks of J, over the trials of each J; reweighting to supports."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.experiments.nu.samples import Samples, gamma_c

__all__ = ["bands", "gamma_c_block", "reweighted"]

Array = npt.NDArray[np.float64]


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


def bands(reps: Array) -> tuple[list[float], list[float]]:
    """The 95% percentile band (2.5%, 97.5%) of bootstrap replicates (R, k), per column."""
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


def gamma_c_block(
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
