"""One report builder per target: its JSON -> rows of the paper-vs-ours table.

Each module `rows/<target>.py` has `rows(d) -> list[Row]` for one JSON file of
its target (and, for the topological parts, the Markdown of their own
tables); `cells` formats the numbers; `readings` puts the metric numbers of
the SPEC and the paper reading side by side.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from optimizers.experiments.reproduce.rows import (
    border_bias,
    ga,
    j3_sweep,
    mechanism,
    optimal_metric,
    structure,
    table3,
    topological,
    topological_ga,
    topological_optima,
)
from optimizers.experiments.reproduce.rows.cells import Row

__all__ = ["ROWS", "Row"]

#: Target name -> the function that turns its JSON into table rows.
ROWS: dict[str, Callable[[dict[str, Any]], list[Row]]] = {
    "table3": table3.rows,
    "j3-sweep": j3_sweep.rows,
    "ga": ga.rows,
    "optimal-metric": optimal_metric.rows,
    "topological": topological.rows,
    "topological-survey": topological.rows,
    "topological-mechanism": mechanism.rows,
    "topological-ga": topological_ga.rows,
    "topological-optima": topological_optima.rows,
    "structure": structure.rows,
    "border-bias": border_bias.rows,
}
