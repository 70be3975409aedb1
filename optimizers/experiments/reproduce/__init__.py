"""Reproduce Makiguchi & Inoue: every table and figure of the paper from one command.

    flock-opt reproduce TARGET [--trials M] [--out DIR] [--json] [...]
    python examples/reproduce_paper.py TARGET [...]

TARGET is one of `TARGETS` (SPEC section 7) or "all". Each target writes
`<out>/<file>.json` (its numbers, a "meta" block with the command, settings,
seeds and wall time) and PNG figures; docs/REPRODUCTION.md documents the keys
and compares them with the paper.

The command is plugged into the `flock-opt` console script by appending
"optimizers.experiments.reproduce:add_parser" to `optimizers.cli.SUBCOMMANDS`.
"""

from __future__ import annotations

from optimizers.experiments.reproduce.runner import (
    TARGETS,
    add_parser,
    build_parser,
    main,
    run_targets,
)

__all__ = ["TARGETS", "add_parser", "build_parser", "main", "run_targets"]
