"""The J3 sweep of the paper (Fig. fg_case2): J1 = 1, J2 = 5, J3 = 0.2, 0.4, ..., 2.0.

For each J3, gamma(1) (mean over `settings.trials` trials, with its standard
error) under every border of `settings.borders` (same runs), and the frequency
of collisions FC (with its binomial standard error and 95% Wilson interval).
The paper: FC falls monotonically to 0 near J3 = 1.4; gamma peaks at about
0.70 around J3 = 1.2.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from optimizers.experiments.reproduce import common

NAME = "j3-sweep"
FILE = "j3_sweep"

#: The swept values of J3.
J3_VALUES: tuple[float, ...] = tuple(round(0.2 * k, 1) for k in range(1, 11))
J1, J2 = 1.0, 5.0


def run(settings: common.Settings) -> dict[str, Any]:
    """Run the sweep, write j3_sweep[__suffix].json and its figure.

    Args:
        settings: The run's settings.

    Returns:
        {"j3": [...], "gamma": [...], "fc": [...], "gamma_sem", "fc_se",
        "borders": {border: {"gamma", "gamma_sem", "gamma_peak", ...}}, ...}.
    """
    timer = common.Timer()
    params = common.model_params("metric", settings)
    stem = settings.stem(FILE)
    per: dict[str, dict[str, list[float]]] = {
        b: {"gamma": [], "gamma_sem": []} for b in settings.borders
    }
    fc, fc_se, fc_ci, brk = [], [], [], []
    for j3 in J3_VALUES:
        seeds = common.experiment_seeds(settings.seed, f"j3-sweep/{j3}", settings.trials)
        tr = common.observe(params, (J1, J2, j3), seeds, settings, n_max=1, desc=f"J3={j3}")
        for b, bg in tr.by_border.items():
            m, e, _ = common.mean_sem(bg.gamma[:, 0])
            per[b]["gamma"].append(float(m))
            per[b]["gamma_sem"].append(float(e))
        r = common.rate(tr.collided)
        fc.append(r["p"])
        fc_se.append(r["se"])
        fc_ci.append([r["ci_low"], r["ci_high"]])
        brk.append(float(tr.broke_up.mean()))
    f = np.asarray(fc)
    for d in per.values():
        g = np.asarray(d["gamma"])
        d["gamma_peak"] = float(np.nanmax(g))
        d["gamma_peak_j3"] = J3_VALUES[int(np.nanargmax(g))]
        d["gamma_peak_sem"] = d["gamma_sem"][int(np.nanargmax(g))]
    head = per[settings.borders[0]]
    zero = [j for j, v in zip(J3_VALUES, fc, strict=True) if v == 0.0]
    payload: dict[str, Any] = {
        "reading": settings.reading_label,
        "params": common.params_dict(params),
        "j3": list(J3_VALUES),
        "border": settings.borders[0],
        "gamma": head["gamma"],
        "gamma_sem": head["gamma_sem"],
        "gamma_peak": head["gamma_peak"],
        "gamma_peak_j3": head["gamma_peak_j3"],
        "borders": per,
        "fc": fc,
        "fc_se": fc_se,
        "fc_ci95": fc_ci,
        "breakup_rate": brk,
        "J1": J1,
        "J2": J2,
        "trials": settings.trials,
        "fc_first_zero_j3": zero[0] if zero else None,
        "fc_monotone_nonincreasing": bool(np.all(np.diff(f) <= 0)),
        "paper": {"gamma_peak": 0.70, "gamma_peak_j3": 1.2, "fc_first_zero_j3": 1.4},
    }
    figures = _plot(settings, stem, per, f, fc_se)
    payload["figures"] = figures
    common.write_json(settings, stem, payload, timer.seconds)
    return payload


def _plot(
    settings: common.Settings,
    stem: str,
    per: dict[str, dict[str, Any]],
    f: np.ndarray,
    fc_se: list[float],
) -> list[str]:
    """gamma(1) per border and FC against J3, one figure."""
    figures: list[str] = []
    with common.figure(settings, stem, figsize=(6.5, 4.2), written=figures) as (_fig, ax):
        for b, d in per.items():
            ax.errorbar(
                J3_VALUES, d["gamma"], yerr=d["gamma_sem"], marker="o", capsize=2,
                label=f"gamma(1), border {b}",
            )  # fmt: skip
        ax.axhline(common.ISOTROPIC, color="k", ls=":", lw=1)
        ax.axhline(0.70, color="tab:blue", ls="--", lw=0.8)
        ax.set_xlabel("J3 (J1 = 1, J2 = 5)")
        ax.set_ylabel("gamma(1) (paper peak 0.70: dashed)")
        ax.legend(fontsize=7, loc="lower left")
        ax2 = ax.twinx()
        ax2.errorbar(
            J3_VALUES,
            100 * f,
            yerr=100 * np.asarray(fc_se),
            marker="s",
            color="tab:red",
            capsize=2,
            label="FC",
        )
        ax2.set_ylabel("FC [%]", color="tab:red")
        ax2.set_ylim(-3, 103)
        ax.axvline(1.4, color="gray", ls="--", lw=0.8)
        ax.set_title(
            f"gamma(1) and FC vs J3 ({settings.trials} trials each, {settings.reading_label}); "
            "paper: FC -> 0 near 1.4",
            fontsize=8,
        )
    return figures
