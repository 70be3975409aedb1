"""Table 3 of the paper: the metric model without GA at three ad-hoc weight vectors.

Crowded J = (1, 0, 0), Synchronized (0, 1, 0), Spread (0, 0, 1); for each,
gamma(1) with its standard deviation, and the frequency of collisions FC (with
its 95% Wilson interval) over `settings.trials` trials. gamma(1) is measured
under every border method of `settings.borders` on the same runs. The paper's
"[SD]" is read as the standard deviation of the gamma_t(1) samples pooled over
trials (its values, 0.29-0.30 for the isotropic cases, are those of single
samples of an isotropic W: sqrt(4/45) = 0.298); the standard deviation over the
trials' means and the standard error of gamma are reported too. Figure:
Mollweide angular maps of the nearest-neighbour directions of the final states.

`--env-kwarg reading=paper` runs the paper's reading of the metric model
(uniform initial positions, events checked at the sample times) and writes
`table3__reading-paper.json`.
"""

from __future__ import annotations

from typing import Any

from optimizers.experiments.reproduce import common

NAME = "table3"
FILE = "table3"

#: Behaviour -> (J, paper gamma, paper SD, paper FC).
CASES: dict[str, tuple[tuple[float, float, float], float, float, float]] = {
    "crowded": ((1.0, 0.0, 0.0), 0.332, 0.0816, 1.0),
    "synchronized": ((0.0, 1.0, 0.0), 0.319, 0.292, 0.1793),
    "spread": ((0.0, 0.0, 1.0), 0.347, 0.304, 0.0),
}


def gamma1_by_border(tr: common.Trials) -> dict[str, dict[str, float]]:
    """gamma(1) per border: mean over trials, its SE, the pooled-sample SD, SD over trials."""
    out = {}
    for b, bg in tr.by_border.items():
        mean, sem, sd = common.mean_sem(bg.gamma[:, 0])
        out[b] = {
            "gamma": float(mean),
            "gamma_sem": float(sem),
            "gamma_sd": float(bg.sample_sd[0]),
            "gamma_sd_trials": float(sd),
            "dropped_samples": int(bg.dropped[0]),
        }
    return out


def run(settings: common.Settings) -> dict[str, Any]:
    """Simulate the three cases, write table3[__suffix].json and its angular maps.

    Args:
        settings: The run's settings.

    Returns:
        {"crowded": {"gamma", "gamma_sd", "fc", "borders", ...}, "synchronized": ...,
        "spread": ..., "reading": ..., "params": ...}.
    """
    timer = common.Timer()
    params = common.model_params("metric", settings)
    stem = settings.stem(FILE)
    payload: dict[str, Any] = {
        "reading": settings.reading_label,
        "params": common.params_dict(params),
    }
    maps = {}
    for name, (J, g_paper, sd_paper, fc_paper) in CASES.items():
        seeds = common.experiment_seeds(settings.seed, f"table3/{name}", settings.trials)
        tr = common.observe(params, J, seeds, settings, n_max=1, desc=f"table3 {name}")
        by_border = gamma1_by_border(tr)
        head = by_border[settings.borders[0]]
        fc = common.rate(tr.collided)
        payload[name] = {
            "J": list(J),
            **head,
            "border": settings.borders[0],
            "borders": by_border,
            "fc": fc["p"],
            "fc_se": fc["se"],
            "fc_ci95": [fc["ci_low"], fc["ci_high"]],
            "breakup_rate": float(tr.broke_up.mean()),
            "trials": tr.m,
            "seed_tag": f"table3/{name}",
            "paper": {"gamma": g_paper, "gamma_sd": sd_paper, "fc": fc_paper},
        }
        maps[name] = tr
    figures: list[str] = []
    with common.figure(
        settings,
        f"{stem}_angular_maps",
        3,
        1,
        figsize=(7, 10.5),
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
        fig.suptitle(
            f"Nearest-neighbour directions, (0, 0) = direction of motion; {settings.reading_label}",
            fontsize=10,
        )
    payload["figures"] = figures
    common.write_json(settings, stem, payload, timer.seconds)
    return payload
