"""Rows of the `topological` target (and its `topological-survey` part): the readings survey."""

from __future__ import annotations

from typing import Any

from optimizers.experiments.reproduce.rows.cells import (
    Row,
    command_cell,
    pct,
    pm,
    rank_list,
    seed_cell,
)

__all__ = ["rows"]


def rows(tp: dict[str, Any]) -> list[Row]:
    """The table rows of one JSON file of the target."""
    table: list[Row] = []
    for r in tp["readings"]:
        bf = r["representative"]
        extra = (
            f"; {r['representative_why']}: "
            f"J={tuple(round(v, 3) for v in r['representative_J'])} on {bf['trials']} "
            f"trials: FC {pct(bf['fc'], bf['fc_ci95'])}, breaking-up {pct(bf['breakup_rate'])}, "
            f"gamma(1) {pm(bf['gamma'][0], bf['gamma_sem'][0])}, gamma > 1/3 at "
            f"n = {rank_list(bf['ranks_above_isotropic'])}"
        )
        table.append(
            (
                f"Topological reading `{r['reading']}`: feasible J in the survey",
                "GA optima exist (collision-free)",
                f"{r['feasible_weights']}/{r['weights']} feasible; FC {pct(r['fc'])}, "
                f"breaking-up {pct(r['breakup_rate'])}{extra}",
                f"{r['trials_per_weight']} per J",
                seed_cell(tp, "topological/survey"),
                command_cell(tp),
            )
        )
    return table
