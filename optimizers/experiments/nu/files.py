"""The files of a nu run besides config.json and history.csv: samples.csv and sessions.jsonl."""

from __future__ import annotations

import csv
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from optimizers.experiments.nu.config import NuConfig
from optimizers.experiments.nu.stats import Samples
from optimizers.runs import RunDir

__all__ = [
    "RESULT",
    "SAMPLES",
    "SESSIONS",
    "load_samples",
    "log_session",
    "read_sessions",
    "write_samples",
]

NAME = "nu"
RESULT = "nu.json"
SAMPLES = "samples.csv"
SESSIONS = "sessions.jsonl"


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


def log_session(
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


def read_sessions(rundir: RunDir) -> list[dict[str, Any]]:
    """The sessions logged in sessions.jsonl (empty if none)."""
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


def write_samples(path: Path, s: Samples) -> None:
    """samples.csv: per J its weights, seed block and per-J statistics (atomically)."""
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
