"""`EvalResult`: the outcome of evaluating one candidate J on a set of trials.

The suite MAXIMISES the fitness, the mean anisotropy gamma(1) over the trials of
one candidate (SPEC section 8). The budget currency is the simulated episode:
one flock observation of 1600 frames; a candidate evaluated on 8 trials costs 8.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.evaluation.stats import ISOTROPIC, dropped_as_isotropic

__all__ = ["EvalResult"]


@dataclass(frozen=True)
class EvalResult:
    """The outcome of evaluating one candidate J on a set of trials.

    Attributes:
        fitness: Mean over trials of gamma(1) (dimensionless, in [0, 1] for the
            flock). Always finite; ValueError otherwise.
        feasible: True iff no trial collided or broke up (SPEC section 8).
        gammas: Per-trial gamma(1), length = number of trials. A trial whose
            samples were all dropped may hold NaN here; `fitness` never does.
        collided: Per-trial collision flags, same length as `gammas`.
        broke_up: Per-trial breaking-up flags, same length as `gammas`.
        seeds: Per-trial seeds, same length as `gammas`.
        episodes: Simulated episodes this evaluation cost (normally the number
            of trials).
    """

    fitness: float
    feasible: bool
    gammas: tuple[float, ...] = ()
    collided: tuple[bool, ...] = ()
    broke_up: tuple[bool, ...] = ()
    seeds: tuple[int, ...] = ()
    episodes: int = 0

    def __post_init__(self) -> None:
        # Normalise to plain Python types so results pickle, compare and
        # serialise the same whichever backend produced them.
        object.__setattr__(self, "fitness", float(self.fitness))
        object.__setattr__(self, "feasible", bool(self.feasible))
        object.__setattr__(self, "gammas", tuple(float(g) for g in self.gammas))
        object.__setattr__(self, "collided", tuple(bool(c) for c in self.collided))
        object.__setattr__(self, "broke_up", tuple(bool(b) for b in self.broke_up))
        object.__setattr__(self, "seeds", tuple(int(s) for s in self.seeds))
        object.__setattr__(self, "episodes", int(self.episodes))
        if not math.isfinite(self.fitness):
            raise ValueError(f"EvalResult.fitness must be finite, got {self.fitness!r}")
        n = len(self.gammas)
        for name in ("collided", "broke_up", "seeds"):
            if len(getattr(self, name)) != n:
                raise ValueError(
                    f"EvalResult.{name} has length {len(getattr(self, name))}, "
                    f"but gammas has length {n}"
                )
        if self.episodes < 0:
            raise ValueError(f"EvalResult.episodes must be >= 0, got {self.episodes}")
        if n and self.feasible != (not any(self.collided) and not any(self.broke_up)):
            raise ValueError("EvalResult.feasible must be True iff no trial collided or broke up")

    @property
    def trials(self) -> int:
        """Number of trials (length of `gammas`)."""
        return len(self.gammas)

    @property
    def violations(self) -> int:
        """Number of trials that collided or broke up (0 iff feasible, when trials are given)."""
        if not self.gammas:
            return 0 if self.feasible else 1
        return sum(c or b for c, b in zip(self.collided, self.broke_up, strict=True))

    @classmethod
    def from_trials(
        cls,
        gammas: Sequence[float] | npt.ArrayLike,
        collided: Sequence[bool] | npt.ArrayLike,
        broke_up: Sequence[bool] | npt.ArrayLike,
        seeds: Sequence[int] | npt.ArrayLike,
        episodes: int | None = None,
    ) -> EvalResult:
        """Build a result from per-trial values (the objective's usual path).

        fitness = mean over trials of gamma, a trial with every sample dropped
        (gamma NaN) counted as 1/3, the isotropic value, as `FlockObjective`
        does; so fitness is never NaN.
        feasible = no trial collided or broke up. episodes defaults to the
        number of trials.

        Args:
            gammas: (trials,) per-trial gamma(1).
            collided: (trials,) bool.
            broke_up: (trials,) bool.
            seeds: (trials,) int.
            episodes: simulated episodes spent; None -> number of trials.

        Returns:
            The EvalResult.
        """
        g = np.asarray(gammas, dtype=np.float64).reshape(-1)
        c = np.asarray(collided, dtype=bool).reshape(-1)
        b = np.asarray(broke_up, dtype=bool).reshape(-1)
        s = [int(v) for v in np.asarray(seeds).reshape(-1)]
        fitness = float(dropped_as_isotropic(g).mean()) if g.size else ISOTROPIC
        return cls(
            fitness=fitness,
            feasible=not bool(c.any() or b.any()),
            gammas=tuple(g.tolist()),
            collided=tuple(c.tolist()),
            broke_up=tuple(b.tolist()),
            seeds=tuple(s),
            episodes=len(g) if episodes is None else episodes,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dict (NaN gammas become None)."""
        return {
            "fitness": self.fitness,
            "feasible": self.feasible,
            "gammas": [g if math.isfinite(g) else None for g in self.gammas],
            "collided": list(self.collided),
            "broke_up": list(self.broke_up),
            "seeds": list(self.seeds),
            "episodes": self.episodes,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EvalResult:
        """Inverse of `to_dict`."""
        return cls(
            fitness=d["fitness"],
            feasible=d["feasible"],
            gammas=tuple(math.nan if g is None else g for g in d["gammas"]),
            collided=tuple(d["collided"]),
            broke_up=tuple(d["broke_up"]),
            seeds=tuple(d["seeds"]),
            episodes=d["episodes"],
        )
