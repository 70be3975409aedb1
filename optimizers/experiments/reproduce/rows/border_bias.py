"""Rows of the `border-bias` target: gamma of isotropic flocks under each border method."""

from __future__ import annotations

from typing import Any

from optimizers.experiments.reproduce.rows.cells import Row, command_cell, pm, seed_cell

__all__ = ["rows"]


def rows(bb: dict[str, Any]) -> list[Row]:
    """The table rows of one JSON file of the target."""
    table: list[Row] = []
    if bb:
        for h in ("shortest", "longest", "random"):
            s = bb["box"][h]
            g = s["gamma"]
            table.append(
                (
                    f"Border bias, 7:3:1 box of {bb['box_agents']}, heading {h}: "
                    f"gamma(1), gamma({len(g)})",
                    "!= 1/3" if h != "random" else "1/3",
                    f"{pm(g[0], s['gamma_sem'][0])}, {pm(g[-1], s['gamma_sem'][-1])}; "
                    f"largest deviation from 1/3: "
                    f"{s['max_abs_deviation']:.3f}",
                    str(bb["trials"]),
                    seed_cell(bb, f"box/{h}"),
                    command_cell(bb),
                )
            )
        for b, s in bb["ellipsoid"].items():
            g = s["gamma"]
            table.append(
                (
                    f"Border bias, ellipsoid {tuple(bb['ellipsoid_axes'])} of "
                    f"{bb['ellipsoid_agents']}, border={b}: gamma(1), gamma({len(g)})",
                    "drifts from 1/3" if b == "none" else ("1/3" if b == "sphere" else "-"),
                    f"{pm(g[0], s['gamma_sem'][0])}, {pm(g[-1], s['gamma_sem'][-1])}; "
                    f"largest deviation from 1/3: "
                    f"{s['max_abs_deviation']:.3f}",
                    str(bb["trials"]),
                    seed_cell(bb, "ellipsoid"),
                    command_cell(bb),
                )
            )
    return table
