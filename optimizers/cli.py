"""The `flock-opt` console script: `optimize` and `evaluate` (and later subcommands).

    flock-opt optimize --optimizer {ga,cmaes,sa,random,ppo,sac} --env ID
        [--budget-episodes K] [--seed S] --out DIR [--backend {local,process,ray}]
        [--resume] [--trials 8] [--heldout-trials 64] [--hp KEY=VALUE ...]
        [--env-kwarg KEY=VALUE ...] [--workers W] [--ray-address ADDR] [--quiet]
    flock-opt evaluate --env ID --weights a,b,c[,d] [--trials M] [--nmax 25]
        --out DIR [--json] [--seed S] [--border B] [--backend B] [--env-kwarg ...]

`optimize` writes a run directory (optimizers.rundir): config.json,
history.csv, result.json and plots. Without --budget-episodes the GA runs the
paper's full settings (G = 25 generations); the other optimisers need a
budget. The headline `best_gamma` of result.json is the recommendation's mean
gamma(1) on --heldout-trials held-out seeds (optimizers.heldout), never seen
in the search. `--resume` continues a killed run by replay (no completed
evaluation lost, none duplicated; the final result equals an uninterrupted
run's, wall time aside). ppo and sac (optimizers.rl) are not ask/tell: they
train a stable-baselines3 policy on the env for the same budget in episodes
and take its mean deterministic action as x; they write the same files plus
model.zip.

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

Subcommands are pluggable: `SUBCOMMANDS` lists "module:function" strings; each
function takes the argparse subparsers object, adds one subparser and sets
its `func` default to a callable(args) -> exit code. A later module (e.g.
`optimizers.reproduce:add_parser`) is added by appending it to the list.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import importlib
import json
import math
import os
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flock_env.measures import BORDERS

#: "module:function" adders of the subcommands, in the order of `flock-opt --help`.
SUBCOMMANDS: list[str] = [
    "optimizers.cli:add_optimize_parser",
    "optimizers.cli:add_evaluate_parser",
    "optimizers.compare:add_parser",
    "optimizers.reproduce:add_parser",
    "optimizers.view:add_parser",
    "optimizers.nu:add_parser",
]

#: Optimisers `optimize` knows (the registry may hold more; see `_optimizer_names`).
OPTIMIZERS: tuple[str, ...] = ("ga", "cmaes", "sa", "random", "ppo", "sac")
DEFAULT_ENV = "Flock-Metric-v0"


def _view() -> Any:
    """optimizers.view (the `view` command and `--record`), imported on use."""
    return importlib.import_module("optimizers.view")


class UsageError(ValueError):
    """Bad command-line input; `main` prints it on one line and exits with code 2."""


# --------------------------------------------------------------------- parsing helpers


def _key_values(items: Sequence[str] | None, what: str) -> dict[str, Any]:
    """Parse ["k=v", ...]; v is JSON (numbers, true/false, null, lists) or a plain string."""
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key.isidentifier():
            raise UsageError(f"{what} must look like KEY=VALUE, got {item!r}")
        try:
            value: Any = json.loads(text)
        except json.JSONDecodeError:
            value = text
        out[key] = value
    return out


def _weights(text: str) -> list[float]:
    """Parse "a,b,c[,d]" into floats in [0, 1], the env's action space (argparse type)."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"weights must be comma-separated numbers like 0.19,0.895,1, got {text!r}"
        ) from None
    if not values or not all(math.isfinite(v) and 0.0 <= v <= 1.0 for v in values):
        raise argparse.ArgumentTypeError(
            f"weights must be numbers in [0, 1] (the env's action space; only their "
            f"ratios matter, so divide by the largest), got {text!r}"
        )
    return values


def _int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    return v


def _positive(name: str, value: int | None, minimum: int = 1) -> None:
    if value is not None and value < minimum:
        raise UsageError(f"{name} must be an integer >= {minimum}, got {value}")


def _optimizer_names() -> list[str]:
    try:
        from optimizers.registry import REGISTRY
        from optimizers.rl import register_rl

        register_rl()

        names = list(REGISTRY)
    except ImportError:  # pragma: no cover - registry not importable
        names = []
    for n in OPTIMIZERS:
        if n not in names:
            names.append(n)
    return names


