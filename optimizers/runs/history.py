"""history.csv: one row per evaluation of one candidate, written so that a resumed run replays it.

Floats are written with repr (they round-trip exactly), per-trial values
";"-joined, and every append is fsynced, so a kill loses at most the batch in
flight; a torn last line is cut off on load.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.common.types import EvalResult

__all__ = [
    "HISTORY_COLUMNS",
    "HistoryRow",
    "append_history",
    "history_header",
    "parse_row",
    "read_history",
]

#: history.csv columns; "J" stands for J1..Jd (d = the objective's dimension).
HISTORY_COLUMNS: tuple[str, ...] = (
    "optimizer",
    "stage",  # "search" or "heldout"
    "ask",  # index k of the ask (of the objective call in the held-out stage)
    "index",  # row of the candidate in its batch
    "generation",  # the optimiser's generation at ask time (GA: g; 0 = initialisation)
    "phase",  # the optimiser's phase at ask time (GA: init, crossover, local, ...)
    "J",
    "fitness",
    "feasible",
    "trials",
    "seeds",  # ";"-joined trial seeds
    "gammas",  # ";"-joined per-trial gamma(1)
    "collided",  # ";"-joined 0/1 per trial
    "broke_up",  # ";"-joined 0/1 per trial
    "episodes",  # simulated episodes of the run so far, this row included
    "wall_seconds",  # wall time of the run so far (over all sessions), in s
)


@dataclass(frozen=True)
class HistoryRow:
    """One parsed row of history.csv.

    Attributes:
        optimizer: Registry name of the optimizer.
        stage: "search" or "heldout".
        ask: Index k of the ask (the objective call of this stage).
        index: Row of the candidate in its batch.
        generation: The optimiser's generation at ask time.
        phase: The optimiser's phase label at ask time.
        x: The candidate, shape (d,).
        result: Its EvalResult.
        episodes: Episodes of the run so far, this row included.
        wall_seconds: Wall time of the run so far in s.
    """

    optimizer: str
    stage: str
    ask: int
    index: int
    generation: int
    phase: str
    x: npt.NDArray[np.float64]
    result: EvalResult
    episodes: int
    wall_seconds: float


def _join(values: Sequence[Any]) -> str:
    return ";".join(values)


def _split(text: str) -> list[str]:
    return [] if text == "" else text.split(";")


def history_header(dim: int) -> list[str]:
    """The header of history.csv for candidates of dimension `dim` (J1..Jd for "J")."""
    cols: list[str] = []
    for c in HISTORY_COLUMNS:
        cols.extend(f"J{k + 1}" for k in range(dim)) if c == "J" else cols.append(c)
    return cols


def read_history(path: Path, repair: bool = True) -> list[HistoryRow]:
    """Parse history.csv (an empty list if there is none).

    Args:
        path: The file.
        repair: Cut a torn last line (no newline, or unparsable) off the file.

    Returns:
        The rows in file order.
    """
    if not path.is_file():
        return []
    raw = path.read_bytes()
    complete = raw[: raw.rfind(b"\n") + 1] if b"\n" in raw else b""
    text = complete.decode("utf-8")
    rows: list[HistoryRow] = []
    good_bytes = 0
    reader_lines = text.splitlines(keepends=True)
    if not reader_lines:
        if repair and raw:
            path.write_bytes(b"")
        return []
    header = next(csv.reader([reader_lines[0]]))
    good_bytes = len(reader_lines[0].encode("utf-8"))
    dim = sum(1 for h in header if h.startswith("J") and h[1:].isdigit())
    for line in reader_lines[1:]:
        try:
            values = next(csv.reader([line]))
            rows.append(parse_row(dict(zip(header, values, strict=True)), dim))
        except (ValueError, StopIteration):
            break
        good_bytes += len(line.encode("utf-8"))
    if repair and good_bytes != len(raw):
        with open(path, "r+b") as fh:
            fh.truncate(good_bytes)
            fh.flush()
            os.fsync(fh.fileno())
    return rows


def parse_row(rec: dict[str, str], dim: int) -> HistoryRow:
    """One history.csv record (column -> text) as a HistoryRow; ValueError if malformed."""
    x = np.array([float(rec[f"J{k + 1}"]) for k in range(dim)], dtype=np.float64)
    seeds = tuple(int(s) for s in _split(rec["seeds"]))
    gammas = tuple(float(s) for s in _split(rec["gammas"]))
    collided = tuple(s == "1" for s in _split(rec["collided"]))
    broke_up = tuple(s == "1" for s in _split(rec["broke_up"]))
    trials = int(rec["trials"])
    if not (len(seeds) == len(gammas) == len(collided) == len(broke_up) == trials):
        raise ValueError("inconsistent per-trial columns")
    result = EvalResult(
        fitness=float(rec["fitness"]),
        feasible=rec["feasible"] == "1",
        gammas=gammas,
        collided=collided,
        broke_up=broke_up,
        seeds=seeds,
        episodes=trials,
    )
    return HistoryRow(
        optimizer=rec["optimizer"],
        stage=rec["stage"],
        ask=int(rec["ask"]),
        index=int(rec["index"]),
        generation=int(rec["generation"]),
        phase=rec["phase"],
        x=x,
        result=result,
        episodes=int(rec["episodes"]),
        wall_seconds=float(rec["wall_seconds"]),
    )


def append_history(path: Path, rows: Sequence[HistoryRow]) -> None:
    """Append rows to history.csv (writing the header first) and fsync.

    Floats are written with repr, which round-trips exactly, so a replayed
    result equals the one first told.

    Args:
        path: The file.
        rows: Rows of one evaluated batch.
    """
    if not rows:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    dim = rows[0].x.size
    new = not path.is_file() or path.stat().st_size == 0
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    if new:
        writer.writerow(history_header(dim))
    for r in rows:
        res = r.result
        writer.writerow(
            [
                r.optimizer,
                r.stage,
                r.ask,
                r.index,
                r.generation,
                r.phase,
                *(repr(float(v)) for v in r.x),
                repr(float(res.fitness)),
                int(bool(res.feasible)),
                len(res.gammas),
                _join([str(int(s)) for s in res.seeds]),
                _join([repr(float(g)) for g in res.gammas]),
                _join([str(int(bool(c))) for c in res.collided]),
                _join([str(int(bool(b))) for b in res.broke_up]),
                r.episodes,
                repr(round(float(r.wall_seconds), 6)),
            ]
        )
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(buf.getvalue())
        fh.flush()
        os.fsync(fh.fileno())
