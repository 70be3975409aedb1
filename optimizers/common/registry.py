"""Optimiser names -> classes, and `make_optimizer`.

Built in: the ask/tell optimisers "ga", "cmaes", "sa", "random" and the
policy searches (optimizers.rl.PolicySearch) "ppo", "sac", "ppo-shared",
these as lazy "module:Class" strings imported on first use, so that the
optional dependencies (stable-baselines3, torch) load only when asked for.
Others are added with `register(name, cls)`. Looking a name up never changes
the registry.
"""

from __future__ import annotations

import importlib
from typing import Any

from optimizers.algorithms.cmaes import CMAES
from optimizers.algorithms.ga import GA
from optimizers.algorithms.random_search import RandomSearch
from optimizers.algorithms.sa import SimulatedAnnealing
from optimizers.common.base import GENE_LOWER, GENE_UPPER, Bounds, Optimizer
from optimizers.rl.protocol import PolicySearch

__all__ = [
    "REGISTRY",
    "available",
    "get_optimizer_class",
    "make_optimizer",
    "optimizer_from_state_dict",
    "register",
]

#: An ask/tell Optimizer subclass or a PolicySearch class.
Searcher = type[Optimizer] | type[PolicySearch]

#: name -> Optimizer subclass or PolicySearch class, or a lazy "module:Class" string.
REGISTRY: dict[str, Searcher | str] = {
    "ga": GA,
    "cmaes": CMAES,
    "sa": SimulatedAnnealing,
    "random": RandomSearch,
    # stable-baselines3 policies: imported on first use (the `rl` extra).
    "ppo": "optimizers.rl.ppo:PPOOptimizer",
    "sac": "optimizers.rl.sac:SACOptimizer",
    "ppo-shared": "optimizers.rl.ppo_shared:SharedPolicyPPO",
}


def _is_searcher(cls: Any) -> bool:
    """An Optimizer subclass, or a class with PolicySearch's `train` and `recommend`."""
    if not isinstance(cls, type):
        return False
    return issubclass(cls, Optimizer) or (hasattr(cls, "train") and hasattr(cls, "recommend"))


def register(name: str, cls: Searcher | str) -> None:
    """Add an optimiser under `name`.

    Args:
        name: Registry name (non-empty).
        cls: An Optimizer subclass or PolicySearch class, or "module:Class" to
            import lazily.

    Raises:
        ValueError: If the name is empty, already taken by another class, or
            `cls` is none of those.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"optimizer name must be a non-empty string, got {name!r}")
    if isinstance(cls, str):
        if cls.count(":") != 1 or not all(cls.split(":")):
            raise ValueError(f"lazy optimizer path must look like 'module:Class', got {cls!r}")
    elif not _is_searcher(cls):
        raise ValueError(f"{cls!r} is neither an Optimizer subclass nor a PolicySearch")
    old = REGISTRY.get(name)
    if old is not None and old != cls:
        raise ValueError(f"optimizer name {name!r} is already registered to {old!r}")
    REGISTRY[name] = cls


def available() -> tuple[str, ...]:
    """Registered names, sorted."""
    return tuple(sorted(REGISTRY))


def get_optimizer_class(name: str) -> Any:
    """The class registered under `name` (importing a lazy entry; REGISTRY is unchanged).

    Raises:
        ValueError: For an unknown name (the message lists the known ones).
    """
    entry = REGISTRY.get(name)
    if entry is None:
        raise ValueError(f"unknown optimizer {name!r}; choose from {', '.join(available())}")
    if isinstance(entry, str):
        module, _, attr = entry.partition(":")
        cls = getattr(importlib.import_module(module), attr)
        if not _is_searcher(cls):
            raise ValueError(f"{entry!r} is neither an Optimizer subclass nor a PolicySearch")
        return cls
    return entry


def make_optimizer(
    name: str,
    dim: int,
    lower: Bounds = GENE_LOWER,
    upper: Bounds = GENE_UPPER,
    seed: int = 0,
    **hyperparameters: Any,
) -> Any:
    """Build the optimiser `name` (an Optimizer, or a PolicySearch for the RL names).

    Args:
        name: Registry name.
        dim: Number of genes.
        lower: Lower bounds, default 0.001.
        upper: Upper bounds, default 0.999.
        seed: The optimiser's seed.
        **hyperparameters: Passed to the class; an unknown one -> TypeError.

    Returns:
        The optimiser.

    Raises:
        ValueError: Unknown name or bad value; TypeError: unknown hyperparameter.
    """
    return get_optimizer_class(name)(dim, lower, upper, seed, **hyperparameters)


def optimizer_from_state_dict(state: dict[str, Any]) -> Optimizer:
    """Re-create an optimiser from `state_dict()` output (its "name" picks the class)."""
    return get_optimizer_class(state["name"]).from_state_dict(state)
