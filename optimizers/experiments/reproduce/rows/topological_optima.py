"""Rows of the `topological-optima` part, and its Markdown tables of the GA optima."""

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
    rank_list,
    ranks_cell,
    seed_cell,
)

__all__ = ["rows", "topological_optima_markdown"]


def rows(to: dict[str, Any]) -> list[Row]:
    """The table rows of one JSON file of the target."""
    table: list[Row] = []
    for o in to["optima"]:
        reading = kv_label(o["reading"])
        J = tuple(round(v, 3) for v in o["J"])
        tag = f"Topological `{reading}`, GA seed {o['seed']} optimum J={J}"
        seed = seed_cell(to, f"topological-optima/seed{o['seed']}")
        for start, c in o["starts"].items():
            for b, v in c["borders"].items():
                table.append(
                    (
                        f"{tag}, {start} start: gamma(1); ranks with gamma > 1/3, < 1/3 "
                        f"(by > 2 SE), border {b}",
                        "n <= 6 above; none below",
                        ranks_cell(v),
                        str(c["trials"]),
                        seed,
                        command_cell(to),
                    )
                )
        for r in o["readings"]:
            table.append(
                (
                    f"{tag}, {r['reading']}: FC; breaking-up",
                    "0 (a GA optimum)",
                    f"{pct(r['fc']['rate'], r['fc']['ci95'])}; "
                    f"{pct(r['breakup']['rate'], r['breakup']['ci95'])}",
                    str(r["trials"]),
                    seed,
                    command_cell(to),
                )
            )
        c = o["starts"]["hard-core"]
        rr = c["r3_ratio_to_n1"]
        table.append(
            (
                f"{tag}: R^3(n) increases monotonically; R^3(n)/R^3(1) at n = 4, 8, 25",
                "yes",
                f"{c['r3_monotone_increasing']}; "
                + ", ".join(f"{rr[n - 1]:.2f}" for n in (4, 8, 25) if n <= len(rr)),
                str(c["trials"]),
                seed,
                command_cell(to),
            )
        )
        m = to.get("metric_optimum")
        table.append(
            (
                f"{tag}: Gamma(r) reaches half its maximum at r"
                + (" (metric optimum beside)" if m else ""),
                "topological: gradual from 0.4 m; metric: sudden near R0 = 1.09 m",
                f"topological {c['structure']['r_half_Gamma_max']:.2f} m"
                + (f"; metric {m['structure']['r_half_Gamma_max']:.2f} m" if m else ""),
                str(c["trials"]),
                seed,
                command_cell(to),
            )
        )
    return table


def _half(c: dict[str, Any]) -> float:
    return float(c["structure"]["r_half_Gamma_max"])


def topological_optima_markdown(out: Path) -> str:
    """The GA optima of every `topological_optima*.json` in `out`, as Markdown.

    FC and breaking-up under the four readings of the starts and the event
    checks, and gamma(n) from both starts.
    """
    text = ""
    for path in files(out, "topological_optima"):
        d = json.loads(path.read_text())
        if not d["optima"]:
            continue
        names = [r["reading"] for r in d["optima"][0]["readings"]]
        text += (
            f"FC and breaking-up of each GA optimum ({path.name}; trials in brackets):\n\n"
            "| GA seed, J | " + " | ".join(names) + " |\n|---|" + "---|" * len(names) + "\n"
        )
        for o in d["optima"]:
            cells = [
                f"FC {pct(r['fc']['rate'], r['fc']['ci95'])}; break-up "
                f"{pct(r['breakup']['rate'], r['breakup']['ci95'])} ({r['trials']})"
                for r in o["readings"]
            ]
            text += (
                f"| {o['seed']}, {tuple(round(v, 2) for v in o['J'])} | "
                + " | ".join(cells)
                + " |\n"
            )
        text += (
            "\ngamma(n) of each GA optimum from both starts (the two event checks of one start "
            "share their runs):\n\n"
            "| GA seed, start, border | trials | gamma(1) | gamma(6) | gamma(10) | gamma(25) | "
            "ranks > 1/3 | ranks < 1/3 | R^3(n) monotone; R^3(4)/R^3(1) |\n"
            "|---|---|---|---|---|---|---|---|---|\n"
        )
        for o in d["optima"]:
            for start, c in o["starts"].items():
                rr = c["r3_ratio_to_n1"]
                for b, v in c["borders"].items():
                    cells = gamma_at(v)
                    text += (
                        f"| {o['seed']}, {start}, {b} | {c['trials']} | "
                        + " | ".join(cells)
                        + f" | {rank_list(v['ranks_above_isotropic'])} | "
                        f"{rank_list(v['ranks_below_isotropic'])} | {c['r3_monotone_increasing']}; "
                        + (f"{rr[3]:.2f}" if len(rr) > 3 else "-")
                        + " |\n"
                    )
        m = d.get("metric_optimum")
        if m:
            text += (
                "\nGamma(r) at half its maximum: "
                + ", ".join(
                    f"GA seed {o['seed']} {_half(o['starts']['hard-core']):.2f} m"
                    for o in d["optima"]
                )
                + f"; metric optimum ({m['trials']} trials) {_half(m):.2f} m.\n"
            )
    return text
