"""The sphere border from the kept neighbours against a second search, in `common.observe`.

    .venv/bin/python -m benchmarks.sphere_kept [--model topological] [--n-max 25]

`reproduce.observe.observe_batch` measures the borders none, sphere and
sphere_only on the same runs. From `SPHERE_FROM_KEPT_N` ranks on it measures
the sphere border from the neighbours that each interval's snapshot kept
(`measures.gamma_sphere_of`); below, by a second search
(`measures.gamma_profile`). Here both paths observe the same 128 trials
(J of a topological GA optimum, or the paper's metric optimum), alternated
`--repeats` times in this process; printed: every wall time, the best of each,
their ratio (kept / searched), and whether every trial's gamma(n) is identical.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from optimizers.experiments.reproduce import common
from optimizers.experiments.reproduce import observe as observe_module
from optimizers.experiments.reproduce.settings import Settings

CASES = {
    "topological": ([0.08, 1.0, 0.47, 0.07], {"reading": "collision-free"}),
    "metric": ([0.19, 0.895, 1.0], {}),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", choices=sorted(CASES), default="topological")
    ap.add_argument("--n-max", type=int, default=25)
    ap.add_argument("--trials", type=int, default=128)
    ap.add_argument("--repeats", type=int, default=4)
    args = ap.parse_args()
    settings = Settings(out=Path("."), progress=False)
    J, ov = CASES[args.model]
    params = common.model_params(args.model, settings, **ov)
    seeds = list(range(args.trials))
    real_threshold = observe_module.SPHERE_FROM_KEPT_N
    common.observe(params, J, seeds[:8], settings)  # compile / load the kernels
    times: dict[str, list[float]] = {"searched": [], "kept": []}
    gammas: dict[str, Any] = {}
    try:
        for _ in range(args.repeats):
            for mode in times:
                # The threshold decides the path: 1 keeps from every n_max, above it never.
                observe_module.SPHERE_FROM_KEPT_N = 1 if mode == "kept" else args.n_max + 1
                t = time.perf_counter()
                tr = common.observe(params, J, seeds, settings, n_max=args.n_max)
                times[mode].append(time.perf_counter() - t)
                gammas[mode] = {b: tr.by_border[b].gamma for b in tr.by_border}
    finally:
        observe_module.SPHERE_FROM_KEPT_N = real_threshold
    same = all(
        np.array_equal(gammas["kept"][b], gammas["searched"][b], equal_nan=True)
        for b in gammas["kept"]
    )
    best = {k: min(v) for k, v in times.items()}
    print(f"{args.model} n_max {args.n_max}, {args.trials} trials, borders {settings.borders}")
    for k, v in times.items():
        print(f"  {k:9s} " + " ".join(f"{x:6.2f}" for x in v) + f"   best {best[k]:.2f} s")
    print(f"  kept / searched {best['kept'] / best['searched']:.3f}; identical gamma: {same}")


if __name__ == "__main__":
    main()
