"""Throughput of flock_env.dynamics.simulate against the plain-numpy reference.

Run from the repository root:

    python -m benchmarks.throughput            # full run, a few minutes on 2 cores
    python -m benchmarks.throughput --quick    # under a minute
    python -m benchmarks.throughput --clock cpu --threads 1 --no-load
                                               # per-core cost on a busy machine
    python -m benchmarks.throughput --load-only    # the under-load table alone

It prints three tables:
1. kernel rates at N = 100 (B = 1, 16, 64) beside the plain-numpy reference frame
   of tests/reference.py, and their ratio;
2. the under-load ratio: the default thread settings (with the load rule of
   `flock_env._threads`) against one numba thread, both with two busy processes
   on the machine (the benchmark starts them itself and stops them), for the
   kernel, the batch measurement and an observation interval (frames and
   measurement in one parallel region);
3. the cost per frame against N (100 ... 5,000, one flock), the fitted exponent
   and the N = 3,000 / N = 300 ratio (all pairs below `_grid.GRID_MIN_N`, cell
   lists and grid k-NN above);
4. the update schemes (`FlockParams.update`) at B = 16, N = 100 against the
   synchronous scheme, interleaved in this process (the random plan drawn in
   numpy is included).

One flock-frame is one synchronous update of all N agents of one flock, so a batch of
B flocks run for F frames is B x F flock-frames. Numba compilation is excluded by a
warm-up call before any timing. Each measurement is repeated and the best (shortest)
wall time is kept, the usual choice for timing compiled code on a shared machine.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time
from collections.abc import Callable
from functools import partial

import numba
import numpy as np
import numpy.typing as npt

from flock_env import _grid, _threads, dynamics, measures
from flock_env.observation import advance_interval
from flock_env.params import MetricParams, TopologicalParams
from tests.reference import reference_metric_step, reference_topological_step

FloatArray = npt.NDArray[np.float64]
Params = MetricParams | TopologicalParams
MODELS = ("metric", "topological")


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


#: The clock of every timing: wall time (the default), or with --clock cpu the CPU
#: time of this process (all its threads), which a busy machine skews less for
#: one-thread runs but which hides waiting.
_CLOCK: list[Callable[[], float]] = [time.perf_counter]


def _best_time(fn: Callable[[], object], repeats: int) -> float:
    """Shortest time in s (wall, or CPU with --clock cpu) of `repeats` calls of fn."""
    clock = _CLOCK[0]
    best = np.inf
    for _ in range(repeats):
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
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


def _warm_up() -> float:
    """Compile the kernels (first call) outside any timing; returns the time it took."""
    t0 = time.perf_counter()
    for model in MODELS:
        for N, search in ((20, "pairs"), (_grid.GRID_MIN_N, "grid")):
            p = _params(model, N)
            X, V, J, r0 = _state(p, 2, 1)
            for driver in ("serial", "flocks", "agents"):
                dynamics.simulate(X, V, J, p, 2, r0=r0, driver=driver, search=search)
    return time.perf_counter() - t0


def _load() -> str:
    """The 1, 5 and 15 minute load averages, or "n/a" where the OS has none."""
    try:
        return ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except (AttributeError, OSError):
        return "n/a"


def _busy(stop: object) -> None:
    """A CPU-bound loop until `stop` (a multiprocessing Event) is set."""
    x = 0
    while not stop.is_set():  # type: ignore[attr-defined]
        for _ in range(100_000):
            x += 1


def _rates_table(quick: bool, repeats: int) -> None:
    print("1. N = 100: package simulate vs numpy reference, flock-frames per second")
    pkg_frames = {1: 40, 16: 40, 64: 20} if quick else {1: 200, 16: 100, 64: 100}
    ref_frames = {1: 10, 16: 2, 64: 1} if quick else {1: 40, 16: 6, 64: 3}
    header = (
        f"{'model':<12}{'B':>4}  {'package fr/s':>14}{'frames':>8}  "
        f"{'reference fr/s':>15}{'frames':>8}  {'ratio':>8}"
    )
    print(header)
    print("-" * len(header))
    for model in MODELS:
        p = _params(model, 100)
        for B in (1, 16, 64):
            t_pkg = _package_time(p, B, pkg_frames[B], repeats)
            t_ref = _reference_time(p, B, ref_frames[B], repeats)
            rate_pkg = B * pkg_frames[B] / t_pkg
            rate_ref = B * ref_frames[B] / t_ref
            print(
                f"{model:<12}{B:>4}  {rate_pkg:>14,.0f}{pkg_frames[B]:>8}  "
                f"{rate_ref:>15,.0f}{ref_frames[B]:>8}  {rate_pkg / rate_ref:>7.1f}x"
            )
    print()


def _measure_time(B: int, repeats: int) -> float:
    """Best time of one `measures.snapshot` (n_max 10, the observation's default) of B flocks."""
    p = _params("metric", 100)
    X, V, J, _ = _state(p, B, 0)
    run = dynamics.simulate(X, V, J, p, 100)  # a flown state, not the initial lattice
    return _best_time(lambda: measures.snapshot(run.X, run.V, 10, check=False), repeats)


def _interval_time(model: str, B: int, intervals: int, repeats: int) -> float:
    """Best time of `intervals` calls of `advance_interval` (20 frames + the fused measurement)."""
    p = _params(model, 100)
    X, V, J, r0 = _state(p, B, 0)

    def run() -> None:
        x, v = X, V
        for _ in range(intervals):
            iv = advance_interval(x, v, J, p, r0, n_max=10)
            x, v = iv.X, iv.V

    return _best_time(run, repeats)


def _under_load_table(quick: bool, repeats: int) -> None:
    """Default threads vs one thread with two busy processes running.

    Rows: the kernel alone (`simulate`, 50 frames per call); the measurement alone
    (`measures.snapshot`, a prange over flocks from 64 flocks); one vector-env
    step's frames (B = 16, 20 frames: a short call); an observation's interval
    (`advance_interval`: 20 frames and the measurement in one parallel region,
    as `run_observation` and the reproduce targets run them), for 64 flocks and,
    a long region that keeps two threads under load, for 512.
    """
    threads = numba.get_num_threads()
    print(
        f"2. Under load: two busy processes started; default settings ({threads} numba "
        "threads, auto driver, load rule) vs one thread, B = 64 unless named, N = 100"
    )
    # ratio: of the best rates; median: of the median rates, which shows the
    # spread (one call of ours can take 2-3x another identical one, by where
    # the scheduler puts our thread among the busy processes).
    header = f"{'what':<32}{'default /s':>12}{'1 thread /s':>13}{'ratio':>8}{'median':>8}"
    print(header)
    print("-" * len(header))
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    procs = [ctx.Process(target=_busy, args=(stop,), daemon=True) for _ in range(2)]
    for proc in procs:
        proc.start()
    clock = _CLOCK[0]
    _CLOCK[0] = time.perf_counter  # waiting is what this table measures
    try:
        time.sleep(1.0)
        frames = 20 if quick else 50
        intervals = 2 if quick else 5
        # One timing per turn, default and one thread alternated, best of
        # `rounds` each: the scheduler's placement of our thread among the busy
        # processes lasts about as long as a few timings, and in blocks of
        # `repeats` timings one column could see a phase the other did not.
        rounds = (2 if quick else 3) * repeats
        rows: list[tuple[str, Callable[[], float], float]] = []
        for model in MODELS:
            p = _params(model, 100)
            rows.append((f"{model} kernel fr/s", partial(_package_time, p, 64, frames, 1),
                         64 * frames))  # fmt: skip
        rows.append(("measurement flocks/s", partial(_measure_time, 64, 1), 64))
        p = _params("metric", 100)  # a vector env's step: short, so one thread under load
        rows.append(("metric B=16 x 20 frames fr/s", partial(_package_time, p, 16, 20, 1),
                     16 * 20))  # fmt: skip
        for model in MODELS:
            rows.append((f"{model} interval fr/s", partial(_interval_time, model, 64, intervals,
                         1), 64 * 20 * intervals))  # fmt: skip
        # A long region (about 0.2 s of one-thread work): two threads even under load.
        rows.append(("topological B=512 x 2 int. fr/s", partial(_interval_time, "topological",
                     512, 2, 1), 512 * 20 * 2))  # fmt: skip
        for name, timed, work in rows:
            times: dict[str, list[float]] = {"default": [], "one": []}
            for _ in range(rounds):  # interleaved, so both see the same load
                times["default"].append(timed())
                numba.set_num_threads(1)
                try:
                    times["one"].append(timed())
                finally:
                    numba.set_num_threads(threads)
            r_def, r_one = work / min(times["default"]), work / min(times["one"])
            med = float(np.median(times["one"]) / np.median(times["default"]))
            print(f"{name:<32}{r_def:>12,.0f}{r_one:>13,.0f}{r_def / r_one:>8.2f}{med:>8.2f}")
        print(
            f"(the load rule saw {_threads.other_load():.1f} runnable tasks of other processes: "
            f"{_threads.free_cpus()} free CPU(s) of {_threads.usable_cpus()})"
        )
    finally:
        _CLOCK[0] = clock
        stop.set()
        for proc in procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.terminate()
    print(f"(load average during and after: {_load()})")
    print()


def _sweep_table(quick: bool, repeats: int) -> None:
    sizes = (100, 300, 1000, 3000) if quick else (100, 300, 1000, 2000, 3000, 5000)
    print(
        f"3. Cost vs N: package simulate, B = 1, default threads (grid from N = {_grid.GRID_MIN_N})"
    )
    header = f"{'model':<12}{'N':>6}{'frames':>8}  {'ms / frame':>11}  {'flock-frames/s':>15}"
    print(header)
    print("-" * len(header))
    for model in MODELS:
        costs = []
        for N in sizes:
            n_frames = max(4, round((40 if quick else 200) * (100 / N)))
            t = _package_time(_params(model, N), 1, n_frames, repeats) / n_frames
            costs.append(t)
            print(f"{model:<12}{N:>6}{n_frames:>8}  {1e3 * t:>11.3f}  {1 / t:>15,.0f}")
        logn, logc = np.log(np.asarray(sizes, float)), np.log(np.asarray(costs))
        slope = np.polyfit(logn, logc, 1)[0]
        big = [(a, c) for a, c in zip(sizes, costs, strict=True) if a >= 300]
        slope_big = np.polyfit(np.log([a for a, _ in big]), np.log([c for _, c in big]), 1)[0]
        ratio = costs[sizes.index(3000)] / costs[sizes.index(300)]
        print(
            f"{model:<12}cost ~ N^{slope:.2f} over all N, N^{slope_big:.2f} from N = 300; "
            f"N = 3000 / N = 300 per frame: {ratio:.1f}x"
        )
    print()


def _update_table(quick: bool, repeats: int) -> None:
    """Asynchronous and sequential updates against the synchronous one, same process."""
    print("4. Update schemes, B = 16, N = 100, default threads: rate and ratio to synchronous")
    header = f"{'model':<12}{'scheme':<26}{'fr/s':>12}{'/ sync':>9}"
    print(header)
    print("-" * len(header))
    frames = 20 if quick else 100
    schemes = (
        ("synchronous", 1.0),
        ("asynchronous", 1.0),
        ("asynchronous", 0.5),
        ("sequential", 0.5),
    )
    for model in MODELS:
        base = _params(model, 100)
        best = dict.fromkeys(schemes, np.inf)
        for _ in range(2 if quick else 3):  # interleaved, so all see the same load
            for scheme in schemes:
                p = base.replace(update=scheme[0], update_probability=scheme[1])
                best[scheme] = min(best[scheme], _package_time(p, 16, frames, repeats))
        sync = best[schemes[0]]
        for (name, prob), t in best.items():
            label = f"{name} p={prob:g}"
            print(f"{model:<12}{label:<26}{16 * frames / t:>12,.0f}{sync / t:>9.2f}")
    print()


def main(argv: list[str] | None = None) -> None:
    """Print the four tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short run (under a minute)")
    parser.add_argument("--repeats", type=int, default=None, help="timings per entry")
    parser.add_argument("--threads", type=int, default=None, help="numba threads to use")
    parser.add_argument("--no-load", action="store_true", help="skip the under-load table")
    parser.add_argument("--load-only", action="store_true", help="only the under-load table")
    parser.add_argument(
        "--clock", choices=("wall", "cpu"), default="wall", help="time tables 1 and 3 by"
    )
    args = parser.parse_args(argv)
    if args.threads is not None:
        numba.set_num_threads(args.threads)

    t_start = time.perf_counter()
    _CLOCK[0] = time.process_time if args.clock == "cpu" else time.perf_counter
    repeats = args.repeats or (2 if args.quick else 5)
    print("flock-opt dynamics throughput (one flock-frame = all N agents updated once)")
    print(
        f"numpy {np.__version__}, numba {numba.__version__}, "
        f"numba threads {numba.get_num_threads()}, cpus {os.cpu_count()}, "
        f"best of {repeats}, {args.clock} clock{', --quick' if args.quick else ''}"
    )
    print(f"load average before: {_load()}  (other processes on the machine skew timings)")
    print(f"warm-up (numba compilation, untimed below): {_warm_up():.1f} s")
    print()
    if args.load_only:
        _under_load_table(args.quick, repeats)
        return
    _rates_table(args.quick, repeats)
    if not args.no_load:
        _under_load_table(args.quick, repeats)
    _sweep_table(args.quick, repeats)
    _update_table(args.quick, repeats)
    print(f"load average after: {_load()}; total {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
