"""The optimal metric flock (Figs. N_Gamma_Result and distance): gamma(n) and R^3(n).

The paper's optimal weights of GA Case 3, J = (0.190, 0.895, 1), simulated on
`settings.trials` trials; gamma(n) for n = 1..25 (the paper: highest at n = 1,
below 1/3 for 7 <= n <= 14, "anti-anisotropy"), R^3(n) = (mean_i r_i,j(n))^3
of the final states (the paper: nearly flat up to n = 8..10), and the angular
map of the nearest neighbours. If `<out>/ga.json` holds a finished metric GA
(the `ga` target ran first, as in `reproduce all`), its best weights are
simulated on the same trials as a second curve.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from flock_env import measures
from optimizers.experiments.reproduce import common

NAME = "optimal-metric"
FILE = "optimal_metric"


def _ga_weights(settings: common.Settings) -> list[float] | None:
    path = settings.out / f"{settings.stem('ga')}.json"
    if not path.is_file():
        return None
    data = json.loads(path.read_text())
    return data.get("best_J")


def summarise(tr: common.Trials, n_max: int) -> dict[str, Any]:
    """gamma(n), R^3(n), FC and the anti-anisotropy ranks of one set of trials.

    Args:
        tr: The trials.
        n_max: Largest rank.

    Returns:
        JSON-ready dict.
    """
    borders = {b: _gamma_ranks(common.gamma_summary(tr, b)) for b in tr.by_border}
    r3 = measures.r3(tr.X, n_max)  # (M, n_max), m^3
    r3m, r3e, _ = common.mean_sem(r3, axis=0)
    fc = common.rate(tr.collided)
    return {
        **next(iter(borders.values())),
        "border": next(iter(borders)),
        "borders": borders,
        "r3": r3m.tolist(),
        "r3_sem": r3e.tolist(),
        "r3_unit": "m^3",
        # Flatness: R^3(n) / R^3(1) (a uniform random gas gives about n).
        "r3_ratio_to_n1": (r3m / r3m[0]).tolist(),
        "r3_monotone_increasing": bool(np.all(np.diff(r3m) > 0)),
        "fc": fc["p"],
        "fc_ci95": [fc["ci_low"], fc["ci_high"]],
        "breakup_rate": float(tr.broke_up.mean()),
        "trials": tr.m,
    }


def _gamma_ranks(g: dict[str, Any]) -> dict[str, Any]:
    """A gamma_summary plus its argmax and the ranks above / below 1/3 by > 2 SE."""
    gm = np.asarray(g["gamma"], dtype=np.float64)
    ge = np.asarray(g["gamma_sem"], dtype=np.float64)
    n = np.arange(1, gm.size + 1)
    ok = np.isfinite(gm) & np.isfinite(ge)
    below = [
        int(k)
        for k, v, e, o in zip(n, gm, ge, ok, strict=True)
        if o and v + 2 * e < common.ISOTROPIC
    ]
    above = [
        int(k)
        for k, v, e, o in zip(n, gm, ge, ok, strict=True)
        if o and v - 2 * e > common.ISOTROPIC
    ]
    return {
        **g,
        "argmax_gamma_n": int(n[np.nanargmax(gm)]) if np.isfinite(gm).any() else None,
        "ranks_below_isotropic": below,
        "ranks_above_isotropic": above,
    }


def run(settings: common.Settings) -> dict[str, Any]:
    """Simulate the optimal metric flock(s); write optimal_metric.json and its figures.

    Args:
        settings: The run's settings.

    Returns:
        {"paper_J": {...}, "ga_J": {...} or None, "figures": [...]}.
    """
    timer = common.Timer()
    params = common.model_params("metric", settings)
    stem = settings.stem(FILE)
    nm = settings.n_max_for(params)
    seeds = common.experiment_seeds(settings.seed, "optimal-metric", settings.trials)
    cases: dict[str, tuple[list[float], common.Trials]] = {}
    J = list(common.PAPER_OPTIMAL_METRIC_J)
    cases["paper_J"] = (J, common.observe(params, J, seeds, settings, desc="optimal (paper J)"))
    ga_J = _ga_weights(settings)
    if ga_J is not None:
        cases["ga_J"] = (ga_J, common.observe(params, ga_J, seeds, settings, desc="optimal (GA J)"))
    payload: dict[str, Any] = {
        "ga_J": None,
        "reading": settings.reading_label,
        "params": common.params_dict(params),
    }
    for key, (Jc, tr) in cases.items():
        payload[key] = {"J": Jc, **summarise(tr, nm)}
    payload["paper"] = {
        "J": J,
        "gamma_max_at_n": 1,
        "anti_anisotropy_ranks": list(range(7, 15)),
        "r3_flat_up_to": [8, 10],
    }
    figures = _plot(settings, stem, payload, cases, nm)
    payload["figures"] = figures
    common.write_json(settings, stem, payload, timer.seconds)
    return payload


def _plot(
    settings: common.Settings,
    stem: str,
    payload: dict[str, Any],
    cases: dict[str, tuple[list[float], common.Trials]],
    nm: int,
) -> list[str]:
    """gamma(n), R^3(n) and the angular map of the optimal metric flock(s)."""
    figures: list[str] = []
    n = list(range(1, nm + 1))
    with common.figure(settings, f"{stem}_gamma_n", figsize=(6.5, 4.2), written=figures) as (
        _fig,
        ax,
    ):
        curves = [
            (
                f"{lbl} J={np.round(payload[k]['J'], 3).tolist()}, border {b}",
                c["gamma"],
                c["gamma_sem"],
            )
            for k, lbl in (("paper_J", "paper"), ("ga_J", "our GA"))
            if payload.get(k)
            for b, c in payload[k]["borders"].items()
        ]
        common.plot_gamma_n(ax, n, curves)
        ax.axvspan(7, 14, color="tab:red", alpha=0.07, lw=0)
        ax.set_title(
            f"optimal metric flock, {settings.trials} trials, {settings.reading_label} "
            "(red band: paper's anti-anisotropy 7 <= n <= 14)",
            fontsize=8,
        )
    with common.figure(settings, f"{stem}_r3", figsize=(6, 4), written=figures) as (
        _fig,
        ax,
    ):
        curves = [
            (f"metric, {lbl}", payload[k]["r3"], payload[k]["r3_sem"])
            for k, lbl in (("paper_J", "paper J"), ("ga_J", "our GA J"))
            if payload.get(k)
        ]
        common.plot_r3(
            ax, curves, "R^3(n) of the final states (paper: flat up to n = 8..10, shaded)"
        )
        ax.axvspan(8, 10, color="gray", alpha=0.1, lw=0)
    with common.figure(
        settings,
        f"{stem}_angular_map",
        figsize=(7, 3.8),
        subplot_kw={"projection": "mollweide"},
        written=figures,
    ) as (_fig, ax):
        Jc, tr = cases["paper_J"]
        phi, alpha = measures.angular_map(tr.X, tr.V)
        common.mollweide(
            ax,
            phi,
            alpha,
            f"optimal metric flock J={Jc}: nearest-neighbour "
            f"directions ({tr.m} trials, final states)",
        )
    return figures
