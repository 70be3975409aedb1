"""The ask/tell optimisers, one file (or folder) each, in evosax's shape.

Each is a frozen params dataclass (its hyperparameters), a state dataclass
(everything `tell` changes), `_init` (the initial state), `_ask` and `_tell`
over the bookkeeping of `optimizers.common.base.Optimizer`:

- ga/: the paper's genetic algorithm (params, state, operators, selection, ga);
- cmaes: CMA-ES, wrapping pycma; feasibility: Deb's rules as losses for it;
- sa: simulated annealing (parallel Metropolis chains);
- random_search: Sobol' / Latin-hypercube random search (the baseline).
"""
