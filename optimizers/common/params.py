"""What the algorithms' parameter and state dataclasses share: JSON conversion, checked fields.

An algorithm (evosax's shape) is a frozen params dataclass (its hyperparameters,
validated once in `__post_init__`), a state dataclass (everything `tell`
changes) and `ask`/`tell`. `Params.to_json()` is what result.json records as
the hyperparameters; a state's `to_dict()` is the algorithm part of
`Optimizer.state_dict()`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

__all__ = ["Params", "plain"]


def plain(value: Any) -> Any:
    """A JSON-serialisable copy: arrays and tuples as lists, numpy scalars as Python ones.

    Dicts and lists are copied recursively; anything else that is not a plain
    number, string, bool or None (e.g. a pycma stop message object) becomes its str().
    """
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, int | float | str | bool) or value is None:
        return value
    return str(value)


@dataclasses.dataclass(frozen=True)
class Params:
    """Base of the algorithms' frozen hyperparameter dataclasses.

    Subclasses declare the fields with the defaults and check (and normalise)
    them in `__post_init__` with `_set`; an unknown keyword raises TypeError
    (the dataclass constructor), a bad value ValueError.
    """

    def _set(self, name: str, value: Any) -> None:
        """Replace a field's value during `__post_init__` (the dataclass is frozen)."""
        object.__setattr__(self, name, value)

    def to_json(self) -> dict[str, Any]:
        """The hyperparameters as result.json records them (field order, defaults resolved)."""
        return {f.name: plain(getattr(self, f.name)) for f in dataclasses.fields(self)}
