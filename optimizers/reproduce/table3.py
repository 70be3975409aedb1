"""Table 3 of the paper: the metric model without GA at three ad-hoc weight vectors.

Crowded J = (1, 0, 0), Synchronized (0, 1, 0), Spread (0, 0, 1); for each,
gamma(1) with its standard deviation, and the frequency of collisions FC over
`settings.trials` trials. The paper's "[SD]" is read as the standard
deviation of the gamma_t(1) samples pooled over trials (its values, 0.29-0.30
for the isotropic cases, are those of single samples of an isotropic W:
sqrt(4/45) = 0.298); the standard deviation over the trials' means and the
standard error of gamma are reported too. Figure: Mollweide angular maps of
the nearest-neighbour directions of the final states.
"""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt

from optimizers.reproduce import common

NAME = "table3"
FILE = "table3"

#: Behaviour -> (J, paper gamma, paper SD, paper FC).
CASES: dict[str, tuple[tuple[float, float, float], float, float, float]] = {
    "crowded": ((1.0, 0.0, 0.0), 0.332, 0.0816, 1.0),
    "synchronized": ((0.0, 1.0, 0.0), 0.319, 0.292, 0.1793),
    "spread": ((0.0, 0.0, 1.0), 0.347, 0.304, 0.0),
}


def run(settings: common.Settings) -> dict[str, Any]:
    """Simulate the three cases, write table3.json and table3_angular_maps.png.

    Args:
        settings: The run's settings.

    Returns:
        {"crowded": {"gamma", "gamma_sd", "fc", ...}, "synchronized": ..., "spread": ...}.
    """
    timer = common.Timer()
    params = common.model_params("metric", settings)
    payload: dict[str, Any] = {}
    maps = {}
    for name, (J, g_paper, sd_paper, fc_paper) in CASES.items():
        seeds = common.experiment_seeds(settings.seed, f"table3/{name}", settings.trials)
        tr = common.observe(params, J, seeds, settings, n_max=1, desc=f"table3 {name}")
        mean, sem, sd = common.mean_sem(tr.gamma[:, 0])
        fc = common.rate(tr.collided)
        payload[name] = {
            "J": list(J),
            "gamma": float(mean),
            "gamma_sd": float(tr.sample_sd[0]),
            "gamma_sem": float(sem),
            "gamma_sd_trials": float(sd),
            "fc": fc["p"],
            "fc_se": fc["se"],
            "fc_ci95": [fc["ci_low"], fc["ci_high"]],
            "breakup_rate": float(tr.broke_up.mean()),
            "dropped_samples": int(tr.dropped[0]),
            "trials": tr.m,
            "seed_tag": f"table3/{name}",
            "paper": {"gamma": g_paper, "gamma_sd": sd_paper, "fc": fc_paper},
        }
        maps[name] = tr
    figures: list[str] = []
    with common.figure(
        settings,
        "table3_angular_maps",
        3,
        1,
        figsize=(7, 10),
        subplot_kw={"projection": "mollweide"},
        written=figures,
    ) as (fig, axes):
        from flock_env import measures

        for ax, (name, tr) in zip(axes, maps.items(), strict=True):
            phi, alpha = measures.angular_map(tr.X, tr.V)
            J = CASES[name][0]
            ax_title = (
                f"{name.capitalize()} J={J}: gamma(1)={payload[name]['gamma']:.3f}, "
                f"FC={100 * payload[name]['fc']:.1f}% ({tr.m} trials, final states)"
            )
            common.mollweide(ax, phi, alpha, ax_title)
        fig.suptitle("Nearest-neighbour directions, (0, 0) = direction of motion", fontsize=10)
    plt.close("all")
    payload["figures"] = figures
    common.write_json(settings, FILE, payload, timer.seconds)
    return payload
