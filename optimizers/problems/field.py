"""The field problem: agent-dependent weights J_k(theta, phi) as 9 x K harmonic coefficients.

A candidate is the flattened (9, K) matrix a_{lm,k} of `flock_env.field`
(column k the coefficients of weight k, row l^2 + l + m the harmonic Y_lm),
d = 9 K (27 metric, 36 topological). Each agent's weights are re-read from
the field at every sample interval (0.1 s); see `flock_env.field` for the
frame, the harmonics and the squashing J = 0.001 + 0.998 sigmoid(z).

Box (documented difficulty, docs/COMPARISON.md): the constant part a_00 in
[-A0, A0] = [-4, 4] (J_k from 0.019 to 0.982), the l >= 1 coefficients in
[-A1, A1] = [-2, 2]. With l >= 1 coefficients of 2 the field's exponent
changes by several units across the flock, i.e. J_k spans most of (0, 1)
between front and back: the box contains strongly heterogeneous flocks,
and the constant-J problem is the plane a_lm = 0 (l >= 1) through its centre.

The axisymmetric variant (`harmonics="axisymmetric"`, problem
"field-metric-axi") keeps only the m = 0 harmonics Y_00, Y_10, Y_20: the
weights depend on the polar angle theta from the heading alone, not on the
azimuth phi about it (d = 3 K). It is the symmetric control of issue 16,
item 3: the model has no preferred side about the heading, so a field that
needs phi to pay would be suspect. A candidate is then the flattened (3, K)
matrix of those rows; `coefficients` gives the full (9, K) field.

Everything else (trials, seeds, fitness, feasibility, the callable and its
constraint convention, the batching of candidates x trials) is
`optimizers.objective.FlockObjective`'s: the class only maps candidates to
full coefficients and hands the batch to `FieldBackend`, whose task's J are
field coefficients.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import numpy.typing as npt

from flock_env.field import N_COEFFS, constant_coefficients, run_field_observation
from optimizers.evaluation.backends import BatchOutcome, BatchTask
from optimizers.objective import FlockObjective

__all__ = ["A0", "A1", "HARMONICS", "FieldBackend", "FieldObjective", "axisymmetric_part"]

#: Half-width of the box of the constant coefficients a_00,k.
A0 = 4.0
#: Half-width of the box of the l >= 1 coefficients.
A1 = 2.0
#: Rows (l^2 + l + m) of the harmonics a candidate holds: all 9, or m = 0 only.
HARMONICS: dict[str, tuple[int, ...]] = {
    "all": tuple(range(N_COEFFS)),
    "axisymmetric": (0, 2, 6),  # Y_00, Y_10, Y_20
}


def axisymmetric_part(x: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """A full field candidate (9 K,) with its m != 0 coefficients set to 0 (same shape)."""
    a = np.asarray(x, dtype=np.float64).reshape(N_COEFFS, -1).copy()
    drop = [r for r in range(N_COEFFS) if r not in HARMONICS["axisymmetric"]]
    a[drop] = 0.0
    return a.reshape(-1)


class FieldBackend:
    """In-process backend of field tasks: task.J holds coefficients (B, 9, K), not weights."""

    name = "field"

    def run(self, task: BatchTask) -> BatchOutcome:
        """Simulate every flock of the task under its own field (`run_field_observation`)."""
        obs = run_field_observation(
            task.params, task.J, task.state, n_max=task.n_max, border=task.border
        )
        keep = {"X", "V"} if task.keep_state else set()
        return BatchOutcome(**{
            f.name: getattr(obs, f.name)
            for f in dataclasses.fields(BatchOutcome)
            if f.name in keep or f.default is dataclasses.MISSING
        })  # fmt: skip

    def close(self) -> None:
        """Nothing to release."""


class FieldObjective(FlockObjective):
    """Objective of the field problem on a shared-J flock env (to be MAXIMISED).

    Args:
        env_id: The shared-J env whose model, parameters and reward are used
            ("Flock-Metric-v0" or "Flock-Topological-v0").
        trials: Trials per evaluation.
        n_max: Largest neighbour rank of the per-n statistics.
        border: Border method of gamma (None: the env's).
        a0, a1: Half-widths of the box of the constant and of the l >= 1
            coefficients (defaults A0 = 4, A1 = 2).
        harmonics: "all" (9 harmonics) or "axisymmetric" (m = 0 only, 3).
        **env_kwargs: Overrides of the env's kwargs (as for FlockObjective).

    Attributes:
        dim: R K, R = len(rows). lower, upper: (R K,) the box, row-major over (R, K).
        rows: The harmonic rows l^2 + l + m a candidate holds.
        weight_shape: (R, K), the shape of one candidate's coefficients.
    """

    def __init__(
        self,
        env_id: str = "Flock-Metric-v0",
        trials: int = 8,
        n_max: int | None = None,
        border: str | None = None,
        *,
        a0: float = A0,
        a1: float = A1,
        harmonics: str = "all",
        **env_kwargs: Any,
    ) -> None:
        super().__init__(env_id, trials, n_max, border, FieldBackend(), **env_kwargs)
        if self.settings.per_agent:
            raise ValueError(f"the field problem needs a shared-J env, got {env_id!r}")
        for name, v in (("a0", a0), ("a1", a1)):
            if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        if harmonics not in HARMONICS:
            raise ValueError(f"harmonics must be one of {sorted(HARMONICS)}, got {harmonics!r}")
        K = self.n_weights
        self.harmonics = harmonics
        self.rows = HARMONICS[harmonics]
        self.weight_shape = (len(self.rows), K)
        self.dim = len(self.rows) * K
        half = np.full(self.weight_shape, float(a1))
        half[0] = float(a0)  # row 0 is Y_00 in both sets
        self.lower = -half.reshape(-1)
        self.upper = half.reshape(-1)
        self.a0, self.a1 = float(a0), float(a1)

    def constant(self, J: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The candidate (dim,) of the constant weights J (K,)."""
        return constant_coefficients(J)[list(self.rows)].reshape(-1)

    def coefficients(self, candidates: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Candidates (n, dim) (or one (dim,)) as full field coefficients (n, 9, K).

        Raises:
            ValueError: If the candidates are malformed or not finite.
        """
        C = np.asarray(candidates, dtype=np.float64)
        # The base class checks the shape and finiteness; |C| since coefficients may be < 0.
        shape = super()._weights(np.abs(C)).shape
        a = np.zeros((shape[0], N_COEFFS, self.n_weights))
        a[:, list(self.rows)] = C.reshape(shape)
        return a

    def _weights(self, candidates: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """What `FlockObjective.simulate` hands the backend: full coefficients (n, 9, K)."""
        return self.coefficients(candidates)

    def __repr__(self) -> str:
        return (
            f"FieldObjective({self.env_id!r}, trials={self.trials}, a0={self.a0}, a1={self.a1}"
            + (f", harmonics={self.harmonics!r}" if self.harmonics != "all" else "")
            + "".join(f", {k}={v!r}" for k, v in self.env_kwargs.items())
            + ")"
        )
