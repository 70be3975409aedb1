"""The paper's GA on the topological model's collision-free reading.

Paper Figs. result_top and gamma_evolution_topo. `settings.ga_runs` runs of the
paper's GA (seeds settings.seed + r, full settings unless overridden) on
Flock-Topological-v0 with `reading="collision-free"` (SPEC section 3; any
topological env kwarg given on the command line replaces it). For each run:
the best search fitness, the recommendation scaled to max J_k = 1, its weight
order (the paper: J2 > J3 > J4 > J1), and its held-out gamma(1) on
`settings.side` trials under every border of `settings.borders`.

Beside each GA run, every optimiser of `settings.baselines` (CMA-ES and SA by
default) runs with the same seed and a budget of the episodes that GA run
spent. With `settings.ga_from` (`--ga-from FILE`, a topological_ga JSON of an
earlier run) the GA runs are not run again: the baselines run beside the
file's GA runs, at their seeds and episodes, and this file lists no GA run
and no optimum (they are in FILE).

The best GA recommendation (highest held-out gamma(1)) is then simulated on
`settings.trials` fresh trials: gamma(n) for n = 1..n_max under every border,
R^3(n), FC and breaking-up with Wilson intervals, and Gamma(r), g(r) of the
final states, beside those of the paper's optimal metric flock,
J = (0.190, 0.895, 1) on `settings.side` trials (the metric model's SPEC reading
or the metric env kwargs given).

Resume. Every GA and baseline run is recorded as it goes in a run directory
`<out>/runs/topological_ga/<optimizer>-seed<S>-<hash>/` (`ga.run_ga` with
`runs_dir`; the run directories of optimizers.runs.rundir): config.json holds
the run's key (`rundirs.run_key`: optimiser, hyperparameters, seed, budget, env
kwargs and resolved model parameters, fitness border and trials, held-out
trials and borders), history.csv every evaluated batch, result.json the
finished run. Re-running the same command reads the finished runs back,
resumes an interrupted one by replaying its history, and computes only what
is missing; its payload equals an uninterrupted run's (wall times aside). A
run with other settings has another key, hence another directory, and is
computed afresh (nothing is deleted; switching back reuses the old one); a
directory whose config.json disagrees with its key is refused, naming the
fields. The commit is recorded in config.json but is not part of the key: a
code change that alters a run's numbers makes an interrupted run's replay
fail (optimizers.runs.ResumeError, naming the folder), and a finished run is
read back as it was; delete `<out>/runs/topological_ga/` (or bump
`rundirs.RUN_FORMAT`) to recompute. The best optimum's and the metric
optimum's trials are re-simulated on every run (seeded: the same numbers).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from flock_env import measures
from optimizers.experiments.reproduce import common
from optimizers.experiments.reproduce.ga import run_ga
from optimizers.experiments.reproduce.optimal_metric import summarise
from optimizers.experiments.reproduce.rundirs import RUNS
from optimizers.experiments.reproduce.structure import RADII
from optimizers.experiments.reproduce.topological import weight_order

NAME = "topological-ga"
FILE = "topological_ga"

#: The reading the GA runs on unless the command line names a topological one.
DEFAULT_READING: dict[str, Any] = {"reading": "collision-free"}

WEIGHT_NAMES = (
    "J1 topological cohesion",
    "J2 topological alignment",
    "J3 modified separation",
    "J4 global cohesion",
)


def _structure(tr: common.Trials) -> dict[str, Any]:
    """Gamma(r), g(r) (m^-3) of the final states, mean and SE over trials."""
    G = measures.gamma_r(tr.X, RADII)
    g = measures.g_r(tr.X, RADII)
    Gm, Ge, _ = common.mean_sem(G, axis=0)
    gm, ge, _ = common.mean_sem(g, axis=0)
    return {
        "r": RADII.tolist(),
        "Gamma": Gm.tolist(),
        "Gamma_sem": Ge.tolist(),
        "g": gm.tolist(),
        "g_sem": ge.tolist(),
        "r_half_Gamma_max": float(RADII[int(np.argmax(Gm >= 0.5 * np.nanmax(Gm)))]),
    }


def _searches(
    settings: common.Settings, ov: dict[str, Any]
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[tuple[int, Any]]]:
    """The GA runs (or those of `settings.ga_from`) and the baselines at each GA's budget.

    Each run is recorded in, and resumed or read back from, its run directory
    under `<out>/runs/topological_ga/` (the module docstring).

    Returns:
        (GA runs made here, baseline runs, (seed, earlier GA run or None) per GA seed).
    """
    runs, baselines = [], []
    runs_dir = settings.out / RUNS / FILE
    if settings.ga_from is not None:
        # The GA runs of an earlier file: only the baselines run, at their budgets.
        loaded = json.loads(Path(settings.ga_from).read_text())["runs"]
        todo = [(int(g["seed"]), g) for g in loaded]
    else:
        todo = [(settings.seed + r, None) for r in range(settings.ga_runs)]
    for seed, earlier in todo:
        if earlier is None:
            ga = run_ga(
                "Flock-Topological-v0",
                settings,
                seed,
                ov,
                desc=f"topo GA seed {seed}",
                runs_dir=runs_dir,
            )
            if ga["J"] is not None:
                ga["weight_order"] = weight_order(ga["J"])
            runs.append(ga)
        else:
            ga = earlier
        for name in settings.baselines:
            b = run_ga(
                "Flock-Topological-v0",
                settings,
                seed,
                ov,
                desc=f"topo {name} seed {seed}",
                optimizer=name,
                budget=max(int(ga["episodes"]), 1),
                runs_dir=runs_dir,
            )
            if b["J"] is not None:
                b["weight_order"] = weight_order(b["J"])
            baselines.append(b)
    return runs, baselines, todo


def run(settings: common.Settings) -> dict[str, Any]:
    """GA runs, baselines at equal budget, the optimum on settings.trials trials.

    Args:
        settings: The run's settings.

    Returns:
        {"reading", "runs", "baselines", "best", "metric_optimum", "figures", ...}.
    """
    timer = common.Timer()
    stem = settings.stem(FILE)
    ov = {} if settings.model_kwargs("topological") else dict(DEFAULT_READING)
    params = common.model_params("topological", settings, **ov)
    runs, baselines, todo = _searches(settings, ov)
    ok = [i for i, r in enumerate(runs) if r["heldout"] is not None]
    payload: dict[str, Any] = {
        "reading": {**settings.model_kwargs("topological"), **ov},
        "params": common.params_dict(params),
        "runs": runs,
        "ga_from": None if settings.ga_from is None else Path(settings.ga_from).name,
        "ga_from_seeds": [seed for seed, g in todo if g is not None],
        "baselines": baselines,
        "best_run": None,
        "best": None,
        "metric_optimum": None,
        "paper": {
            "weight_order": "J2 > J3 > J4 > J1",
            "gamma_above_isotropic_up_to": 6,
            "anti_anisotropy": False,
            "r3_monotone_increasing": True,
        },
    }
    if ok:
        best = max(ok, key=lambda i: runs[i]["heldout"]["gamma"])
        payload["best_run"] = best
        x = runs[best]["x"]
        seeds = common.experiment_seeds(settings.seed, "topological-ga/best", settings.trials)
        tr = common.observe(params, x, seeds, settings, desc="topological GA optimum")
        brk = common.rate(tr.broke_up)
        payload["best"] = {
            "J": runs[best]["J"],
            "x": x,
            "weight_order": runs[best]["weight_order"],
            "seed": runs[best]["seed"],
            **summarise(tr, settings.n_max_for(params)),
            "breakup_ci95": [brk["ci_low"], brk["ci_high"]],
            "structure": _structure(tr),
        }
        mparams = common.model_params("metric", settings)
        # The metric optimum is a reference curve here (its own target is
        # optimal-metric), so it gets the secondary trial count.
        mseeds = common.experiment_seeds(settings.seed, "topological-ga/metric", settings.side)
        J = list(common.PAPER_OPTIMAL_METRIC_J)
        mtr = common.observe(mparams, J, mseeds, settings, desc="metric optimum")
        payload["metric_optimum"] = {
            "J": J,
            **summarise(mtr, settings.n_max_for(mparams)),
            "structure": _structure(mtr),
        }
    payload["figures"] = _plot(settings, payload, stem)
    common.write_json(settings, stem, payload, timer.seconds)
    return payload


def _plot(settings: common.Settings, payload: dict[str, Any], stem: str) -> list[str]:
    written: list[str] = []
    runs = [r for r in payload["runs"] if r["generations"]]
    if runs:
        with common.figure(
            settings, f"{stem}_generations", 2, len(runs), figsize=(4.6 * len(runs), 6.5),
            squeeze=False, written=written,
        ) as (fig, axes):  # fmt: skip
            for c, r in enumerate(runs):
                common.plot_generations(axes[0][c], r, "")
                best = r["best_search_gamma"]
                best = float("nan") if best is None else best
                axes[0][c].set_title(
                    f"GA seed {r['seed']}: best search {best:.3f}",
                    fontsize=9,
                )
                axes[0][c].set_xlabel("generation")
                common.plot_best_weights(axes[1][c], r, WEIGHT_NAMES)
                axes[1][c].set_xlabel("generation")
            axes[0][0].set_ylabel(f"population fitness gamma(1), {settings.ga_trials} trials")
            axes[0][0].legend(fontsize=7)
            axes[1][0].legend(fontsize=6)
            fig.suptitle(f"paper's GA, topological model, {payload['reading']}", fontsize=9)
            fig.tight_layout()
    best, met = payload["best"], payload["metric_optimum"]
    if best is None:
        return written
    n = list(range(1, len(best["gamma"]) + 1))
    with common.figure(settings, f"{stem}_gamma_n", figsize=(7, 4.5), written=written) as (
        _fig,
        ax,
    ):
        curves = [
            (
                f"topological GA J={np.round(best['J'], 2).tolist()}, border {b}",
                c["gamma"],
                c["gamma_sem"],
            )
            for b, c in best["borders"].items()
        ]
        curves += [
            (f"metric optimum (paper J), border {b}", c["gamma"], c["gamma_sem"])
            for b, c in met["borders"].items()
            if b == settings.borders[0]
        ]
        common.plot_gamma_n(ax, n, curves)
        ax.set_title(
            f"gamma(n), {best['trials']} trials; topological FC {100 * best['fc']:.1f}%, "
            f"break-up {100 * best['breakup_rate']:.1f}%",
            fontsize=9,
        )
    with common.figure(settings, f"{stem}_r3", figsize=(6, 4), written=written) as (_fig, ax):
        common.plot_r3(
            ax,
            [(lbl, c["r3"], c["r3_sem"])
             for lbl, c in (("topological GA optimum", best), ("metric optimum", met))],
            "R^3(n) of the final states (paper: topological increases monotonically)",
            title_size=8,
        )  # fmt: skip
    with common.figure(settings, f"{stem}_structure", 1, 2, figsize=(10, 4), written=written) as (
        _fig,
        (a0, a1),
    ):
        common.plot_structure(
            a0,
            a1,
            [("topological GA optimum", best["structure"]), ("metric optimum", met["structure"])],
            "r [m] (dashed: R0 of each model)",
        )
        for R0 in (payload["params"]["R0"], common.model_params("metric", settings).R0):
            for a in (a0, a1):
                a.axvline(R0, ls="--", lw=0.8, color="gray")
    return written
