"""The paper's GA on the metric model, and the GA runner the topological target shares.

Table GA_result and Figs. gamma_evolution, P_evolution, hist_gamma, hist_fin.

`settings.ga_runs` independent runs (seeds settings.seed + r) of the paper's GA
(optimizers.ga.GA with its defaults: G = 25, |U| = 10, gamma-max(0) = 0.5,
|E| = 1, |I_s| = 2, |I_a| = 1; fitness = mean gamma(1) over 8 trials) on
Flock-Metric-v0, through the public driver `optimizers.driver.optimize`.

Per run it reports the highest fitness of the search (the paper's number,
biased upwards: a maximum over noisy 8-trial estimates), the recommendation
(the elite of the final population) scaled to max J_k = 1, and the
recommendation re-evaluated on `settings.side` held-out trials that no search
evaluation used (the unbiased number).

Figures: min / mean / max fitness of the population per generation; the best
J per generation; histograms of the initial and final population's fitness
and of the final weights (all runs pooled).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from optimizers.experiments.reproduce import common
from optimizers.experiments.reproduce.rundirs import RUNS, recorded, run_key, run_path
from optimizers.runs.replay import CachedObjective
from optimizers.runs.rundir import RESULT, ResumeError, RunDir

NAME = "ga"
FILE = "ga"

#: The paper's three runs: (gamma, J scaled to max 1).
PAPER_RUNS: tuple[tuple[float, tuple[float, float, float]], ...] = (
    (0.795, (0.270, 0.640, 1.0)),
    (0.797, (0.234, 0.699, 1.0)),
    (0.797, (0.190, 0.895, 1.0)),
)


def run_ga(
    env_id: str,
    settings: common.Settings,
    run_seed: int,
    env_kwargs: dict[str, Any] | None = None,
    desc: str = "GA",
    *,
    optimizer: str = "ga",
    budget: int | None = None,
    runs_dir: Path | None = None,
) -> dict[str, Any]:
    """One run of the paper's GA (or another optimiser) on a flock env, plus its held-out check.

    The fitness is gamma(1) under `settings.fitness_border` (default the first of
    `settings.borders`); the recommendation is re-simulated on `settings.side`
    held-out trials and measured there under every border of `settings.borders`.

    Args:
        env_id: "Flock-Metric-v0" or "Flock-Topological-v0".
        settings: The run's settings (GA generations, trials, parameter overrides,
            the env kwargs that reach this model).
        run_seed: Seed of the optimiser and of its trial streams.
        env_kwargs: Model-parameter overrides on top of those.
        desc: Progress-bar label.
        optimizer: Registry name ("ga", "cmaes", "sa", ...).
        budget: Episodes (needed by optimisers that do not stop by themselves).
        runs_dir: Folder of resumable run directories, None = keep nothing. The
            run is recorded in `runs_dir/<optimizer>-seed<S>-<hash of its key>/`
            (optimizers.experiments.reproduce.rundirs): config.json (the key) at the
            start, history.csv after every evaluated batch, result.json (this
            dict) at the end. A finished run is read back without simulating; an
            interrupted one is resumed by replay of its history (the same
            result as an uninterrupted run, wall time aside).

    Returns:
        A JSON-ready dict: stop reason, per-generation records, best search
        fitness and weights, recommendation (raw and scaled), held-out result,
        initial and final population, evaluations, episodes, wall seconds.

    Raises:
        ValueError: If the run directory's config.json holds another key.
        optimizers.runs.ResumeError: If its history does not replay.
    """
    from optimizers import FlockObjective

    model = "topological" if "Topological" in env_id else "metric"
    kwargs = {**settings.params, **settings.model_kwargs(model), **(env_kwargs or {})}
    border = settings.fitness_border or settings.borders[0]
    # The search's trials end at their first event, as an env episode does: what
    # the optimisers read (feasible fitness, violated trials) is unchanged, and
    # the held-out check below observes whole trials (`_heldout`, common.observe).
    objective = FlockObjective(
        env_id, trials=settings.ga_trials, border=border, stop_at_event=True, **kwargs
    )
    hp: dict[str, Any] = {}
    if optimizer == "ga" and settings.generations is not None:
        hp["generations"] = settings.generations
    args = (objective, settings, run_seed, optimizer, budget, hp, desc)
    try:
        if runs_dir is None:
            return _run_one(*args, rundir=None)
        key = run_key(env_id, objective, settings, run_seed, optimizer, budget, hp)
        rundir = RunDir(run_path(runs_dir, key))
        with rundir.lock():
            if recorded(rundir, key, settings):
                return rundir.read_json(RESULT)
            # What the JSON file holds (NaN -> None, tuples -> lists), returned
            # as well: a re-run that reads result.json back gets the same dict.
            out: dict[str, Any] = json.loads(common.dumps(_run_one(*args, rundir=rundir)))
            rundir.write_result(out)
            return out
    finally:
        objective.close()


def _run_one(
    objective: Any,
    settings: common.Settings,
    run_seed: int,
    optimizer: str,
    budget: int | None,
    hp: dict[str, Any],
    desc: str,
    *,
    rundir: RunDir | None,
) -> dict[str, Any]:
    """The search (recorded in `rundir` if given), the held-out check, the run's dict."""
    from optimizers import make_optimizer

    timer = common.Timer()
    border = objective.border
    opt: Any = make_optimizer(
        optimizer, objective.dim, objective.lower, objective.upper, run_seed, **hp
    )
    res, initial, wall = _search(
        opt, objective, budget, run_seed, desc, settings.progress, optimizer == "ga", rundir
    )
    out: dict[str, Any] = {
        "optimizer": optimizer,
        "env_id": objective.env_id,
        "env_kwargs": dict(objective.env_kwargs),
        "fitness_border": border,
        "budget": budget,
        "seed": run_seed,
        "hyperparameters": dict(opt.hyperparameters),
        "stop": res.stop,
        "evaluations": res.evaluations,
        "episodes": res.episodes,
        "generations": getattr(opt, "generations", None) or [],
        "initial_population": initial or None,
        "feasible_found": res.best_seen_x is not None,
    }
    init_evals = [e for e in res.history if e.phase == "init"]
    out["init_evaluations"] = len(init_evals)
    out["init_feasible"] = sum(e.result.feasible for e in init_evals)
    if res.best_seen_x is None:
        out.update(best_search_gamma=None, best_search_J=None, x=None, J=None, heldout=None)
    else:
        if hasattr(opt, "population"):
            X, f = opt.population
            out["final_population"] = {"x": X.tolist(), "fitness": f.tolist()}
        out["best_search_gamma"] = res.best_seen_gamma
        out["best_search_J"] = common.scaled(res.best_seen_x)
        out["x"] = np.asarray(res.x).tolist()
        out["J"] = common.scaled(res.x)
        out["heldout"] = _heldout(objective, res, run_seed, settings, border)
    out["wall_seconds"] = timer.seconds if wall is None else wall()
    return out


