"""A/B timing of the frame kernels against an older `_kernels.py`, in one process.

On a shared machine single timings drift by tens of percent; a candidate and
the code it replaces, alternated in one process, see the same load. The old
module is imported from a file under another name (numba compiles it without
caching), e.g.:

    git show 4a5a28d:flock_env/_kernels.py > /tmp/kernels_old.py
    .venv/bin/python -m benchmarks.ab_kernels /tmp/kernels_old.py [--B 16] [--model metric]

It prints the largest difference of the final states and the rates of both,
one thread (`driver="serial"`, timed by process time: the work done) and the
default driver (wall time), best of --repeats alternated calls of 20 frames.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time

import numpy as np

from flock_env import _kernels, dynamics
from flock_env.params import MetricParams, TopologicalParams


def _load(path: str) -> object:
    """The module in `path` with numba's on-disk cache off (cache=True -> False)."""
    with open(path) as f:
        text = f.read().replace("cache=True", "cache=False")
    spec = importlib.util.spec_from_loader("kernels_old", loader=None)
    assert spec is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["kernels_old"] = module
    exec(compile(text, path, "exec"), module.__dict__)
    return module


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", help="path of the older flock_env/_kernels.py")
    ap.add_argument("--B", type=int, default=16)
    ap.add_argument("--N", type=int, default=100)
    ap.add_argument("--model", choices=("metric", "topological"), default="metric")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    old = _load(args.old)
    B, N = args.B, args.N
    topo = args.model == "topological"
    p = TopologicalParams(n_agents=N) if topo else MetricParams(n_agents=N)
    state = dynamics.initial_state(p, B, np.random.default_rng(0))
    X, V = state[0], state[1]
    r0 = state[2] if topo else np.zeros((B, N))
    J = np.random.default_rng(1).uniform(0.0, 1.0, (B, N, p.n_weights))
    run = dynamics.simulate(X, V, J, p, 100, r0=r0 if topo else None)  # a flown state
    X, V = run.X, run.V
    model, n_c, R = (1, p.n_c, 0.0) if topo else (0, 0, p.R)  # type: ignore[union-attr]

    def call(module: object, driver: str) -> tuple[np.ndarray, ...]:
        return module.run(model, X, V, J, r0, R, p.R0, p.eta, n_c, False, 20, driver)  # type: ignore[attr-defined]

    a, b = call(_kernels, "serial"), call(old, "serial")
    print(f"load {os.getloadavg()[0]:.2f}; {args.model}, B = {B}, N = {N}, 20 frames per call")
    print(f"max |X new - X old| {np.abs(a[0] - b[0]).max():.2e}, "
          f"|V| {np.abs(a[1] - b[1]).max():.2e}")  # fmt: skip
    for driver, clock in (("serial", time.process_time), ("auto", time.perf_counter)):
        best = {"old": np.inf, "new": np.inf}
        for _ in range(args.repeats):  # alternated: both see the same load
            for name, module in (("old", old), ("new", _kernels)):
                t = clock()
                call(module, driver)
                best[name] = min(best[name], clock() - t)
        rate = {k: B * 20 / v for k, v in best.items()}
        print(f"{driver:>7}: old {rate['old']:,.0f}  new {rate['new']:,.0f} flock-frames/s  "
              f"new/old {best['old'] / best['new']:.3f}")  # fmt: skip
    print(f"load after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
