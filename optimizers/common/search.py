"""What every optimiser and policy search is built with: the box, the seed, the hyperparameters.

`BoxSearch(dim, lower, upper, seed, **hyperparameters)` checks the box and the
seed once (`optimizers.common.bounds.check_box`) and builds the class's frozen
`Params` dataclass from the hyperparameters, so an unknown name raises
TypeError and a bad value ValueError. The ask/tell `Optimizer` and the SB3
policy searches both start from it.
"""

from __future__ import annotations

import copy
from typing import Any, ClassVar

from optimizers.common.bounds import GENE_LOWER, GENE_UPPER, Bounds, check_box
from optimizers.common.params import Params as ParamsBase

__all__ = ["BoxSearch"]


class BoxSearch:
    """The search box, the seed and the validated hyperparameters of a search.

    Args:
        dim: Number of genes d >= 1 (3: the metric model's K).
        lower: Lower bounds, scalar or (d,); default 0.001 (SPEC section 8).
        upper: Upper bounds, scalar or (d,); default 0.999; lower < upper.
        seed: Non-negative integer seed of the search's own randomness.
        **hyperparameters: The fields of the class's `Params`; none when it
            has no Params (TypeError otherwise).

    Attributes:
        Params: The class's frozen hyperparameter dataclass, or None.
        params: Its instance (None without Params).
        dim, lower, upper, seed: As given; lower/upper as (d,) float64 arrays.
    """

    Params: ClassVar[type[ParamsBase] | None] = None

    def __init__(
        self,
        dim: int = 3,
        lower: Bounds = GENE_LOWER,
        upper: Bounds = GENE_UPPER,
        seed: int = 0,
        **hyperparameters: Any,
    ) -> None:
        self.dim, self.lower, self.upper, self.seed = check_box(dim, lower, upper, seed)
        self.params: Any = None
        self._hyperparameters: dict[str, Any] = {}
        if self.Params is not None:
            self.params = self.Params(**hyperparameters)
            self._hyperparameters = self.params.to_json()
        elif hyperparameters:
            raise TypeError(
                f"{type(self).__name__} takes no hyperparameters, got {sorted(hyperparameters)}"
            )

    @property
    def hyperparameters(self) -> dict[str, Any]:
        """The hyperparameters as given to the constructor, defaults resolved (JSON-able)."""
        return copy.deepcopy(self._hyperparameters)