def _search(
    opt: Any,
    objective: Any,
    budget: int | None,
    run_seed: int,
    desc: str,
    progress: bool,
    is_ga: bool,
    rundir: RunDir | None,
) -> tuple[Any, dict[str, Any], Callable[[], float] | None]:
    """The search (no held-out trials), the GA's population right after initialisation.

    With `rundir`, every evaluation goes through a `CachedObjective`: recorded
    rows are replayed, the rest simulated and appended to history.csv. The
    third value is then the run's wall clock over all its sessions.
    """
    from optimizers import optimize

    target = objective
    if rundir is not None:
        target = CachedObjective(objective, rundir, opt.name, source=opt)
    initial: dict[str, Any] = {}
    bar = common.progress_bar(0, desc, progress)

    def callback(batch: Any) -> None:
        bar.update(sum(r.episodes for r in batch.results))
        if not initial and is_ga and batch.optimizer.generation >= 1:
            X, f = batch.optimizer.population  # U right after the initialisation
            initial["x"] = X.tolist()
            initial["fitness"] = f.tolist()

    try:
        res = optimize(opt, target, budget, run_seed, callbacks=[callback], heldout_trials=0)
    except ResumeError as exc:
        assert rundir is not None  # only a CachedObjective raises it
        raise ResumeError(f"{rundir.path}: {exc} (delete that folder to recompute it)") from exc
    finally:
        bar.close()
    return res, initial, None if rundir is None else target.wall_seconds


def _heldout(
    objective: Any, res: Any, run_seed: int, settings: common.Settings, border: str
) -> dict[str, Any]:
    """The recommendation on `settings.side` held-out trials, under every border."""
    from optimizers import heldout_seeds

    seen = {s for e in res.history for s in e.result.seeds}
    hs = heldout_seeds(run_seed, settings.side, exclude=seen)
    borders = tuple(dict.fromkeys([border, *settings.borders]))
    tr = common.observe(objective.params, res.x, hs, settings, n_max=1, borders=borders)
    by_border = {}
    for b, bg in tr.by_border.items():
        m, e, sd = common.mean_sem(bg.gamma[:, 0])
        by_border[b] = {"gamma": float(m), "gamma_sem": float(e), "gamma_sd_trials": float(sd)}
    fc = common.rate(tr.collided)
    return {
        **by_border[border],
        "border": border,
        "borders": by_border,
        "feasible": not bool((tr.collided | tr.broke_up).any()),
        "fc": fc["p"],
        "fc_ci95": [fc["ci_low"], fc["ci_high"]],
        "breakup_rate": float(tr.broke_up.mean()),
        "trials": tr.m,
        "seed_stream": f"optimizers.heldout.heldout_seeds({run_seed}, {settings.side})",
    }


