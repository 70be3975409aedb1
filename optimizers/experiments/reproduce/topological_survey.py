"""The survey part of `reproduce topological` alone (the readings and their feasibility).

`reproduce topological` runs this survey, then `topological-mechanism` and
`topological-ga`; `reproduce topological-survey` runs only the survey and writes
the same `topological[__suffix].json`. See optimizers/experiments/reproduce/topological.py.
"""

from __future__ import annotations

from optimizers.experiments.reproduce.topological import FILE, run_survey

NAME = "topological-survey"

run = run_survey

__all__ = ["FILE", "NAME", "run"]
