"""Rows of the `structure` target: Gamma(r), g(r) and the shape of the flock."""

from __future__ import annotations

from typing import Any

from optimizers.experiments.reproduce.rows.cells import Row, command_cell, pm, seed_cell

__all__ = ["rows"]


def rows(st: dict[str, Any]) -> list[Row]:
    """The table rows of one JSON file of the target."""
    table: list[Row] = []
    if st:
        for key in ("metric", "topological"):
            s = st.get(key)
            if s:
                table.append(
                    (
                        f"Gamma(r) {key}: r where Gamma reaches half its maximum",
                        "metric: sudden rise near R0 = 1.09 m; topological: gradual from 0.4 m",
                        f"{s['r_half_Gamma_max']:.2f} m (R0 = {s['R0']} m)",
                        str(st["trials"]),
                        seed_cell(st, f"structure/{key}"),
                        command_cell(st),
                    )
                )
                a, e = s["aspect"], s["aspect_sem"]
                table.append(
                    (
                        f"Aspect ratio I1 : I2 : I3 of the {key} flock (final states)",
                        "starlings: 1 : 2.8 : 5.6",
                        f"1 : {pm(a[1], e[1])} : {pm(a[2], e[2])}",
                        str(st["trials"]),
                        seed_cell(st, f"structure/{key}"),
                        command_cell(st),
                    )
                )
    return table
