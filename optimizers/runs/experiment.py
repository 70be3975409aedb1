"""`run(config) -> RunResult`: one optimisation run into a run directory, resumable.

This is what `flock-opt optimize` does, as a library function (the CLI only
parses its flags into a RunConfig); `compare` and the examples call it too.

    config -> objective (optimizers.evaluation.objective.FlockObjective, its backend)
           -> optimiser (optimizers.common.registry, budget-aware defaults)
           -> search: driver.optimize (ask/tell Optimizer) or PolicySearch.train (RL),
              every evaluation recorded in DIR/history.csv (CachedObjective)
           -> held-out re-evaluation of the recommendation (optimizers.evaluation.heldout)
           -> DIR/result.json (RunResult), plots, optional recording

Resume: with `resume=True` a run directory that holds config.json is
continued by replay (optimizers.runs.rundir); a finished one (result.json) is read
back without simulating. The resumed result equals an uninterrupted run's,
wall time aside (RL: statistically, see optimizers.rl).
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from optimizers.rl.protocol import PolicySearch
from optimizers.runs.config import CONFIG_VERSION, ConfigError, RunConfig
from optimizers.runs.result import RunResult
from optimizers.runs.search import Search, estimate_episodes, result, run_policy, run_search

__all__ = ["check_rundir", "make_objective", "run", "writable_dir"]


def run(
    config: RunConfig,
    *,
    resume: bool = False,
    quiet: bool = True,
    record: int | None = None,
    command: str | None = None,
) -> RunResult:
    """Run (or resume) the optimisation `config` describes into `config.out`.

    Args:
        config: The run; `config.out` is required.
        resume: Continue the run recorded in `config.out` (its config.json must
            equal `config`'s recorded fields); a finished run is read back.
        quiet: No progress bar or progress lines (stderr).
        record: Also record the first `record` held-out trials of the
            recommendation to DIR/episode.npz (`flock-opt view`).
        command: The command line stored in config.json (default: the
            equivalent `flock-opt optimize` line).

    Returns:
        The RunResult, also written to DIR/result.json.

    Raises:
        ConfigError: Bad settings, an existing run without `resume`, a
            `resume` without a run, or a config that differs from the recorded one.
        optimizers.runs.rundir.ResumeError: The history does not replay.
        optimizers.runs.rundir.RunDirLocked: Another process runs this directory.
    """
    from optimizers.runs.rundir import RunDir

    if config.out is None:
        raise ConfigError("RunConfig.out (the run directory, --out) is required")
    rundir = RunDir(config.out)
    with _cleanup_on_error(rundir.path):
        writable_dir(rundir.path, "--out")
        with rundir.lock():
            check_rundir(config, rundir, resume)
            if resume and rundir.result_path.is_file():
                return RunResult.from_json(rundir.read_json("result.json"))
            return _run_locked(config, rundir, resume, quiet, record, command)


def check_rundir(config: RunConfig | None, rundir: Any, resume: bool) -> None:
    """Refuse a resume without a run, a run over an existing one, or a changed config.

    Args:
        config: The run to start or continue (None: check only the directory).
        rundir: Its optimizers.runs.rundir.RunDir.
        resume: Whether the caller asks to continue a recorded run.

    Raises:
        ConfigError: With the message `flock-opt optimize` prints.
    """
    if not rundir.exists():
        if resume:
            raise ConfigError(
                f"--resume: {rundir.path} holds no run (no config.json); drop --resume to start one"
            )
        return
    if not resume:
        raise ConfigError(
            f"{rundir.path} already holds a run; pass --resume to continue it "
            "or choose another --out"
        )
    if config is None:
        return
    for key, mine, theirs in config.differences(rundir.read_config()):
        raise ConfigError(
            f"--resume: {key}={mine!r} differs from the run's {theirs!r} "
            f"(config.json); drop the option or use another --out"
        )


def _run_locked(
    config: RunConfig,
    rundir: Any,
    resume: bool,
    quiet: bool,
    record: int | None,
    command: str | None,
) -> RunResult:
    from optimizers.runs.progress import Progress

    objective = make_objective(
        config.env_id,
        config.env_kwargs,
        trials=config.trials,
        backend=config.backend,
        workers=config.workers,
        ray_address=config.ray_address,
    )
    try:
        opt = _make_optimizer(config, objective)
    except BaseException:
        objective.close()
        raise
    if not rundir.exists():
        line = command or config.command_line()
        rundir.write_config({**config.to_json(), "version": CONFIG_VERSION, "command": line})
    total = config.budget_episodes or estimate_episodes(opt, config.trials)
    is_policy = isinstance(opt, PolicySearch)
    progress = Progress(
        config.optimizer,
        total,
        quiet=quiet,
        trials=1 if is_policy else config.trials,
        best=not is_policy,
    )
    try:
        if is_policy:
            search = run_policy(opt, objective, config, rundir, progress, resume)
        else:
            search = run_search(opt, objective, config, rundir, progress)
    finally:
        progress.close()
        objective.close()
    res = result(config, opt, search)
    rundir.write_result(res.to_json())
    if record and search.heldout is not None:
        _record(rundir, objective, config, search, record, command or config.command_line())
    _plot(rundir, res)
    return res


def make_objective(
    env_id: str,
    env_kwargs: Mapping[str, Any],
    *,
    trials: int,
    backend: str = "local",
    workers: int | None = None,
    ray_address: str | None = None,
    **kwargs: Any,
) -> Any:
    """A FlockObjective; bad env ids, kwargs or Ray addresses -> ConfigError.

    Args:
        env_id: A registered flock env id.
        env_kwargs: Env arguments or model-parameter overrides.
        trials: Trials per evaluation.
        backend: "local", "process" or "ray".
        workers: Process workers or Ray chunks per batch.
        ray_address: Ray address, None for a local Ray.
        **kwargs: Further FlockObjective arguments (n_max, border).
    """
    from optimizers.evaluation.objective import FlockObjective

    try:
        return FlockObjective(
            env_id,
            trials=trials,
            backend=backend,
            workers=workers,
            address=ray_address,
            **kwargs,
            **env_kwargs,
        )
    except (TypeError, ValueError, ConnectionError, ImportError) as exc:
        raise ConfigError(str(exc)) from exc


def _make_optimizer(config: RunConfig, objective: Any) -> Any:
    """Build the optimiser from the registry; bad names or hyperparameters -> ConfigError."""
    from optimizers.common.registry import available, make_optimizer
    from optimizers.runs.budget import budget_hyperparameters

    name = config.optimizer
    if name not in available():
        raise ConfigError(f"unknown optimizer {name!r}; choose one of {', '.join(available())}")
    hp = budget_hyperparameters(
        name, dict(config.hyperparameters), config.budget_episodes, config.trials
    )
    try:
        opt = make_optimizer(
            name,
            dim=objective.dim,
            lower=objective.lower,
            upper=objective.upper,
            seed=config.seed,
            **hp,
        )
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"bad hyperparameters for {name!r}: {exc}") from exc
    if config.budget_episodes is None and not getattr(opt, "terminates", False):
        raise ConfigError(
            f"--budget-episodes is required for the {name!r} optimizer "
            "(only the GA has a budget-free default: the paper's full settings)"
        )
    return opt


def _record(
    rundir: Any, objective: Any, config: RunConfig, s: Search, count: int, command: str
) -> None:
    """The recommended J's first held-out trials, recorded next to result.json."""
    from optimizers.cli.view import record_trials

    held = s.heldout
    assert held is not None
    record_trials(
        rundir.path, params=objective.params, weights=np.asarray(s.x), seeds=held.seeds,
        count=count, env_id=config.env_id, n_max=objective.n_max, border=objective.border,
        headline={"held-out trials": held.trials, "gamma(1) =": held.gamma, "FC =": held.fc},
        command=command,
    )  # fmt: skip


def _plot(rundir: Any, result: RunResult) -> None:
    """The run's plots; a failure only warns (a plot must not lose a finished run)."""
    held = result.heldout
    try:
        rundir.plot(
            generations=None if result.generations is None else list(result.generations),
            title=f"{result.optimizer} on {result.env_id}",
            heldout=None if held is None else (held.gamma, held.gamma_sem),
        )
    except Exception as exc:
        print(f"flock-opt: warning: plotting failed: {exc}", file=sys.stderr)


@contextlib.contextmanager
def _cleanup_on_error(path: Path) -> Iterator[None]:
    """Remove the directories a failed run created that hold nothing but .lock.

    A bad setting found after `out` was created (and locked) must not leave an
    empty run directory behind that the next attempt refuses.
    """
    path = path.absolute()
    created = [p for p in (path, *path.parents) if not p.exists()]
    try:
        yield
    except BaseException:
        for p in created:  # deepest first
            try:
                if p.is_dir() and {c.name for c in p.iterdir()} <= {".lock"}:
                    (p / ".lock").unlink(missing_ok=True)
                    p.rmdir()
            except OSError:
                break
        raise


def writable_dir(path: Path, what: str) -> None:
    """Create `path` (and its parents) or raise a one-line ConfigError naming `what`."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{what} {path}: cannot create it ({exc.strerror or exc})") from None
    if not path.is_dir() or not os.access(path, os.W_OK | os.X_OK):
        raise ConfigError(f"{what} {path}: not a writable directory")
