"""One nu(gamma) run: sample J, simulate them in seed blocks, record, resume, analyse.

A run directory (optimizers.rundir.RunDir) holds:
    config.json   the `NuConfig` and the command that started the run (written once),
    history.csv   one row per J with its per-trial gamma(1), collision and
                  breaking-up flags and seeds, appended and fsynced after every
                  block (`CachedObjective`: a kill loses at most the block in flight),
    samples.csv   per J: J, block, feasible, gamma(1) mean and SEM, FC, break-up rate,
    sessions.jsonl  one line per session that simulated (episodes, wall time, load),
    nu.json       the `Analysis` (optimizers.experiments.nu.stats) with the config and timings,
    PNG figures   (optimizers.experiments.nu.plots).

The M weight vectors are `sample_weights(M, K, seed, support)`. They are cut
into blocks of `block` consecutive vectors (a block of 2^m consecutive Sobol
points is itself a balanced net); block k is one call of
`FlockObjective.evaluate` (one batched simulation of block x T flocks) on the
trial seeds `optimizers.trial_seeds(seed, k, T)`, shared by the block
(common random numbers) and prefix-stable: the first T' seeds of a T-trial run
are the seeds of a T'-trial run, so a prefix of each J's trials is exactly a
shorter run. Resume replays history.csv through `CachedObjective` (same block,
same row, same J and seeds), so a resumed run's outputs equal an uninterrupted
run's, wall time aside.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from typing import Any

from optimizers import trial_seeds
from optimizers.experiments.nu.config import NuConfig
from optimizers.experiments.nu.files import (
    NAME,
    RESULT,
    SAMPLES,
    load_samples,
    log_session,
    read_sessions,
    write_samples,
)
from optimizers.experiments.nu.sampler import sample_weights
from optimizers.experiments.nu.stats import RESOLUTIONS, Analysis, analyse
from optimizers.runs import CachedObjective, RunDir

__all__ = ["NuConfig", "load_samples", "run_nu"]


class _Progress:
    """tqdm on a terminal; otherwise a line on stderr at most every `every` seconds."""

    def __init__(self, total: int, quiet: bool, desc: str, every: float = 30.0) -> None:
        self.total, self.quiet, self.desc, self.every = total, quiet, desc, every
        self.bar: Any = None
        if not quiet and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="ep", desc=desc, file=sys.stderr, dynamic_ncols=True)
        self.t0 = time.perf_counter()
        self.last = -1e9
        self.start: int | None = None

    def __call__(self, episodes: int) -> None:
        if self.bar is not None:
            self.bar.n = min(episodes, self.total)
            self.bar.refresh()
            return
        now = time.perf_counter()
        if self.quiet or (now - self.last < self.every and episodes < self.total):
            return
        self.last = now
        done = episodes - (self.start or 0)
        left = self.total - episodes
        el = now - self.t0
        eta = f", eta {left * el / done:.0f} s" if done > 0 and left > 0 else ""
        print(
            f"{self.desc}: {episodes}/{self.total} episodes "
            f"({100 * episodes / self.total:.1f}%), {el:.0f} s{eta}",
            file=sys.stderr,
            flush=True,
        )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run_nu(
    config: NuConfig,
    out: str | os.PathLike[str],
    *,
    objective: Any = None,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    resolutions: tuple[float, ...] = RESOLUTIONS,
    bootstrap: int = 500,
    quiet: bool = False,
    plots: bool = True,
    command: str = "",
    after_block: Callable[[int], Any] | None = None,
    simulate: bool = True,
) -> Analysis:
    """Run (or resume) a nu run into `out` and analyse it.

    If `out` holds a config.json it must equal `config` (else ValueError); the
    recorded blocks are replayed and the rest simulated.

    Args:
        config: The run's NuConfig.
        out: Run directory.
        objective: An Objective to use instead of `FlockObjective(config.env_id,
            ...)` (tests); it must have `dim` = K.
        backend: Backend of the FlockObjective ("local", "process", "ray").
        workers: Process workers or Ray chunks (optimizers.backends).
        address: Ray address (None: a local Ray).
        resolutions: Resolutions r of gamma_c.
        bootstrap: Bootstrap replicates.
        quiet: No progress output.
        plots: Draw the figures.
        command: The command line, recorded in nu.json.
        after_block: Called with the block index after each block (tests use it
            to interrupt a run).
        simulate: False analyses only what is recorded (a partial run: nu.json
            says how many of the M vectors it holds) and simulates nothing.

    Returns:
        The Analysis (also written to nu.json).
    """
    rundir = RunDir(out)
    with rundir.lock():
        first_command = _check_recorded(rundir, config, command)
        if not simulate:
            if not rundir.exists():
                raise ValueError(f"{rundir.path} holds no nu run to analyse")
            return _finish(rundir, config, first_command, command, resolutions, bootstrap, plots)
        owned = objective is None
        if owned:
            from optimizers import FlockObjective

            objective = FlockObjective(
                config.env_id,
                trials=config.trials,
                backend=backend,
                workers=workers,
                address=address,
                **config.env_kwargs,
            )
        try:
            K = int(getattr(objective, "n_weights", objective.dim))
            if int(objective.dim) != K:
                raise ValueError(
                    f"nu samples one J shared by all agents; {config.env_id} has "
                    f"{objective.dim} weights per candidate (a per-agent env)"
                )
            if not rundir.exists():
                rundir.write_config({**config.to_dict(), "command": command})
            _simulate(config, objective, rundir, K, quiet, command, after_block)
        finally:
            if owned:
                objective.close()
        return _finish(rundir, config, first_command, command, resolutions, bootstrap, plots)


def _check_recorded(rundir: RunDir, config: NuConfig, command: str) -> str:
    """The first session's command; ValueError if `rundir` holds another run's config."""
    if not rundir.exists():
        return command
    recorded = rundir.read_config()
    first_command = str(recorded.pop("command", ""))
    old = NuConfig.from_dict(recorded)
    if old != config:
        diff = {
            k: (v, getattr(config, k)) for k, v in old.to_dict().items() if v != getattr(config, k)
        }
        raise ValueError(
            f"{rundir.path} holds another nu run (recorded vs given: {diff}); use another --out"
        )
    return first_command


def _simulate(
    config: NuConfig,
    objective: Any,
    rundir: RunDir,
    K: int,
    quiet: bool,
    command: str,
    after_block: Callable[[int], Any] | None,
) -> None:
    """Simulate the blocks not yet in history.csv (the recorded ones are replayed)."""
    J = sample_weights(config.samples, K, config.seed, config.support)
    total = config.samples * config.trials
    prog = _Progress(total, quiet, f"nu {config.env_id}")
    load0 = os.getloadavg()
    cached = CachedObjective(
        objective, rundir, NAME, progress=prog, chunk_episodes=config.block * config.trials
    )
    prog.start = cached.episodes  # the ETA counts this session's episodes only
    t0 = time.perf_counter()
    try:
        for k in range(config.n_blocks):
            lo = k * config.block
            seeds = trial_seeds(config.seed, k, config.trials)
            cached.evaluate(J[lo : lo + config.block], seeds)
            if after_block is not None:
                after_block(k)
    finally:
        prog.close()
        # Every session that simulated something, interrupted ones too, is
        # logged with its wall time and load (the timings quoted in the docs).
        if cached.evaluated:
            log_session(rundir, cached.evaluated * config.trials, t0, load0, command)


def _finish(
    rundir: RunDir,
    config: NuConfig,
    first_command: str,
    command: str,
    resolutions: tuple[float, ...],
    bootstrap: int,
    plots: bool,
) -> Analysis:
    """Analyse the recorded samples and write samples.csv, nu.json and the figures."""
    samples = load_samples(rundir, config)
    analysis = analyse(
        samples,
        resolutions=resolutions,
        n_boot=bootstrap,
        seed=config.seed,
        support=config.support,
    )
    write_samples(rundir.path / SAMPLES, samples)
    rundir.write_json(
        RESULT,
        {
            "config": config.to_dict(),
            "analysis": analysis.to_dict(),
            "meta": {
                "command": first_command,
                "last_command": command,
                "episodes": samples.M * config.trials,
                "complete": samples.M == config.samples,
                "recorded_samples": samples.M,
                "sessions": read_sessions(rundir),
            },
        },
    )
    if plots:
        from optimizers.experiments.nu.plots import draw_all

        draw_all(rundir.path, config, samples, analysis)
    return analysis
