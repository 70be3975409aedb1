"""The topological GA optima on fresh trials, and the metric model's paper reading on them.

For every GA run recorded in the `topological_ga*.json` files of `settings.out`
(as `topological-ga` wrote them; one entry per seed), its recommendation x is
simulated on fresh trials under the reading its file names (the collision-free
one by default), twice from the same trial seeds:

- start `hard-core` (SPEC's initial spacing, as the GA flew it), on
  `settings.trials` trials;
- start `uniform` (`initial_spacing="uniform"`, the start of the metric
  model's paper reading), on `settings.side` trials.

Each simulated run's events are judged both at every frame and at the sample
times only (`event_check="samples"`, the events of the metric model's paper
reading), from the same run. So the four readings (hard-core / every frame =
the GA's own; uniform / every frame; hard-core / samples; uniform / samples =
the metric paper reading as a whole) are compared on paired trials; the two
event checks of one start share their gamma(n) (the same runs).

Reported per GA run: FC and breaking-up with 95% Wilson intervals under each of
the four readings; gamma(n), n = 1..n_max, under every border of
`settings.borders` with the ranks above and below 1/3 (by > 2 SE) and R^3(n)
for each start; Gamma(r) and g(r) of the hard-core start's final states. The
metric optimum beside them is the one the topological_ga file measured.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from optimizers.experiments.reproduce import common
from optimizers.experiments.reproduce.optimal_metric import summarise
from optimizers.experiments.reproduce.report import files
from optimizers.experiments.reproduce.topological import weight_order
from optimizers.experiments.reproduce.topological_ga import FILE as GA_FILE
from optimizers.experiments.reproduce.topological_ga import _structure

NAME = "topological-optima"
FILE = "topological_optima"

#: The four readings of the starts and the event checks: (name, start, events).
READINGS: tuple[tuple[str, str, str], ...] = (
    ("hard-core start, events every frame (the GA's)", "hard-core", "every-frame"),
    ("uniform start, events every frame", "uniform", "every-frame"),
    ("hard-core start, events at the samples", "hard-core", "samples"),
    ("uniform start, events at the samples (the metric paper reading)", "uniform", "samples"),
)


def ga_runs(settings: common.Settings) -> list[dict[str, Any]]:
    """The GA runs of every topological_ga*.json in settings.out, one per seed (first file wins).

    Returns:
        [{"file", "seed", "x", "J", "weight_order", "reading", "metric_optimum"}], by seed.
    """
    found: dict[int, dict[str, Any]] = {}
    for path in files(settings.out, GA_FILE):
        d = json.loads(path.read_text())
        for r in d.get("runs", []):
            if r.get("optimizer", "ga") != "ga" or r.get("x") is None:
                continue
            found.setdefault(
                int(r["seed"]),
                {
                    "file": path.name,
                    "seed": int(r["seed"]),
                    "x": r["x"],
                    "J": r["J"],
                    "weight_order": r.get("weight_order") or weight_order(r["J"]),
                    "reading": d.get("reading") or {},
                    "metric_optimum": d.get("metric_optimum"),
                },
            )
    return [found[s] for s in sorted(found)]


def _events(flags: np.ndarray) -> dict[str, Any]:
    r = common.rate(flags)
    return {"rate": r["p"], "ci95": [r["ci_low"], r["ci_high"]], "count": r["count"]}


def measure(settings: common.Settings, run: dict[str, Any]) -> dict[str, Any]:
    """Simulate one GA run's recommendation from both starts; JSON-ready summary."""
    seeds = common.experiment_seeds(
        settings.seed, f"topological-optima/seed{run['seed']}", max(settings.trials, settings.side)
    )
    out: dict[str, Any] = {k: run[k] for k in ("file", "seed", "x", "J", "weight_order", "reading")}
    starts: dict[str, Any] = {}
    trials = {"hard-core": settings.trials, "uniform": settings.side}
    for start, m in trials.items():
        params = common.model_params(
            "topological",
            settings,
            **{**run["reading"], "initial_spacing": start, "event_check": "every-frame"},
        )
        tr = common.observe(
            params, run["x"], seeds[:m], settings, sample_events=True,
            desc=f"GA seed {run['seed']} optimum, {start} start",
        )  # fmt: skip
        s = summarise(tr, settings.n_max_for(params))
        s["events"] = {
            "every-frame": {"fc": _events(tr.collided), "breakup": _events(tr.broke_up)},
            "samples": {
                "fc": _events(tr.collided_at_samples),
                "breakup": _events(tr.broke_up_at_samples),
            },
        }
        if start == "hard-core":
            s["structure"] = _structure(tr)
        starts[start] = s
    out["starts"] = starts
    out["readings"] = [
        {
            "reading": name,
            "initial_spacing": start,
            "event_check": events,
            "trials": starts[start]["trials"],
            **starts[start]["events"][events],
            "feasible": starts[start]["events"][events]["fc"]["count"] == 0
            and starts[start]["events"][events]["breakup"]["count"] == 0,
        }
        for name, start, events in READINGS
    ]
    return out


