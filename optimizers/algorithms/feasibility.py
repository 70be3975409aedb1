"""Deb's feasibility rules as finite losses for a minimiser that knows no constraints.

A minimiser (pycma) is told, for each candidate of a batch, the loss

    loss_i = -fitness_i              if i is feasible,
    loss_i = W + 1 + v_i             otherwise,

where W = max(loss of the feasible candidates of the batch) (0 if none) and
v_i is the number of violated trials (collided or broke up). These are Deb's
feasibility rules (Deb 2000): every infeasible candidate ranks below every
feasible one, and among infeasible ones only the violation counts, fewer
ranking higher; their fitness does not. (An earlier version broke ties
between equal violations by fitness. On the flock that drove CMA-ES into the
collision regime: with every trial colliding, a higher gamma came with less
separation, J3 went to 0 and no feasible candidate was ever found. With
equal losses pycma sees a flat batch and widens its step instead.) The loss
is always finite: pycma would silently replace NaN by the median.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from optimizers.common.eval_result import EvalResult

__all__ = ["penalized_losses"]


def penalized_losses(results: list[EvalResult]) -> npt.NDArray[np.float64]:
    """The losses told to pycma: Deb's feasibility rules (module docstring).

    Args:
        results: n EvalResults of one batch.

    Returns:
        (n,) finite float64 losses (lower is better).
    """
    feas = [-r.fitness for r in results if r.feasible]
    worst = max(feas) if feas else 0.0
    out = np.empty(len(results))
    for i, r in enumerate(results):
        out[i] = -r.fitness if r.feasible else worst + 1.0 + r.violations
    return out
