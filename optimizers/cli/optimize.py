"""`flock-opt optimize`: flags -> RunConfig -> optimizers.run -> one summary line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from optimizers.cli import OPTIMIZERS, _view
from optimizers.cli.args import UsageError, check_backend, int_arg, key_values
from optimizers.runs.config import DEFAULT_ENV

__all__ = ["add_parser", "cmd_optimize"]


def add_parser(subparsers: Any) -> None:
    """Add the `optimize` subcommand."""
    p = subparsers.add_parser(
        "optimize",
        help="run one optimiser on a flock env and write a run directory",
        description=(
            "Maximise the flock's anisotropy gamma(1) over the weights J with one "
            "optimiser; write config.json, history.csv, result.json and plots to --out."
        ),
    )
    p.add_argument("--optimizer", help=f"one of {', '.join(OPTIMIZERS)}")
    p.add_argument("--env", default=None, help=f"gymnasium id (default {DEFAULT_ENV})")
    p.add_argument(
        "--budget-episodes",
        type=int_arg,
        default=None,
        help="episodes (1600-frame observations) to spend; default: the GA's full "
        "paper settings (required for the other optimisers)",
    )
    p.add_argument("--seed", type=int_arg, default=None, help="run seed (default 0)")
    p.add_argument("--out", required=True, help="run directory")
    p.add_argument("--backend", choices=("local", "process", "ray"), default=None)
    p.add_argument(
        "--workers",
        type=int_arg,
        default=None,
        help="process workers (2) or Ray chunks per batch (the cluster's CPUs)",
    )
    p.add_argument("--ray-address", default=None, help="Ray address (default: a local Ray)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--trials", type=int_arg, default=None, help="trials per evaluation (8)")
    p.add_argument(
        "--heldout-trials",
        type=int_arg,
        default=None,
        help="held-out trials of the final recommendation (64)",
    )
    p.add_argument(
        "--hp",
        action="append",
        metavar="KEY=VALUE",
        help="optimiser hyperparameter (repeatable), e.g. --hp generations=5",
    )
    p.add_argument(
        "--env-kwarg",
        action="append",
        metavar="KEY=VALUE",
        help="env argument or model parameter override (repeatable), e.g. n_agents=50",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    _view().add_record_argument(p, "the held-out evaluation of the recommendation")
    p.set_defaults(func=cmd_optimize)


def _resolve_config(args: argparse.Namespace) -> Any:
    """The run's RunConfig: from the arguments, or from config.json with --resume."""
    from optimizers.runs import RunConfig
    from optimizers.runs.experiment import check_rundir
    from optimizers.runs.rundir import RunDir

    given = {
        "optimizer": args.optimizer,
        "env_id": args.env,
        "seed": args.seed,
        "budget_episodes": args.budget_episodes,
        "trials": args.trials,
        "heldout_trials": args.heldout_trials,
        "hyperparameters": key_values(args.hp, "--hp") if args.hp else None,
        "env_kwargs": key_values(args.env_kwarg, "--env-kwarg") if args.env_kwarg else None,
    }
    runtime = {
        "backend": args.backend or "local",
        "workers": args.workers,
        "ray_address": args.ray_address,
        "out": Path(args.out),
    }
    rundir = RunDir(args.out)
    if args.resume or rundir.exists():
        check_rundir(None, rundir, args.resume)
        recorded = rundir.read_config()
        for key, value in given.items():
            if value is not None and value != recorded.get(key):
                raise UsageError(
                    f"--resume: {key}={value!r} differs from the run's {recorded.get(key)!r} "
                    f"(config.json); drop the option or use another --out"
                )
        return RunConfig.from_json(recorded, **runtime)
    if not args.optimizer:
        raise UsageError("--optimizer is required")
    return RunConfig(
        optimizer=args.optimizer,
        env_id=args.env or DEFAULT_ENV,
        env_kwargs=given["env_kwargs"] or {},
        hyperparameters=given["hyperparameters"] or {},
        budget_episodes=args.budget_episodes,
        trials=8 if args.trials is None else args.trials,
        heldout_trials=64 if args.heldout_trials is None else args.heldout_trials,
        seed=0 if args.seed is None else args.seed,
        **runtime,
    )


def cmd_optimize(args: argparse.Namespace) -> int:
    """Run `flock-opt optimize` (optimizers.run); returns the exit code."""
    from optimizers.runs import run

    check_backend(args)
    config = _resolve_config(args)
    result = run(
        config,
        resume=args.resume,
        quiet=args.quiet,
        record=args.record,
        command="flock-opt " + " ".join(args.argv),
    )
    if not args.quiet:
        print(result.summary(), file=sys.stderr)
    return 0
