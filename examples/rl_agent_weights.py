"""Agent-dependent interaction weights J^(i) learnt by PPO with a parameter-shared policy.

The paper's open question ("Symmetry breaking in the space of interactions"):
if every agent i had its own (J_1^(i), J_2^(i), J_3^(i)), would the optimum
break the symmetry, and how would J_k(theta, phi) depend on the agent's
position in the flock? A GA over 3N weights is out of reach; here one small
network, shared by all agents (optimizers.rl.shared_policy.SharedAgentPolicy),
maps each agent's own observation (its position and neighbour distances in
the flock's frame, its speed and heading) to its weights, every 0.1 s. It is
trained with PPO (stable-baselines3, the registry's "ppo-shared", run by
`optimizers.run` as `flock-opt optimize` runs it: the budget in episodes,
history.csv, checkpoints, model.zip, result.json) on Flock-Metric-PerAgent-v0 and
Flock-Topological-PerAgent-v0.

Then, on the same held-out seeds (flocks never seen in training), with the
events not terminating the episode (so every trial flies its full 8 s, as
in the paper's measurements):
    policy         the trained policy, deterministic (the mean weights)
    constant-best  the best constant J of the black-box optimisers (the
                   best held-out run of a `flock-opt compare` directory, or
                   --baseline-weights), the same for every agent
    constant-mean  the policy's own mean weights, averaged over agents and
                   time, the same for every agent: does the agent dependence
                   matter, or only the average?
gamma(n) for n = 1..10 (mean over the 80 samples, then over trials), the
collision rate FC and the breaking-up rate are reported (results.json,
results.md, gamma_n.png), and J_k(theta, phi) is drawn (j_theta_phi.png):
each agent's share of weight k, J_k^(i) / sum_k' J_k'^(i) (only the ratios
of an agent's weights matter, SPEC section 2), against its position angle in
the flock frame (theta from the heading, phi around it), averaged over
agents, steps and held-out trials in equal-area bins; j_theta.png gives the
front-to-back profile. The library parts: `optimizers.rl.rollout` (flying the
held-out trials with a controller) and `optimizers.rl.agent_weights` (shares,
angles, profiles); this script trains, compares and reports.

    python examples/rl_agent_weights.py --budget 400 --out runs/rl-agent-weights \\
        --compare-metric runs/compare-metric --compare-topological runs/compare-topological

Re-running continues an interrupted training (checkpoints) and skips a
finished one.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from optimizers.rl.agent_weights import theta_phi_maps, theta_profile
from optimizers.rl.rollout import Rollout, constant_controller, policy_controller, rollout

ENVS = {"metric": "Flock-Metric-PerAgent-v0", "topological": "Flock-Topological-PerAgent-v0"}
#: Fallback constant J when no comparison directory is given: the paper's best
#: metric GA run (SPEC section 7); for the topological model the paper gives
#: only the order J2 > J3 > J4 > J1, so this is an ordering-only guess.
FALLBACK_J = {"metric": (0.190, 0.895, 1.0), "topological": (0.25, 1.0, 0.75, 0.5)}
WEIGHT_NAMES = {
    "metric": ("J1 cohesion", "J2 alignment", "J3 separation"),
    "topological": ("J1 topo cohesion", "J2 topo alignment", "J3 separation", "J4 global coh."),
}


def baseline_weights(model: str, compare_dir: str | None) -> tuple[list[float], str]:
    """The best constant J of a `flock-opt compare` directory (its per_run.csv), or the fallback.

    Returns:
        (weights scaled to max 1, a description of where they come from).
    """
    if not compare_dir:
        return list(FALLBACK_J[model]), "fallback (no comparison directory given)"
    path = Path(compare_dir) / "per_run.csv"
    with open(path, encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise ValueError(f"{path} has no finished runs")
    feasible = [r for r in rows if r["feasible"] == "1"] or rows
    best = max(feasible, key=lambda r: float(r["heldout_gamma"]))
    how = (
        f"best held-out run of {compare_dir}: {best['optimizer']} seed {best['seed']}, "
        f"held-out gamma(1) {float(best['heldout_gamma']):.4f}"
        + ("" if best["feasible"] == "1" else " (no feasible run; best infeasible)")
    )
    return [float(v) for v in best["best_weights"].split(";")], how


def train(
    model: str,
    args: argparse.Namespace,
    out: Path,
    env_kwargs: dict[str, Any],
    init_J: list[float] | None,
) -> tuple[Any, dict[str, Any]]:
    """Train (or resume, or load) the shared policy; returns (PPO model, train record).

    out/ppo-shared is an ordinary `flock-opt optimize --optimizer ppo-shared`
    run (history.csv, checkpoints, model.zip, result.json); train.json adds the
    timesteps and the mean weights of x per weight.
    """
    from stable_baselines3 import PPO

    from optimizers import RunConfig, run

    policy_kwargs: dict[str, Any] = {"log_std_init": float(args.log_std_init)}
    if init_J is not None:  # scaled into the action box: only the ratios matter
        policy_kwargs["action_bias_init"] = (0.999 * np.asarray(init_J) / max(init_J)).tolist()
    hp = {
        "n_envs": args.n_envs,
        "eval_episodes": args.eval_episodes,
        "checkpoint_episodes": args.checkpoint_episodes,
        "learning_rate": args.learning_rate,
        "net_arch": [args.hidden, args.hidden],
        "policy_kwargs": policy_kwargs,
        "algo_kwargs": {"n_steps": args.n_steps, "batch_size": args.batch_size},
    }
    path = out / "ppo-shared"
    config = RunConfig(
        "ppo-shared",
        env_id=ENVS[model],
        env_kwargs=env_kwargs,
        hyperparameters=hp,
        budget_episodes=args.budget,
        trials=1,
        heldout_trials=args.heldout_trials,
        seed=args.seed,
        out=path,
    )
    result = run(config, resume=(path / "config.json").is_file(), quiet=args.quiet)
    K = len(WEIGHT_NAMES[model])
    record = {
        "env_id": ENVS[model],
        "budget": args.budget,
        "seed": args.seed,
        "env_kwargs": env_kwargs,
        "hyperparameters": dict(result.hyperparameters),
        "timesteps": json.loads((path / "rl_state.json").read_text())["timesteps"],
        "episodes": result.episodes,
        "wall_seconds": result.wall_seconds,
        "mean_weights": np.asarray(result.x).reshape(-1, K).mean(axis=0).tolist(),
        "heldout_gamma": result.best_gamma,
    }
    (path / "train.json").write_text(json.dumps(record, indent=2) + "\n")
    return PPO.load(str(path / "model.zip"), device="cpu"), record


def figures(
    ro: Rollout, results: dict[str, dict[str, Any]], names: tuple[str, ...], title: str, out: Path
) -> None:
    """gamma_n.png (the controllers' gamma(n)), j_theta_phi.png and j_theta.png (the policy's)."""
    from matplotlib.figure import Figure  # no pyplot, no backend chosen

    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot(111)
    for name, st in results.items():
        g, s = np.asarray(st["gamma"]), np.asarray(st["gamma_sem"])
        lab = f"{name} (FC {st['fc']:.2f}, break-up {st['breakup_rate']:.2f})"
        ax.errorbar(np.arange(1, g.size + 1), g, yerr=1.96 * s, fmt="o-", capsize=3, label=lab)
    ax.axhline(1 / 3, color="grey", ls="--", lw=0.8, label="isotropy 1/3")
    ax.set(xlabel="n (n-th nearest neighbour)", ylabel="gamma(n)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "gamma_n.png", dpi=110)

    assert ro.actions is not None and ro.rel is not None
    p_edges, t_edges, means = theta_phi_maps(ro.actions, ro.rel)
    fig = Figure(figsize=(4.2 * len(means), 3.8))
    for k, mean in enumerate(means):
        ax = fig.add_subplot(1, len(means), k + 1)
        im = ax.pcolormesh(p_edges, t_edges, mean.T, shading="flat", cmap="viridis")
        fig.colorbar(im, ax=ax, shrink=0.85)
        ax.set(
            xlabel="phi (deg), azimuth around the heading", ylabel="cos theta  (+1 front, -1 back)"
        )
        ax.set_title(f"share of {names[k]}", fontsize=9)
    fig.suptitle(f"{title}: trained policy", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "j_theta_phi.png", dpi=110)

    prof = theta_profile(ro.actions, ro.rel)
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot(111)
    for k, row in enumerate(prof["profile"]):
        ax.plot(prof["cos_theta_bins"], row, "o-", label=names[k])
    ax.set(
        xlabel="cos theta of the agent's position (+1 front of the flock, -1 back)",
        ylabel="mean share J_k / sum J",
    )
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "j_theta.png", dpi=110)


def run_model(model: str, args: argparse.Namespace, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """Train and compare for one model; writes out/<model>/ and returns its record."""
    from flock_env.envs.settings import make_settings
    from optimizers.evaluation.heldout import heldout_seeds

    out = Path(args.out) / model
    out.mkdir(parents=True, exist_ok=True)
    given = getattr(args, f"baseline_{model}")
    if given:
        J_best, how = [float(v) for v in given.split(",")], f"--baseline-{model}"
    else:
        J_best, how = baseline_weights(model, getattr(args, f"compare_{model}"))
    t0 = time.perf_counter()
    ppo, record = train(model, args, out, env_kwargs, None if args.init == "middle" else J_best)
    settings = make_settings(model, per_agent=True, **env_kwargs)
    N, names = settings.params.n_agents, WEIGHT_NAMES[model][: settings.n_weights]
    seeds = heldout_seeds(args.seed, args.heldout_trials)
    t1 = time.perf_counter()
    controllers = {
        "policy": policy_controller(ppo),
        "constant-best": constant_controller(J_best, N),
        "constant-mean": constant_controller(record["mean_weights"], N),
    }
    rollouts = {
        name: rollout(ENVS[model], seeds, c, env_kwargs, record=name == "policy")
        for name, c in controllers.items()
    }
    results = {name: ro.stats() for name, ro in rollouts.items()}
    title = f"{ENVS[model]}: PPO shared policy ({args.budget} episodes) vs constant J"
    figures(rollouts["policy"], results, names, title, out)
    rec = {
        "model": model,
        "env_id": ENVS[model],
        "env_kwargs": env_kwargs,
        "budget": args.budget,
        "seed": args.seed,
        "heldout_seeds": seeds,
        "baseline_weights": J_best,
        "baseline_source": how,
        "policy_mean_weights": record["mean_weights"],
        "train": record,
        "results": results,
        "j_theta": theta_profile(rollouts["policy"].actions, rollouts["policy"].rel),
        "train_seconds": record["wall_seconds"],
        "eval_seconds": time.perf_counter() - t1,
        "wall_seconds": time.perf_counter() - t0,
    }
    (out / "results.json").write_text(json.dumps(rec, indent=2) + "\n")
    (out / "results.md").write_text(markdown(rec))
    return rec


def markdown(rec: dict[str, Any]) -> str:
    """A results.md table of one model."""
    fmt = ", ".join
    n_max = len(next(iter(rec["results"].values()))["gamma"])
    ranks = [i for i in (0, 1, 3, 5, 9) if i < n_max]
    lines = [
        f"# {rec['env_id']}: shared PPO policy vs constant J",
        "",
        f"Training budget {rec['budget']} episodes (seed {rec['seed']}), "
        f"{len(rec['heldout_seeds'])} held-out trials, events recorded but not terminating.",
        f"constant-best J = ({fmt(f'{v:.3f}' for v in rec['baseline_weights'])}): "
        f"{rec['baseline_source']}.",
        f"constant-mean J = ({fmt(f'{v:.3f}' for v in rec['policy_mean_weights'])}): "
        "the policy's mean weights.",
        "",
        "| controller | " + " | ".join(f"gamma({i + 1})" for i in ranks) + " | FC | break-up |",
        "|---|" + "---|" * (len(ranks) + 2),
    ]
    for name, st in rec["results"].items():
        cells = " | ".join(f"{st['gamma'][i]:.3f} ± {st['gamma_sem'][i]:.3f}" for i in ranks)
        lines.append(f"| {name} | {cells} | {st['fc']:.3f} | {st['breakup_rate']:.3f} |")
    prof = np.asarray(rec["j_theta"]["profile"])
    front_back = "; ".join(
        f"J{k + 1} {prof[k, -2:].mean():.3f} vs {prof[k, :2].mean():.3f}"
        for k in range(prof.shape[0])
    )
    lines += [
        "",
        "Spread over agents of the weight shares J_k / sum J (std, mean over steps): "
        f"({fmt(f'{v:.3f}' for v in rec['j_theta']['spread'])}).",
        f"Front (cos theta > 0.67) vs back (< -0.67) mean share per weight: {front_back}",
        f"Training {rec['train_seconds']:.0f} s, evaluation {rec['eval_seconds']:.0f} s.",
        "",
    ]
    return "\n".join(lines)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The example's flags (see the module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add = p.add_argument
    add("--models", default="metric,topological", help="metric,topological")
    add("--budget", type=int, default=400, help="training episodes per model (400)")
    add("--seed", type=int, default=0)
    add("--out", default="runs/rl-agent-weights")
    add("--compare-metric", default=None, help="flock-opt compare dir (metric)")
    add("--compare-topological", default=None, help="compare dir (topological)")
    add("--baseline-metric", default=None, help="constant J a,b,c (metric)")
    add("--baseline-topological", default=None, help="constant J a,b,c,d")
    add("--heldout-trials", type=int, default=32)
    add(
        "--init",
        choices=("baseline", "middle"),
        default="baseline",
        help="start the policy's mean at the constant-best J (default) or at 0.5",
    )
    add("--log-std-init", type=float, default=-2.0, help="initial log std (-2)")
    add("--hidden", type=int, default=64, help="hidden units of the shared MLP")
    add("--n-envs", type=int, default=2)
    add("--n-steps", type=int, default=320, help="PPO rollout steps per env")
    add("--batch-size", type=int, default=64)
    add("--learning-rate", type=float, default=3e-4)
    add("--eval-episodes", type=int, default=4)
    add("--checkpoint-episodes", type=int, default=32)
    add("--env-kwarg", action="append", metavar="KEY=VALUE", default=[])
    add("--quiet", action="store_true")
    args = p.parse_args(argv)
    args.models = [m.strip() for m in args.models.split(",") if m.strip()]
    bad = [m for m in args.models if m not in ENVS]
    if bad:
        p.error(f"unknown model(s) {bad}; choose from {sorted(ENVS)}")
    if args.budget < 1 or args.heldout_trials < 2:
        p.error("--budget must be >= 1 and --heldout-trials >= 2")
    return args


def main(argv: list[str] | None = None) -> int:
    """Train and compare every model asked for; prints results.md unless --quiet."""
    from optimizers.cli import key_values

    args = parse_args(argv)
    env_kwargs = key_values(args.env_kwarg, "--env-kwarg")
    for model in args.models:
        rec = run_model(model, args, env_kwargs)
        if not args.quiet:
            print((Path(args.out) / model / "results.md").read_text())
            print(f"plots in {Path(args.out) / model} ({rec['wall_seconds']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
