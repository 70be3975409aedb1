"""Simulated annealing as batched Metropolis chains (maximising fitness).

`n_chains` independent chains advance one step per ask, so a batch is one
proposal per chain (plus, with `reevaluate=True`, the chains' current states).

Schedule (geometric, step k = 0 .. n_steps - 1):
    T_k = T0 * (T_final / T0) ** (k / (n_steps - 1))      (T_k = T0 if n_steps == 1)
i.e. T_k = T0 * alpha**k with alpha = (T_final / T0) ** (1 / (n_steps - 1)).
Temperatures are in units of fitness (gamma); the defaults T0 = 0.05 and
T_final = 0.001 accept a loss of 0.05 with probability 1/e at the start and
make the last steps nearly greedy. The optimiser stops after n_steps steps.

Proposal (Gaussian step with reflection at the bounds, shrinking with T):
    sigma_k = max(step_min, step0 * sqrt(T_k / T0))      (fractions of the box width w)
    y = reflect(x + sigma_k * w * z),  z ~ N(0, I_d),
    reflect(t) folds t back into [lower, upper] like a mirror (any number of times).

Acceptance (Metropolis, maximisation):
    infeasible y: rejected;
    feasible y: accepted if f(y) >= f(x), else with probability exp((f(y) - f(x)) / T_k).

Start: a chain without a feasible state proposes a uniform draw in the box
each step until one is feasible; it then starts its Metropolis walk (so the
batch size stays n_chains and no loop is unbounded). With `x0`, every
chain's first proposal is x0 (then uniform draws where it is infeasible);
with a small step0 (e.g. 0.05) this is a local search about x0.

Noise: the current state's fitness is the one measured when it was accepted.
With `reevaluate=True` each step also re-evaluates the current states on the
step's seeds, so that x and y are compared under common random numbers; it
costs twice the episodes. A current state that is infeasible on
re-evaluation is replaced by any feasible proposal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.common.base import Optimizer
from optimizers.common.eval_result import EvalResult
from optimizers.common.params import Params
from optimizers.common.validation import check_float, check_positive_int

__all__ = ["SAParams", "SAState", "SimulatedAnnealing", "reflect"]


def reflect(
    y: npt.ArrayLike, lower: npt.ArrayLike, upper: npt.ArrayLike
) -> npt.NDArray[np.float64]:
    """Fold points back into [lower, upper] by mirror reflection at the bounds.

    Args:
        y: (..., d) points.
        lower: Scalar or (d,) lower bounds.
        upper: Scalar or (d,) upper bounds.

    Returns:
        (..., d) points inside the box.
    """
    lo = np.asarray(lower, dtype=np.float64)
    w = np.asarray(upper, dtype=np.float64) - lo
    t = np.mod(np.asarray(y, dtype=np.float64) - lo, 2.0 * w)  # in [0, 2w)
    t = np.where(t > w, 2.0 * w - t, t)
    return lo + np.clip(t, 0.0, w)


@dataclass(frozen=True)
class SAParams(Params):
    """SA's hyperparameters (module docstring), validated once.

    Attributes:
        n_chains: Chains (= proposals per ask) (8).
        n_steps: Steps of the schedule; the optimiser stops after them. None
            (the default) means 100 steps and a run that needs a budget: SA
            counts as terminating only when n_steps is given (`flock-opt`
            fits n_steps to --budget-episodes, `optimizers.runs.budget`).
        T0: Initial temperature, in fitness units (0.05).
        T_final: Temperature of the last step (0.001), 0 < T_final <= T0.
        step0: Initial proposal std as a fraction of the box width (0.2).
        step_min: Smallest proposal std, same units (0.01).
        reevaluate: Re-evaluate current states with each step's seeds (False).
        x0: The chains' first proposal (d,) in the box; None: uniform draws.
    """

    n_chains: int = 8
    n_steps: int | None = None
    T0: float = 0.05
    T_final: float = 0.001
    step0: float = 0.2
    step_min: float = 0.01
    reevaluate: bool = False
    x0: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        self._set("n_chains", check_positive_int("n_chains", self.n_chains))
        if self.n_steps is not None:
            self._set("n_steps", check_positive_int("n_steps", self.n_steps))
        self._set("T0", check_float("T0", self.T0, 0.0, low_open=True))
        self._set("T_final", check_float("T_final", self.T_final, 0.0, self.T0, low_open=True))
        self._set("step0", check_float("step0", self.step0, 0.0, low_open=True))
        self._set("step_min", check_float("step_min", self.step_min, 0.0, self.step0))
        if not isinstance(self.reevaluate, bool):
            raise ValueError(f"reevaluate must be a bool, got {self.reevaluate!r}")
        x0 = np.asarray(self.x0 if self.x0 is not None else [0.0], dtype=np.float64)
        if x0.ndim != 1 or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be a sequence of d finite numbers, got {self.x0!r}")
        self._set("x0", None if self.x0 is None else tuple(x0.tolist()))

    @property
    def steps(self) -> int:
        """The schedule's length: n_steps, or 100 when it was not given."""
        return 100 if self.n_steps is None else self.n_steps