def run(settings: common.Settings) -> dict[str, Any]:
    """Measure every GA optimum found in settings.out; write topological_optima[__suffix].json.

    Args:
        settings: The run's settings.

    Returns:
        {"optima": [...], "metric_optimum": {...} or None, "figures": [...]}.
    """
    timer = common.Timer()
    stem = settings.stem(FILE)
    runs = ga_runs(settings)
    optima = [measure(settings, r) for r in runs]
    metric = next((r["metric_optimum"] for r in runs if r["metric_optimum"]), None)
    payload: dict[str, Any] = {
        "optima": optima,
        "metric_optimum": metric,
        "readings": [
            {"reading": n, "initial_spacing": s, "event_check": e} for n, s, e in READINGS
        ],
        "paper": {
            "weight_order": "J2 > J3 > J4 > J1",
            "gamma_above_isotropic_up_to": 6,
            "anti_anisotropy": False,
            "r3_monotone_increasing": True,
        },
    }
    payload["figures"] = _plot(settings, payload, stem) if optima else []
    common.write_json(settings, stem, payload, timer.seconds)
    return payload


def _plot(settings: common.Settings, payload: dict[str, Any], stem: str) -> list[str]:
    written: list[str] = []
    optima, met = payload["optima"], payload["metric_optimum"]
    _plot_gamma(settings, stem, optima, met, written)
    with common.figure(settings, f"{stem}_r3", figsize=(6, 4), written=written) as (_fig, ax):
        curves = [
            (
                f"GA seed {o['seed']}",
                o["starts"]["hard-core"]["r3"],
                o["starts"]["hard-core"]["r3_sem"],
            )
            for o in optima
        ]
        if met:
            curves.append(("metric optimum", met["r3"], met["r3_sem"]))
        common.plot_r3(
            ax,
            curves,
            "R^3(n) of the final states (paper: topological increases monotonically)",
            title_size=8,
        )
    with common.figure(settings, f"{stem}_structure", 1, 2, figsize=(10, 4), written=written) as (
        _fig,
        (a0, a1),
    ):
        rows = [(f"GA seed {o['seed']}", o["starts"]["hard-core"]["structure"]) for o in optima]
        if met and met.get("structure"):
            rows.append(("metric optimum", met["structure"]))
        common.plot_structure(a0, a1, rows)
    return written


def _plot_gamma(
    settings: common.Settings,
    stem: str,
    optima: list[dict[str, Any]],
    met: dict[str, Any] | None,
    written: list[str],
) -> None:
    """gamma(n) of the optima under two borders; FC under the four readings, both starts."""
    first = settings.borders[0]
    with common.figure(settings, f"{stem}_gamma_n", 1, 2, figsize=(13, 4.5), written=written) as (
        _fig,
        (a0, a1),
    ):
        for ax, b in ((a0, first), (a1, settings.borders[-1])):
            curves = []
            for o in optima:
                c = o["starts"]["hard-core"]
                if b in c["borders"]:
                    v = c["borders"][b]
                    curves.append(
                        (
                            f"GA seed {o['seed']} J={np.round(o['J'], 2).tolist()}, "
                            f"FC {100 * c['fc']:.1f}%",
                            v["gamma"],
                            v["gamma_sem"],
                        )
                    )
            if met and b in met.get("borders", {}):
                curves.append(
                    (
                        "metric optimum (paper J)",
                        met["borders"][b]["gamma"],
                        met["borders"][b]["gamma_sem"],
                    )
                )
            if curves:
                common.plot_gamma_n(ax, list(range(1, len(curves[0][1]) + 1)), curves)
            ax.set_title(f"topological GA optima, hard-core start, border {b}", fontsize=9)
    with common.figure(settings, f"{stem}_readings", 1, 2, figsize=(13, 4.5), written=written) as (
        _fig,
        (a0, a1),
    ):
        width = 0.8 / len(READINGS)
        for k, (name, start, events) in enumerate(READINGS):
            fc = [100 * o["starts"][start]["events"][events]["fc"]["rate"] for o in optima]
            lo = [100 * o["starts"][start]["events"][events]["fc"]["ci95"][0] for o in optima]
            hi = [100 * o["starts"][start]["events"][events]["fc"]["ci95"][1] for o in optima]
            x = np.arange(len(optima)) + (k - (len(READINGS) - 1) / 2) * width
            a0.bar(x, fc, width, label=name)
            a0.errorbar(
                x,
                fc,
                yerr=[np.subtract(fc, lo), np.subtract(hi, fc)],
                fmt="none",
                ecolor="k",
                capsize=2,
            )
        a0.set_xticks(np.arange(len(optima)), [f"GA seed {o['seed']}" for o in optima])
        a0.set_ylabel("FC [%] (95% Wilson interval)")
        a0.legend(fontsize=6)
        a0.set_title("FC of the topological GA optima under the four readings", fontsize=9)
        for o in optima:
            for start, ls in (("hard-core", "-"), ("uniform", "--")):
                c = o["starts"][start]["borders"][first]
                a1.errorbar(
                    range(1, len(c["gamma"]) + 1), c["gamma"], yerr=c["gamma_sem"], ls=ls,
                    marker="o", ms=2, capsize=1, label=f"seed {o['seed']}, {start} start",
                )  # fmt: skip
        a1.axhline(common.ISOTROPIC, color="k", ls=":", lw=1)
        a1.set_xlabel("neighbour rank n")
        a1.set_ylabel(f"gamma(n), border {first}")
        a1.legend(fontsize=6)
        a1.set_title("gamma(n): hard-core (solid) against uniform (dashed) start", fontsize=9)
