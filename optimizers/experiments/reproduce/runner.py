"""The `reproduce` subcommand: argument parsing and running targets in order.

`add_parser(subparsers)` is the hook of `optimizers.cli` (its SUBCOMMANDS list);
`main(argv)` is a standalone entry point with the same options
(examples/reproduce_paper.py).
"""

from __future__ import annotations

import argparse
import importlib
import json
import shlex
import sys
import time
from collections.abc import Sequence
from typing import Any

#: Target name -> module, in the order `all` runs them (structure reads the
#: topological result, optimal-metric the GA's, when they are in --out).
TARGETS: dict[str, str] = {
    "table3": "optimizers.experiments.reproduce.table3",
    "j3-sweep": "optimizers.experiments.reproduce.j3_sweep",
    "ga": "optimizers.experiments.reproduce.ga",
    "optimal-metric": "optimizers.experiments.reproduce.optimal_metric",
    "topological": "optimizers.experiments.reproduce.topological",
    "structure": "optimizers.experiments.reproduce.structure",
    "border-bias": "optimizers.experiments.reproduce.border_bias",
}

#: Parts of a target that can also be run alone (`topological` runs them after
#: its survey, in this order); not run a second time by `all`.
PARTS: dict[str, str] = {
    "topological-survey": "optimizers.experiments.reproduce.topological_survey",
    "topological-mechanism": "optimizers.experiments.reproduce.mechanism",
    "topological-ga": "optimizers.experiments.reproduce.topological_ga",
    "topological-optima": "optimizers.experiments.reproduce.topological_optima",
}

#: Every runnable target name.
ALL_TARGETS: dict[str, str] = {**TARGETS, **PARTS}

DEFAULT_OUT = "reproduce_out"

#: Flags of a smoke run of every target in about a minute (3 trials, 30 agents,
#: 2 samples, a one-generation GA): the tests' `reproduce all` and the
#: outputs-unchanged check (tools/check_outputs.py) both run exactly these.
SMOKE_ARGS: tuple[str, ...] = (
    "--trials", "3",
    "--param", "n_agents=30",
    "--param", "n_samples=2",
    "--nmax", "8",
    "--generations", "1",
    "--ga-runs", "1",
    "--ga-trials", "2",
    "--survey-weights", "2",
    "--batch", "64",
    "--quiet",
)  # fmt: skip


def _key_value(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip().isidentifier():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        parsed: Any = json.loads(value)
    except json.JSONDecodeError:
        parsed = value
    return key.strip(), parsed


def _names(text: str) -> tuple[str, ...]:
    words = tuple(w.strip() for w in text.split(",") if w.strip())
    return () if words == ("none",) else words


def _borders(text: str) -> tuple[str, ...]:
    words = _names(text)
    if not words:
        raise argparse.ArgumentTypeError(f"expected border names, got {text!r}")
    return words


def _int(low: int) -> Any:
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {v}")
        return v

    return parse


def configure(p: argparse.ArgumentParser) -> None:
    """Add the reproduce options to a parser."""
    p.add_argument("target", choices=[*ALL_TARGETS, "all"], help="what to reproduce")
    p.add_argument(
        "--trials",
        type=_int(2),
        default=1000,
        help="trials per weight vector of the headline numbers (1000, as the paper)",
    )
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output directory ({DEFAULT_OUT})")
    p.add_argument("--json", action="store_true", help="also print the JSON to stdout")
    p.add_argument("--seed", type=_int(0), default=0, help="root seed (0)")
    p.add_argument(
        "--generations",
        type=_int(1),
        default=None,
        help="GA generations G (default: the paper's 25)",
    )
    p.add_argument("--ga-runs", type=_int(1), default=3, help="metric GA runs (3, as the paper)")
    p.add_argument(
        "--ga-trials",
        type=_int(1),
        default=8,
        help="trials per GA fitness evaluation (8, as the paper)",
    )
    p.add_argument(
        "--side-trials",
        type=_int(1),
        default=None,
        help="trials of secondary numbers (default min(trials, 200))",
    )
    p.add_argument(
        "--survey-weights",
        type=_int(1),
        default=48,
        help="random J per reading in the topological feasibility survey (48)",
    )
    p.add_argument("--nmax", type=_int(1), default=25, help="largest neighbour rank n (25)")
    p.add_argument("--batch", type=_int(1), default=128, help="flocks per simulation call (128)")
    p.add_argument(
        "--param",
        action="append",
        type=_key_value,
        default=[],
        metavar="KEY=VALUE",
        help="model-parameter override for both models, repeatable "
        "(e.g. --param n_samples=4 for a smoke test)",
    )
    p.add_argument(
        "--env-kwarg",
        action="append",
        type=_key_value,
        default=[],
        metavar="KEY=VALUE",
        help="reading or parameter of the model(s) that accept it, repeatable "
        "(e.g. reading=paper: the metric model's paper reading; "
        "reading=collision-free: the topological one); files get a suffix naming it",
    )
    p.add_argument(
        "--borders",
        type=_borders,
        default=None,
        help="border methods of gamma measured on the same runs, comma-separated; "
        "the first is the headline (none,sphere,sphere_only)",
    )
    p.add_argument(
        "--fitness-border",
        default=None,
        help="border of the GA fitness (default: the first of --borders)",
    )
    p.add_argument(
        "--baselines",
        type=_names,
        default=None,
        help="optimisers run at the topological GA's budget, comma-separated, or 'none' (cmaes,sa)",
    )
    p.add_argument(
        "--ga-from",
        default=None,
        metavar="FILE",
        help="topological-ga: take the GA runs from this earlier topological_ga JSON and run "
        "only the baselines beside them (at their seeds and episodes)",
    )
    p.add_argument("--tag", default="", help="extra suffix of the file stems (e.g. seeds1-2)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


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
