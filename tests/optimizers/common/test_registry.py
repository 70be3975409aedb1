"""The registry: names -> classes, lazy "module:Class" entries, refusals."""

from __future__ import annotations

import pytest

from optimizers import REGISTRY, available, make_optimizer, register

NAMES = ["ga", "cmaes", "sa", "random"]


def test_registry_register_and_lazy_entries() -> None:
    assert set(NAMES) <= set(available())
    with pytest.raises(ValueError, match="already registered"):
        register("ga", "optimizers.algorithms.sa:SimulatedAnnealing")
    with pytest.raises(ValueError, match="module:Class"):
        register("x", "no_colon")
    with pytest.raises(ValueError, match="Optimizer subclass"):
        register("x", int)  # type: ignore[arg-type]
    try:
        register("lazy-sa", "optimizers.algorithms.sa:SimulatedAnnealing")
        opt = make_optimizer("lazy-sa", 3, n_chains=2)
        assert opt.name == "sa" and opt.params.n_chains == 2
    finally:
        REGISTRY.pop("lazy-sa", None)