def _check_backend(args: argparse.Namespace) -> None:
    """--ray-address only means something with --backend ray."""
    if getattr(args, "ray_address", None) and args.backend != "ray":
        raise UsageError("--ray-address needs --backend ray")


@contextlib.contextmanager
def _cleanup_on_error(path: Path) -> Iterator[None]:
    """Remove the directories a failed command created that hold nothing but .lock.

    A usage error found after `--out` was created (and locked) must not leave
    an empty run directory behind that the next attempt refuses.
    """
    path = path.absolute()
    created = [p for p in (path, *path.parents) if not p.exists()]
    try:
        yield
    except BaseException:
        for p in created:  # deepest first
            try:
                if p.is_dir() and {c.name for c in p.iterdir()} <= {".lock"}:
                    (p / ".lock").unlink(missing_ok=True)
                    p.rmdir()
            except OSError:
                break
        raise


def _writable_dir(path: Path, what: str) -> None:
    """Create `path` (and its parents) or raise a one-line UsageError."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{what} {path}: cannot create it ({exc.strerror or exc})") from None
    if not path.is_dir() or not os.access(path, os.W_OK | os.X_OK):
        raise UsageError(f"{what} {path}: not a writable directory")


# --------------------------------------------------------------------- optimize


def add_optimize_parser(subparsers: Any) -> None:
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
        type=_int,
        default=None,
        help="episodes (1600-frame observations) to spend; default: the GA's full "
        "paper settings (required for the other optimisers)",
    )
    p.add_argument("--seed", type=_int, default=None, help="run seed (default 0)")
    p.add_argument("--out", required=True, help="run directory")
    p.add_argument("--backend", choices=("local", "process", "ray"), default=None)
    p.add_argument(
        "--workers",
        type=_int,
        default=None,
        help="process workers (2) or Ray chunks per batch (the cluster's CPUs)",
    )
    p.add_argument("--ray-address", default=None, help="Ray address (default: a local Ray)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--trials", type=_int, default=None, help="trials per evaluation (8)")
    p.add_argument(
        "--heldout-trials",
        type=_int,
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


def _resolve_config(args: argparse.Namespace, rundir: Any) -> dict[str, Any]:
    """The run's config: from the arguments, or from config.json with --resume."""
    given = {
        "optimizer": args.optimizer,
        "env_id": args.env,
        "seed": args.seed,
        "budget_episodes": args.budget_episodes,
        "trials": args.trials,
        "heldout_trials": args.heldout_trials,
        "hyperparameters": _key_values(args.hp, "--hp") if args.hp else None,
        "env_kwargs": _key_values(args.env_kwarg, "--env-kwarg") if args.env_kwarg else None,
    }
    if args.resume and not rundir.exists():
        raise UsageError(
            f"--resume: {rundir.path} holds no run (no config.json); drop --resume to start one"
        )
    if rundir.exists():
        if not args.resume:
            raise UsageError(
                f"{rundir.path} already holds a run; pass --resume to continue it "
                "or choose another --out"
            )
        config = rundir.read_config()
        for key, value in given.items():
            if value is not None and value != config.get(key):
                raise UsageError(
                    f"--resume: {key}={value!r} differs from the run's {config.get(key)!r} "
                    f"(config.json); drop the option or use another --out"
                )
        return config
    if not args.optimizer:
        raise UsageError("--optimizer is required")
    names = _optimizer_names()
    if args.optimizer not in names:
        raise UsageError(f"unknown optimizer {args.optimizer!r}; choose one of {', '.join(names)}")
    for name in ("budget_episodes", "trials", "heldout_trials"):
        _positive("--" + name.replace("_", "-"), given[name])
    _positive("--seed", args.seed, 0)
    trials = 8 if args.trials is None else args.trials
    if args.budget_episodes is not None and args.budget_episodes < trials:
        raise UsageError(
            f"--budget-episodes {args.budget_episodes} cannot pay for one evaluation of "
            f"--trials {trials} episodes"
        )
    return {
        "optimizer": args.optimizer,
        "env_id": args.env or DEFAULT_ENV,
        "seed": 0 if args.seed is None else args.seed,
        "budget_episodes": args.budget_episodes,
        "trials": 8 if args.trials is None else args.trials,
        "heldout_trials": 64 if args.heldout_trials is None else args.heldout_trials,
        "hyperparameters": given["hyperparameters"] or {},
        "env_kwargs": given["env_kwargs"] or {},
    }


