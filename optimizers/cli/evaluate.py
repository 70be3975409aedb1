"""`flock-opt evaluate`: one weight vector on many trials, gamma(n), FC, R^3(n) and plots."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from flock_env.measures import BORDERS
from optimizers.cli import _view
from optimizers.cli.args import (
    UsageError,
    check_backend,
    int_arg,
    key_values,
    positive,
    weights_arg,
)
from optimizers.runs.config import DEFAULT_ENV

__all__ = ["add_parser", "cmd_evaluate"]


def add_parser(subparsers: Any) -> None:
    """Add the `evaluate` subcommand."""
    p = subparsers.add_parser(
        "evaluate",
        help="simulate one weight vector: gamma(n), FC, breaking-up rate, R^3(n), plots",
        description="Evaluate weights J on many trials and draw gamma(n) and the angular map.",
    )
    p.add_argument("--env", default=DEFAULT_ENV, help=f"gymnasium id (default {DEFAULT_ENV})")
    p.add_argument("--weights", required=True, type=weights_arg, help="a,b,c (metric) or a,b,c,d")
    p.add_argument("--trials", type=int_arg, default=64, help="trials M (64)")
    p.add_argument("--nmax", type=int_arg, default=25, help="largest rank n (25)")
    p.add_argument(
        "--out", default=None,
        help="directory for the plots and evaluate.json (default: none, print only)",
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    p.add_argument("--seed", type=int_arg, default=0, help="seed of the trial seeds (0)")
    p.add_argument(
        "--border",
        choices=BORDERS,
        default=None,
        help="border method of gamma (default the env's, normally none)",
    )
    p.add_argument("--backend", choices=("local", "process", "ray"), default="local")
    p.add_argument("--workers", type=int_arg, default=None)
    p.add_argument("--ray-address", default=None)
    p.add_argument("--env-kwarg", action="append", metavar="KEY=VALUE")
    _view().add_record_argument(p, "the evaluation")
    p.set_defaults(func=cmd_evaluate)


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Run `flock-opt evaluate`; returns the exit code."""
    from optimizers.evaluation.heldout import heldout_seeds
    from optimizers.runs.experiment import make_objective, writable_dir

    check_backend(args)
    positive("--trials", args.trials)
    positive("--nmax", args.nmax)
    positive("--seed", args.seed, 0)
    env_kwargs = key_values(args.env_kwarg, "--env-kwarg")
    if args.out is None and args.record:
        raise UsageError("--record needs --out (the directory the recordings go to)")
    out = None if args.out is None else Path(args.out)
    objective = make_objective(
        args.env, env_kwargs, trials=args.trials, backend=args.backend, workers=args.workers,
        ray_address=args.ray_address, n_max=args.nmax, border=args.border,
    )  # fmt: skip
    try:
        J = _agent_weights(args, objective)
        if out is not None:
            writable_dir(out, "--out")  # before the simulation, not after it
        seeds = heldout_seeds(args.seed, args.trials)
        t0 = time.perf_counter()
        stats = objective.evaluate_weights(J, seeds=seeds, n_max=args.nmax)
    finally:
        objective.close()
    wall = time.perf_counter() - t0
    record = {"env_id": args.env, "env_kwargs": env_kwargs, "border": objective.border,
              **stats.to_dict(), "seed": args.seed, "wall_seconds": wall}  # fmt: skip
    if out is not None:
        _write(args, out, record, stats, objective, J, seeds)
    if args.json:
        print(json.dumps(record))
    else:
        _print_table(args, stats, wall, out)
    return 0


def _agent_weights(args: argparse.Namespace, objective: Any) -> np.ndarray:
    """--weights as the env's action: K weights, tiled over the agents of a per-agent env."""
    J = np.asarray(args.weights, dtype=np.float64)
    K = objective.n_weights
    if J.size != K and J.size != objective.dim:
        raise UsageError(
            f"--weights: {args.env} needs {K} weights "
            f"({'J1..J4' if K == 4 else 'J1,J2,J3'}), got {J.size}"
        )
    if J.size == K and objective.dim != K:  # per-agent env: the same J for every agent
        J = np.tile(J, objective.dim // K)
    return J


def _write(args: argparse.Namespace, out: Path, record: dict[str, Any], stats: Any,
           objective: Any, J: np.ndarray, seeds: list[int]) -> None:  # fmt: skip
    """evaluate.json, the plots and (--record) the recorded first trials into `out`."""
    with open(out / "evaluate.json", "w", encoding="utf-8") as fh:
        json.dump(record, fh, indent=2)
        fh.write("\n")
    title = f"{args.env} J={','.join(f'{v:g}' for v in args.weights)}"
    _plot_evaluation(stats, out, title=title)
    if args.record:  # the first trials once more, recorded (optimizers.cli.view)
        _view().record_trials(
            out, params=objective.params, weights=J, seeds=seeds, count=args.record,
            env_id=args.env, n_max=args.nmax, border=objective.border,
            headline={"trials": stats.trials, "gamma(1) =": float(stats.gamma[0]),
                      "FC =": stats.fc, "breaking-up rate =": stats.breakup_rate},
            command="flock-opt " + " ".join(getattr(args, "argv", [])),
        )  # fmt: skip


def _print_table(args: argparse.Namespace, stats: Any, wall: float, out: Path | None) -> None:
    """gamma(n), its 95% interval and R^3(n) per rank, for the terminal."""
    print(f"{args.env}, J = {args.weights}, {stats.trials} trials, {wall:.1f} s")
    print(f"FC = {stats.fc:.4f}, breaking-up rate = {stats.breakup_rate:.4f}")
    print(" n   gamma(n)   95% CI               R^3(n) m^3")
    for i, n in enumerate(stats.n):
        print(
            f"{n:2d}   {stats.gamma[i]:.4f}   [{stats.gamma_ci_low[i]:.4f}, "
            f"{stats.gamma_ci_high[i]:.4f}]   {stats.r3[i]:.3f}"
        )
    if out is not None:
        print(f"plots and evaluate.json in {out}")


def _plot_evaluation(stats: Any, out: Path, title: str) -> None:
    """gamma_n.png, r3.png and angular_map.png (Mollweide) into `out`."""
    from optimizers import plots

    for name, fig in plots.evaluation_figures(stats, title).items():
        plots.save(fig, out / f"{name}.png", bbox_inches=None)
