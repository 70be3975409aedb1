"""The paper's genetic algorithm (Appendix A).

- params: GAParams (the paper's defaults and the decisions where SPEC is silent);
- state: GAState (the populations U, E, I and the phase's counters);
- operators: quantisation, crossover, local / global mutation, scaling, roulette;
- selection: step (s), the elite and the roulette picks, re-evaluated;
- ga: the GA, ask/tell per step of the appendix.
"""

from optimizers.algorithms.ga.ga import GA
from optimizers.algorithms.ga.params import GAParams

__all__ = ["GA", "GAParams"]