def _scaled(x: np.ndarray) -> list[float]:
    """Weights scaled so that max_k J_k = 1 (only ratios matter)."""
    m = float(np.max(x))
    return [float(v) for v in (x / m if m > 0 else x)]


def cmd_optimize(args: argparse.Namespace) -> int:
    """Run `flock-opt optimize`; returns the exit code."""
    from optimizers.rundir import RunDir

    _check_backend(args)
    rundir = RunDir(args.out)
    with _cleanup_on_error(rundir.path):
        _writable_dir(rundir.path, "--out")
        with rundir.lock():
            return _optimize(args, rundir)


def _objective(config: dict[str, Any], args: argparse.Namespace, **kwargs: Any) -> Any:
    """The run's FlockObjective; bad env ids, kwargs or Ray addresses -> UsageError."""
    from optimizers.objective import FlockObjective

    try:
        return FlockObjective(
            config["env_id"],
            trials=config["trials"],
            backend=args.backend or "local",
            workers=args.workers,
            address=args.ray_address,
            **kwargs,
            **config["env_kwargs"],
        )
    except (TypeError, ValueError, ConnectionError, ImportError) as exc:
        raise UsageError(str(exc)) from exc


def _optimize(args: argparse.Namespace, rundir: Any) -> int:
    from optimizers.progress import Progress

    config = _resolve_config(args, rundir)
    if args.resume and rundir.result_path.is_file():
        result = rundir.read_json("result.json")
        if not args.quiet:
            print(_summary(result), file=sys.stderr)
        return 0
    name = config["optimizer"]
    objective = _objective(config, args)
    try:
        opt = _make_optimizer(name, objective, config)
        if config["budget_episodes"] is None and not getattr(opt, "terminates", False):
            raise UsageError(
                f"--budget-episodes is required for the {name!r} optimizer "
                "(only the GA has a budget-free default: the paper's full settings)"
            )
    except BaseException:
        objective.close()
        raise
    if not rundir.exists():
        rundir.write_config({**config, "version": 1, "command": "flock-opt " + " ".join(args.argv)})

    total = config["budget_episodes"] or _estimate_episodes(opt, config["trials"])
    is_policy = hasattr(opt, "run_policy")
    trials = 1 if is_policy else config["trials"]
    progress = Progress(name, total, quiet=args.quiet, trials=trials, best=not is_policy)
    try:
        run = (
            _run_policy(opt, objective, config, rundir, progress, args)
            if is_policy
            else (_run_search(opt, objective, config, rundir, progress))
        )
    finally:
        progress.close()
        objective.close()
    result = _result_record(name, config, opt, run)
    rundir.write_result(result)
    held_run = run["heldout"]
    if args.record and held_run is not None:  # the recommended J next to result.json
        x = np.asarray(run["x"])
        hs, held = held_run.seeds, held_run
        _view().record_trials(
            rundir.path, params=objective.params, weights=x, seeds=hs, count=args.record,
            env_id=config["env_id"], n_max=objective.n_max, border=objective.border,
            headline={"held-out trials": held.trials, "gamma(1) =": held.gamma,
                      "FC =": held.fc},
            command="flock-opt " + " ".join(getattr(args, "argv", [])),
        )  # fmt: skip
    try:
        held = result["heldout"]
        rundir.plot(
            generations=result["generations"],
            title=f"{name} on {config['env_id']}",
            heldout=None if held is None else (held["gamma"], held["gamma_sem"]),
        )
    except Exception as exc:  # a plot must not lose a finished run
        print(f"flock-opt: warning: plotting failed: {exc}", file=sys.stderr)
    if not args.quiet:
        print(_summary(result), file=sys.stderr)
    return 0


