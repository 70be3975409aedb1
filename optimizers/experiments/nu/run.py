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

import csv
import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from optimizers import trial_seeds
from optimizers.experiments.nu.sampler import SUPPORTS, sample_weights
from optimizers.experiments.nu.stats import RESOLUTIONS, Analysis, Samples, analyse
from optimizers.runs import CachedObjective, RunDir

#: The name written in history.csv's "optimizer" column.
NAME = "nu"
RESULT = "nu.json"
SAMPLES = "samples.csv"
SESSIONS = "sessions.jsonl"

__all__ = ["NuConfig", "load_samples", "run_nu"]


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


def load_samples(rundir: RunDir, config: NuConfig) -> Samples:
    """The recorded per-trial outcomes of a run (complete blocks and partial ones).

    Args:
        rundir: The run directory.
        config: Its config (for the block size).

    Returns:
        The Samples of every recorded J, in sampling order.
    """
    rows = [r for r in rundir.read_history(repair=False) if r.stage == "search"]
    rows.sort(key=lambda r: (r.ask, r.index))
    if not rows:
        raise ValueError(f"{rundir.history_path} holds no samples yet")
    return Samples(
        J=np.array([r.x for r in rows]),
        block=np.array([r.ask for r in rows], dtype=np.int64),
        gammas=np.array([r.result.gammas for r in rows], dtype=np.float64),
        collided=np.array([r.result.collided for r in rows], dtype=bool),
        broke_up=np.array([r.result.broke_up for r in rows], dtype=bool),
    )


def _log_session(
    rundir: RunDir, episodes: int, t0: float, load0: tuple[float, ...], command: str
) -> None:
    """Append one simulating session to sessions.jsonl (fsynced)."""
    rec = {
        "episodes_simulated": int(episodes),
        "wall_seconds": time.perf_counter() - t0,
        "loadavg_start": list(load0),
        "loadavg_end": list(os.getloadavg()),
        "ended": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "command": command,
    }
    with open(rundir.path / SESSIONS, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(rec) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def _read_sessions(rundir: RunDir) -> list[dict[str, Any]]:
    path = rundir.path / SESSIONS
    if not path.is_file():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:  # a torn last line
            break
    return out


_FLOAT_COLUMNS = ("gamma", "gamma_sem", "fc", "breakup_rate")


def _write_samples(path: Path, s: Samples) -> None:
    cols = s.per_j()
    K = s.J.shape[1]
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow([*(f"J{k + 1}" for k in range(K)), "block", *cols])
        for i in range(s.M):
            w.writerow(
                [
                    *(repr(float(v)) for v in s.J[i]),
                    int(s.block[i]),
                    int(bool(cols["feasible"][i])),
                    *(repr(float(cols[c][i])) for c in _FLOAT_COLUMNS),
                ]
            )
    os.replace(tmp, path)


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
            _log_session(rundir, cached.evaluated * config.trials, t0, load0, command)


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
    _write_samples(rundir.path / SAMPLES, samples)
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
                "sessions": _read_sessions(rundir),
            },
        },
    )
    if plots:
        from optimizers.experiments.nu.plots import draw_all

        draw_all(rundir.path, config, samples, analysis)
    return analysis
