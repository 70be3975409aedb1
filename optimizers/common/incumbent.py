"""The incumbent of a run: the best feasible candidate told, and the least violating one.

Every optimiser of the suite recommends the incumbent (`Optimizer.recommend`):
the best feasible candidate by the fitness of its evaluation; when nothing
feasible was told, the candidate with the fewest violated trials (then the
highest fitness).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.common.eval_result import EvalResult

__all__ = ["Incumbent"]


@dataclass
class Incumbent:
    """Best-so-far candidates of a run.

    Attributes:
        x: (d,) best feasible candidate told, or None.
        result: Its EvalResult, or None.
        any_x: (d,) best candidate of all, feasible or not: fewest violated
            trials, then highest fitness (the fallback recommendation).
        any_result: Its EvalResult, or None.
    """

    x: npt.NDArray[np.float64] | None = None
    result: EvalResult | None = None
    any_x: npt.NDArray[np.float64] | None = None
    any_result: EvalResult | None = None

    def update(self, x: npt.NDArray[np.float64], r: EvalResult) -> None:
        """See one told candidate x (d,) and its result (a strictly better one replaces)."""
        if r.feasible and (self.result is None or r.fitness > self.result.fitness):
            self.x, self.result = x.copy(), r
        if self.any_result is None or (-r.violations, r.fitness) > (
            -self.any_result.violations,
            self.any_result.fitness,
        ):
            self.any_x, self.any_result = x.copy(), r

    def best(self) -> npt.NDArray[np.float64] | None:
        """(d,) copy of the feasible incumbent, else the least violating candidate, else None."""
        for x in (self.x, self.any_x):
            if x is not None:
                return x.copy()
        return None

    def to_dict(self) -> dict[str, Any]:
        """The four entries of `Optimizer.state_dict()` (keys best_x, ..., best_any_result)."""
        return {
            "best_x": _list(self.x),
            "best_result": None if self.result is None else self.result.to_dict(),
            "best_any_x": _list(self.any_x),
            "best_any_result": None if self.any_result is None else self.any_result.to_dict(),
        }

    @classmethod
    def from_dict(cls, state: dict[str, Any]) -> Incumbent:
        """Inverse of `to_dict` (reads the four keys of a whole state dict)."""
        return cls(
            x=_array(state["best_x"]),
            result=_result(state["best_result"]),
            any_x=_array(state["best_any_x"]),
            any_result=_result(state["best_any_result"]),
        )


def _list(x: npt.NDArray[np.float64] | None) -> list[float] | None:
    return None if x is None else x.tolist()


def _array(value: Any) -> npt.NDArray[np.float64] | None:
    return None if value is None else np.asarray(value, dtype=np.float64)


def _result(value: Any) -> EvalResult | None:
    return None if value is None else EvalResult.from_dict(value)
