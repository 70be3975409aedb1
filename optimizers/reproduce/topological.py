"""The topological model (Figs. result_top and gamma_evolution_topo): GA, gamma(n), R^3(n).

SPEC section 3 warns that the faithful reading of the paper's topological model
collides almost always. This target therefore does three things, all recorded
in topological.json:

1. Feasibility survey. For every reading of `READINGS` (the faithful default
   first, then the named, documented TopologicalParams options alone and
   combined), `settings.survey_weights` random weight vectors (half uniform in
   [0.001, 0.999]^4, half log-uniform, the same vectors for every reading) are
   each observed on `settings.ga_trials` trials (the GA's feasibility test: a J
   is feasible iff none of its trials collides or breaks up). Reported per
   reading: feasible J, FC, breaking-up rate, median first-collision time, and
   gamma(n), R^3(n), FC of a representative J on `settings.side` trials (the
   best feasible J of the survey; without one, the J with the fewest colliding
   or breaking-up trials, ties to the highest fitness).
2. The paper's GA on Flock-Topological-v0 with the faithful default (four
   weights), as the paper did. Where no feasible J exists its initialisation
   fails, and that is the result.
3. The "tuned" reading: the first reading of `READINGS` (fixed order, fewest
   changes first, decided before any run) whose survey found at least two
   feasible J, so that the GA can start. The GA runs on it; its recommendation is
   simulated on `settings.trials` trials: gamma(n), R^3(n), FC, and the order of
   the weights (the paper: J2 > J3 > J4 > J1; gamma > 1/3 up to n = 6, no
   anti-anisotropy; R^3(n) increasing).

Nothing here changes the defaults: the faithful model stays TopologicalParams().
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flock_env.observation import run_observation
from optimizers.reproduce import common
from optimizers.reproduce.ga import plot_best_weights, plot_generations, run_ga
from optimizers.reproduce.optimal_metric import summarise

NAME = "topological"
FILE = "topological"

#: (name, TopologicalParams overrides). Order of preference for the tuned
#: reading: the faithful default, then single options from the least to the most
#: invasive (a warm-up the paper never mentions; the r0 spread, whose "unit
#: variance" gives |r0| a strange distribution; the density, a Table 5 value;
#: nearest_separation, which changes an equation), then combinations by the same
#: ranking.
READINGS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("faithful", {}),
    ("warmup=2s", {"warmup_frames": 400}),
    ("r0_std=0.3", {"r0_std": 0.3}),
    ("r0_std=0.1", {"r0_std": 0.1}),
    ("density=0.13", {"density": 0.13}),
    ("nearest_separation", {"nearest_separation": True}),
    ("r0_std=0.1+density=0.13", {"r0_std": 0.1, "density": 0.13}),
    ("nearest_separation+r0_std=0.1", {"nearest_separation": True, "r0_std": 0.1}),
    ("nearest_separation+density=0.13", {"nearest_separation": True, "density": 0.13}),
    (
        "nearest_separation+r0_std=0.1+density=0.13",
        {"nearest_separation": True, "r0_std": 0.1, "density": 0.13},
    ),
)

#: GA runs tried on non-faithful readings before giving up.
MAX_GA_TRIES = 2

WEIGHT_NAMES = (
    "J1 topological cohesion",
    "J2 topological alignment",
    "J3 modified separation",
    "J4 global cohesion",
)


def survey_weights(settings: common.Settings) -> np.ndarray:
    """(S, 4) random weight vectors of the survey: half uniform, half log-uniform."""
    rng = np.random.default_rng(common.experiment_seeds(settings.seed, "topological/J", 1))
    S = settings.survey_weights
    lo, hi = 0.001, 0.999
    half = S // 2
    uni = rng.uniform(lo, hi, (S - half, 4))
    log = np.exp(rng.uniform(np.log(lo), np.log(hi), (half, 4)))
    return np.round(np.vstack([uni, log]), 3)


def survey(
    settings: common.Settings, name: str, overrides: dict[str, Any], Js: np.ndarray
) -> dict[str, Any]:
    """Observe every J of the survey on the GA's number of trials under one reading.

    Args:
        settings: The run's settings.
        name: Reading name.
        overrides: TopologicalParams overrides of the reading.
        Js: (S, 4) weight vectors.

    Returns:
        JSON-ready summary of the reading.
    """
    params = common.model_params("topological", settings, **overrides)
    t = settings.ga_trials
    seeds = common.experiment_seeds(settings.seed, "topological/survey", t)
    state = common.initial_states(params, seeds)
    S = Js.shape[0]
    Jb = np.repeat(Js, t, axis=0)  # flock b = j * t + trial
    coll, brk, frame, g1 = [], [], [], []
    bar = common.progress_bar(S * t, f"survey {name}", settings.progress)
    try:
        for s in range(0, S * t, settings.batch):
            idx = np.arange(s, min(s + settings.batch, S * t))
            st = tuple(a[idx % t] for a in state)
            o = run_observation(params, Jb[idx], idx.size, None, n_max=1, state=st)
            coll.append(o.collided)
            brk.append(o.broke_up)
            frame.append(o.collision_frame)
            g1.append(o.gamma[:, 0])
            bar.update(idx.size)
    finally:
        bar.close()
    c = np.concatenate(coll).reshape(S, t)
    b = np.concatenate(brk).reshape(S, t)
    f = np.concatenate(frame)
    g = np.concatenate(g1).reshape(S, t)
    feasible = ~(c | b).any(axis=1)
    fit = np.where(np.isfinite(g), g, common.ISOTROPIC).mean(axis=1)
    out: dict[str, Any] = {
        "reading": name,
        "reading_params": overrides,
        "weights": S,
        "trials_per_weight": t,
        "feasible_weights": int(feasible.sum()),
        "fc": float(c.mean()),
        "breakup_rate": float(b.mean()),
        "weights_never_colliding": int((~c.any(axis=1)).sum()),
        "median_first_collision_s": (
            float(np.median(f[f > 0]) / params.frame_rate) if (f > 0).any() else None
        ),
        "feasible_J": Js[feasible].tolist(),
        "feasible_fitness": fit[feasible].tolist(),
    }
    if feasible.any():
        k = int(np.flatnonzero(feasible)[np.argmax(fit[feasible])])
        out["best_feasible_J"] = Js[k].tolist()
        out["best_feasible_fitness"] = float(fit[k])
        why = "the survey's best feasible J"
    else:
        # No feasible J: the one with the fewest violating trials, then the highest fitness.
        bad = (c | b).sum(axis=1)
        k = int(np.lexsort((-fit, bad))[0])
        why = f"no feasible J; the J with the fewest violating trials ({int(bad[k])}/{t})"
    out["representative_J"] = Js[k].tolist()
    out["representative_why"] = why
    return out


def weight_order(J: list[float]) -> str:
    """E.g. "J2 > J3 > J4 > J1" (descending)."""
    order = np.argsort(-np.asarray(J), kind="stable")
    return " > ".join(f"J{k + 1}" for k in order)


def _tuned_reading(
    settings: common.Settings, readings: list[dict[str, Any]], ga_faithful: dict[str, Any]
) -> tuple[str | None, dict[str, Any] | None, list[dict[str, Any]]]:
    """Pick the reading to tune, by a rule fixed before any run, and run its GA.

    The faithful default if its GA found a feasible J. Otherwise the readings of
    `READINGS` (in order) whose survey found at least 2 feasible J (else at least
    1) are tried, at most `MAX_GA_TRIES` of them, until one GA ends with a
    feasible population.

    Returns:
        (reading name or None, its GA record or None, a summary of every GA
        that ran, the faithful one first).
    """
    attempts = [_attempt("faithful", ga_faithful)]
    if ga_faithful.get("x") is not None:
        return "faithful", ga_faithful, attempts
    others = readings[1:]
    candidates = [r for r in others if r["feasible_weights"] >= 2] or [
        r for r in others if r["feasible_weights"] >= 1
    ]
    for r in candidates[:MAX_GA_TRIES]:
        name = r["reading"]
        ga = run_ga(
            "Flock-Topological-v0",
            settings,
            settings.seed,
            env_kwargs=dict(READINGS)[name],
            desc=f"GA topological {name}",
        )
        attempts.append(_attempt(name, ga))
        if ga.get("x") is not None:
            return name, ga, attempts
    return None, None, attempts


def _attempt(name: str, ga: dict[str, Any]) -> dict[str, Any]:
    """What one GA run on a reading achieved (JSON-ready)."""
    keys = (
        "stop",
        "evaluations",
        "episodes",
        "init_evaluations",
        "init_feasible",
        "best_search_gamma",
        "best_search_J",
    )
    return {
        "reading": name,
        **{k: ga.get(k) for k in keys},
        "completed_generations": max(len(ga.get("generations") or []) - 1, 0),
    }


def run(settings: common.Settings) -> dict[str, Any]:
    """Survey, GA on the faithful default, GA on the tuned reading; write topological.json.

    Args:
        settings: The run's settings.

    Returns:
        {"readings": [...], "ga_faithful": {...}, "tuned": {...} or None, ...}.
    """
    timer = common.Timer()
    Js = survey_weights(settings)
    readings = [survey(settings, name, ov, Js) for name, ov in READINGS]
    payload: dict[str, Any] = {"readings": readings, "survey_J": Js.tolist()}
    # gamma(n), R^3(n) and FC of every reading's representative J (its best feasible
    # J, else its least violating one) on settings.side trials.
    for r in readings:
        params = common.model_params("topological", settings, **r["reading_params"])
        seeds = common.experiment_seeds(settings.seed, f"topological/{r['reading']}", settings.side)
        tr = common.observe(
            params, r["representative_J"], seeds, settings, desc=f"J of {r['reading']}"
        )
        r["representative"] = summarise(tr, settings.n_max_for(params))
    ga_faithful = run_ga(
        "Flock-Topological-v0", settings, settings.seed, desc="GA topological faithful"
    )
    payload["ga_faithful"] = ga_faithful
    tuned_name, ga, attempts = _tuned_reading(settings, readings, ga_faithful)
    payload["tuned"] = None
    payload["ga_attempts"] = attempts
    if tuned_name is not None and ga is not None:
        ov = dict(READINGS)[tuned_name]
        params = common.model_params("topological", settings, **ov)
        seeds = common.experiment_seeds(settings.seed, "topological/tuned", settings.trials)
        tr = common.observe(params, ga["x"], seeds, settings, desc="topological tuned J")
        payload["tuned"] = {
            "reading": tuned_name,
            "reading_params": ov,
            "ga": ga if tuned_name != "faithful" else "see ga_faithful",
            "J": ga["J"],
            "x": ga["x"],
            "weight_order": weight_order(ga["J"]),
            **summarise(tr, settings.n_max_for(params)),
        }
    payload["paper"] = {
        "weight_order": "J2 > J3 > J4 > J1",
        "gamma_above_isotropic_up_to": 6,
        "anti_anisotropy": False,
        "r3_monotone_increasing": True,
    }
    payload["figures"] = _plot(settings, payload)
    common.write_json(settings, FILE, payload, timer.seconds)
    return payload


def _plot(settings: common.Settings, payload: dict[str, Any]) -> list[str]:
    written: list[str] = []
    readings = payload["readings"]
    with common.figure(settings, "topological_feasibility", figsize=(8, 4.2), written=written) as (
        fig,
        ax,
    ):
        y = np.arange(len(readings))
        ax.barh(y - 0.27, [r["fc"] for r in readings], 0.27, label="FC (share of trials)")
        ax.barh(
            y, [r["breakup_rate"] for r in readings], 0.27, label="breaking-up (share of trials)"
        )
        ax.barh(
            y + 0.27,
            [r["feasible_weights"] / r["weights"] for r in readings],
            0.27,
            label="feasible J (share of the survey's J)",
        )
        ax.set_yticks(y, [r["reading"] for r in readings], fontsize=7)
        ax.invert_yaxis()
        ax.set_xlim(0, 1)
        ax.legend(fontsize=7)
        ax.set_title(
            f"topological readings: {readings[0]['weights']} random J x "
            f"{readings[0]['trials_per_weight']} trials each",
            fontsize=9,
        )
    curves = [
        (
            f"{r['reading']}: FC {100 * r['representative']['fc']:.0f}%",
            r["representative"]["gamma"],
            r["representative"]["gamma_sem"],
        )
        for r in readings
    ]
    tuned = payload["tuned"]
    if tuned is not None:
        curves.insert(
            0,
            (
                f"{tuned['reading']}: GA J={np.round(tuned['J'], 3).tolist()}, "
                f"{tuned['trials']} trials",
                tuned["gamma"],
                tuned["gamma_sem"],
            ),
        )
    if curves:
        n = list(range(1, len(curves[0][1]) + 1))
        with common.figure(settings, "topological_gamma_n", figsize=(7, 4.5), written=written) as (
            fig,
            ax,
        ):
            common.plot_gamma_n(ax, n, curves)
            ax.set_title(
                "topological model (n_c = 6): gamma(n) of each reading's representative J",
                fontsize=9,
            )
    r3_curves = [
        (f"{r['reading']}: FC {100 * r['representative']['fc']:.0f}%", r["representative"])
        for r in readings
    ]
    if tuned is not None:
        r3_curves.insert(0, (f"{tuned['reading']}: GA J", tuned))
    if r3_curves:
        with common.figure(settings, "topological_r3", figsize=(6, 4), written=written) as (
            fig,
            ax,
        ):
            for label, c in r3_curves:
                n = list(range(1, len(c["r3"]) + 1))
                ax.errorbar(n, c["r3"], yerr=c["r3_sem"], marker="o", ms=3, capsize=2, label=label)
            ax.set_xlabel("neighbour rank n")
            ax.set_ylabel("R^3(n) [m^3]")
            ax.legend(fontsize=7)
            ax.set_title(
                "topological R^3(n) of the final states (paper: increases monotonically)",
                fontsize=9,
            )
    if tuned is not None:
        ga = tuned["ga"] if isinstance(tuned["ga"], dict) else payload["ga_faithful"]
        with common.figure(
            settings, "topological_ga", 1, 2, figsize=(10, 3.6), written=written
        ) as (fig, (a0, a1)):
            plot_generations(a0, ga, "")
            a0.set_xlabel("generation")
            a0.set_ylabel("population fitness gamma(1)")
            a0.legend(fontsize=7)
            plot_best_weights(a1, ga, WEIGHT_NAMES)
            a1.set_xlabel("generation")
            a1.legend(fontsize=6)
            fig.suptitle(f"GA on the topological model, reading {tuned['reading']}", fontsize=9)
    return written
