"""`make demo`: simulate the paper's Case 3 weights and print gamma(n), FC and the breaking-up rate.

Run as `python -m flock_env.demo [--trials M] [--seed S] [--weights a,b,c]`.
The defaults are the GA optimum of the paper's third run, J = (0.190, 0.895, 1),
on 32 trials of the metric model with Table 1's parameters.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from flock_env.observation import run_observation
from flock_env.params import MetricParams, TopologicalParams

CASE3 = (0.190, 0.895, 1.0)


def _weights(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"weights must be numbers like 0.19,0.895,1: {text!r}"
        ) from None
    if len(values) not in (3, 4) or not all(np.isfinite(values)) or min(values) < 0:
        raise argparse.ArgumentTypeError(
            f"need 3 (metric) or 4 (topological) weights >= 0: {text!r}"
        )
    return values


def main(argv: list[str] | None = None) -> int:
    """Run the demo and print its table; returns the exit code."""
    parser = argparse.ArgumentParser(prog="python -m flock_env.demo", description=__doc__)
    parser.add_argument("--trials", type=int, default=32, help="trials (flocks), default 32")
    parser.add_argument("--seed", type=int, default=0, help="seed of the initial states")
    parser.add_argument("--weights", type=_weights, default=CASE3, help="J, default 0.19,0.895,1")
    args = parser.parse_args(argv)
    if args.trials < 1:
        parser.error("--trials must be >= 1")
    params = MetricParams() if len(args.weights) == 3 else TopologicalParams()
    model = "metric" if len(args.weights) == 3 else "topological"
    print(
        f"flock-opt demo: {model} BOIDS, J = {args.weights}, {args.trials} trials, seed {args.seed}"
    )
    print(
        f"  N = {params.n_agents}, {params.frames_per_observation} frames per trial "
        f"({params.n_samples} gamma samples), R_break = {params.break_radius:.2f} m"
    )
    t0 = time.perf_counter()
    obs = run_observation(params, args.weights, args.trials, args.seed, n_max=10)
    wall = time.perf_counter() - t0
    g = obs.gamma  # (trials, 10): each trial's gamma(n)
    mean = np.nanmean(g, axis=0)
    sem = np.nanstd(g, axis=0, ddof=1) / np.sqrt(np.sum(np.isfinite(g), axis=0))
    print("\n   n   gamma(n)   s.e.")
    for n in range(g.shape[1]):
        print(f"  {n + 1:2d}   {mean[n]:.4f}   {sem[n]:.4f}")
    print(f"\n  FC (share of trials with a collision): {obs.collided.mean():.1%}")
    print(f"  breaking-up rate:                      {obs.broke_up.mean():.1%}")
    print(f"  dropped gamma samples:                 {int(obs.dropped[:, 0].sum())}")
    print("  paper (GA run 3): gamma(1) = 0.797 with no collision; isotropy = 1/3")
    print(f"  wall time {wall:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
