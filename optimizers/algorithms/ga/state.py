"""The GA's state: the populations of Appendix A and where the phase machine stands."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["GAState", "Member"]

# A member of a population: (genes as a list, fitness). Lists keep the whole
# state JSON-serialisable.
Member = tuple[list[float], float]


def _members(v: list[Any]) -> list[Member]:
    return [([float(g) for g in x], float(f)) for x, f in v]


@dataclass
class GAState:
    """Everything the GA's tell changes (the optimiser's `phase` and `generation` aside).

    Attributes:
        U: The population (|U| members once initialised).
        E: Crossover children of this generation.
        I: I = U + E + the feasible mutants (selection draws from it).
        extra: Feasible initial draws above gamma_max0 (the initialisation's fallback).
        round: Asks done in the current phase.
        collected: Feasible results collected in the current mutation phase.
        next_U: Members selected for the next U so far.
        wheel: Members of I still on the roulette wheel.
        elite: Index in I of the elite still to re-evaluate, or None.
        meta: What the pending selection ask holds ({"elite", "picks"}).
        stopped: Why the GA stopped ({} while it runs).
        generations: The records of U, one per completed generation.
    """

    U: list[Member] = field(default_factory=list)
    E: list[Member] = field(default_factory=list)
    I: list[Member] = field(default_factory=list)  # noqa: E741 (the paper's name)
    extra: list[Member] = field(default_factory=list)
    round: int = 0
    collected: int = 0
    next_U: list[Member] = field(default_factory=list)
    wheel: list[bool] = field(default_factory=list)
    elite: int | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    stopped: dict[str, Any] = field(default_factory=dict)
    generations: list[dict[str, Any]] = field(default_factory=list)

    def population(self, dim: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """U as (genes (m, dim), fitness (m,))."""
        if not self.U:
            return np.empty((0, dim)), np.empty(0)
        return (
            np.array([x for x, _ in self.U], dtype=np.float64),
            np.array([f for _, f in self.U], dtype=np.float64),
        )

    def to_dict(self) -> dict[str, Any]:
        """The GA's part of the state dict (keys as in every earlier version)."""
        return {
            "generations": self.generations,
            "U": self.U,
            "E": self.E,
            "I": self.I,
            "extra": self.extra,
            "round": self.round,
            "collected": self.collected,
            "next_U": self.next_U,
            "wheel": self.wheel,
            "elite": self.elite,
            "meta": self.meta,
            "stopped": self.stopped,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GAState:
        """Inverse of `to_dict`."""
        return cls(
            U=_members(d["U"]),
            E=_members(d["E"]),
            I=_members(d["I"]),
            extra=_members(d["extra"]),
            round=int(d["round"]),
            collected=int(d["collected"]),
            next_U=_members(d["next_U"]),
            wheel=[bool(w) for w in d["wheel"]],
            elite=None if d["elite"] is None else int(d["elite"]),
            meta=dict(d["meta"]),
            stopped=dict(d["stopped"]),
            generations=list(d["generations"]),
        )
