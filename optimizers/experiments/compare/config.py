"""The settings of a comparison (CompareConfig), its entries and its checks."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "DEFAULT_OPTIMIZERS",
    "DEFAULT_THRESHOLD",
    "FIXED_KEYS",
    "POLICY_OPTIMIZERS",
    "RANDOM_BATCH",
    "CompareConfig",
    "CompareError",
    "parse_entries",
    "parse_hyperparameters",
    "run_path",
    "split_entry",
]


DEFAULT_OPTIMIZERS: tuple[str, ...] = ("ga", "cmaes", "sa", "random", "ppo")


DEFAULT_THRESHOLD = 0.75
#: Random search's batch in the comparison (smaller than its own default, 16, so that
#: the trimmed last batch is a small share of a small budget).


RANDOM_BATCH = 4


POLICY_OPTIMIZERS: frozenset[str] = frozenset({"ppo", "sac", "ppo-shared"})
#: compare.json keys that a re-run must not change.


FIXED_KEYS: tuple[str, ...] = (
    "env_id",
    "budget_episodes",
    "trials",
    "heldout_trials",
    "env_kwargs",
    "threshold",
)


class CompareError(ValueError):
    """Bad input or an inconsistent comparison directory (exit code 2)."""


@dataclass(frozen=True)
class CompareConfig:
    """The settings of one comparison.

    Attributes:
        optimizers: Entries "NAME" or "LABEL:NAME" (NAME a registry name), in the
            order of the tables and the plot.
        seeds: Run seeds (the same for every optimiser).
        env_id: Gymnasium id.
        budget_episodes: Episodes per run (>= 1).
        trials: Trials per evaluation.
        heldout_trials: Held-out trials of each run's recommendation.
        hyperparameters: Per-entry hyperparameters given by the user
            (label -> {key: value}); budget-aware defaults are added per run.
        env_kwargs: Env / model parameter overrides, as for `flock-opt optimize`.
        threshold: The gamma of "episodes to the first feasible gamma >= threshold".
    """

    optimizers: tuple[str, ...]
    seeds: tuple[int, ...]
    env_id: str
    budget_episodes: int
    trials: int = 8
    heldout_trials: int = 64
    hyperparameters: dict[str, dict[str, Any]] | None = None
    env_kwargs: dict[str, Any] | None = None
    threshold: float = DEFAULT_THRESHOLD

    @property
    def labels(self) -> tuple[str, ...]:
        """The entries' labels (the registry name where no label is given)."""
        return tuple(split_entry(e)[0] for e in self.optimizers)

    def registry_name(self, label: str) -> str:
        """The registry name of the entry with this label."""
        for e in self.optimizers:
            lab, name = split_entry(e)
            if lab == label:
                return name
        raise KeyError(label)

    def run_hyperparameters(self, label: str) -> dict[str, Any]:
        """The hyperparameters of an entry's runs (user's plus the budget-aware ones).

        Args:
            label: The entry's label.

        Returns:
            {key: value} passed as `--hp key=value`.
        """
        from optimizers.runs.budget import budget_hyperparameters

        name = self.registry_name(label)
        hp = dict((self.hyperparameters or {}).get(label, {}))
        if name == "random" and "batch_size" not in hp:
            hp["batch_size"] = RANDOM_BATCH
        return budget_hyperparameters(name, hp, self.budget_episodes, self.trials)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (compare.json)."""
        return {
            "optimizers": list(self.optimizers),
            "seeds": list(self.seeds),
            "env_id": self.env_id,
            "budget_episodes": self.budget_episodes,
            "trials": self.trials,
            "heldout_trials": self.heldout_trials,
            "hyperparameters": {lab: self.run_hyperparameters(lab) for lab in self.labels},
            "env_kwargs": dict(self.env_kwargs or {}),
            "threshold": self.threshold,
        }


def split_entry(entry: str) -> tuple[str, str]:
    """Split an --optimizers entry: LABEL:NAME -> (LABEL, NAME), NAME -> (NAME, NAME)."""
    label, sep, name = entry.partition(":")
    return (label.strip(), name.strip()) if sep else (entry.strip(), entry.strip())


def run_path(out: Path, label: str, seed: int) -> Path:
    """The run directory of (entry label, seed) inside the comparison directory."""
    return out / "runs" / label / f"seed{seed}"


def parse_hyperparameters(items: Sequence[str] | None) -> dict[str, dict[str, Any]]:
    """Parse ["LABEL.KEY=VALUE", ...] into {label: {key: value}} (VALUE as JSON if it parses)."""
    out: dict[str, dict[str, Any]] = {}
    for item in items or ():
        head, sep, text = item.partition("=")
        name, dot, key = head.strip().rpartition(".")
        if not sep or not dot or not name or not key.isidentifier():
            raise CompareError(f"--hp must look like NAME.KEY=VALUE (e.g. ga.population=6), "
                               f"got {item!r}")  # fmt: skip
        try:
            value: Any = json.loads(text)
        except json.JSONDecodeError:
            value = text
        out.setdefault(name, {})[key] = value
    return out


def parse_entries(text: str) -> tuple[str, ...]:
    """Split the comma-separated --optimizers value into entries."""
    return tuple(n.strip() for n in text.split(",") if n.strip())


def _check_config(cfg: CompareConfig) -> None:
    if not cfg.optimizers:
        raise CompareError("--optimizers must name at least one optimiser")
    labels = cfg.labels
    if len(set(labels)) != len(labels):
        raise CompareError(f"--optimizers lists a label twice: {','.join(cfg.optimizers)}")
    bad_label = [
        lab for lab in labels if not lab or not all(c.isalnum() or c in "-_." for c in lab)
    ]
    if bad_label:
        raise CompareError(f"labels may hold letters, digits, '-', '_' and '.', got {bad_label}")
    from optimizers.common.registry import available

    known = available()
    unknown = [split_entry(e)[1] for e in cfg.optimizers if split_entry(e)[1] not in known]
    if unknown:
        raise CompareError(f"unknown optimizer(s) {unknown}; choose from {', '.join(known)}")
    if not cfg.seeds or any(s < 0 for s in cfg.seeds):
        raise CompareError(f"seeds must be non-negative integers, got {list(cfg.seeds)}")
    for name, v, minimum in (
        ("--budget-episodes", cfg.budget_episodes, 1),
        ("--trials", cfg.trials, 1),
        ("--heldout-trials", cfg.heldout_trials, 1),
    ):
        _check_int(name, v, minimum)
    if not (math.isfinite(cfg.threshold) and 0 < cfg.threshold <= 1):
        raise CompareError(f"--threshold must be in (0, 1], got {cfg.threshold}")
    bad = sorted(set(cfg.hyperparameters or {}) - set(labels))
    if bad:
        raise CompareError(f"--hp names optimiser label(s) {bad} not in --optimizers")
    from optimizers.evaluation.objective import env_settings

    try:
        env_settings(cfg.env_id, **(cfg.env_kwargs or {}))
    except (TypeError, ValueError) as exc:
        raise CompareError(str(exc)) from exc


def _check_int(name: str, value: Any, minimum: int) -> None:
    from optimizers.common.validation import check_int

    try:
        check_int(name, value, minimum)
    except ValueError as exc:
        raise CompareError(str(exc)) from None
