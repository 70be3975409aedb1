"""Rows of the `table3` target: Table 3 of the paper (three ad-hoc metric weights)."""

from __future__ import annotations

from typing import Any

from optimizers.experiments.reproduce.rows.cells import Row, command_cell, pct, pm, seed_cell

__all__ = ["rows"]


def rows(t3: dict[str, Any]) -> list[Row]:
    """The table rows of one JSON file of the target."""
    table: list[Row] = []
    if t3:
        for case in ("crowded", "synchronized", "spread"):
            c = t3[case]
            p = c["paper"]
            table.append(
                (
                    f"Table 3 {case.capitalize()} J={tuple(c['J'])}: gamma(1) [SD]",
                    f"{p['gamma']:.3f} [{p['gamma_sd']}]",
                    f"{pm(c['gamma'], c['gamma_sem'])} [SD {c['gamma_sd']:.3f}]",
                    str(c["trials"]),
                    seed_cell(t3, c["seed_tag"]),
                    command_cell(t3),
                )
            )
            table.append(
                (
                    f"Table 3 {case.capitalize()}: FC",
                    pct(p["fc"]),
                    pct(c["fc"], c["fc_ci95"]),
                    str(c["trials"]),
                    seed_cell(t3, c["seed_tag"]),
                    command_cell(t3),
                )
            )
            others = {b: v for b, v in c.get("borders", {}).items() if b != c.get("border", "none")}
            if others:
                table.append(
                    (
                        f"Table 3 {case.capitalize()}: gamma(1) under other borders (same runs)",
                        f"{p['gamma']:.3f}",
                        "; ".join(
                            f"{b}: {pm(v['gamma'], v['gamma_sem'])}" for b, v in others.items()
                        ),
                        str(c["trials"]),
                        seed_cell(t3, c["seed_tag"]),
                        command_cell(t3),
                    )
                )
    return table
