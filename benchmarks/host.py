"""How steady the machine is: the spread of identical compiled calls, and its CPUs.

Run from the repository root:

    python -m benchmarks.host [--calls 2000] [--seconds 4]

It prints two tables, both on one numba thread per process:
1. the spread: `dynamics.simulate` of 16 metric flocks of N = 100 for 20 frames
   (one vector-env step's frames) called --calls times back to back on the same
   state. Percentiles of the time per call, and the smallest and largest median
   over windows of 50 consecutive calls: a host whose speed drifts in phases
   (other guests, frequency changes) shows windows far apart, which no choice
   of ours can remove, and which the best-of-blocks rates of the other
   benchmarks pick the fast end of;
2. the CPUs: the one-thread rate of metric B = 64 (flock-frames/s over --seconds)
   of one process alone, then of two processes at once. If the two CPUs were
   SMT siblings (two hardware threads of one core) each of the two would run
   well below the rate alone; separate cores give about the same rate. Then
   the rate of one process with numba's default threads, metric and
   topological B = 64, against one thread: what a second thread gives.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time

import numba
import numpy as np

from benchmarks.env_steps import CASE3
from benchmarks.throughput import Params, _params, _state
from flock_env import dynamics

#: Calls per window of table 1.
WINDOW = 50

Flocks = tuple[np.ndarray, np.ndarray, np.ndarray, Params, np.ndarray | None]


def _flocks(B: int, model: str = "metric", seed: int = 0) -> Flocks:
    """(X, V, J, params, r0) of B flocks of N = 100 with Case 3 weights, after 100 frames."""
    p = _params(model, 100)
    X, V, _, r0 = _state(p, B, seed)
    J = np.tile(CASE3[p.n_weights], (B, 1))
    run = dynamics.simulate(X, V, J, p, 100, r0=r0)
    return run.X, run.V, J, p, r0


def spread(calls: int) -> np.ndarray:
    """(calls,) wall times in s of identical 20-frame calls of 16 flocks, one thread."""
    numba.set_num_threads(1)
    X, V, J, p, _ = _flocks(16)
    dynamics.simulate(X, V, J, p, 20)
    out = np.empty(calls)
    for c in range(calls):
        t = time.perf_counter()
        dynamics.simulate(X, V, J, p, 20)
        out[c] = time.perf_counter() - t
    return out


def _rate(seconds: float, model: str, threads: int, start: object, queue: object) -> None:
    """Worker: flock-frames/s of B = 64 flocks, 20-frame calls for `seconds`.

    threads: numba threads (0: numba's default).
    """
    if threads:
        numba.set_num_threads(threads)
    X, V, J, p, r0 = _flocks(64, model)
    dynamics.simulate(X, V, J, p, 20, r0=r0)  # loaded from the cache, then warm
    start.wait()  # type: ignore[attr-defined]
    frames = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        dynamics.simulate(X, V, J, p, 20, r0=r0)
        frames += 64 * 20
    queue.put(frames / (time.perf_counter() - t0))  # type: ignore[attr-defined]


def rates(processes: int, seconds: float, model: str = "metric", threads: int = 1) -> list[float]:
    """The rates (flock-frames/s) of `processes` processes running at once (spawned)."""
    ctx = mp.get_context("spawn")
    start = ctx.Barrier(processes)
    queue = ctx.Queue()
    job = (seconds, model, threads, start, queue)
    procs = [ctx.Process(target=_rate, args=job) for _ in range(processes)]
    for pr in procs:
        pr.start()
    out = [queue.get() for _ in procs]
    for pr in procs:
        pr.join()
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--calls", type=int, default=2000, help="calls timed in table 1")
    ap.add_argument("--seconds", type=float, default=4.0, help="time per process in table 2")
    args = ap.parse_args(argv)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"host: {os.cpu_count()} CPUs, load average {load}")
    t = spread(args.calls) * 1e3
    win = np.array([np.median(t[i : i + WINDOW]) for i in range(0, t.size - WINDOW + 1, WINDOW)])
    q = np.percentile(t, [5, 25, 50, 75, 95])
    print(f"1. {args.calls} identical calls (16 metric flocks, 20 frames, 1 thread), ms per call")
    print("   p5 {:.2f}  p25 {:.2f}  median {:.2f}  p75 {:.2f}  p95 {:.2f}".format(*q))
    print(f"   medians of {win.size} windows of {WINDOW} calls: {win.min():.2f} ... {win.max():.2f}"
          f" ({win.max() / win.min():.2f}x)")  # fmt: skip
    alone = rates(1, args.seconds)[0]
    both = rates(2, args.seconds)
    print("2. one-thread rate, metric B = 64, flock-frames/s")
    print(f"   one process alone {alone:,.0f}; two at once {both[0]:,.0f} and {both[1]:,.0f}"
          f" ({sum(both) / alone:.2f}x the rate alone in total)")  # fmt: skip
    for model in ("metric", "topological"):
        one = alone if model == "metric" else rates(1, args.seconds, model)[0]
        default = rates(1, args.seconds, model, threads=0)[0]
        print(f"   {model}: default threads ({numba.config.NUMBA_NUM_THREADS}) {default:,.0f}"
              f" against one thread {one:,.0f} ({default / one:.2f}x)")  # fmt: skip
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
