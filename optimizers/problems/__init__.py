"""Benchmark problems: named presets of the flock objective, from easy to hard.

    make_problem("metric")          Flock-Metric-v0, constant J, d = 3 (easy)
    make_problem("topological-cf")  Flock-Topological-v0 on its collision-free
                                    reading, constant J, d = 4 (thin feasible set)
    make_problem("field-metric")    J_k(theta, phi) on the metric model, 9 harmonic
                                    coefficients x 3 weights, d = 27
    make_problem("field-metric-axi") its axisymmetric variant J_k(theta): the m = 0
                                    harmonics only, d = 9 (the symmetric control)
    make_problem("peragent-metric") Flock-Metric-PerAgent-v0: one J^(i) per agent,
                                    d = N x 3 = 300

Each returns an `optimizers.objective.FlockObjective` (or its subclass
`FieldObjective`): the batched `evaluate(candidates, seeds)` the suite's
optimisers use, and the plain callable `objective(J)` / `objective.batch(Js)`
for other libraries. `PROBLEMS[name].difficulty` says what was measured of each
(docs/COMPARISON.md, with the commands).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from optimizers.objective import FlockObjective
from optimizers.problems.field import FieldObjective

__all__ = ["PROBLEMS", "FieldObjective", "Problem", "make_problem"]


@dataclass(frozen=True)
class Problem:
    """A named benchmark problem.

    Attributes:
        name: Its name (the key of PROBLEMS).
        env_id: The registered env it is built on.
        env_kwargs: The objective's keyword arguments that define it (env
            overrides; for a field problem also its `harmonics`).
        kind: "weights" (FlockObjective) or "field" (FieldObjective).
        description: What a candidate is.
        difficulty: What is known of its difficulty (docs/COMPARISON.md).
    """

    name: str
    env_id: str
    env_kwargs: dict[str, Any] = dataclasses.field(default_factory=dict)
    kind: str = "weights"
    description: str = ""
    difficulty: str = ""

    @property
    def factory(self) -> Callable[..., FlockObjective]:
        """The objective class."""
        return FieldObjective if self.kind == "field" else FlockObjective


PROBLEMS: dict[str, Problem] = {
    p.name: p
    for p in (
        Problem(
            "metric",
            "Flock-Metric-v0",
            description="constant J = (cohesion, alignment, separation) in [0.001, 0.999]^3",
            difficulty=(
                "easy: every method's recommendation reaches held-out gamma(1) 0.83-0.86 "
                "(median of 5 seeds) by 400 episodes; ERT to 0.80: 160-570 episodes"
            ),
        ),
        Problem(
            "topological-cf",
            "Flock-Topological-v0",
            {"reading": "collision-free"},
            description="constant J (4 weights, + global cohesion), collision-free reading",
            difficulty=(
                "thin feasible set: 9% of uniform draws feasible on 8 trials; 20-40% of "
                "the recommendations of GA, SA, random collide on fresh trials at 400 episodes; "
                "CMA-ES's held-out median stays at 0.43-0.45 from 400 to 1,600 episodes"
            ),
        ),
        Problem(
            "field-metric",
            "Flock-Metric-v0",
            kind="field",
            description=(
                "J_k(theta, phi) = squash(sum_lm a_lm,k Y_lm), real harmonics l <= 2 in "
                "the flock frame; a_00 in [-4, 4], l >= 1 in [-2, 2]; d = 27"
            ),
            difficulty=(
                "very hard from scratch: 3 of 850 evaluations feasible at 400 episodes, CMA-ES "
                "1 of 5 held-out feasible at 1,600; from J*, CMA-ES gains held-out gamma(1) "
                "+0.015-0.024 at 4,000 episodes, +0.027-0.042 with its phi part removed"
            ),
        ),
        Problem(
            "field-metric-axi",
            "Flock-Metric-v0",
            {"harmonics": "axisymmetric"},
            kind="field",
            description=(
                "J_k(theta) = squash(a_00,k + a_10,k Y_10 + a_20,k Y_20): the field problem "
                "without the azimuth phi (m = 0 harmonics only); d = 9"
            ),
            difficulty=(
                "the symmetric control of field-metric (issue 16, item 3); searched from "
                "J* only; its difficulty from scratch was not measured"
            ),
        ),
        Problem(
            "peragent-metric",
            "Flock-Metric-PerAgent-v0",
            description="one J^(i) per agent (agent index i), d = 3 N = 300",
            difficulty=(
                "out of reach from scratch: 0 of 475 evaluations feasible at 200 episodes; "
                "J^(i) cannot encode a place in the flock (agents start at random places)"
            ),
        ),
    )
}


def make_problem(name: str, trials: int = 8, **overrides: Any) -> FlockObjective:
    """Build the objective of a named problem.

    Args:
        name: A key of PROBLEMS.
        trials: Trials per evaluation (8, the paper's).
        **overrides: Further env / model overrides (e.g. n_agents=30), on top of
            the problem's own.

    Returns:
        The objective.

    Raises:
        ValueError: For an unknown name (the message lists the known ones).
    """
    if name not in PROBLEMS:
        raise ValueError(f"unknown problem {name!r}; choose from {', '.join(sorted(PROBLEMS))}")
    p = PROBLEMS[name]
    return p.factory(p.env_id, trials, **{**p.env_kwargs, **overrides})
