"""The paper-vs-ours table of docs/REPRODUCTION.md, built from the JSON files of a run.

    python -m optimizers.experiments.reproduce.report DIR      # prints Markdown rows

One row per number of SPEC section 7 whose target's JSON is in DIR: the
quantity, the paper's value, ours with its uncertainty (standard error of a mean
gamma; 95% Wilson interval of a rate), the trials, the seed stream and the
command that produced it (from the JSON's "meta" block). Nothing is typed by
hand, so the table cannot drift from the runs.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from optimizers.experiments.reproduce.rows import ROWS, Row
from optimizers.experiments.reproduce.rows.cells import files
from optimizers.experiments.reproduce.rows.readings import (
    gamma_agrees,
    rate_agrees,
    readings_markdown,
    readings_rows,
)
from optimizers.experiments.reproduce.rows.topological_ga import topological_ga_markdown
from optimizers.experiments.reproduce.rows.topological_optima import topological_optima_markdown
from optimizers.experiments.reproduce.runner import ALL_TARGETS
from optimizers.experiments.reproduce.settings import STEM_SEP

__all__ = [
    "ROWS",
    "STEMS",
    "STEMS_BY_TARGET",
    "files",
    "gamma_agrees",
    "main",
    "markdown",
    "rate_agrees",
    "readings_markdown",
    "readings_rows",
    "rows",
    "splice",
    "target_markdown",
    "timings",
    "topological_ga_markdown",
    "topological_optima_markdown",
    "update",
]


def _file_rows(target: str, path: Path) -> list[Row]:
    d = json.loads(path.read_text())
    label = d.get("reading")
    if isinstance(label, dict):
        label = ", ".join(f"{k}={v}" for k, v in label.items())
    suffix = path.stem.partition(STEM_SEP)[2]
    prefix = f"[{suffix}] " if suffix else ""
    return [(prefix + r[0], *r[1:]) for r in ROWS[target](d)]


def rows(out: Path) -> list[Row]:
    """The table rows from the JSON files in `out` (every reading's file of every target)."""
    table: list[Row] = []
    done: set[str] = set()
    for target in ALL_TARGETS:
        stem = STEMS_BY_TARGET[target]
        if stem in done:
            continue
        done.add(stem)
        for path in files(out, stem):
            table.extend(_file_rows(target, path))
    return table


HEAD = "| quantity | paper | ours | trials | seeds | command |\n|---|---|---|---|---|---|\n"


def _table(rs: list[Row]) -> str:
    return HEAD + "".join("| " + " | ".join(r) + " |\n" for r in rs)


def markdown(out: Path) -> str:
    """The rows as a Markdown table."""
    return _table(rows(out))


def target_markdown(target: str, path: Path) -> str:
    """The rows of one target's JSON file as a Markdown table (what `reproduce T` prints)."""
    return _table(_file_rows(target, path))


#: JSON stem of every target (its module's FILE: its name with "_" for "-"; the
#: survey part writes the topological target's file).
STEMS_BY_TARGET: dict[str, str] = {
    name: "topological" if name == "topological-survey" else name.replace("-", "_")
    for name in ALL_TARGETS
}


#: The distinct stems, in the order `reproduce all` runs them, then the parts.
STEMS: tuple[str, ...] = tuple(dict.fromkeys(STEMS_BY_TARGET.values()))


def timings(out: Path) -> str:
    """Wall time, commit and command of every target's JSON in `out`, as Markdown."""
    lines = [
        "| target | wall time (s) | git commit | finished | command |",
        "|---|---|---|---|---|",
    ]
    total = 0.0
    for stem in STEMS:
        for path in files(out, stem):
            meta = json.loads(path.read_text())["meta"]
            total += meta["wall_seconds"]
            lines.append(
                f"| {path.stem} | {meta['wall_seconds']:.0f} | {str(meta.get('git_commit'))[:7]} | "
                f"{meta.get('finished', '')} | `{meta['command']}` |"
            )
    lines.append(f"| sum | {total:.0f} ({total / 3600:.2f} h) | | | |")
    return "\n".join(lines) + "\n"


def splice(doc: str, name: str, text: str) -> str:
    """Replace the text between `<!-- name:begin -->` and `<!-- name:end -->`.

    Raises:
        ValueError: If the markers are missing or out of order.
    """
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    i, j = doc.find(begin), doc.find(end)
    if i < 0 or j < i:
        raise ValueError(f"markers {begin} ... {end} not found in order")
    return doc[: i + len(begin)] + "\n" + text + doc[j:]


def update(doc_path: Path, out: Path) -> None:
    """Rewrite the results and timing tables of a Markdown file from the JSON of `out`."""
    doc = doc_path.read_text(encoding="utf-8")
    doc = splice(doc, "results-table", markdown(out))
    doc = splice(doc, "timings", timings(out))
    if "<!-- readings-table:begin -->" in doc:
        doc = splice(doc, "readings-table", readings_markdown(out))
    if "<!-- topological-ga:begin -->" in doc:
        doc = splice(doc, "topological-ga", topological_ga_markdown(out))
    if "<!-- topological-optima:begin -->" in doc:
        doc = splice(doc, "topological-optima", topological_optima_markdown(out))
    doc_path.write_text(doc, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """`python -m optimizers.experiments.reproduce.report DIR [--update DOC.md]`."""
    import argparse

    p = argparse.ArgumentParser(description="Paper-versus-ours table from reproduce JSON files.")
    p.add_argument("out", nargs="?", default="reproduce_out", help="directory of the JSON files")
    p.add_argument("--update", default=None, help="Markdown file whose marked tables to rewrite")
    args = p.parse_args(argv)
    out = Path(args.out)
    if args.update:
        update(Path(args.update), out)
    else:
        print(markdown(out), end="")
        print()
        print(readings_markdown(out), end="")
        print()
        print(timings(out), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
