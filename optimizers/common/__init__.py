"""What every layer of the optimiser side shares.

- eval_result: EvalResult, the outcome of one candidate's evaluation;
- types: Objective (the protocol), Evaluation (a history row), Result (of `optimize`);
- bounds: the gene box (defaults, checks); incumbent: the best candidates told;
- base: the ask/tell Optimizer base class (bookkeeping written once);
- params: the base of the algorithms' frozen parameter dataclasses, JSON conversion;
- registry: optimiser names -> classes, make_optimizer;
- seeds: every trial-seed stream (SeedSequence);
- validation: argument validators with one wording;
- testing: cheap analytic objectives for tests and examples.
"""
