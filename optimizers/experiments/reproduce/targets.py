"""The reproduce targets by name, in the order `all` runs them, and the smoke-run flags."""

from __future__ import annotations

__all__ = ["ALL_TARGETS", "DEFAULT_OUT", "PARTS", "SMOKE_ARGS", "TARGETS"]

#: Target name -> module, in the order `all` runs them (structure reads the
#: topological result, optimal-metric the GA's, when they are in --out).
TARGETS: dict[str, str] = {
    "table3": "optimizers.experiments.reproduce.table3",
    "j3-sweep": "optimizers.experiments.reproduce.j3_sweep",
    "ga": "optimizers.experiments.reproduce.ga",
    "optimal-metric": "optimizers.experiments.reproduce.optimal_metric",
    "topological": "optimizers.experiments.reproduce.topological",
    "structure": "optimizers.experiments.reproduce.structure",
    "border-bias": "optimizers.experiments.reproduce.border_bias",
}

#: Parts of a target that can also be run alone (`topological` runs them after
#: its survey, in this order); not run a second time by `all`.
PARTS: dict[str, str] = {
    "topological-survey": "optimizers.experiments.reproduce.topological_survey",
    "topological-mechanism": "optimizers.experiments.reproduce.mechanism",
    "topological-ga": "optimizers.experiments.reproduce.topological_ga",
    "topological-optima": "optimizers.experiments.reproduce.topological_optima",
}

#: Every runnable target name.
ALL_TARGETS: dict[str, str] = {**TARGETS, **PARTS}

DEFAULT_OUT = "reproduce_out"

#: Flags of a smoke run of every target in about a minute (3 trials, 30 agents,
#: 2 samples, a one-generation GA): the tests' `reproduce all` and the
#: outputs-unchanged check (tools/check_outputs.py) both run exactly these.
SMOKE_ARGS: tuple[str, ...] = (
    "--trials", "3",
    "--param", "n_agents=30",
    "--param", "n_samples=2",
    "--nmax", "8",
    "--generations", "1",
    "--ga-runs", "1",
    "--ga-trials", "2",
    "--survey-weights", "2",
    "--batch", "64",
    "--quiet",
)  # fmt: skip
