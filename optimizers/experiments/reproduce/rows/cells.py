"""Cells of the report tables (numbers as text) and the JSON files they come from."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from optimizers.experiments.reproduce.settings import STEM_SEP

__all__ = ["Row", "command_cell", "files", "load", "pct", "pm", "rank_list", "seed_cell"]


Row = tuple[str, str, str, str, str, str]


def load(out: Path, stem: str) -> dict[str, Any] | None:
    """The JSON of `<out>/<stem>.json`, None if there is none."""
    path = out / f"{stem}.json"
    return json.loads(path.read_text()) if path.is_file() else None


def pm(v: float | None, e: float | None = None) -> str:
    """A gamma plus-minus its standard error, "0.797 +- 0.003" ("n/a" for None)."""
    if v is None:
        return "n/a"
    return f"{v:.3f}" if e is None else f"{v:.3f} +- {e:.3f}"


def pct(p: float, ci: list[float] | None = None) -> str:
    """A rate in percent with its 95% interval, "1.20% [0.5, 2.4]"."""
    s = f"{100 * p:.2f}%"
    return s if ci is None else f"{s} [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"


def command_cell(d: dict[str, Any]) -> str:
    """The command that wrote a target's JSON, as inline code."""
    return f"`{d['meta']['command']}`"


def seed_cell(d: dict[str, Any], tag: str) -> str:
    """The seed stream of a number: the run's seed and the experiment's tag."""
    return f"seed {d['meta']['settings']['seed']}, `{tag}`"


def rank_list(ranks: list[int]) -> str:
    """Ranks as runs, "1-6, 9" ("none" if empty)."""
    if not ranks:
        return "none"
    out, start, prev = [], ranks[0], ranks[0]
    for r in [*ranks[1:], None]:
        if r is not None and r == prev + 1:
            prev = r
            continue
        out.append(f"{start}" if start == prev else f"{start}-{prev}")
        if r is not None:
            start = prev = r
    return ", ".join(out)


def files(out: Path, stem: str) -> list[Path]:
    """`<stem>.json` (default reading) first, then `<stem>__<suffix>.json` in name order."""
    first = [out / f"{stem}.json"] if (out / f"{stem}.json").is_file() else []
    return first + sorted(out.glob(f"{stem}{STEM_SEP}*.json"))
