"""A run directory: config, per-evaluation history, result, plots, and resume by replay.

Layout of DIR:
    config.json    everything needed to re-create the run (optimizer, env, seed,
                   budget, trials, hyperparameters, ...), written once at the start.
    history.csv    one row per evaluation of one candidate (columns: HISTORY_COLUMNS
                   with J1..Jd in place of "J"), appended and fsynced after every
                   evaluated batch, so a kill loses at most the batch in flight.
    result.json    the final result (written last, atomically).
    convergence.png, and for the GA ga_gamma.png and ga_weights.png.

Resume (`--resume`) replays. The optimisers are deterministic given their seed
and the results they are told, and the driver derives the trial seeds of the
k-th ask from (seed, k). So the resumed run re-creates the optimizer from
config.json and runs the driver again with the objective wrapped in a
`CachedObjective` (optimizers.runs.replay): for every candidate already in history.csv (same call k,
same row index, same J, same seeds) it returns the recorded EvalResult without
simulating; the others (the rest of a partially recorded batch, then every
later batch) are simulated and appended. No completed evaluation is lost, none
is duplicated, and the final result equals an uninterrupted run's (all but the
wall time). A torn last line (a kill while writing) is cut off on load.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from optimizers.runs.history import HISTORY_COLUMNS, HistoryRow, append_history, read_history

__all__ = [
    "CONFIG",
    "HISTORY",
    "HISTORY_COLUMNS",
    "RESULT",
    "HistoryRow",
    "ResumeError",
    "RunDir",
    "RunDirLocked",
]


CONFIG = "config.json"
HISTORY = "history.csv"
RESULT = "result.json"


class ResumeError(RuntimeError):
    """The recorded history does not match what the re-created run asks for."""


class RunDirLocked(RuntimeError):
    """Another process holds the run directory's lock (it is running this run)."""


class RunDir:
    """The files of one run.

    Args:
        path: The run directory (created if missing).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)

    # -- config and result ----------------------------------------------------------

    @property
    def config_path(self) -> Path:
        """Path of config.json."""
        return self.path / CONFIG

    @property
    def history_path(self) -> Path:
        """Path of history.csv."""
        return self.path / HISTORY

    @property
    def result_path(self) -> Path:
        """Path of result.json."""
        return self.path / RESULT

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold DIR/.lock exclusively for the duration (one process per run directory).

        The lock is an advisory `fcntl.flock`; the OS releases it when the holder
        dies, so a SIGKILLed run leaves no stale lock behind.

        Raises:
            RunDirLocked: If another process holds it.
        """
        self.path.mkdir(parents=True, exist_ok=True)
        with open(self.path / ".lock", "a+") as fh:
            try:
                import fcntl

                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except ImportError:  # pragma: no cover - not POSIX: no locking
                pass
            except OSError as exc:
                raise RunDirLocked(f"{self.path} is in use by another flock-opt process") from exc
            yield

    def exists(self) -> bool:
        """True if the directory already holds a run (its config.json)."""
        return self.config_path.is_file()

    def write_json(self, name: str, data: dict[str, Any]) -> Path:
        """Write `data` as DIR/name atomically (a temporary file, fsync, rename).

        Args:
            name: File name inside the run directory.
            data: JSON-serialisable dict.

        Returns:
            The file's path.
        """
        self.path.mkdir(parents=True, exist_ok=True)
        target = self.path / name
        tmp = target.with_name(target.name + ".tmp")
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=2, sort_keys=False, allow_nan=False)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
        return target

    def read_json(self, name: str) -> dict[str, Any]:
        """Read DIR/name.

        Args:
            name: File name inside the run directory.

        Returns:
            The parsed dict.
        """
        with open(self.path / name, encoding="utf-8") as fh:
            return dict(json.load(fh))

    def write_config(self, config: dict[str, Any]) -> None:
        """Write config.json."""
        self.write_json(CONFIG, config)

    def read_config(self) -> dict[str, Any]:
        """Read config.json."""
        return self.read_json(CONFIG)

    def write_result(self, result: dict[str, Any]) -> None:
        """Write result.json."""
        self.write_json(RESULT, result)

    # -- history (optimizers.runs.history) -------------------------------------------

    def read_history(self, repair: bool = True) -> list[HistoryRow]:
        """Parse history.csv (an empty list if there is none); `repair` cuts a torn last line."""
        return read_history(self.history_path, repair)

    def append_history(self, rows: Sequence[HistoryRow]) -> None:
        """Append the rows of one evaluated batch to history.csv (header first) and fsync."""
        append_history(self.history_path, rows)

    def rewrite_history(self, rows: Sequence[HistoryRow]) -> None:
        """Replace history.csv by `rows` atomically (a temporary file, fsync, rename).

        Args:
            rows: The rows to keep, in order.
        """
        tmp = RunDir(self.path / ".rewrite")
        tmp.path.mkdir(parents=True, exist_ok=True)
        if tmp.history_path.exists():
            tmp.history_path.unlink()
        tmp.append_history(rows)
        if not rows:
            tmp.history_path.write_text("")
        os.replace(tmp.history_path, self.history_path)
        tmp.path.rmdir()

    # -- plots ----------------------------------------------------------------------

    def plot(
        self,
        rows: Sequence[HistoryRow] | None = None,
        generations: Sequence[dict[str, Any]] | None = None,
        title: str = "",
        heldout: tuple[float, float] | None = None,
    ) -> list[Path]:
        """Draw the run's plots (matplotlib, Agg) into the run directory.

        Args:
            rows: History rows (default: read history.csv).
            generations: GA per-generation records with keys "generation", "min",
                "mean", "max" (fitness) and "best_x" (the best J); draws
                ga_gamma.png and ga_weights.png when given.
            title: Plot title prefix.
            heldout: (gamma, sem) of the recommendation on held-out seeds, drawn
                at the last episode (the unbiased headline beside the search's best).

        Returns:
            Paths of the files written.
        """
        from optimizers import plots

        rows = list(self.read_history(repair=False) if rows is None else rows)
        search = [r for r in rows if r.stage == "search"]

        # Convergence: best feasible fitness so far against episodes.
        eps, best = [], []
        current = -math.inf
        for r in search:
            if r.result.feasible and r.result.fitness > current:
                current = r.result.fitness
            if math.isfinite(current):
                eps.append(r.episodes)
                best.append(current)
        fig = plots.run_convergence_figure(eps, best, heldout, title)
        written = [plots.save(fig, self.path / "convergence.png")]
        if generations:
            fig_g, fig_w = plots.ga_generation_figures(generations, title)
            written.append(plots.save(fig_g, self.path / "ga_gamma.png"))
            written.append(plots.save(fig_w, self.path / "ga_weights.png"))
        return written
