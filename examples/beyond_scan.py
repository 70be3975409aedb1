"""Scan model options (n_c, eta, R0, r0_std, ...) at fixed weights J on fresh trials.

For the search of docs/BEYOND.md ("A collision-free topological flock with
gamma(1) >= 0.6?"): each (setting, J) pair is one `FlockObjective.evaluate_weights`
call (the code behind `flock-opt evaluate`) on the held-out seeds
`heldout_seeds(--seed, --trials)`, and one JSON line of OUT: the setting, J,
FC and breaking-up rate with their Wilson 95% intervals, gamma(n) with its SE
for n = 1..--nmax, and the wall time with the 1-min load average. Pairs
already in OUT are skipped, so an interrupted scan resumes.

    nice -n 5 .venv/bin/python examples/beyond_scan.py --env Flock-Topological-v0 \\
        --env-kwarg reading=collision-free --setting "" --setting eta=4 \\
        --weights 0.848,0.882,1,0.169 --trials 64 --nmax 10 --out runs/beyond/scan.jsonl

A setting is "" (the base) or comma-separated KEY=VALUE model overrides on top
of the --env-kwarg ones (values parsed as JSON where they can be, as by
`flock-opt --env-kwarg`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from optimizers import heldout_seeds
from optimizers.cli import key_values as _key_values
from optimizers.evaluation.objective import FlockObjective
from optimizers.evaluation.stats import wilson_rate as rate


def parse_setting(text: str) -> dict[str, Any]:
    """Parse a setting: `eta=4,n_c=8` -> {"eta": 4, "n_c": 8}; the empty string -> {}."""
    items = [s for s in text.split(",") if s.strip()]
    return _key_values(items, "--setting")


def evaluate(
    env_id: str,
    base: dict[str, Any],
    setting: dict[str, Any],
    J: list[float],
    trials: int,
    seed: int,
    n_max: int,
) -> dict[str, Any]:
    """One (setting, J) on `trials` held-out trials; a JSON-ready record.

    Returns:
        {"setting", "J", "trials", "seed", "fc", "breakup" (rate dicts with
        Wilson intervals), "gamma", "gamma_sem" (lists of length n_max),
        "wall_seconds", "load"}.
    """
    obj = FlockObjective(env_id, trials=trials, n_max=n_max, **{**base, **setting})
    seeds = heldout_seeds(seed, trials)
    t0 = time.perf_counter()
    try:
        stats = obj.evaluate_weights(np.asarray(J, dtype=np.float64), seeds=seeds, n_max=n_max)
    finally:
        obj.close()
    wall = time.perf_counter() - t0
    gt = stats.gamma_trials  # (M, n_max)
    collided = stats.fc * trials
    # evaluate_weights gives rates; the flags are needed for the intervals.
    fc = rate(np.arange(trials) < round(collided))
    bu = rate(np.arange(trials) < round(stats.breakup_rate * trials))
    return {
        "env_id": env_id,
        "base": base,
        "setting": setting,
        "J": [float(v) for v in J],
        "trials": trials,
        "seed": seed,
        "fc": fc,
        "breakup": bu,
        "gamma": [float(v) for v in stats.gamma],
        "gamma_sem": [float(v) for v in stats.gamma_sem],
        "gamma_valid_trials": [int(v) for v in np.isfinite(gt).sum(axis=0)],
        "wall_seconds": wall,
        "load": os.getloadavg()[0],
    }


def _key(rec: dict[str, Any]) -> str:
    return json.dumps([rec["setting"], [round(v, 6) for v in rec["J"]], rec["trials"], rec["seed"]])


def main(argv: list[str] | None = None) -> int:
    """Run the scan; print one line per pair."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", default="Flock-Topological-v0")
    ap.add_argument("--env-kwarg", action="append", metavar="KEY=VALUE", default=[])
    ap.add_argument("--setting", action="append", default=None, help='"" or "k=v,k=v"')
    ap.add_argument("--weights", action="append", required=True, help="a,b,c,d (repeatable)")
    ap.add_argument("--trials", type=int, default=64)
    ap.add_argument("--seed", type=int, default=101, help="held-out seed stream (101)")
    ap.add_argument("--nmax", type=int, default=10)
    ap.add_argument("--out", type=Path, required=True, help="JSON-lines file (appended)")
    args = ap.parse_args(argv)
    base = _key_values(args.env_kwarg, "--env-kwarg")
    settings = [parse_setting(s) for s in (args.setting or [""])]
    weights = [[float(v) for v in w.split(",")] for w in args.weights]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    done = set()
    if args.out.exists():
        for line in args.out.read_text(encoding="utf-8").splitlines():
            if line.strip():
                done.add(_key(json.loads(line)))
    for setting in settings:
        for J in weights:
            probe = {"setting": setting, "J": J, "trials": args.trials, "seed": args.seed}
            if _key(probe) in done:
                continue
            rec = evaluate(args.env, base, setting, J, args.trials, args.seed, args.nmax)
            with open(args.out, "a", encoding="utf-8") as fh:
                fh.write(json.dumps(rec) + "\n")
            g = rec["gamma"]
            print(
                f"{json.dumps(setting):32s} J={J} FC={rec['fc']['p']:.3f} "
                f"BU={rec['breakup']['p']:.3f} g1={g[0]:.3f}+-{rec['gamma_sem'][0]:.3f} "
                f"g6={g[min(5, len(g) - 1)]:.3f} {rec['wall_seconds']:.0f}s load {rec['load']:.1f}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
