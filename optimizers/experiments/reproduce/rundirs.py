"""The run directories of reproduce's optimiser runs: keyed by what a run depends on.

`ga.run_ga(..., runs_dir=DIR)` records one run in `DIR/<optimizer>-seed<S>-<hash>/`,
a run directory of optimizers.runs.rundir (config.json, history.csv replayed
by optimizers.runs.replay.CachedObjective, result.json). This module names
that directory: its key (`run_key`) is everything the run's numbers depend
on, and `<hash>` is the key's hash (`key_hash`), so a run with other settings
gets another directory and never reads a stale result back; config.json
stores the key and `recorded` checks it.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from optimizers.experiments.reproduce import common
from optimizers.runs.rundir import RunDir

__all__ = ["RUNS", "RUN_FORMAT", "key_hash", "recorded", "run_key", "run_path"]

#: The folder under a target's --out that holds its run directories (`<out>/runs/<FILE>/`).
RUNS = "runs"

#: Version of a run directory's key (`run_key`): bump it when `run_ga`
#: computes or records a run differently, so that no older result.json is reused.
RUN_FORMAT = 2


def run_key(
    env_id: str,
    objective: Any,
    settings: common.Settings,
    run_seed: int,
    optimizer: str,
    budget: int | None,
    hp: dict[str, Any],
) -> dict[str, Any]:
    """What one `run_ga` run depends on (JSON-ready): its run directory's key.

    The optimiser, its hyperparameters, seed and budget; the env, its kwargs and
    the model parameters they resolve to (so a changed code default is a
    changed key); the fitness border and trials; whether a search trial stops
    at its first event (`FlockObjective.stop_at_event`; RUN_FORMAT 2, whose
    history rows of infeasible candidates differ from format 1's); the held-out trials
    (`settings.side`, through which `--trials` reaches a run) and borders;
    `RUN_FORMAT`. Not in it: what changes no number (`--batch`, `--quiet`,
    `--out`, `--tag`, the command line, `--trials` beyond `settings.side`).
    """
    key = {
        "format": RUN_FORMAT,
        "optimizer": optimizer,
        "hyperparameters": hp,
        "seed": run_seed,
        "budget": budget,
        "env_id": env_id,
        "env_kwargs": objective.env_kwargs,
        "params": common.params_dict(objective.params),
        "fitness_border": objective.border,
        "trials": objective.trials,
        "stop_at_event": objective.stop_at_event,
        "heldout_trials": settings.side,
        "heldout_borders": list(settings.borders),
    }
    return dict(json.loads(common.dumps(key)))


def key_hash(key: dict[str, Any]) -> str:
    """The first 12 hex digits of the SHA-256 of the key's canonical JSON."""
    text = json.dumps(key, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def recorded(rundir: RunDir, key: dict[str, Any], settings: common.Settings) -> bool:
    """True if `rundir` holds the finished run of `key`; starts its config.json if new.

    Raises:
        ValueError: If its config.json holds another key (a hand-edited file, or
            a hash collision), naming each field that differs.
    """
    if not rundir.exists():
        # "meta" as in the targets' JSON: what started the run, not part of the key.
        meta = {"command": settings.command, "git_commit": common.start_commit()}
        rundir.write_config({"key": key, "meta": meta})
        return False
    old = rundir.read_config().get("key", {})
    diff = [f"{k}={old.get(k)!r}, not {key.get(k)!r}" for k in sorted(set(old) | set(key))
            if old.get(k) != key.get(k)]  # fmt: skip
    if diff:
        raise ValueError(
            f"{rundir.path} holds a run with other settings ({'; '.join(diff)}); "
            "delete that folder to recompute it"
        )
    return rundir.result_path.is_file()


def run_path(runs_dir: Path, key: dict[str, Any]) -> Path:
    """`runs_dir/<optimizer>-seed<S>-<key_hash(key)>`: the run directory of `key`."""
    return runs_dir / f"{key['optimizer']}-seed{key['seed']}-{key_hash(key)}"
