"""The GA's hyperparameters (paper defaults; Appendix A; SPEC section 8).

Where SPEC is silent this implementation decides (all are hyperparameters):
- Bounded tries: every phase gives up after `max_rounds` asks (the
  initialisation after `init_rounds`) and goes on with what it collected.
  If the initialisation finds fewer than |U| feasible candidates with
  fitness <= gamma_max0, it fills U with the feasible ones above gamma_max0
  (lowest fitness first); with fewer than 2 feasible candidates in all, the
  GA stops with {"init_failed": ...}. A U smaller than |U| grows back to |U|
  at the next selection (the roulette fills |U| slots).
- Batches have a fixed size in every phase but selection; surplus feasible
  results of a round are discarded (they stay in the run's history).
- Selection evaluates each distinct candidate once per round (the elite
  and duplicate roulette picks share one evaluation: under common random
  numbers a second evaluation on the same seeds would be identical). Its
  first round asks the elite plus |U| - 1 picks; later rounds ask for the
  slots still empty. If the wheel runs empty or the rounds run out with fewer
  than 2 members, the GA stops with {"population_extinct": g}.
- Global mutants must be feasible too ("the same procedure", m5), so that
  every member of I has a fitness.
- The roulette uses max(fitness, 0) (gamma >= 0 anyway); an all-zero wheel
  is uniform.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from optimizers.common.params import Params
from optimizers.common.validation import check_float, check_positive_int

__all__ = ["GAParams"]


@dataclass(frozen=True)
class GAParams(Params):
    """The GA's hyperparameters (paper defaults; Appendix A), validated once.

    Attributes:
        generations: G (25).
        population: |U| (10).
        gamma_max0: Initial gamma-max (0.5): initial members have fitness <= it.
        n_crossover: |E| (1).
        n_local: |I_s| (2).
        n_global: |I_a| (1).
        local_step: (min, max) of the local mutation step delta ((0.001, 0.01)).
        resolution: Gene grid step (0.001).
        scaling_multiple: Goldberg's C_mult (2.0) for g > G/2.
        init_batch: Candidates per initialisation round (None: |U|).
        init_rounds: Initialisation rounds before falling back (20).
        crossover_pairs: Pairs per crossover round (None: ceil(|E| / 2)).
        max_rounds: Rounds per crossover / mutation / selection phase (20).
    """

    generations: int = 25
    population: int = 10
    gamma_max0: float = 0.5
    n_crossover: int = 1
    n_local: int = 2
    n_global: int = 1
    local_step: tuple[float, float] | list[float] = (0.001, 0.01)
    resolution: float = 0.001
    scaling_multiple: float = 2.0
    init_batch: int | None = None
    init_rounds: int = 20
    crossover_pairs: int | None = None
    max_rounds: int = 20

    def __post_init__(self) -> None:
        self._set("generations", check_positive_int("generations", self.generations))
        self._set("population", check_positive_int("population", self.population, 2))
        self._set("gamma_max0", check_float("gamma_max0", self.gamma_max0))
        for name in ("n_crossover", "n_local", "n_global"):
            self._set(name, check_positive_int(name, getattr(self, name), 0))
        self._set("resolution", check_float("resolution", self.resolution, 0.0, low_open=True))
        if len(self.local_step) != 2:
            raise ValueError(f"local_step must be (min, max), got {self.local_step!r}")
        s_lo = check_float("local_step[0]", self.local_step[0], 0.0)
        s_hi = check_float("local_step[1]", self.local_step[1], s_lo)
        if s_lo < self.resolution:
            raise ValueError(f"local_step[0]={s_lo} must be >= resolution={self.resolution}")
        self._set("local_step", (s_lo, s_hi))
        self._set(
            "scaling_multiple",
            check_float("scaling_multiple", self.scaling_multiple, 1.0, low_open=True),
        )
        batch = self.population if self.init_batch is None else self.init_batch
        self._set("init_batch", check_positive_int("init_batch", batch))
        self._set("init_rounds", check_positive_int("init_rounds", self.init_rounds))
        pairs = self.crossover_pairs
        pairs = max(1, math.ceil(self.n_crossover / 2)) if pairs is None else pairs
        self._set("crossover_pairs", check_positive_int("crossover_pairs", pairs))
        self._set("max_rounds", check_positive_int("max_rounds", self.max_rounds))
