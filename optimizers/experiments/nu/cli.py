"""The `flock-opt nu` subcommand: parse, then call `optimizers.experiments.nu.run.run_nu`.

    flock-opt nu --env ID [--samples M] [--trials T] [--seed S]
        [--support cube|simplex|sphere] [--block B] [--resolution R ...]
        [--bootstrap N] [--backend local|process|ray] [--workers W]
        [--ray-address A] [--env-kwarg KEY=VALUE ...] --out DIR [--resume]
        [--analyse-only] [--quiet]

A new --out starts a run; an existing one needs --resume, takes its settings
from config.json, refuses options that differ from them, replays what is
recorded and simulates the rest (`--analyse-only`: nothing, it only analyses
what is recorded, e.g. a run stopped before its end). The analysis options (--resolution,
--bootstrap) may change on resume: they do not touch the simulations.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from optimizers.experiments.nu.sampler import SUPPORTS
from optimizers.experiments.nu.stats import RESOLUTIONS

__all__ = ["add_parser", "cmd_nu"]


def add_parser(subparsers: Any) -> None:
    """Add the `nu` subcommand to the `flock-opt` parser."""
    from optimizers.cli import int_arg as _int

    p = subparsers.add_parser(
        "nu",
        help="fraction of solution space nu(gamma), gamma_c and the phase diagram of J",
        description=(
            "Sample weight vectors J quasi-randomly (scrambled Sobol), run T trials of "
            "each, and report the feasible fraction, nu(>= gamma), its density, gamma_c "
            "and the phase diagram on (J1/J3, J2/J3)."
        ),
    )
    p.add_argument("--env", default=None, help="gymnasium id (default Flock-Metric-v0)")
    p.add_argument("--samples", type=_int, default=None, help="weight vectors M (256)")
    p.add_argument("--trials", type=_int, default=None, help="trials per J, T (8)")
    p.add_argument("--seed", type=_int, default=None, help="seed (0)")
    p.add_argument("--support", choices=SUPPORTS, default=None, help="support of J (cube)")
    p.add_argument("--block", type=_int, default=None, help="J per seed block (32)")
    p.add_argument(
        "--resolution",
        type=float,
        action="append",
        default=None,
        help=f"resolution r of gamma_c (repeatable; default {', '.join(map(str, RESOLUTIONS))})",
    )
    p.add_argument("--bootstrap", type=_int, default=500, help="bootstrap replicates (500)")
    p.add_argument("--backend", choices=("local", "process", "ray"), default="local")
    p.add_argument("--workers", type=_int, default=None)
    p.add_argument("--ray-address", default=None)
    p.add_argument("--env-kwarg", action="append", metavar="KEY=VALUE")
    p.add_argument("--out", required=True, help="run directory")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument(
        "--analyse-only",
        action="store_true",
        help="with --resume: analyse what is recorded (a partial run), simulate nothing",
    )
    p.add_argument("--quiet", action="store_true", help="no progress, no summary")
    p.set_defaults(func=cmd_nu)


def _config(args: argparse.Namespace) -> Any:
    from optimizers.cli import UsageError
    from optimizers.cli import key_values as _key_values
    from optimizers.experiments.nu.run import NuConfig
    from optimizers.runs import RunDir

    given = {
        "env_id": args.env,
        "samples": args.samples,
        "trials": args.trials,
        "seed": args.seed,
        "support": args.support,
        "block": args.block,
        "env_kwargs": _key_values(args.env_kwarg, "--env-kwarg") if args.env_kwarg else None,
    }
    rundir = RunDir(args.out)
    if rundir.exists():
        if not args.resume:
            raise UsageError(
                f"{rundir.path} already holds a run; pass --resume to continue it "
                "or choose another --out"
            )
        recorded = rundir.read_config()
        for key, value in given.items():
            if value is not None and value != recorded.get(key):
                raise UsageError(
                    f"--resume: {key}={value!r} differs from the run's {recorded.get(key)!r} "
                    "(config.json); drop the option or use another --out"
                )
        recorded.pop("command", None)
        return NuConfig.from_dict(recorded)
    try:
        return NuConfig(**{k: v for k, v in given.items() if v is not None})
    except (TypeError, ValueError) as exc:
        raise UsageError(str(exc)) from exc


def cmd_nu(args: argparse.Namespace) -> int:
    """Run `flock-opt nu`; returns the exit code."""
    from optimizers.cli import UsageError
    from optimizers.experiments.nu.run import run_nu

    config = _config(args)
    resolutions = tuple(args.resolution) if args.resolution else RESOLUTIONS
    try:
        a = run_nu(
            config,
            args.out,
            backend=args.backend,
            workers=args.workers,
            address=args.ray_address,
            resolutions=resolutions,
            bootstrap=args.bootstrap,
            quiet=args.quiet,
            command="flock-opt " + " ".join(getattr(args, "argv", [])),
            simulate=not args.analyse_only,
        )
    except (TypeError, ValueError) as exc:
        raise UsageError(str(exc)) from exc
    if not args.quiet:
        f = a.feasible
        print(
            f"{config.env_id}: M = {a.M}, T = {a.T}: feasible {f['count']}/{f['trials']} = "
            f"{f['p']:.4f} (Wilson 95% [{f['ci_low']:.4f}, {f['ci_high']:.4f}])",
            file=sys.stderr,
        )
        for key, v in a.gamma_c.items():
            b = v["bootstrap_both"]
            ci = "" if b["ci_low"] is None else f" (95% [{b['ci_low']:.4f}, {b['ci_high']:.4f}])"
            if not v["resolvable"]:
                val = f"not resolved (r M = {v['resolution'] * a.M:.2g} < 1)"
            elif v["value"] is None:
                val = "undefined (too few feasible J)"
            else:
                val = f"{v['value']:.4f}"
            print(f"gamma_c(r = {float(key):g}) = {val}{ci}", file=sys.stderr)
        print(f"nu.json, samples.csv and figures in {args.out}", file=sys.stderr)
    return 0
