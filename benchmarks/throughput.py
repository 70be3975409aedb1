"""Throughput of flock_env.dynamics.simulate against the plain-numpy reference.

Run from the repository root:

    python -m benchmarks.throughput            # full run, about 1-3 minutes on 2 cores
    python -m benchmarks.throughput --quick    # a few seconds

One flock-frame is one synchronous update of all N agents of one flock, so a batch of
B flocks run for F frames is B x F flock-frames. Numba compilation is excluded by a
warm-up call before any timing. Each measurement is repeated and the best (shortest)
time is kept, the usual choice for timing compiled code on a shared machine.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from flock_env import dynamics
from flock_env.params import MetricParams, TopologicalParams
from tests.reference import reference_metric_step, reference_topological_step

FloatArray = npt.NDArray[np.float64]
Params = MetricParams | TopologicalParams


def _params(model: str, n_agents: int) -> Params:
    if model == "metric":
        return MetricParams(n_agents=n_agents)
    return TopologicalParams(n_agents=n_agents)


def _state(
    params: Params, n_flocks: int, seed: int
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
    """Initial state (package's initial_state) and random shared weights J (B, K)."""
    rng = np.random.default_rng(seed)
    out = dynamics.initial_state(params, n_flocks, rng)
    J = rng.uniform(0.0, 1.0, size=(n_flocks, params.n_weights))
    if isinstance(params, TopologicalParams):
        X, V, r0 = out
        return X, V, J, r0
    X, V = out
    return X, V, J, None


def _best_time(fn: Callable[[], object], repeats: int) -> float:
    """Shortest wall time in s of `repeats` calls of fn."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _package_time(params: Params, B: int, n_frames: int, repeats: int, seed: int = 0) -> float:
    X, V, J, r0 = _state(params, B, seed)
    return _best_time(lambda: dynamics.simulate(X, V, J, params, n_frames, r0=r0), repeats)


def _reference_time(params: Params, B: int, n_frames: int, repeats: int, seed: int = 0) -> float:
    X0, V0, J, r0 = _state(params, B, seed)

    def run() -> None:
        X, V = X0, V0
        for _ in range(n_frames):
            if r0 is None:
                X, V = reference_metric_step(X, V, J, params)
            else:
                X, V = reference_topological_step(X, V, J, r0, params)

    return _best_time(run, repeats)


def _warm_up(models: tuple[str, ...]) -> float:
    """Compile the kernels (first call) outside any timing; returns the time it took."""
    t0 = time.perf_counter()
    for model in models:
        p = _params(model, 20)
        X, V, J, r0 = _state(p, 2, 1)
        dynamics.simulate(X, V, J, p, 2, r0=r0)
        dynamics.simulate(
            X, V, np.broadcast_to(J[:, None, :], (2, 20, J.shape[1])).copy(), p, 2, r0=r0
        )
    return time.perf_counter() - t0


def _load() -> str:
    """The 1, 5 and 15 minute load averages, or "n/a" where the OS has none."""
    try:
        return ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except (AttributeError, OSError):
        return "n/a"


def main(argv: list[str] | None = None) -> None:
    """Print the throughput table and the fitted cost exponent."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short run (a few seconds)")
    parser.add_argument("--repeats", type=int, default=None, help="timings per entry")
    parser.add_argument("--threads", type=int, default=None, help="numba threads to use")
    args = parser.parse_args(argv)

    import numba

    if args.threads is not None:
        numba.set_num_threads(args.threads)

    t_start = time.perf_counter()
    quick = args.quick
    repeats = args.repeats or (2 if quick else 5)
    models = ("metric", "topological")
    batches = (1, 8, 64)
    # Package frames per batch size (fewer at B = 64 to keep the run short).
    pkg_frames = {1: 40, 8: 40, 64: 20} if quick else {1: 200, 8: 200, 64: 100}
    # Reference frames per batch size: the reference costs O(B N^2) per frame in numpy.
    ref_frames = {1: 10, 8: 3, 64: 1} if quick else {1: 40, 8: 10, 64: 3}
    sizes = (100, 300, 1000) if quick else (100, 300, 1000, 3000)

    print("flock-opt dynamics throughput (one flock-frame = all N agents updated once)")
    print(
        f"numpy {np.__version__}, numba {numba.__version__}, "
        f"numba threads {numba.get_num_threads()}, cpus {os.cpu_count()}, "
        f"best of {repeats}{', --quick' if quick else ''}"
    )
    print(f"load average before: {_load()}  (other processes on the machine skew timings)")
    print(f"warm-up (numba compilation, untimed below): {_warm_up(models):.1f} s")
    print()

    print("N = 100: package simulate vs numpy reference, flock-frames per second")
    header = (
        f"{'model':<12}{'B':>4}  {'package fr/s':>14}{'frames':>8}  "
        f"{'reference fr/s':>15}{'frames':>8}  {'speed-up':>9}"
    )
    print(header)
    print("-" * len(header))
    for model in models:
        p = _params(model, 100)
        for B in batches:
            t_pkg = _package_time(p, B, pkg_frames[B], repeats)
            t_ref = _reference_time(p, B, ref_frames[B], repeats)
            rate_pkg = B * pkg_frames[B] / t_pkg
            rate_ref = B * ref_frames[B] / t_ref
            print(
                f"{model:<12}{B:>4}  {rate_pkg:>14,.0f}{pkg_frames[B]:>8}  "
                f"{rate_ref:>15,.0f}{ref_frames[B]:>8}  {rate_pkg / rate_ref:>8.1f}x"
            )
    print()

    print("Cost vs N: package simulate, B = 1")
    header = f"{'model':<12}{'N':>6}{'frames':>8}  {'ms / frame':>11}  {'flock-frames/s':>15}"
    print(header)
    print("-" * len(header))
    for model in models:
        costs = []
        for N in sizes:
            # Frames scaled as N^-2 (the expected cost), at least 10.
            n_frames = max(10, round((40 if quick else 200) * (100 / N) ** 2))
            t = _package_time(_params(model, N), 1, n_frames, repeats) / n_frames
            costs.append(t)
            print(f"{model:<12}{N:>6}{n_frames:>8}  {1e3 * t:>11.3f}  {1 / t:>15,.0f}")
        logn, logc = np.log(np.asarray(sizes, float)), np.log(np.asarray(costs))
        slope = np.polyfit(logn, logc, 1)[0]
        local = np.diff(logc) / np.diff(logn)
        local_txt = ", ".join(
            f"{a}-{b}: {s:.2f}" for a, b, s in zip(sizes[:-1], sizes[1:], local, strict=True)
        )
        print(f"{model:<12}cost ~ N^{slope:.2f} (log-log fit over all N; local {local_txt})")
    print(f"load average after: {_load()}; total {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