def run(settings: common.Settings) -> dict[str, Any]:
    """Run the metric GA `settings.ga_runs` times; write ga.json and the GA figures.

    Args:
        settings: The run's settings.

    Returns:
        {"runs": [...], "best_run": index, "paper": [...], "figures": [...]}.
    """
    timer = common.Timer()
    stem = settings.stem(FILE)
    # Each run recorded in <out>/runs/ga/ as it goes: a re-run reads finished runs back
    # and resumes an interrupted one (`run_ga`'s runs_dir).
    runs = [
        run_ga(
            "Flock-Metric-v0",
            settings,
            settings.seed + r,
            desc=f"GA run {r + 1}",
            runs_dir=settings.out / RUNS / FILE,
        )
        for r in range(settings.ga_runs)
    ]
    ok = [i for i, r in enumerate(runs) if r["heldout"] is not None]
    best = max(ok, key=lambda i: runs[i]["heldout"]["gamma"]) if ok else None
    payload: dict[str, Any] = {
        "runs": runs,
        "best_run": best,
        "best_J": runs[best]["J"] if best is not None else None,
        "best_x": runs[best]["x"] if best is not None else None,
        "paper": [{"gamma": g, "J": list(J)} for g, J in PAPER_RUNS],
        "reading": settings.reading_label,
        "params": common.params_dict(common.model_params("metric", settings)),
    }
    payload["figures"] = _plot(settings, runs, stem) if ok else []
    common.write_json(settings, stem, payload, timer.seconds)
    return payload


def _plot(settings: common.Settings, runs: list[dict[str, Any]], stem: str) -> list[str]:
    written: list[str] = []
    good = [r for r in runs if r["generations"]]
    panels = {"figsize": (4.2 * len(good), 3.6), "sharey": True, "squeeze": False}
    with common.figure(
        settings, f"{stem}_generations", 1, len(good), written=written, **panels
    ) as (_fig, axes):
        for ax, r in zip(axes[0], good, strict=True):
            common.plot_generations(ax, r, "")
            ax.set_title(f"run seed {r['seed']}: max {r['generations'][-1]['max']:.3f}", fontsize=9)
            ax.set_xlabel("generation")
        axes[0][0].set_ylabel("population fitness gamma(1), 8 trials")
        axes[0][0].legend(fontsize=7)
    with common.figure(
        settings, f"{stem}_best_weights", 1, len(good), written=written, **panels
    ) as (_fig, axes):
        for ax, r in zip(axes[0], good, strict=True):
            common.plot_best_weights(ax, r, ("J1 cohesion", "J2 alignment", "J3 separation"))
            ax.set_title(f"run seed {r['seed']}: best J per generation (max J = 1)", fontsize=9)
            ax.set_xlabel("generation")
        axes[0][0].legend(fontsize=7)
    init = [v for r in good if r["initial_population"] for v in r["initial_population"]["fitness"]]
    final = [v for r in good if r.get("final_population") for v in r["final_population"]["fitness"]]
    with common.figure(
        settings, f"{stem}_hist_gamma", 1, 2, figsize=(8, 3.2), sharex=True, written=written
    ) as (_fig, (a0, a1)):
        bins = np.linspace(0.0, 1.0, 41)
        a0.hist(init, bins=bins, color="tab:gray")
        a0.set_title(f"initial population ({len(init)} members, all runs)", fontsize=9)
        a1.hist(final, bins=bins, color="tab:green")
        a1.set_title(f"final population ({len(final)} members, all runs)", fontsize=9)
        for a in (a0, a1):
            a.set_xlabel("fitness gamma(1)")
            a.axvline(common.ISOTROPIC, color="k", ls="--", lw=0.8)
    W = np.array(
        [
            common.scaled(x)
            for r in good
            if r.get("final_population")
            for x in r["final_population"]["x"]
        ]
    )
    with common.figure(
        settings, f"{stem}_hist_weights", 1, 3, figsize=(10, 3), sharey=True, written=written
    ) as (_fig, axes):
        for k, (ax, nm) in enumerate(
            zip(axes, ("cohesion J1", "alignment J2", "separation J3"), strict=True)
        ):
            if W.size:
                ax.hist(W[:, k], bins=np.linspace(0, 1, 21), color="tab:purple")
            ax.set_xlabel(f"{nm} (scaled, max J = 1)")
        axes[0].set_ylabel("final members")
    return written