def _run_search(
    opt: Any, objective: Any, config: dict[str, Any], rundir: Any, progress: Any
) -> dict[str, Any]:
    """An ask/tell run through the driver, recorded in (and replayed from) the run directory."""
    from optimizers.driver import optimize
    from optimizers.rundir import CachedObjective

    cached = CachedObjective(objective, rundir, opt.name, progress=progress.episodes, source=opt)
    res = optimize(
        opt,
        cached,
        config["budget_episodes"],
        config["seed"],
        callbacks=[progress.batch],
        trials=config["trials"],
        heldout_trials=config["heldout_trials"],
        heldout_objective=cached.in_stage("heldout"),
    )
    return {
        "x": res.x,
        "gamma": res.gamma,
        "reason": res.gamma_reason,
        "found_feasible": res.best_seen_x is not None,
        "heldout": res.heldout,
        "evaluations": res.evaluations,
        "episodes": res.episodes,
        "stop": res.stop,
        "wall_seconds": cached.wall_seconds(),
        "generations": getattr(opt, "generations", None),
    }


def _run_policy(
    opt: Any,
    objective: Any,
    config: dict[str, Any],
    rundir: Any,
    progress: Any,
    args: argparse.Namespace,
) -> dict[str, Any]:
    """An RL run: train, take the policy's mean action, re-evaluate it on held-out trials."""
    from optimizers.heldout import evaluate_heldout, heldout_seeds
    from optimizers.rundir import CachedObjective

    def report(episodes: int) -> None:
        progress.episodes(episodes)
        progress.update(episodes, episodes, None)

    run = opt.run_policy(
        objective=objective,
        budget=config["budget_episodes"],
        rundir=rundir,
        progress=report,
        resume=bool(args.resume),
    )
    # Built after training so that its episode count includes the policy's rows.
    cached = CachedObjective(objective, rundir, opt.name, progress=progress.episodes, source=opt)
    hs = heldout_seeds(config["seed"], config["heldout_trials"], exclude=set(run.seen_seeds))
    held = evaluate_heldout(cached.in_stage("heldout"), run.x, hs)
    return {
        "x": run.x,
        "gamma": held.gamma,
        "reason": None,
        "found_feasible": True,
        "heldout": held,
        "evaluations": run.evaluations,
        "episodes": run.episodes,
        "stop": run.stop,
        "wall_seconds": cached.wall_seconds(),
        "generations": None,
    }


def _result_record(
    name: str, config: dict[str, Any], opt: Any, run: dict[str, Any]
) -> dict[str, Any]:
    """result.json: the keys of every earlier version, plus best_gamma_reason.

    best_gamma is the held-out gamma(1) of the recommendation x; null (with
    best_gamma_reason) when the search found no feasible candidate.
    """
    held = run["heldout"]
    gamma = run["gamma"]
    best_seen = getattr(opt, "best_x", None)
    x = np.asarray(run["x"])
    return {
        "optimizer": name,
        "env_id": config["env_id"],
        "seed": config["seed"],
        "best_weights": _scaled(x),
        "best_gamma": float(gamma) if math.isfinite(gamma) else None,
        "best_gamma_sem": None if held is None else held.gamma_sem,
        "feasible": bool(run["found_feasible"] and (held is None or held.feasible)),
        "evaluations": int(run["evaluations"]),
        "episodes": int(run["episodes"]),
        "wall_seconds": run["wall_seconds"],
        # Beyond the required keys:
        "x": [float(v) for v in x],
        "budget_episodes": config["budget_episodes"],
        "trials": config["trials"],
        "env_kwargs": config["env_kwargs"],
        "hyperparameters": dict(getattr(opt, "hyperparameters", config["hyperparameters"])),
        "heldout": None if held is None else held.to_dict(),
        "heldout_episodes": 0 if held is None else held.trials,
        "best_seen_gamma": getattr(opt, "best_fitness", None),
        "best_seen_weights": None if best_seen is None else _scaled(np.asarray(best_seen)),
        "best_gamma_reason": run["reason"],
        "stop": _jsonable(run["stop"]),
        "generations": run["generations"],
    }


def _jsonable(value: Any) -> Any:
    try:
        json.dumps(value)
        return value
    except TypeError:
        return json.loads(json.dumps(value, default=str))