@dataclass
class SAState:
    """What SA's tell changes (one row per chain).

    Attributes:
        x: (n_chains, d) current states.
        f: (n_chains,) their fitness (measured when accepted or re-evaluated).
        started: (n_chains,) the chain has a feasible state.
        proposals: (n_chains, d) the proposals of the pending ask.
        current_rows: Chains whose current state the pending ask re-evaluates.
    """

    x: npt.NDArray[np.float64]
    f: npt.NDArray[np.float64]
    started: npt.NDArray[np.bool_]
    proposals: npt.NDArray[np.float64]
    current_rows: npt.NDArray[np.int64]

    @classmethod
    def initial(cls, n_chains: int, dim: int) -> SAState:
        """No chain started: every first proposal is a uniform draw."""
        zeros = np.zeros((n_chains, dim))
        return cls(zeros, np.zeros(n_chains), np.zeros(n_chains, dtype=bool), zeros.copy(),
                   np.zeros(0, dtype=np.int64))  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable lists, keyed by field name."""
        return {k: v.tolist() for k, v in vars(self).items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SAState:
        """Inverse of `to_dict`."""
        x = np.asarray(d["x"], dtype=np.float64)
        return cls(
            x=x,
            f=np.asarray(d["f"], dtype=np.float64),
            started=np.asarray(d["started"], dtype=bool),
            proposals=np.asarray(d["proposals"], dtype=np.float64).reshape(x.shape),
            current_rows=np.asarray(d["current_rows"], dtype=np.int64),
        )


class SimulatedAnnealing(Optimizer):
    """Batched Metropolis chains with a geometric schedule (module docstring).

    Args:
        dim: Number of genes.
        lower, upper: Box, default [0.001, 0.999].
        seed: Seed of the optimiser's Generator.
        **hyperparameters: The fields of `SAParams` (an unknown name raises TypeError).

    Attributes:
        params: The SAParams.
        state: The SAState (the chains).
    """

    name = "sa"

    Params = SAParams

    def _init(self) -> SAState:
        self.phase = "anneal"
        x0 = np.asarray(self.params.x0 if self.params.x0 is not None else self.lower)
        if x0.shape != (self.dim,) or np.any(x0 < self.lower) or np.any(x0 > self.upper):
            raise ValueError(f"x0 must have shape ({self.dim},) and lie in the bounds")
        return SAState.initial(self.params.n_chains, self.dim)

    @property
    def terminates(self) -> bool:
        """True iff n_steps was given: a budget-free run needs an explicit schedule."""
        return self.params.n_steps is not None

    def temperature(self, k: int) -> float:
        """T_k of the geometric schedule."""
        p, n = self.params, self.params.steps
        return p.T0 if n == 1 else p.T0 * (p.T_final / p.T0) ** (min(k, n - 1) / (n - 1))

    def step_size(self, k: int) -> float:
        """sigma_k, the proposal std as a fraction of the box width."""
        p = self.params
        return max(p.step_min, p.step0 * float(np.sqrt(self.temperature(k) / p.T0)))

    @property
    def states(
        self,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
        """(x (n_chains, d), fitness (n_chains,), started (n_chains,)) copies."""
        return self.state.x.copy(), self.state.f.copy(), self.state.started.copy()

    def _stop(self) -> dict[str, Any]:
        n = self.params.steps
        return {"n_steps": n} if self.generation >= n else {}

    def _ask(self) -> npt.NDArray[np.float64]:
        s, k = self.state, self.generation
        # y = reflect(x + sigma_k w z), z ~ N(0, I); a chain not started draws uniformly.
        z = self.rng.standard_normal((self.params.n_chains, self.dim))
        walk = reflect(s.x + self.step_size(k) * (self.upper - self.lower) * z,
                       self.lower, self.upper)  # fmt: skip
        fresh = self._uniform(self.params.n_chains)
        if k == 0 and self.params.x0 is not None:  # the first proposal of every chain
            fresh = np.broadcast_to(np.asarray(self.params.x0), fresh.shape)
        s.proposals = np.where(s.started[:, None], walk, fresh)
        # With reevaluate, the started chains' current states go first, on the same seeds.
        rows = np.flatnonzero(s.started) if self.params.reevaluate else np.zeros(0, np.int64)
        s.current_rows = rows.astype(np.int64)
        return np.vstack([s.x[s.current_rows], s.proposals])

    def _tell(self, candidates: npt.NDArray[np.float64], results: list[EvalResult]) -> None:
        s, T = self.state, self.temperature(self.generation)
        # The current states' fitness this step (re-evaluated ones on this step's seeds).
        n_cur = s.current_rows.size
        f_cur, cur_ok = s.f.copy(), s.started.copy()
        for row, chain in enumerate(s.current_rows):
            f_cur[chain], cur_ok[chain] = results[row].fitness, results[row].feasible
        u = self.rng.random(self.params.n_chains)
        for i in range(self.params.n_chains):
            r = results[n_cur + i]
            if not r.feasible:
                # Rejected; a re-evaluated current state keeps its new fitness.
                if cur_ok[i]:
                    s.f[i] = f_cur[i]
                continue
            # Metropolis: accept a gain, a loss with probability exp((f(y) - f(x)) / T_k);
            # any feasible proposal replaces a chain without a feasible current state.
            accept = (not s.started[i] or not cur_ok[i] or r.fitness >= f_cur[i]
                      or u[i] < np.exp((r.fitness - f_cur[i]) / T))  # fmt: skip
            if accept:
                s.x[i], s.f[i], s.started[i] = s.proposals[i], r.fitness, True
            else:
                s.f[i] = f_cur[i]
        self.generation += 1
