"""Rows of the `optimal-metric` target: gamma(n), R^3(n) of the optimal metric flock."""

from __future__ import annotations

from typing import Any

from optimizers.experiments.reproduce.rows.cells import (
    Row,
    command_cell,
    pm,
    rank_list,
    seed_cell,
)

__all__ = ["rows"]


def rows(om: dict[str, Any]) -> list[Row]:
    """The table rows of one JSON file of the target."""
    table: list[Row] = []
    if om:
        for key, lbl in (("paper_J", "paper's J"), ("ga_J", "our GA's J")):
            c = om.get(key)
            if not c:
                continue
            J = tuple(round(v, 3) for v in c["J"])
            table.append(
                (
                    f"Optimal metric ({lbl} {J}): argmax_n gamma(n); gamma(1)",
                    "n = 1",
                    f"n = {c['argmax_gamma_n']}; gamma(1) = {pm(c['gamma'][0], c['gamma_sem'][0])}",
                    str(c["trials"]),
                    seed_cell(om, "optimal-metric"),
                    command_cell(om),
                )
            )
            table.append(
                (
                    f"Optimal metric ({lbl}): ranks with gamma < 1/3 (by > 2 SE)",
                    "7 <= n <= 14",
                    rank_list(c["ranks_below_isotropic"]),
                    str(c["trials"]),
                    seed_cell(om, "optimal-metric"),
                    command_cell(om),
                )
            )
            table.append(
                (
                    f"Optimal metric ({lbl}) against starlings: gamma(1); ranks with "
                    "gamma > 1/3 (by > 2 SE)",
                    "starlings (not the paper's flock): gamma(1) > 0.8; n = 1-6",
                    f"{pm(c['gamma'][0], c['gamma_sem'][0])}; "
                    f"n = {rank_list(c['ranks_above_isotropic'])}",
                    str(c["trials"]),
                    seed_cell(om, "optimal-metric"),
                    command_cell(om),
                )
            )
            rr = c["r3_ratio_to_n1"]
            table.append(
                (
                    f"Optimal metric ({lbl}): R^3(n)/R^3(1) at n = 4, 8, 10, 25",
                    "nearly flat up to n = 8..10",
                    ", ".join(f"{rr[n - 1]:.2f}" for n in (4, 8, 10, 25) if n <= len(rr)),
                    str(c["trials"]),
                    seed_cell(om, "optimal-metric"),
                    command_cell(om),
                )
            )
    return table
