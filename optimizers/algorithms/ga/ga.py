"""The paper's genetic algorithm (Appendix A; SPEC section 8) as an ask/tell state machine.

Genes lie on the grid of step `resolution` (0.001) in [lower, upper]
(`operators.quantize`); a candidate is feasible iff no trial collided or broke
up, and infeasible ones are discarded wherever the appendix says "if and only
if no collision". The GA MAXIMISES the fitness (mean gamma(1) over trials).

One run (paper defaults G = 25, |U| = 10, gamma_max0 = 0.5, |E| = 1,
|I_s| = 2, |I_a| = 1):

  (i)  Initialisation, phase "init", generation 0. Each round asks
       `init_batch` uniform grid draws; a feasible one with
       fitness <= gamma_max0 joins U until |U| are found.
  For g = 1..G:
  (c)  Crossover, phase "crossover". Each round asks `crossover_pairs`
       pairs: a != b uniform in U, one locus k (uniform among the loci where
       a and b differ, if any), children a' = a with a_k := b_k and
       b' = b with b_k := a_k. Feasible children join E, in batch order,
       until |E| are collected.
  (m)  Mutation. I = U + E.
       Local, phase "local": each round asks |I_s| mutants: c uniform in I,
       one gene k uniform, J_k <- clip(J_k + s * delta), s = +-1 with equal
       probability, delta uniform on the grid of [0.001, 0.01]. Feasible
       mutants join I until |I_s| are collected.
       Global, phase "global": the same with |I_a| mutants whose gene k is
       replaced by a uniform grid draw in [lower, upper]; feasible ones join I.
  (s)  Selection, phase "select": the elite of I and roulette picks from I
       (Goldberg's linear scaling when g > G/2), each re-evaluated and kept
       iff still feasible (`optimizers.algorithms.ga.selection`).
  Record: after the initialisation and after each generation, min / mean /
       max fitness of U and its best J scaled to max_k J_k = 1
       (`generations`).
  Recommendation: the incumbent, the best feasible candidate of the whole run
       (`Optimizer.recommend`), not the elite of U: during the initialisation
       U holds only members with fitness <= gamma_max0 by design, and a
       better feasible candidate already evaluated must not be ignored.

Where SPEC is silent the GA decides as `optimizers.algorithms.ga.params` says
(bounded tries, fallbacks, one evaluation per distinct genome in selection).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.algorithms.ga.operators import (
    crossover,
    global_mutation,
    grid_uniform,
    local_mutation,
    quantize,
)
from optimizers.algorithms.ga.params import GAParams
from optimizers.algorithms.ga.selection import ask_selection, tell_selection
from optimizers.algorithms.ga.state import GAState
from optimizers.common.base import Optimizer
from optimizers.common.eval_result import EvalResult

__all__ = ["GA", "GAParams"]


class GA(Optimizer):
    """The paper's GA (module docstring has the procedure step by step).

    Args:
        dim, lower, upper, seed: As for every Optimizer (dim 3 metric, 4 topological).
        **hyperparameters: The fields of `GAParams` (an unknown name raises TypeError).

    Attributes:
        params: The GAParams.
        state: The GAState (populations U, E, I and the phase's counters).
        generations: Records, one per completed generation (the first, g = 0,
            after the initialisation): dicts with keys generation, min, mean,
            max (fitness of U), best_x, best_J (best_x / max(best_x)),
            best_fitness, population (|U| actually held), evaluations and
            episodes (so far).
    """

    name = "ga"

    Params = GAParams

    def _init(self) -> GAState:
        self.phase = "init"
        return GAState()

    @property
    def G(self) -> int:
        """G, the number of generations (the paper's symbol)."""
        return self.params.generations

    @property
    def U_size(self) -> int:
        """|U|, the population size."""
        return self.params.population

    @property
    def terminates(self) -> bool:
        """The GA stops after G generations."""
        return True

    @property
    def generations(self) -> list[dict[str, Any]]:
        """The records of U per completed generation (class docstring)."""
        return self.state.generations

    @property
    def population(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """The current U as (genes (m, d), fitness (m,))."""
        return self.state.population(self.dim)

    def _stop(self) -> dict[str, Any]:
        return dict(self.state.stopped)

    # ----------------------------------------------------------------- ask
    def _ask(self) -> npt.NDArray[np.float64]:
        p, s, rng, lo, hi = self.params, self.state, self.rng, self.lower, self.upper
        if self.phase == "init":  # (i) uniform grid draws
            X = grid_uniform(rng, lo, hi, p.resolution, (p.init_batch, self.dim))
            s.meta = {}
        elif self.phase == "crossover":  # (c) one-locus swaps of pairs a != b of U
            X = np.array([child for _ in range(p.crossover_pairs)
                          for child in crossover(rng, *self._pick_pair())[:2]])  # fmt: skip
        elif self.phase == "local":  # (m) J_k <- J_k +- delta of a member of I
            X = np.array([local_mutation(rng, self._pick_I(), lo, hi, p.local_step,
                                         p.resolution)[0] for _ in range(p.n_local)])  # fmt: skip
        elif self.phase == "global":  # (m) J_k <- a uniform grid draw
            X = np.array([global_mutation(rng, self._pick_I(), lo, hi, p.resolution)[0]
                          for _ in range(p.n_global)])  # fmt: skip
        elif self.phase == "select":  # (s) the elite and roulette picks, re-evaluated
            X = ask_selection(s, rng, self.U_size, self.generation > self.G / 2,
                              p.scaling_multiple)  # fmt: skip
        else:  # pragma: no cover - ask() refuses after stop
            raise RuntimeError(f"GA has no ask in phase {self.phase!r}")
        return quantize(X, lo, hi, p.resolution)

    def _pick_pair(self) -> tuple[list[float], list[float]]:
        """Parents a != b of U; b has other genes than a whenever U allows it."""
        U = self.state.U
        a = int(self.rng.integers(len(U)))
        others = [i for i in range(len(U)) if i != a and U[i][0] != U[a][0]]
        others = others or [i for i in range(len(U)) if i != a]
        return U[a][0], U[int(others[int(self.rng.integers(len(others)))])][0]

    def _pick_I(self) -> list[float]:
        """A uniform member c of I to mutate."""
        return self.state.I[int(self.rng.integers(len(self.state.I)))][0]

    # ---------------------------------------------------------------- tell
    def _tell(self, candidates: npt.NDArray[np.float64], results: list[EvalResult]) -> None:
        p, s = self.params, self.state
        members = [(x.tolist(), r.fitness) for x, r in zip(candidates, results, strict=True)]
        ok = [m for m, r in zip(members, results, strict=True) if r.feasible]
        s.round += 1
        if self.phase == "init":  # feasible draws with fitness <= gamma_max0 join U
            for m in ok:
                fits = m[1] <= p.gamma_max0 and len(s.U) < self.U_size
                (s.U if fits else s.extra).append(m)
            if len(s.U) >= self.U_size or s.round >= p.init_rounds:
                self._finish_init()
        elif self.phase == "crossover":  # feasible children join E
            s.E += ok[: p.n_crossover - len(s.E)]
            if len(s.E) >= p.n_crossover or s.round >= p.max_rounds:
                self._start_mutation()
        elif self.phase in ("local", "global"):  # feasible mutants join I
            target = p.n_local if self.phase == "local" else p.n_global
            new = ok[: target - s.collected]
            s.I += new
            s.collected += len(new)
            if s.collected >= target or s.round >= p.max_rounds:
                self._next_mutation_phase()
        elif self.phase == "select":
            feasible = [r.feasible for r in results]
            if tell_selection(s, members, feasible, self.U_size, p.max_rounds):
                self._finish_generation()
        else:  # pragma: no cover
            raise RuntimeError(f"GA has no tell in phase {self.phase!r}")

    # ---------------------------------------------------------- transitions
    def _set_phase(self, phase: str) -> None:
        self.phase = phase
        self.state.round = self.state.collected = 0
        self.state.meta = {}

    def _finish_init(self) -> None:
        s = self.state
        # Fallback: feasible draws above gamma_max0, lowest fitness first.
        for m in sorted(s.extra, key=lambda m: m[1])[: max(0, self.U_size - len(s.U))]:
            s.U.append(m)
        if len(s.U) < 2:
            s.stopped = {"init_failed": f"{len(s.U)} feasible initial candidate(s) in "
                         f"{s.round} rounds of {self.params.init_batch}"}  # fmt: skip
            self.phase = "done"
            return
        s.extra = []
        self._record()
        self.generation = 1
        self._start_generation()

    def _start_generation(self) -> None:
        self.state.E = []
        if self.params.n_crossover > 0:
            self._set_phase("crossover")
        else:
            self._start_mutation()

    def _start_mutation(self) -> None:
        s = self.state
        s.I = [(list(x), f) for x, f in s.U] + [(list(x), f) for x, f in s.E]
        self._set_phase("local")
        if self.params.n_local == 0:
            self._next_mutation_phase()

    def _next_mutation_phase(self) -> None:
        if self.phase == "local":
            self._set_phase("global")
            if self.params.n_global > 0:
                return
        s = self.state
        self._set_phase("select")
        s.next_U, s.wheel = [], [True] * len(s.I)
        s.elite = int(np.argmax([f for _, f in s.I]))

    def _finish_generation(self) -> None:
        s, g = self.state, self.generation
        if len(s.next_U) < 2:
            s.stopped, self.phase = {"population_extinct": g}, "done"
            return
        s.U, s.next_U, s.I, s.E, s.wheel = s.next_U, [], [], [], []
        self._record()
        if g >= self.G:
            s.stopped, self.phase = {"generations": self.G}, "done"
            return
        self.generation = g + 1
        self._start_generation()

    def _record(self) -> None:
        X, f = self.population
        b = int(np.argmax(f))
        self.state.generations.append({
            "generation": self.generation,
            "min": float(f.min()), "mean": float(f.mean()), "max": float(f.max()),
            "best_x": X[b].tolist(), "best_J": (X[b] / X[b].max()).tolist(),
            "best_fitness": float(f[b]), "population": len(self.state.U),
            "evaluations": self.evaluations, "episodes": self.episodes,
        })  # fmt: skip
