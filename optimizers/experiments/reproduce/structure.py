"""Integrated conditional density Gamma(r) and pair distribution g(r), metric vs topological.

Fig. result_Gammag of the paper; the measures of Cavagna et al. 2008.

Gamma(r) = mean over agents i of N_i(r) / (4 pi r^3 / 3), N_i(r) the other agents
within r of i; g(r) = Gamma(r) + (r/3) dGamma/dr (flock_env.measures), from the
final states of `settings.side` trials of each model:
- metric: the paper's optimal weights J = (0.190, 0.895, 1) on Table 1;
- topological: the best GA weights of `<out>/topological_ga[__suffix].json` on
  their reading (the `topological-ga` target); without it, the representative
  J of the collision-free reading of `<out>/topological[__suffix].json`.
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
from optimizers.experiments.reproduce import common

NAME = "structure"
FILE = "structure"

#: Radii in m of Gamma(r) and g(r).
RADII = np.round(np.arange(0.05, 4.0001, 0.05), 3)


def _topological(settings: common.Settings) -> tuple[dict[str, Any], list[float], str] | None:
    """(reading overrides, J, description) of the topological flock to compare, or None."""
    path = settings.out / f"{settings.stem('topological_ga')}.json"
    if path.is_file():
        d = json.loads(path.read_text())
        if d.get("best"):
            return d["reading"], d["best"]["J"], f"GA-tuned J, reading {d['reading']}"
    path = settings.out / f"{settings.stem('topological')}.json"
    if path.is_file():
        d = json.loads(path.read_text())
        for r in d["readings"]:
            if r["reading"] == "collision-free":
                return (
                    r["reading_params"],
                    r["representative_J"],
                    f"survey J (not GA-tuned), reading {r['reading']!r}",
                )
    return None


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
    if topo is not None:
        ov, J, what = topo
        models["topological"] = (common.model_params("topological", settings, **ov), J, what)
    payload: dict[str, Any] = {"r": RADII.tolist(), "r_unit": "m", "trials": m, "topological": None}
    for key, (params, J, what) in models.items():
        seeds = common.experiment_seeds(settings.seed, f"structure/{key}", m)
        tr = common.observe(
            params, J, seeds, settings, n_max=1, borders=("none",), desc=f"structure {key}"
        )
        payload[key] = _summary(tr, params, J, what)
    payload["starlings_aspect"] = list(common.STARLING["aspect"])
    payload["note"] = "" if topo is not None else "no topological JSON in --out: metric only"
    figures = _plot(settings, payload)
    payload["figures"] = figures
    common.write_json(settings, settings.stem(FILE), payload, timer.seconds)
    return payload


def _summary(tr: common.Trials, params: Any, J: list[float], what: str) -> dict[str, Any]:
    """Gamma(r), g(r), the semi-axes and aspect ratios of the trials' final states."""
    G = measures.gamma_r(tr.X, RADII)  # (M, R), m^-3
    g = measures.g_r(tr.X, RADII)
    Gm, Ge, _ = common.mean_sem(G, axis=0)
    gm, ge, _ = common.mean_sem(g, axis=0)
    # Aspect ratios I1 : I2 : I3 of the final states (Ballerini et al. 2008);
    # a flat flock (shortest axis 0) has no finite ratio and is left out.
    axes = measures.principal_semi_axes(tr.X)  # (M, 3), m, ascending
    solid = axes[:, 0] > 0.0
    am, ae, _ = common.mean_sem(axes[solid] / axes[solid, :1], axis=0)
    return {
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


def _plot(settings: common.Settings, payload: dict[str, Any]) -> list[str]:
    """Gamma(r) over g(r), one column per model."""
    figures: list[str] = []
    keys = [k for k in ("metric", "topological") if payload.get(k)]
    with common.figure(
        settings,
        settings.stem(FILE),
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
    return figures
