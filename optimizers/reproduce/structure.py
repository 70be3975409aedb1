"""Integrated conditional density Gamma(r) and pair distribution g(r), metric vs topological.

Fig. result_Gammag of the paper; the measures of Cavagna et al. 2008.

Gamma(r) = mean over agents i of N_i(r) / (4 pi r^3 / 3), N_i(r) the other agents
within r of i; g(r) = Gamma(r) + (r/3) dGamma/dr (flock_env.measures), from the
final states of `settings.side` trials of each model:
- metric: the paper's optimal weights J = (0.190, 0.895, 1) on Table 1;
- topological: the GA-tuned weights and the reading of `<out>/topological.json`
  (the `topological` target is run first when that file is missing).
The paper: the metric Gamma and g rise suddenly around R0 = 1.09 m; the
topological ones rise gradually from r = 0.4 m < R0 = 0.73 m, close to starlings.
Also recorded: the flocks' aspect ratios I1 : I2 : I3 (measures.principal_semi_axes),
against the starlings' 1 : 2.8 : 5.6.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from flock_env import measures
from optimizers.reproduce import common

NAME = "structure"
FILE = "structure"

#: Radii in m of Gamma(r) and g(r).
RADII = np.round(np.arange(0.05, 4.0001, 0.05), 3)


def _topological(settings: common.Settings) -> dict[str, Any]:
    path = settings.out / "topological.json"
    if not path.is_file():
        from optimizers.reproduce import topological

        topological.run(settings)
    return json.loads(path.read_text())


def run(settings: common.Settings) -> dict[str, Any]:
    """Compute Gamma(r) and g(r) of both models; write structure.json and structure.png.

    Args:
        settings: The run's settings.

    Returns:
        {"r": [...], "metric": {...}, "topological": {...} or None, "figures": [...]}.
    """
    timer = common.Timer()
    m = settings.side
    models: dict[str, tuple[Any, list[float], str]] = {
        "metric": (
            common.model_params("metric", settings),
            list(common.PAPER_OPTIMAL_METRIC_J),
            "paper's optimal J, Table 1",
        ),
    }
    topo = _topological(settings)
    tuned = topo.get("tuned")
    if tuned is not None:
        models["topological"] = (
            common.model_params("topological", settings, **tuned["reading_params"]),
            tuned["J"],
            f"GA-tuned J, reading {tuned['reading']!r}",
        )
    else:
        # No GA-tuned topological flock: the representative J (topological.py) of the
        # reading whose side trials collided least (ties: the first in READINGS order).
        r = min(topo["readings"], key=lambda r: r["representative"]["fc"])
        models["topological"] = (
            common.model_params("topological", settings, **r["reading_params"]),
            r["representative_J"],
            f"survey J (not GA-tuned), reading {r['reading']!r}, "
            f"FC {100 * r['representative']['fc']:.0f}%",
        )
    payload: dict[str, Any] = {"r": RADII.tolist(), "r_unit": "m", "trials": m, "topological": None}
    for key, (params, J, what) in models.items():
        seeds = common.experiment_seeds(settings.seed, f"structure/{key}", m)
        tr = common.observe(params, J, seeds, settings, n_max=1, desc=f"structure {key}")
        G = measures.gamma_r(tr.X, RADII)  # (M, R), m^-3
        g = measures.g_r(tr.X, RADII)
        Gm, Ge, _ = common.mean_sem(G, axis=0)
        gm, ge, _ = common.mean_sem(g, axis=0)
        # Aspect ratios I1 : I2 : I3 of the final states (Ballerini et al. 2008);
        # a flat flock (shortest axis 0) has no finite ratio and is left out.
        axes = measures.principal_semi_axes(tr.X)  # (M, 3), m, ascending
        solid = axes[:, 0] > 0.0
        am, ae, _ = common.mean_sem(axes[solid] / axes[solid, :1], axis=0)
        payload[key] = {
            "J": J,
            "what": what,
            "R0": params.R0,
            "density": params.density,
            "Gamma": Gm.tolist(),
            "Gamma_sem": Ge.tolist(),
            "g": gm.tolist(),
            "g_sem": ge.tolist(),
            "Gamma_unit": "m^-3",
            "semi_axes": common.mean_sem(axes, axis=0)[0].tolist(),
            "aspect": am.tolist(),
            "aspect_sem": ae.tolist(),
            "fc": float(tr.collided.mean()),
            "breakup_rate": float(tr.broke_up.mean()),
            # Smallest r where Gamma reaches half its maximum: where the density "rises".
            "r_half_Gamma_max": float(RADII[int(np.argmax(Gm >= 0.5 * np.nanmax(Gm)))]),
        }
    payload["starlings_aspect"] = list(common.STARLING["aspect"])
    payload["note"] = (
        ""
        if tuned is not None
        else "no GA-tuned topological flock; topological = " + models["topological"][2]
    )
    figures: list[str] = []
    keys = [k for k in ("metric", "topological") if payload.get(k)]
    with common.figure(
        settings,
        "structure",
        2,
        len(keys),
        figsize=(5 * len(keys), 7),
        squeeze=False,
        written=figures,
    ) as (fig, axes):
        for c, key in enumerate(keys):
            s = payload[key]
            for r, (q, lbl) in enumerate((("Gamma", "Gamma(r) [m^-3]"), ("g", "g(r) [m^-3]"))):
                ax = axes[r][c]
                ax.errorbar(RADII, s[q], yerr=s[f"{q}_sem"], ms=2, marker="o", capsize=1)
                ax.axvline(s["R0"], color="gray", ls="--", lw=0.8, label=f"R0 = {s['R0']} m")
                ax.set_xlabel("r [m]")
                ax.set_ylabel(lbl)
                ax.set_title(f"{key}: {s['what']}", fontsize=8)
                ax.legend(fontsize=7)
        fig.tight_layout()
    payload["figures"] = figures
    common.write_json(settings, FILE, payload, timer.seconds)
    return payload
