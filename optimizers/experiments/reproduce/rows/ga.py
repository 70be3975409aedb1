"""Rows of the `ga` target: the metric GA runs and their held-out optimum."""

from __future__ import annotations

from typing import Any

from optimizers.experiments.reproduce.rows.cells import Row, command_cell, pct, pm

__all__ = ["rows"]


def rows(ga: dict[str, Any]) -> list[Row]:
    """The table rows of one JSON file of the target."""
    table: list[Row] = []
    if ga:
        for i, r in enumerate(ga["runs"]):
            p = ga["paper"][i] if i < len(ga["paper"]) else None
            paper = f"{p['gamma']} J={tuple(p['J'])}" if p else "-"
            if r["J"] is None:
                ours = f"no feasible result ({r['stop']})"
            else:
                h = r["heldout"]
                ours = (
                    f"best search {r['best_search_gamma']:.3f}; held-out "
                    f"{pm(h['gamma'], h['gamma_sem'])} (FC {pct(h['fc'])}); "
                    f"J={tuple(round(v, 3) for v in r['J'])}"
                )
            table.append(
                (
                    f"GA run {i + 1} (Case {i + 1}): highest gamma, J",
                    paper,
                    ours,
                    f"8 per evaluation; {r['heldout']['trials'] if r['heldout'] else 0} held-out",
                    f"GA seed {r['seed']}",
                    command_cell(ga),
                )
            )
        firsts = [r["generations"][0]["max"] for r in ga["runs"] if r["generations"]]
        lasts = [r["generations"][-1]["max"] for r in ga["runs"] if r["generations"]]
        table.append(
            (
                "GA best-of-generation: start -> end",
                "about 0.4 -> about 0.8",
                ", ".join(f"{a:.3f} -> {b:.3f}" for a, b in zip(firsts, lasts, strict=True)),
                "8 per evaluation",
                "GA seeds " + ", ".join(str(r["seed"]) for r in ga["runs"]),
                command_cell(ga),
            )
        )
    return table
