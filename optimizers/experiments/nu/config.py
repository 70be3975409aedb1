"""The settings of a nu run (`NuConfig`), recorded in its config.json and checked on resume."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from optimizers.experiments.nu.sampler import SUPPORTS

__all__ = ["NuConfig"]


@dataclass(frozen=True)
class NuConfig:
    """Everything that fixes the simulations of a nu run (config.json).

    Attributes:
        env_id: Registered env id (a shared-weights env: "Flock-Metric-v0",
            "Flock-Topological-v0").
        samples: M, weight vectors.
        trials: T, trials per weight vector.
        seed: Root of the Sobol scrambling and of the trial seeds.
        support: "cube", "simplex" or "sphere" (optimizers.experiments.nu.sampler).
        block: Weight vectors per seed block (one batched simulation).
        env_kwargs: Env keyword overrides (e.g. {"reading": "collision-free"}).
    """

    env_id: str = "Flock-Metric-v0"
    samples: int = 256
    trials: int = 8
    seed: int = 0
    support: str = "cube"
    block: int = 32
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Check the values; name the wrong one."""
        for name, lo in (("samples", 1), ("trials", 1), ("seed", 0), ("block", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
                raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
        if self.support not in SUPPORTS:
            raise ValueError(f"support must be one of {', '.join(SUPPORTS)}, got {self.support!r}")

    @property
    def n_blocks(self) -> int:
        """Number of seed blocks."""
        return -(-self.samples // self.block)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> NuConfig:
        """Inverse of `to_dict`; unknown keys raise TypeError."""
        return cls(**d)