def _make_optimizer(name: str, objective: Any, config: dict[str, Any]) -> Any:
    """Build the optimiser from the registry; bad hyperparameters -> UsageError."""
    from optimizers.budget import budget_hyperparameters
    from optimizers.registry import make_optimizer
    from optimizers.rl import register_rl

    register_rl()
    hp = budget_hyperparameters(
        name, config["hyperparameters"], config["budget_episodes"], config["trials"]
    )
    try:
        return make_optimizer(
            name,
            dim=objective.dim,
            lower=objective.lower,
            upper=objective.upper,
            seed=config["seed"],
            **hp,
        )
    except (TypeError, ValueError) as exc:
        raise UsageError(f"bad hyperparameters for {name!r}: {exc}") from exc


def _estimate_episodes(opt: Any, trials: int) -> int | None:
    """Rough episodes of a GA run without a budget (for the progress bar only)."""
    hp = getattr(opt, "hyperparameters", {})
    if "generations" in hp and "population" in hp:
        per_gen = 2 * hp.get("n_crossover", 1) + hp.get("n_local", 2) + hp.get("n_global", 1)
        per_gen += hp["population"]
        return int((hp["generations"] * per_gen + 2 * hp["population"]) * trials)
    return None


def _summary(result: dict[str, Any]) -> str:
    w = ", ".join(f"{v:.3f}" for v in result["best_weights"][:8])
    if result.get("best_gamma") is None:
        gamma = f"no gamma ({result.get('best_gamma_reason') or 'nothing feasible'})"
    else:
        sem = result.get("best_gamma_sem")
        gamma = f"{result['best_gamma']:.4f}" + ("" if sem is None else f" +- {sem:.4f}")
    return (
        f"{result['optimizer']} on {result['env_id']}: held-out gamma(1) = {gamma}, J = ({w}), "
        f"feasible = {result['feasible']}, {result['evaluations']} evaluations, "
        f"{result['episodes']} episodes, {result['wall_seconds']:.1f} s"
    )


# --------------------------------------------------------------------- evaluate


