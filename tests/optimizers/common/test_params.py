"""The params base: JSON conversion (plain) and frozen, checked fields."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from optimizers.common.params import Params, plain
from optimizers.common.validation import check_positive_int


@dataclasses.dataclass(frozen=True)
class Toy(Params):
    n: int = 2
    pair: tuple[float, float] = (0.1, 0.2)

    def __post_init__(self) -> None:
        self._set("n", check_positive_int("n", self.n))


def test_to_json_is_plain_and_in_field_order() -> None:
    d = Toy(n=np.int64(3)).to_json()
    assert list(d) == ["n", "pair"] and d == {"n": 3, "pair": [0.1, 0.2]}
    assert type(d["n"]) is int
    json.dumps(d)


def test_frozen_unknown_and_bad_values() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        Toy().n = 5  # type: ignore[misc]
    with pytest.raises(TypeError):
        Toy(m=1)  # type: ignore[call-arg]
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        Toy(n=0)


def test_plain_converts_numpy_and_nested_values() -> None:
    value = {"a": np.arange(3), "b": (np.float64(0.5), [np.bool_(True)]), 3: None, "c": object}
    out = plain(value)
    assert out["a"] == [0, 1, 2] and out["b"] == [0.5, [True]] and out["3"] is None
    assert isinstance(out["c"], str)
