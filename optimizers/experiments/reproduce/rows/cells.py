"""Cells of the report tables (numbers as text) and the JSON files they come from."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from optimizers.experiments.reproduce.settings import STEM_SEP

__all__ = [
    "Row",
    "command_cell",
    "files",
    "gamma_at",
    "kv_label",
    "load",
    "pct",
    "pm",
    "rank_list",
    "ranks_cell",
    "seed_cell",
]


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


def kv_label(d: dict[str, Any]) -> str:
    """A reading's overrides as "k=v, k=v"."""
    return ", ".join(f"{k}={v}" for k, v in d.items())


def gamma_at(v: dict[str, Any], ranks: tuple[int, ...] = (1, 6, 10, 25)) -> list[str]:
    """gamma(n) +- SE at the given ranks of a result ("-" beyond its measured ranks)."""
    g, e = v["gamma"], v["gamma_sem"]
    return [pm(g[k - 1], e[k - 1]) if k <= len(g) else "-" for k in ranks]


def ranks_cell(v: dict[str, Any]) -> str:
    """gamma(1) +- SE and the ranks with gamma above and below 1/3 (by > 2 SE)."""
    return (
        f"{pm(v['gamma'][0], v['gamma_sem'][0])}; above n = "
        f"{rank_list(v['ranks_above_isotropic'])}; below n = "
        f"{rank_list(v['ranks_below_isotropic'])}"
    )
