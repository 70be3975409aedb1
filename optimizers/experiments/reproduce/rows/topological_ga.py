"""Rows of the `topological-ga` part, and its Markdown table of runs and optimum."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from optimizers.experiments.reproduce.rows.cells import (
    Row,
    command_cell,
    files,
    gamma_at,
    kv_label,
    pct,
    pm,
    rank_list,
    ranks_cell,
    seed_cell,
)

__all__ = ["rows", "topological_ga_markdown"]


def rows(tg: dict[str, Any]) -> list[Row]:
    """The table rows of one JSON file of the target."""
    table: list[Row] = []
    reading = kv_label(tg["reading"])
    for r in [*tg["runs"], *tg["baselines"]]:
        name = "GA" if r["optimizer"] == "ga" else r["optimizer"]
        if r["J"] is None:
            ours = f"no feasible result ({r['stop']}); {r['episodes']} episodes"
        else:
            h = r["heldout"]
            hb = "; ".join(f"{b} {pm(v['gamma'], v['gamma_sem'])}" for b, v in h["borders"].items())
            best = r["best_search_gamma"]
            ours = (
                (f"best search {best:.3f}; " if best is not None else "")
                + f"held-out gamma(1) {hb} (FC {pct(h['fc'])}, break-up "
                f"{pct(h['breakup_rate'])}); J={tuple(round(v, 3) for v in r['J'])}, "
                f"{r['weight_order']}; {r['episodes']} episodes"
            )
        table.append(
            (
                f"Topological `{reading}`: {name} seed {r['seed']}",
                "J2 > J3 > J4 > J1" if name == "GA" else "-",
                ours,
                f"{r['heldout']['trials'] if r['heldout'] else 0} held-out",
                f"seed {r['seed']}",
                command_cell(tg),
            )
        )
    t = tg.get("best")
    if t:
        tag = f"Topological `{reading}`, GA optimum J={tuple(round(v, 3) for v in t['J'])}"
        seed = seed_cell(tg, "topological-ga/best")
        for b, c in t["borders"].items():
            table.append(
                (
                    f"{tag}: gamma(1); ranks with gamma > 1/3, < 1/3 (by > 2 SE), border {b}",
                    "n <= 6 above; none below",
                    ranks_cell(c),
                    str(t["trials"]),
                    seed,
                    command_cell(tg),
                )
            )
        table.append(
            (
                f"{tag}: FC; breaking-up",
                "0 (a GA optimum)",
                f"{pct(t['fc'], t['fc_ci95'])}; {pct(t['breakup_rate'], t['breakup_ci95'])}",
                str(t["trials"]),
                seed,
                command_cell(tg),
            )
        )
        rr = t["r3_ratio_to_n1"]
        table.append(
            (
                f"{tag}: R^3(n) increases monotonically; R^3(n)/R^3(1) at n = 4, 8, 25",
                "yes",
                f"{t['r3_monotone_increasing']}; "
                + ", ".join(f"{rr[n - 1]:.2f}" for n in (4, 8, 25) if n <= len(rr)),
                str(t["trials"]),
                seed,
                command_cell(tg),
            )
        )
        m = tg["metric_optimum"]
        table.append(
            (
                f"{tag}: Gamma(r) reaches half its maximum at r (metric optimum beside)",
                "topological: gradual from 0.4 m; metric: sudden near R0 = 1.09 m",
                f"topological {t['structure']['r_half_Gamma_max']:.2f} m; metric "
                f"{m['structure']['r_half_Gamma_max']:.2f} m",
                str(t["trials"]),
                seed,
                command_cell(tg),
            )
        )
    return table


def topological_ga_markdown(out: Path) -> str:
    """Runs of every `topological_ga*.json` in `out` and their optimum, as Markdown."""
    lines = [
        "| file | optimiser | seed | episodes | best search gamma(1) | held-out gamma(1) "
        "(border: value +- SE) | held-out FC; break-up | J (max 1) | order |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    optima = []
    for path in files(out, "topological_ga"):
        d = json.loads(path.read_text())
        for r in [*d["runs"], *d["baselines"]]:
            h = r["heldout"]
            best = r["best_search_gamma"]
            lines.append(
                f"| {path.name} | {r['optimizer']} | {r['seed']} | {r['episodes']} | "
                + (f"{best:.3f}" if best is not None else "none feasible")
                + " | "
                + (
                    "; ".join(
                        f"{b}: {pm(v['gamma'], v['gamma_sem'])}" for b, v in h["borders"].items()
                    )
                    if h
                    else "-"
                )
                + " | "
                + (f"{pct(h['fc'])}; {pct(h['breakup_rate'])} ({h['trials']})" if h else "-")
                + " | "
                + (str(tuple(round(v, 3) for v in r["J"])) if r["J"] else "-")
                + f" | {r.get('weight_order', '-')} |"
            )
        if d.get("best"):
            optima.append((path, d))
    text = "\n".join(lines) + "\n"
    for path, d in optima:
        t, m = d["best"], d["metric_optimum"]
        text += (
            f"\nOptimum of {path.name} (GA seed {t['seed']}, J = "
            f"{tuple(round(v, 3) for v in t['J'])}, {t['weight_order']}) on {t['trials']} fresh "
            f"trials: FC {pct(t['fc'], t['fc_ci95'])}, breaking-up "
            f"{pct(t['breakup_rate'], t['breakup_ci95'])}, R^3(n) monotone "
            f"{t['r3_monotone_increasing']}, Gamma(r) at half its maximum at "
            f"{t['structure']['r_half_Gamma_max']:.2f} m (metric optimum, {m['trials']} trials: "
            f"{m['structure']['r_half_Gamma_max']:.2f} m).\n\n"
            "| border | gamma(1) | gamma(6) | gamma(10) | gamma(25) | ranks > 1/3 | ranks < 1/3 |\n"
            "|---|---|---|---|---|---|---|\n"
        )
        for lbl, c in (("topological", t), ("metric optimum", m)):
            for b, v in c["borders"].items():
                cells = gamma_at(v)
                text += (
                    f"| {lbl}, {b} | "
                    + " | ".join(cells)
                    + f" | {rank_list(v['ranks_above_isotropic'])}"
                    f" | {rank_list(v['ranks_below_isotropic'])} |\n"
                )
    return text
