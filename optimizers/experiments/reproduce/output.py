"""What a target writes: its JSON (with the "meta" block), the commit it ran, its wall time."""

from __future__ import annotations

import functools
import json
import math
import platform
import re
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from optimizers.experiments.reproduce.settings import Settings

__all__ = ["Timer", "dumps", "scaled", "start_commit", "write_json"]


def scaled(J: npt.ArrayLike) -> list[float]:
    """Weights scaled so that max_k J_k = 1 (how the paper reports them)."""
    j = np.asarray(J, dtype=np.float64)
    m = float(j.max())
    return (j / m if m > 0 else j).tolist()


def _clean(value: Any) -> Any:
    """JSON-ready copy: numpy -> python, NaN/inf -> None, tuples -> lists, paths -> str."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, Path):
        return str(value)
    return value


def _git_commit() -> str | None:
    """HEAD of the package's repository, "+dirty" if its code differs from it; None if unknown."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            cwd=Path(__file__).resolve().parent,
            timeout=10,
        )
        head = out.stdout.strip() or None
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "flock_env", "optimizers"],
            capture_output=True,
            text=True,
            check=True,
            cwd=Path(__file__).resolve().parents[3],  # the repository root
            timeout=10,
        ).stdout.strip()
        return f"{head}+dirty" if head and dirty else head
    except (OSError, subprocess.SubprocessError):
        return None


@functools.cache
def start_commit() -> str | None:
    """The commit when this process first asked; None if unknown.

    A run records the code it started with, not a commit made while it ran
    (`runner.run_targets` asks before its first target). Called, not computed
    at import: importing runs no git.
    """
    return _git_commit()


def write_json(settings: Settings, stem: str, payload: dict[str, Any], wall: float) -> Path:
    """Write `<out>/<stem>.json` = payload plus a "meta" block (command, seeds, timing).

    Args:
        settings: The run's settings.
        stem: File stem (the target's FILE).
        payload: The target's numbers.
        wall: Wall time of the target in s.

    Returns:
        The path written.
    """
    settings.out.mkdir(parents=True, exist_ok=True)
    meta = {
        "command": settings.command,
        "settings": settings.to_dict(),
        "wall_seconds": wall,
        "git_commit": start_commit(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    path = settings.out / f"{stem}.json"
    path.write_text(dumps({**payload, "meta": meta}) + "\n")
    return path


def dumps(payload: Any) -> str:
    """JSON text of a payload: indented, but each list of numbers on one line."""
    text = json.dumps(_clean(payload), indent=1)
    return re.sub(
        r"\[\s+([^\[\]{}\"]*?)\s+\]", lambda m: "[" + " ".join(m.group(1).split()) + "]", text
    )


class Timer:
    """Wall-clock timer of a target."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()

    @property
    def seconds(self) -> float:
        """Seconds since construction."""
        return time.perf_counter() - self.t0
