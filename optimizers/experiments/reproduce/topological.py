"""The topological model: a survey of its readings (paper Figs. result_top).

SPEC section 3: under the faithful reading of the paper's topological model
every J collides (FC about 98-100%), so the paper's GA cannot start; three
documented changes together (`reading="collision-free"`: the speed averaged
over all n_c neighbours, 1/r-weighted unit separation vectors, r0 spread 0)
make it fly. This target measures that claim, switch by switch:

For every reading of `READINGS` (the faithful default first, then each switch
alone, the pairs, the triple = "collision-free", variants of the triple, and
the triple under the metric model's paper reading of the starts and of the
event checks), `settings.survey_weights` random weight vectors (half uniform
in [0.001, 0.999]^4, half log-uniform, the same vectors for every reading) are
each observed on `settings.ga_trials` trials (the GA's feasibility test: a J is
feasible iff none of its trials collides or breaks up). Reported per reading:
feasible J, FC, breaking-up rate, median first-collision time, and gamma(n)
(every border of `settings.borders`), R^3(n), FC of a representative J on
`settings.side` trials (the best feasible J of the survey; without one, the J
with the fewest colliding or breaking-up trials, ties to the highest fitness).

The target `topological` also runs `topological-mechanism` (first-contact
diagnostics, optimizers/experiments/reproduce/mechanism.py), `topological-ga` (the
paper's GA on the collision-free reading, CMA-ES and SA at its budget,
optimizers/experiments/reproduce/topological_ga.py) and `topological-optima` (every GA
optimum on fresh trials, also under the metric model's paper reading of the
starts and the event checks, optimizers/experiments/reproduce/topological_optima.py);
each part writes its own JSON and can be run alone.

Nothing here changes the defaults: the faithful model stays TopologicalParams().
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flock_env.observation import run_observation
from optimizers.evaluation.batch import tile_trials
from optimizers.evaluation.stats import dropped_as_isotropic
from optimizers.experiments.reproduce import common
from optimizers.experiments.reproduce.optimal_metric import summarise

NAME = "topological"
FILE = "topological"

_AN = {"speed_rule": "all_nc"}
_ID = {"separation": "inverse_distance"}
_R0 = {"r0_std": 0.0}
_CF = {"reading": "collision-free"}

#: (name, TopologicalParams overrides), fixed before any run: the faithful
#: default; the three switches of the collision-free reading alone (and the
#: rejected alternatives: plain unit separation vectors, r0 spread 0.2); their
#: pairs; the triple; the triple with one switch replaced; the triple under the
#: metric model's paper reading (uniform starts, events at the samples).
READINGS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("faithful", {}),
    ("speed_rule=all_nc", _AN),
    ("separation=unit", {"separation": "unit"}),
    ("separation=inverse_distance", _ID),
    ("r0_std=0.2", {"r0_std": 0.2}),
    ("r0_std=0", _R0),
    ("all_nc+inverse_distance", {**_AN, **_ID}),
    ("all_nc+r0_std=0", {**_AN, **_R0}),
    ("inverse_distance+r0_std=0", {**_ID, **_R0}),
    ("collision-free", _CF),
    ("collision-free, separation=unit", {**_CF, "separation": "unit"}),
    ("collision-free, r0_std=0.2", {**_CF, "r0_std": 0.2}),
    ("collision-free, uniform starts", {**_CF, "initial_spacing": "uniform"}),
    ("collision-free, events at samples", {**_CF, "event_check": "samples"}),
    (
        "collision-free, uniform starts + events at samples",
        {**_CF, "initial_spacing": "uniform", "event_check": "samples"},
    ),
)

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
    S = Js.shape[0]
    Jb, state = tile_trials(Js, common.trial_states(params, seeds))  # flock b = j * t + trial
    coll, brk, frame, g1 = [], [], [], []
    bar = common.progress_bar(S * t, f"survey {name}", settings.progress)
    try:
        for s in range(0, S * t, settings.batch):
            idx = np.arange(s, min(s + settings.batch, S * t))
            st = tuple(a[idx] for a in state)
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
    fit = dropped_as_isotropic(g).mean(axis=1)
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


def run_survey(settings: common.Settings) -> dict[str, Any]:
    """Survey every reading; write topological[__suffix].json and its figures.

    Args:
        settings: The run's settings.

    Returns:
        {"readings": [...], "survey_J": [...], "paper": {...}, "figures": [...]}.
    """
    timer = common.Timer()
    stem = settings.stem(FILE)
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
    payload["paper"] = {
        "weight_order": "J2 > J3 > J4 > J1",
        "gamma_above_isotropic_up_to": 6,
        "anti_anisotropy": False,
        "r3_monotone_increasing": True,
    }
    payload["figures"] = _plot(settings, payload, stem)
    common.write_json(settings, stem, payload, timer.seconds)
    return payload


def run(settings: common.Settings) -> dict[str, Any]:
    """The whole topological reproduction: survey, mechanism diagnostics, GA.

    Args:
        settings: The run's settings.

    Returns:
        The survey's payload, with the other parts' payloads under "mechanism",
        "ga" and "optima" (each part also writes its own JSON).
    """
    from optimizers.experiments.reproduce import mechanism, topological_ga, topological_optima

    payload = run_survey(settings)
    payload["mechanism"] = mechanism.run(settings)
    payload["ga"] = topological_ga.run(settings)
    payload["optima"] = topological_optima.run(settings)
    return payload


def _plot(settings: common.Settings, payload: dict[str, Any], stem: str) -> list[str]:
    written: list[str] = []
    readings = payload["readings"]
    with common.figure(
        settings, f"{stem}_feasibility", figsize=(8, 0.45 * len(readings) + 1.5), written=written
    ) as (_fig, ax):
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
        ax.legend(fontsize=7, loc="lower right")
        ax.set_title(
            f"topological readings: {readings[0]['weights']} random J x "
            f"{readings[0]['trials_per_weight']} trials each",
            fontsize=9,
        )
    shown = [r for r in readings if r["representative"]["fc"] < 0.5 or r["reading"] == "faithful"]
    curves = [
        (
            f"{r['reading']}: FC {100 * r['representative']['fc']:.0f}%",
            r["representative"]["gamma"],
            r["representative"]["gamma_sem"],
        )
        for r in shown
    ]
    if curves:
        n = list(range(1, len(curves[0][1]) + 1))
        with common.figure(settings, f"{stem}_gamma_n", figsize=(7, 4.5), written=written) as (
            _fig,
            ax,
        ):
            common.plot_gamma_n(ax, n, curves)
            ax.set_title(
                "topological (n_c = 6): gamma(n) of each reading's representative J "
                f"(border {settings.borders[0]}; readings with FC < 50% and the faithful one)",
                fontsize=8,
            )
        with common.figure(settings, f"{stem}_r3", figsize=(6, 4), written=written) as (_f, ax):
            common.plot_r3(
                ax,
                [(r["reading"], r["representative"]["r3"], r["representative"]["r3_sem"])
                 for r in shown],
                "topological R^3(n) of the final states (paper: increases monotonically)",
                legend_size=6,
            )  # fmt: skip
    return written
