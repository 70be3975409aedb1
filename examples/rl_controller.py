"""A closed-loop RL controller that sets J(t) every step, against the constant optimum J*.

Issue 16, item 4. Train (resumable; re-running a finished run only reloads it):

    nice -n 5 python examples/rl_controller.py train --algo ppo --steps 512000 \\
        --eval-every 25600 --out runs/rl-controller/ppo

(--algo ppo: shared J on Flock-Metric-v0; ppo-agent: per agent on
Flock-Metric-PerAgent-v0 through optimizers.rl.shared_policy.SharedAgentPolicy;
sac: shared J, SAC). Then compare every trained run with J* on the same
held-out trials, with paired tests, learning curves and J(t) figures:

    python examples/rl_controller.py compare --runs runs/rl-controller/ppo,... \\
        --out runs/rl-controller

compare writes OUT/compare.json, OUT/compare.md, OUT/learning_curves.png and
OUT/j_t_<run>.png (the trained policy's J(t) over held-out episodes).

Is the policy's gain feedback or a schedule? `open-loop` flies a trained run's
policy on the held-out trials, then replays its weights without reading the
flock: "schedule" gives every trial the trial-mean J(t) of step t,
"other trial's J(t)" gives trial i the recorded J(t) of trial i + 1 (mod M),
"mean J" holds the policy's mean weights constant, and each `--switch-at T`
(s) adds a two-phase protocol that uses no policy: J* until T, then pure
alignment (0.001, 0.999, 0.001); all paired with J* and with the policy
itself on the same trials:

    python examples/rl_controller.py open-loop --run runs/rl-controller/ppo \
        --out runs/rl-controller/open-loop
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from optimizers.objective import FlockObjective
from optimizers.rl.controller import (
    J_STAR,
    ControllerConfig,
    fly,
    heldout_trial_seeds,
    paired_test,
    train_controller,
)
from optimizers.rl.controller.heldout import constant_controller
from optimizers.rl.controller.train import evaluate


def _env_kwargs(items: list[str]) -> dict[str, int]:
    return {k: int(v) for k, _, v in (e.partition("=") for e in items)}


def _config(out: Path) -> ControllerConfig:
    cfg = json.loads((out / "state.json").read_text())["config"]
    cfg["out"] = Path(cfg["out"])
    return ControllerConfig(**cfg)


def cmd_train(a: argparse.Namespace) -> int:
    cfg = ControllerConfig(
        algo=a.algo, total_steps=a.steps, eval_every=a.eval_every, out=a.out, seed=a.seed,
        n_envs=a.n_envs, heldout_trials=a.heldout_trials, torch_threads=a.torch_threads,
        env_kwargs=_env_kwargs(a.env_kwarg), start=a.start,
    )  # fmt: skip
    run = train_controller(cfg, progress=None if a.quiet else sys.stderr)
    last = run.curve[-1]
    start = run.curve[0]["gamma"]
    print(f"{cfg.algo}: {run.steps:,} steps in {run.wall_s:.0f} s; held-out gamma(1) "
          f"{last['gamma']:.4f} +- {last['gamma_sem']:.4f} "
          f"(start, {cfg.start}: {start:.4f})")  # fmt: skip
    return 0


def cmd_compare(a: argparse.Namespace) -> int:
    from optimizers.rl.controller.plots import plot_j_t, plot_learning_curves

    runs = [Path(p) for p in a.runs.split(",")]
    a.out.mkdir(parents=True, exist_ok=True)
    cfgs = [_config(p) for p in runs]
    seeds = heldout_trial_seeds(cfgs[0].heldout_trials if a.trials is None else a.trials)
    kw = dict(cfgs[0].env_kwargs)
    ref = fly("Flock-Metric-v0", seeds, constant_controller(J_STAR), kw)
    # The same J* through the optimisers' objective (dropped samples left out of the mean).
    obj = FlockObjective("Flock-Metric-v0", trials=len(seeds), **kw).evaluate([J_STAR], seeds)[0]
    rows: dict[str, Any] = {"J*": {"J": list(J_STAR), **ref.summary(), "objective": obj.fitness}}
    # Chaos control: J* rounded to float32 (what a policy outputs; the untrained policy's
    # flock) differs from J* by < 1e-7 relative, yet its trajectories decorrelate within
    # the 8 s. Its paired difference is the noise floor of the paired test.
    j32 = [float(v) for v in np.asarray(J_STAR, dtype=np.float32)]
    ctl = fly("Flock-Metric-v0", seeds, constant_controller(j32), kw)
    rows["J* float32"] = {"algo": "constant", "steps": 0, "wall_s": 0.0, **ctl.summary(),
                          "paired_vs_J*": paired_test(ctl, ref)}  # fmt: skip
    flights = {}
    for p, cfg in zip(runs, cfgs, strict=True):
        run = train_controller(cfg, progress=None)  # finished: loads, does not train
        fl = evaluate(cfg, run.model, run.vecnormalize, seeds, record=True)
        flights[p.name] = fl
        rows[p.name] = {"algo": cfg.algo, "steps": run.steps, "wall_s": run.wall_s,
                        **fl.summary(), "paired_vs_J*": paired_test(fl, ref)}  # fmt: skip
        plot_j_t(fl, J_STAR, a.out / f"j_t_{p.name}.png", title=f"{p.name} ({cfg.algo})")
    plot_learning_curves({p.name: run_curve(p) for p in runs}, ref.summary(),
                         a.out / "learning_curves.png")  # fmt: skip
    (a.out / "compare.json").write_text(json.dumps({"trials": len(seeds), "rows": rows}, indent=1))
    (a.out / "compare.md").write_text(table(rows, len(seeds)))
    print(table(rows, len(seeds)))
    return 0


def replay_controller(actions: np.ndarray) -> Any:
    """callable(obs) -> the recorded weights of the next step (T, M, K): no feedback."""
    step = iter(range(actions.shape[0]))

    def act(obs: np.ndarray) -> np.ndarray:
        return np.asarray(actions[next(step)], dtype=np.float64)

    return act


#: The second phase of a two-phase protocol: alignment only (inside the squash range).
ALIGN_ONLY = (0.001, 0.999, 0.001)


def two_phase(J: Sequence[float], steps: int, switch_step: int, M: int) -> np.ndarray:
    """(steps, M, K) weights: J before step `switch_step`, ALIGN_ONLY from it on."""
    acts = np.empty((steps, M, len(J)))
    acts[:switch_step] = J
    acts[switch_step:] = ALIGN_ONLY
    return acts


def cmd_open_loop(a: argparse.Namespace) -> int:
    cfg = _config(a.run)
    if cfg.algo == "ppo-agent":
        raise SystemExit("open-loop replays shared-J policies (ppo, sac), not ppo-agent")
    seeds = heldout_trial_seeds(cfg.heldout_trials if a.trials is None else a.trials)
    kw = dict(cfg.env_kwargs)
    run = train_controller(cfg, progress=None)  # finished: loads, does not train
    pol = evaluate(cfg, run.model, run.vecnormalize, seeds, record=True)
    assert pol.actions is not None
    acts = pol.actions.astype(np.float64)  # (T, M, K)
    T, M, _ = acts.shape
    import gymnasium as gym

    # The switch times as steps, checked before the other flights are flown.
    params = gym.make(cfg.env_id, **kw).unwrapped.params  # type: ignore[attr-defined]
    dt = params.sample_every / params.frame_rate  # s per env step
    switches = [(t, round(t / dt)) for t in a.switch_at]
    for t, k in switches:
        if not 0 <= k <= T:
            raise SystemExit(f"--switch-at {t}: must lie in [0, {T * dt:g}] s")
    ref = fly("Flock-Metric-v0", seeds, constant_controller(J_STAR), kw)
    mean_j = acts.reshape(-1, acts.shape[-1]).mean(axis=0)
    flights = {
        "policy (closed loop)": pol,
        "schedule: trial-mean J(t)": fly(cfg.env_id, seeds, replay_controller(
            np.broadcast_to(acts.mean(axis=1, keepdims=True), acts.shape)), kw),
        "other trial's J(t)": fly(cfg.env_id, seeds, replay_controller(
            np.roll(acts, -1, axis=1)), kw),
        "mean J (constant)": fly(cfg.env_id, seeds, constant_controller(mean_j), kw),
    }  # fmt: skip
    for t, k in switches:
        flights[f"J* until {t:g} s, then alignment only"] = fly(
            cfg.env_id, seeds, replay_controller(two_phase(J_STAR, T, k, M)), kw
        )
    rows: dict[str, Any] = {"J*": {"J": list(J_STAR), **ref.summary()}}
    for name, fl in flights.items():
        rows[name] = {**fl.summary(), "paired_vs_J*": paired_test(fl, ref),
                      "paired_vs_policy": paired_test(fl, pol)}  # fmt: skip
    rows["mean J (constant)"]["J"] = mean_j.tolist()
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "open_loop.json").write_text(json.dumps(
        {"run": str(a.run), "trials": M, "steps": T, "rows": rows}, indent=1))  # fmt: skip
    lines = [f"{a.run}: {M} held-out trials, {T} steps", "",
             "| controller | gamma(1) +- SE | FC | break-up | diff vs J* +- SE (t p) "
             "| diff vs the policy +- SE (t p) |", "|---|---|---|---|---|---|"]  # fmt: skip
    for name, r in rows.items():
        cells = [f"{r[k]['diff']:+.4f} +- {r[k]['diff_sem']:.4f} ({r[k]['t_p']:.2g})"
                 if k in r else "-" for k in ("paired_vs_J*", "paired_vs_policy")]  # fmt: skip
        lines.append(f"| {name} | {r['gamma']:.4f} +- {r['gamma_sem']:.4f} | {r['fc']:.3f} | "
                     f"{r['breakup']:.3f} | {cells[0]} | {cells[1]} |")  # fmt: skip
    (a.out / "open_loop.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


def run_curve(path: Path) -> list[dict[str, float]]:
    from optimizers.rl.controller.train import _read_curve

    return _read_curve(path / "curve.csv")


def table(rows: dict[str, Any], trials: int) -> str:
    """The comparison as a markdown table."""
    lines = [f"Held-out: {trials} trials of heldout_seeds({2_000_003}, {trials}), paired with J*.",
             "", "| controller | steps | gamma(1) +- SE | FC | break-up | diff vs J* +- SE "
             "(t p; Wilcoxon p) | collided only / only J* (McNemar p) |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, r in rows.items():
        if name == "J*":
            lines.append(f"| J* (constant; objective {r['objective']:.4f}) | - | "
                         f"{r['gamma']:.4f} +- {r['gamma_sem']:.4f} | "
                         f"{r['fc']:.3f} | {r['breakup']:.3f} | - | - |")  # fmt: skip
            continue
        t = r["paired_vs_J*"]
        lines.append(
            f"| {name} ({r['algo']}) | {r['steps']:,} | {r['gamma']:.4f} +- {r['gamma_sem']:.4f} | "
            f"{r['fc']:.3f} | {r['breakup']:.3f} | {t['diff']:+.4f} +- {t['diff_sem']:.4f} "
            f"({t['t_p']:.2g}; {t['wilcoxon_p']:.2g}) | {t['fc_only_a']:.0f} / "
            f"{t['fc_only_ref']:.0f} ({t['fc_mcnemar_p']:.2g}) |"
        )
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train", help="train (or resume) one controller")
    t.add_argument("--algo", choices=("ppo", "ppo-agent", "sac"), default="ppo")
    t.add_argument("--steps", type=int, default=512_000, help="env steps (the budget)")
    t.add_argument("--eval-every", type=int, default=25_600)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument(
        "--start",
        choices=("jstar", "centre"),
        default="jstar",
        help="the untrained policy's action: J* or 0.5 for every weight",
    )
    t.add_argument("--n-envs", type=int, default=16)
    t.add_argument("--heldout-trials", type=int, default=128)
    t.add_argument("--torch-threads", type=int, default=1)
    t.add_argument("--out", type=Path, default=Path("runs/rl-controller/ppo"))
    t.add_argument("--env-kwarg", action="append", default=[], help="KEY=INT (tests)")
    t.add_argument("--quiet", action="store_true")
    c = sub.add_parser("compare", help="held-out comparison of trained runs with J*")
    c.add_argument("--runs", required=True, help="comma-separated run directories")
    c.add_argument("--trials", type=int, default=None, help="default: the runs' held-out trials")
    c.add_argument("--out", type=Path, default=Path("runs/rl-controller"))
    o = sub.add_parser("open-loop", help="replay a trained policy's J(t) without feedback")
    o.add_argument("--run", type=Path, required=True, help="a trained ppo or sac run directory")
    o.add_argument("--trials", type=int, default=None, help="default: the run's held-out trials")
    o.add_argument("--out", type=Path, default=Path("runs/rl-controller/open-loop"))
    o.add_argument(
        "--switch-at",
        type=float,
        action="append",
        default=[],
        help="add the protocol J* until T s, then alignment only (repeatable)",
    )
    a = ap.parse_args(argv)
    commands = {"train": cmd_train, "compare": cmd_compare, "open-loop": cmd_open_loop}
    return commands[a.cmd](a)


if __name__ == "__main__":
    raise SystemExit(main())
