"""The `reproduce` subcommand: running targets in order (options: flags; names: targets).

`add_parser(subparsers)` is the hook of `optimizers.cli` (its SUBCOMMANDS list);
`main(argv)` is a standalone entry point with the same options
(examples/reproduce_paper.py).
"""

from __future__ import annotations

import argparse
import importlib
import shlex
import sys
import time
from collections.abc import Sequence
from typing import Any

from optimizers.experiments.reproduce.flags import configure
from optimizers.experiments.reproduce.targets import (
    ALL_TARGETS,
    DEFAULT_OUT,
    PARTS,
    SMOKE_ARGS,
    TARGETS,
)

__all__ = [
    "ALL_TARGETS",
    "DEFAULT_OUT",
    "PARTS",
    "SMOKE_ARGS",
    "TARGETS",
    "add_parser",
    "build_parser",
    "cmd_reproduce",
    "configure",
    "main",
    "run_targets",
    "settings_from_args",
]


def add_parser(subparsers: Any) -> None:
    """Add the `reproduce` subcommand to the `flock-opt` parser (optimizers.cli hook)."""
    p = subparsers.add_parser(
        "reproduce",
        help="reproduce the paper's tables and figures",
        description="Reproduce Makiguchi & Inoue (SPEC section 7): write JSON and PNG "
        "figures per target into --out.",
    )
    configure(p)
    p.set_defaults(func=cmd_reproduce)


def build_parser() -> argparse.ArgumentParser:
    """A standalone parser with the same options (examples/reproduce_paper.py)."""
    p = argparse.ArgumentParser(prog="reproduce_paper.py", description=__doc__)
    configure(p)
    return p


def settings_from_args(args: argparse.Namespace, argv: Sequence[str] | None = None) -> Any:
    """Build the Settings of a parsed command line; bad values -> ValueError."""
    from optimizers.experiments.reproduce.common import Settings

    words = ["flock-opt", *sys.argv[1:]] if argv is None else ["flock-opt", "reproduce", *argv]
    return Settings(
        out=args.out,
        trials=args.trials,
        seed=args.seed,
        params=dict(args.param),
        generations=args.generations,
        ga_runs=args.ga_runs,
        ga_trials=args.ga_trials,
        side_trials=args.side_trials,
        survey_weights=args.survey_weights,
        n_max=args.nmax,
        batch=args.batch,
        progress=not args.quiet,
        command=shlex.join(words),
        env_kwargs=dict(args.env_kwarg),
        **({"borders": args.borders} if args.borders is not None else {}),
        fitness_border=args.fitness_border,
        tag=args.tag,
        ga_from=args.ga_from,
        **({"baselines": args.baselines} if args.baselines is not None else {}),
    )


def run_targets(
    names: Sequence[str], settings: Any, echo: bool = True, table: bool = False
) -> dict[str, Any]:
    """Run the targets in order; return {target: payload}.

    Args:
        names: Target names (keys of TARGETS).
        settings: The Settings.
        echo: Print one line per target (name, wall time, files) to stderr.
        table: Print each target's paper-against-ours rows (Markdown) to stdout.

    Returns:
        The payloads by target name.
    """
    from optimizers.experiments.reproduce import report
    from optimizers.experiments.reproduce.output import start_commit

    start_commit()  # the code the run starts with, recorded in every target's meta
    out: dict[str, Any] = {}
    for name in names:
        module = importlib.import_module(ALL_TARGETS[name])
        t0 = time.perf_counter()
        if echo:
            print(f"reproduce: {name} ...", file=sys.stderr, flush=True)
        out[name] = module.run(settings)
        stem = settings.stem(module.FILE)
        if echo:
            files = [f"{stem}.json", *out[name].get("figures", [])]
            print(
                f"reproduce: {name} done in {time.perf_counter() - t0:.0f} s -> "
                f"{settings.out}/ {' '.join(files)}",
                file=sys.stderr,
                flush=True,
            )
        if table:
            print(report.target_markdown(name, settings.out / f"{stem}.json"), flush=True)
    return out


def cmd_reproduce(args: argparse.Namespace, argv: Sequence[str] | None = None) -> int:
    """Run `reproduce`; returns the exit code (bad input raises the CLI's UsageError)."""
    try:
        settings = settings_from_args(args, argv)
    except ValueError as exc:
        try:
            from optimizers.cli import UsageError
        except ImportError:  # pragma: no cover - standalone use
            raise SystemExit(f"reproduce: error: {exc}") from exc
        raise UsageError(str(exc)) from exc
    names = list(TARGETS) if args.target == "all" else [args.target]
    t0 = time.perf_counter()
    payloads = run_targets(names, settings, echo=not args.quiet, table=not args.json)
    print(f"reproduce: {args.target} finished in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    if args.json:
        from optimizers.experiments.reproduce.common import dumps

        print(dumps(payloads[names[0]] if len(names) == 1 else payloads))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Standalone entry point: `python examples/reproduce_paper.py TARGET ...`."""
    args = build_parser().parse_args(argv)
    words = sys.argv[1:] if argv is None else list(argv)
    try:
        return cmd_reproduce(args, words)
    except ValueError as exc:
        print(f"reproduce: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
