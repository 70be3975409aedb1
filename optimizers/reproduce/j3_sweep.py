"""The J3 sweep of the paper (Fig. fg_case2): J1 = 1, J2 = 5, J3 = 0.2, 0.4, ..., 2.0.

For each J3, gamma(1) (mean over `settings.trials` trials, with its standard
error) and the frequency of collisions FC (with its binomial standard error).
The paper: FC falls monotonically to 0 near J3 = 1.4; gamma peaks at about
0.70 around J3 = 1.2.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from optimizers.reproduce import common

NAME = "j3-sweep"
FILE = "j3_sweep"

#: The swept values of J3.
J3_VALUES: tuple[float, ...] = tuple(round(0.2 * k, 1) for k in range(1, 11))
J1, J2 = 1.0, 5.0


def run(settings: common.Settings) -> dict[str, Any]:
    """Run the sweep, write j3_sweep.json and j3_sweep.png.

    Args:
        settings: The run's settings.

    Returns:
        {"j3": [...], "gamma": [...], "fc": [...], "gamma_sem", "fc_se", ...}.
    """
    timer = common.Timer()
    params = common.model_params("metric", settings)
    gam, sem, fc, fc_se, brk = [], [], [], [], []
    for j3 in J3_VALUES:
        seeds = common.experiment_seeds(settings.seed, f"j3-sweep/{j3}", settings.trials)
        tr = common.observe(params, (J1, J2, j3), seeds, settings, n_max=1, desc=f"J3={j3}")
        m, e, _ = common.mean_sem(tr.gamma[:, 0])
        r = common.rate(tr.collided)
        gam.append(float(m))
        sem.append(float(e))
        fc.append(r["p"])
        fc_se.append(r["se"])
        brk.append(float(tr.broke_up.mean()))
    g = np.asarray(gam)
    f = np.asarray(fc)
    zero = [j for j, v in zip(J3_VALUES, fc, strict=True) if v == 0.0]
    payload: dict[str, Any] = {
        "j3": list(J3_VALUES),
        "gamma": gam,
        "fc": fc,
        "gamma_sem": sem,
        "fc_se": fc_se,
        "breakup_rate": brk,
        "J1": J1,
        "J2": J2,
        "trials": settings.trials,
        "gamma_peak": float(np.nanmax(g)),
        "gamma_peak_j3": J3_VALUES[int(np.nanargmax(g))],
        "fc_first_zero_j3": zero[0] if zero else None,
        "fc_monotone_nonincreasing": bool(np.all(np.diff(f) <= 0)),
        "paper": {"gamma_peak": 0.70, "gamma_peak_j3": 1.2, "fc_first_zero_j3": 1.4},
    }
    figures: list[str] = []
    with common.figure(settings, "j3_sweep", figsize=(6.5, 4.2), written=figures) as (_fig, ax):
        ax.errorbar(
            J3_VALUES, gam, yerr=sem, marker="o", color="tab:blue", capsize=2, label="gamma(1)"
        )
        ax.axhline(common.ISOTROPIC, color="tab:blue", ls=":", lw=1)
        ax.set_xlabel("J3 (J1 = 1, J2 = 5)")
        ax.set_ylabel("gamma(1)", color="tab:blue")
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
            f"gamma(1) and FC vs J3 ({settings.trials} trials each); "
            "paper: FC -> 0 near 1.4 (dashed)",
            fontsize=9,
        )
    payload["figures"] = figures
    common.write_json(settings, FILE, payload, timer.seconds)
    return payload
