"""Tables and the figure of an anytime study: held-out curves, feasibility, ERT."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from optimizers.anytime.ert import ert, first_success

__all__ = ["DEFAULT_TARGETS", "plot", "summarize", "write_summary"]

#: ERT targets of held-out gamma(1) (issue 16).
DEFAULT_TARGETS: tuple[float, ...] = (0.75, 0.80, 0.85)


def _q(values: Sequence[float], q: float) -> float:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.quantile(v, q)) if v else math.nan


def summarize(
    meta: dict[str, Any], runs: Sequence[dict[str, Any]], targets: Sequence[float] = DEFAULT_TARGETS
) -> dict[str, Any]:
    """Per method: per checkpoint statistics over seeds, and the ERT per target.

    Args:
        meta: The study's anytime.json.
        runs: Its finished run records.
        targets: ERT targets of held-out gamma(1).

    Returns:
        {"checkpoints", "targets", "methods": {label: {"runs", "rows": [...],
        "ert": {target: {"ert", "successes"}}, "episodes_per_s_median"}}}.
    """
    cps = [int(c) for c in meta["checkpoints"]]
    labels = [m.partition(":")[0] for m in meta["methods"]]
    out: dict[str, Any] = {"checkpoints": cps, "targets": list(targets), "methods": {}}
    for label in labels:
        mine = [r for r in runs if r["label"] == label]
        if not mine:
            continue
        rows = []
        for i, c in enumerate(cps):
            held = [r["checkpoints"][i]["heldout"] for r in mine]
            g = [math.nan if h is None else h["gamma"] for h in held]
            s = [r["checkpoints"][i]["search_best"] for r in mine]
            rows.append({
                "checkpoint": c,
                "gamma_median": _q(g, 0.5),
                "gamma_q25": _q(g, 0.25),
                "gamma_q75": _q(g, 0.75),
                "feasible_share": sum(bool(h and h["feasible"]) for h in held) / len(mine),
                "fc_mean": float(np.mean([1.0 if h is None else h["fc"] for h in held])),
                "search_best_median": _q([math.nan if v is None else v for v in s], 0.5),
                "with_recommendation": sum(h is not None for h in held),
            })  # fmt: skip
        erts = {}
        for t in targets:
            costs, ok = [], []
            for r in mine:
                hs = [row["heldout"] for row in r["checkpoints"]]
                hit = first_success(
                    cps,
                    [None if h is None else h["gamma"] for h in hs],
                    [bool(h and h["feasible"]) for h in hs],
                    t,
                )
                ok.append(hit is not None)
                costs.append(float(hit if hit is not None else r["episodes"]))
            erts[f"{t:.2f}"] = {"ert": ert(costs, ok), "successes": sum(ok)}
        out["methods"][label] = {
            "runs": len(mine),
            "seeds": sorted(r["seed"] for r in mine),
            "rows": rows,
            "ert": erts,
            "episodes_per_s_median": _q([r["episodes_per_s"] for r in mine], 0.5),
            "search_wall_s_median": _q([r["search_wall_s"] for r in mine], 0.5),
            "search_feasible_share_mean": float(
                np.mean([r.get("search_feasible_share", math.nan) for r in mine])
            ),
        }
    return out


def _fmt(v: float, nd: int = 3) -> str:
    return "" if not math.isfinite(v) else f"{v:.{nd}f}"


def markdown(meta: dict[str, Any], s: dict[str, Any]) -> str:
    """summary.md: the held-out table, the search table and the ERT table."""
    cps = s["checkpoints"]
    lines = [
        f"# Anytime study: {meta['problem']} ({meta['trials']} trials per evaluation, "
        f"{meta['heldout_trials']} held-out trials, held-out seed {meta['heldout_seed']})",
        "",
        "Held-out gamma(1) of the recommendation at each budget: median [q25, q75] over "
        "seeds; feasible share in parentheses.",
        "",
        "| method | runs | " + " | ".join(f"{c} ep." for c in cps) + " |",
        "|---|---|" + "---|" * len(cps),
    ]
    for label, m in s["methods"].items():
        cells = []
        for row in m["rows"]:
            if not math.isfinite(row["gamma_median"]):
                cells.append(f"none ({row['feasible_share']:.0%})")
            else:
                cells.append(
                    f"{row['gamma_median']:.3f} [{_fmt(row['gamma_q25'])}, "
                    f"{_fmt(row['gamma_q75'])}] ({row['feasible_share']:.0%})"
                )
        lines.append(f"| {label} | {m['runs']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Best feasible SEARCH gamma(1) so far, median over seeds (biased upwards: the "
        "maximum of noisy estimates; not comparable with the held-out table).",
        "",
        "| method | " + " | ".join(f"{c} ep." for c in cps) + " |",
        "|---|" + "---|" * len(cps),
    ]
    for label, m in s["methods"].items():
        lines.append(
            f"| {label} | " + " | ".join(_fmt(r["search_best_median"]) for r in m["rows"]) + " |"
        )
    ts = s["targets"]
    lines += [
        "",
        "ERT in episodes (COCO: sum of the episodes of all runs / successful runs; a run "
        "succeeds at the first checkpoint whose recommendation is held-out feasible with "
        "gamma(1) >= target); successes / runs in parentheses.",
        "",
        "| method | "
        + " | ".join(f"target {t:.2f}" for t in ts)
        + " | episodes/s (median) | feasible share of search evaluations |",
        "|---|" + "---|" * (len(ts) + 2),
    ]
    for label, m in s["methods"].items():
        cells = []
        for t in ts:
            e = m["ert"][f"{t:.2f}"]
            val = "inf" if not math.isfinite(e["ert"]) else f"{e['ert']:.0f}"
            cells.append(f"{val} ({e['successes']}/{m['runs']})")
        lines.append(
            f"| {label} | " + " | ".join(cells) + f" | {_fmt(m['episodes_per_s_median'], 1)} | "
            f"{_fmt(m['search_feasible_share_mean'], 2)} |"
        )
    return "\n".join(lines) + "\n"


def plot(meta: dict[str, Any], s: dict[str, Any], path: Path) -> Path:
    """anytime.png: held-out gamma(1) median and IQR, feasible share, biased search fitness."""
    from matplotlib.figure import Figure  # saved to a file: no pyplot, no backend chosen

    fig = Figure(figsize=(15, 4.2))
    axes = fig.subplots(1, 3)
    cps = np.array(s["checkpoints"], dtype=float)
    for label, m in s["methods"].items():
        med = np.array([r["gamma_median"] for r in m["rows"]])
        lo = np.array([r["gamma_q25"] for r in m["rows"]])
        hi = np.array([r["gamma_q75"] for r in m["rows"]])
        (line,) = axes[0].plot(cps, med, "o-", label=f"{label} ({m['runs']} seeds)")
        axes[0].fill_between(cps, lo, hi, color=line.get_color(), alpha=0.2)
        axes[1].plot(cps, [r["feasible_share"] for r in m["rows"]], "o-", color=line.get_color(),
                     label=label)  # fmt: skip
        axes[2].plot(cps, [r["search_best_median"] for r in m["rows"]], "o--",
                     color=line.get_color(), label=label)  # fmt: skip
    titles = (
        f"held-out gamma(1) of the recommendation\n(median, IQR band; {meta['heldout_trials']} "
        "trials, same seeds for all)",
        "share of recommendations feasible on the held-out trials",
        "best feasible SEARCH gamma(1) so far\n(biased upwards: max of noisy estimates)",
    )
    for ax, title in zip(axes, titles, strict=True):
        ax.set_xscale("log")
        ax.minorticks_off()  # log minor labels would overprint the checkpoints
        ax.set_xticks(cps)
        ax.set_xticklabels([str(int(c)) for c in cps])
        ax.set_xlabel("episodes spent")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("gamma(1)")
    axes[1].set_ylim(-0.05, 1.05)
    axes[0].legend(fontsize=8, loc="lower right")
    fig.suptitle(f"{meta['problem']}: anytime held-out curves", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path


def write_summary(out: Path, targets: Sequence[float] = DEFAULT_TARGETS) -> dict[str, Any]:
    """Write summary.json, summary.md and anytime.png of a study directory."""
    from optimizers.anytime.run import load_runs

    meta = json.loads((out / "anytime.json").read_text())
    s = summarize(meta, load_runs(out), targets)
    (out / "summary.json").write_text(json.dumps(s, indent=1, allow_nan=True))
    (out / "summary.md").write_text(markdown(meta, s))
    if s["methods"]:
        plot(meta, s, out / "anytime.png")
    return s