def add_evaluate_parser(subparsers: Any) -> None:
    """Add the `evaluate` subcommand."""
    p = subparsers.add_parser(
        "evaluate",
        help="simulate one weight vector: gamma(n), FC, breaking-up rate, R^3(n), plots",
        description="Evaluate weights J on many trials and draw gamma(n) and the angular map.",
    )
    p.add_argument("--env", default=DEFAULT_ENV, help=f"gymnasium id (default {DEFAULT_ENV})")
    p.add_argument("--weights", required=True, type=_weights, help="a,b,c (metric) or a,b,c,d")
    p.add_argument("--trials", type=_int, default=64, help="trials M (64)")
    p.add_argument("--nmax", type=_int, default=25, help="largest rank n (25)")
    p.add_argument("--out", required=True, help="output directory for the plots and JSON")
    p.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    p.add_argument("--seed", type=_int, default=0, help="seed of the trial seeds (0)")
    p.add_argument(
        "--border",
        choices=BORDERS,
        default=None,
        help="border method of gamma (default the env's, normally none)",
    )
    p.add_argument("--backend", choices=("local", "process", "ray"), default="local")
    p.add_argument("--workers", type=_int, default=None)
    p.add_argument("--ray-address", default=None)
    p.add_argument("--env-kwarg", action="append", metavar="KEY=VALUE")
    _view().add_record_argument(p, "the evaluation")
    p.set_defaults(func=cmd_evaluate)


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Run `flock-opt evaluate`; returns the exit code."""
    from optimizers.heldout import heldout_seeds

    _check_backend(args)
    _positive("--trials", args.trials)
    _positive("--nmax", args.nmax)
    _positive("--seed", args.seed, 0)
    env_kwargs = _key_values(args.env_kwarg, "--env-kwarg")
    out = Path(args.out)
    config = {"env_id": args.env, "trials": args.trials, "env_kwargs": env_kwargs}
    objective = _objective(config, args, n_max=args.nmax, border=args.border)
    J = np.asarray(args.weights, dtype=np.float64)
    K = objective.n_weights
    if J.size != K and J.size != objective.dim:
        objective.close()
        raise UsageError(
            f"--weights: {args.env} needs {K} weights "
            f"({'J1..J4' if K == 4 else 'J1,J2,J3'}), got {J.size}"
        )
    if J.size == K and objective.dim != K:  # per-agent env: the same J for every agent
        J = np.tile(J, objective.dim // K)
    try:
        _writable_dir(out, "--out")  # before the simulation, not after it
    except UsageError:
        objective.close()
        raise
    seeds = heldout_seeds(args.seed, args.trials)
    t0 = time.perf_counter()
    try:
        stats = objective.evaluate_weights(J, seeds=seeds, n_max=args.nmax)
    finally:
        objective.close()
    wall = time.perf_counter() - t0
    record = {
        "env_id": args.env,
        "env_kwargs": env_kwargs,
        "border": objective.border,
        **stats.to_dict(),
        "seed": args.seed,
        "wall_seconds": wall,
    }
    with open(out / "evaluate.json", "w", encoding="utf-8") as fh:
        json.dump(record, fh, indent=2)
        fh.write("\n")
    _plot_evaluation(stats, out, title=f"{args.env} J={','.join(f'{v:g}' for v in args.weights)}")
    if args.record:  # the first trials once more, recorded (optimizers.view)
        _view().record_trials(
            out, params=objective.params, weights=J, seeds=seeds, count=args.record,
            env_id=args.env, n_max=args.nmax, border=objective.border,
            headline={"trials": stats.trials, "gamma(1) =": float(stats.gamma[0]),
                      "FC =": stats.fc, "breaking-up rate =": stats.breakup_rate},
            command="flock-opt " + " ".join(getattr(args, "argv", [])),
        )  # fmt: skip
    if args.json:
        print(json.dumps(record))
    else:
        print(f"{args.env}, J = {args.weights}, {stats.trials} trials, {wall:.1f} s")
        print(f"FC = {stats.fc:.4f}, breaking-up rate = {stats.breakup_rate:.4f}")
        print(" n   gamma(n)   95% CI               R^3(n) m^3")
        for i, n in enumerate(stats.n):
            print(
                f"{n:2d}   {stats.gamma[i]:.4f}   [{stats.gamma_ci_low[i]:.4f}, "
                f"{stats.gamma_ci_high[i]:.4f}]   {stats.r3[i]:.3f}"
            )
        print(f"plots and evaluate.json in {out}")
    return 0


def _plot_evaluation(stats: Any, out: Path, title: str) -> None:
    """gamma_n.png, r3.png and angular_map.png (Mollweide) into `out`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flock_env import measures

    n = stats.n
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.errorbar(
        n,
        stats.gamma,
        yerr=1.96 * stats.gamma_sem,
        fmt="o-",
        capsize=3,
        label="gamma(n), 95% CI",
    )
    ax.axhline(1.0 / 3.0, color="grey", ls="--", lw=0.8, label="isotropy 1/3")
    ax.set_xlabel("n (n-th nearest neighbour)")
    ax.set_ylabel("gamma(n)")
    ax.set_title(title, fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "gamma_n.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(n, stats.r3, "o-")
    ax.set_xlabel("n")
    ax.set_ylabel("R^3(n) (m^3), final states")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "r3.png", dpi=110)
    plt.close(fig)

    phi, alpha = measures.angular_map(stats.X, stats.V)  # degrees, (M, N)
    fig = plt.figure(figsize=(7, 4))
    ax = fig.add_subplot(111, projection="mollweide")
    ax.scatter(np.radians(alpha.ravel()), np.radians(phi.ravel()), s=2, alpha=0.3)
    ax.grid(True)
    ax.set_title(
        f"nearest-neighbour directions (x = heading), {stats.trials} trials' final states",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(out / "angular_map.png", dpi=110)
    plt.close(fig)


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
    from optimizers.rundir import ResumeError, RunDirLocked

    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # here, not at exit, so that a closed pipe is caught below
        return code
    except (UsageError, ResumeError, RunDirLocked) as exc:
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


if __name__ == "__main__":
    # Run the imported module's main, not this __main__ copy: the subcommands are
    # looked up as "optimizers.cli:..." and raise that module's UsageError.
    from optimizers.cli import main as _main

    sys.exit(_main())
