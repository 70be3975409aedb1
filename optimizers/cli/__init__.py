"""The `flock-opt` console script: `optimize` and `evaluate` (and later subcommands).

    flock-opt optimize --optimizer {ga,cmaes,sa,random,ppo,sac,ppo-shared} --env ID
        [--budget-episodes K] [--seed S] --out DIR [--backend {local,process,ray}]
        [--resume] [--trials 8] [--heldout-trials 64] [--hp KEY=VALUE ...]
        [--env-kwarg KEY=VALUE ...] [--workers W] [--ray-address ADDR] [--quiet]
    flock-opt evaluate --env ID --weights a,b,c[,d] [--trials M] [--nmax 25]
        --out DIR [--json] [--seed S] [--border B] [--backend B] [--env-kwarg ...]

`optimize` parses its flags into an `optimizers.RunConfig` and calls
`optimizers.run` (optimizers.runs), which writes a run directory
(optimizers.runs.rundir): config.json, history.csv, result.json and plots.
Without --budget-episodes the GA runs the paper's full settings (G = 25
generations); the other optimisers need a budget. The headline `best_gamma`
of result.json is the recommendation's mean gamma(1) on --heldout-trials
held-out seeds (optimizers.evaluation.heldout), never seen in the search.
`--resume` continues a killed run by replay (no completed
evaluation lost, none duplicated; the final result equals an uninterrupted
run's, wall time aside). ppo, sac and ppo-shared (optimizers.rl, a
`PolicySearch`) are not ask/tell: they train a stable-baselines3 policy on the
env for the same budget in episodes and take its mean deterministic action as
x; they write the same files plus model.zip (ppo-shared needs a per-agent
env, e.g. --env Flock-Metric-PerAgent-v0).

`evaluate` simulates one weight vector on --trials seeds (`heldout_seeds(S, M)`,
so `evaluate --seed S --trials 64 --weights <x of result.json>` reproduces the
run's best_gamma bit for bit; best_weights, the same ratios scaled to max 1,
agree statistically, the flock being chaotic under rounding) and reports
gamma(n) with 95% confidence intervals, FC, the breaking-up rate and R^3(n);
it draws gamma_n.png, angular_map.png (Mollweide map of nearest-neighbour
directions) and r3.png into --out.

Errors in the input (unknown optimiser, malformed weights, negative budget, an
existing run directory without --resume, ...) print one line
"flock-opt: error: ..." on stderr and exit with code 2.

The argument types and checks shared by the subcommands are in
`optimizers.cli.args`. Subcommands are pluggable: `SUBCOMMANDS` lists
"module:function" strings; each function takes the argparse subparsers
object, adds one subparser and sets its `func` default to a callable(args)
-> exit code. A later module (e.g. `optimizers.experiments.reproduce:add_parser`) is
added by appending it to the list.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import importlib
import os
import sys
from collections.abc import Sequence
from typing import Any

from optimizers.cli.args import (
    UsageError,
    check_backend,
    int_arg,
    key_values,
    positive,
    weights_arg,
)
from optimizers.runs.config import ConfigError

# The argument helpers live in optimizers.cli.args; the old names stay importable here.
_check_backend, _positive, _weights = check_backend, positive, weights_arg
__all__ = ["OPTIMIZERS", "SUBCOMMANDS", "UsageError", "build_parser", "int_arg", "key_values",
           "main"]  # fmt: skip

#: "module:function" adders of the subcommands, in the order of `flock-opt --help`.
SUBCOMMANDS: list[str] = [
    "optimizers.cli.optimize:add_parser",
    "optimizers.cli.evaluate:add_parser",
    "optimizers.cli.compare:add_parser",
    "optimizers.experiments.reproduce:add_parser",
    "optimizers.cli.view:add_parser",
    "optimizers.experiments.nu:add_parser",
]

#: The built-in optimisers, for --help (`optimizers.common.registry.available()` is the full list).
OPTIMIZERS: tuple[str, ...] = ("ga", "cmaes", "sa", "random", "ppo", "sac", "ppo-shared")


def _view() -> Any:
    """optimizers.cli.view (the `view` command and `--record`), imported on use."""
    return importlib.import_module("optimizers.cli.view")


# --------------------------------------------------------------------- main


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2, as argparse does)."""

    def error(self, message: str) -> Any:
        """Print one line and exit with code 2."""
        if message.endswith("expected one argument"):
            # argparse reads a value that starts with '-' as an option.
            option = message.removeprefix("argument ").split(":")[0].split("/")[-1].strip()
            message += f" (for a value that starts with '-', write {option}=VALUE)"
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The `flock-opt` parser with every subcommand of `SUBCOMMANDS`."""
    parser = _Parser(
        prog="flock-opt",
        description="Optimise and evaluate the interaction weights of a 3D BOIDS flock "
        "(Makiguchi & Inoue). The suite maximises the anisotropy gamma(1).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for spec in SUBCOMMANDS:
        module, _, func = spec.partition(":")
        getattr(importlib.import_module(module), func)(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `flock-opt`; returns the exit code.

    Args:
        argv: Arguments (default sys.argv[1:]).

    Returns:
        0 on success, 2 on bad input, 130 after Ctrl-C.
    """
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.argv = argv
    from optimizers.runs.rundir import ResumeError, RunDirLocked

    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # here, not at exit, so that a closed pipe is caught below
        return code
    except (ConfigError, ResumeError, RunDirLocked) as exc:
        print(f"flock-opt: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return _broken_pipe()
    except OSError as exc:
        if exc.errno != errno.EPIPE:
            raise
        return _broken_pipe()
    except KeyboardInterrupt:
        out = getattr(args, "out", None)
        hint = f"; resume with: flock-opt {args.command} --out {out} --resume" if out else ""
        print(f"flock-opt: interrupted{hint}", file=sys.stderr)
        return 130


def _broken_pipe() -> int:
    """The reader of stdout went away (`flock-opt evaluate | head`): stop quietly.

    stdout is pointed at /dev/null so that the interpreter's final flush does
    not raise again; the files of the run are already written.
    """
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    return 0


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())
