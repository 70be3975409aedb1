"""Every row of the speed table of docs/PERFORMANCE.md, in one run (`make bench`).

    .venv/bin/python -m benchmarks.all                 # kernels, load, N sweep, envs, GA
    .venv/bin/python -m benchmarks.all --reproduce     # ... and `reproduce all --trials 1000`
    .venv/bin/python -m benchmarks.all --quick         # a short smoke run (no GA)

Rows:
  1. kernel rates at B = 64, N = 100, both models, beside the plain-numpy
     reference of tests/reference.py, and their ratio;
  2. the under-load ratio: two busy processes are started (and stopped) by
     this script; the rate with the default numba threads divided by the rate
     with one thread, both under that load (>= 0.9 wanted);
  3. the N sweep 100 ... 5,000 (B = 1, both models), time per frame, the
     fitted exponent and the ratio N = 3,000 / N = 300;
  4. env steps/s: one `Flock-Metric-v0`, and `make_vec` with 16 envs, beside
     the kernel's own rate for the same flocks (benchmarks/env_steps.py);
  5. the paper's GA at full settings, one run, as a user runs it
     (`flock-opt optimize --optimizer ga --seed 0`), wall time;
  6. with --reproduce: `flock-opt reproduce all --trials 1000`, wall time.
Every rate is the best of several timed blocks (the least disturbed by other
processes); the load average is printed before and after every section.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba

from benchmarks import env_steps, throughput


def _load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def envs(repeats: int, quick: bool) -> None:
    """Row 4: env steps per second beside the kernel's own rate."""
    steps = 50 if quick else 200
    env_id = "Flock-Metric-v0"
    print(f"4. envs, {env_id} (load {_load()})")
    single = env_steps.single_env_rate(env_id, steps, repeats)
    k1, k1m = env_steps.kernel_rates(env_id, 1, steps, repeats)
    vec = env_steps.vector_env_rate(env_id, 16, max(steps // 16, 10), repeats)
    kb, kbm = env_steps.kernel_rates(env_id, 16, max(steps // 16, 10), repeats)
    print(f"   {'':28}{'env steps/s':>12}{'kernel':>10}{'+ measure':>11}{'env/kernel':>12}")
    print(f"   {'single env':28}{single:>12,.0f}{k1:>10,.0f}{k1m:>11,.0f}{single / k1m:>12.2f}")
    print(f"   {'make_vec, 16 envs':28}{vec:>12,.0f}{kb:>10,.0f}{kbm:>11,.0f}{vec / kbm:>12.2f}")


def _flock_opt() -> list[str]:
    exe = Path(sys.executable).with_name("flock-opt")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "optimizers.cli"]


def _timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def ga_run() -> None:
    """Row 5: the paper's GA at full settings, one run, through the CLI."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [*_flock_opt(), "optimize", "--optimizer", "ga", "--seed", "0", "--out",
               f"{tmp}/ga", "--quiet"]  # fmt: skip
        print(f"5. paper GA, full settings: {' '.join(cmd[-7:-3])} ... (load {_load()})")
        seconds = _timed(cmd)
        print(f"   {seconds:.0f} s wall (load after {_load()})")


def reproduce_all(out: str | None = None) -> None:
    """Row 6: `flock-opt reproduce all --trials 1000`, with each target's wall time.

    The outputs go to `out` if given (kept, e.g. for tools/check_outputs.py),
    else to a temporary folder that is removed.
    """
    with tempfile.TemporaryDirectory() as tmp:
        dest = out or tmp
        cmd = [*_flock_opt(), "reproduce", "all", "--trials", "1000", "--out", dest]
        print(f"6. reproduce all --trials 1000 (load {_load()})")
        t0 = time.perf_counter()
        # Without --quiet the runner prints one line per target to stderr (with its
        # progress bars, which are dropped here).
        done = subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)  # fmt: skip
        seconds = time.perf_counter() - t0
        for line in done.stderr.splitlines():
            if " done in " in line:
                print(f"   {line.split(' -> ')[0].removeprefix('reproduce: ')}")
        print(f"   {seconds:.0f} s wall = {seconds / 60:.1f} min (load after {_load()})")


def main(argv: list[str] | None = None) -> None:
    """Print every row."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a short smoke run (no GA)")
    ap.add_argument("--reproduce", action="store_true", help="also time reproduce all")
    ap.add_argument("--reproduce-out", default=None, help="keep reproduce's outputs here")
    ap.add_argument("--repeats", type=int, default=None)
    args = ap.parse_args(argv)
    repeats = args.repeats or (2 if args.quick else 5)
    t0 = time.perf_counter()
    print(
        f"flock-opt speed table: numba {numba.__version__}, {numba.get_num_threads()} threads, "
        f"cpus {os.cpu_count()}, affinity {len(os.sched_getaffinity(0))}, best of {repeats}"
    )
    print(f"warm-up (numba compilation, untimed): {throughput._warm_up():.1f} s")
    # Rows 1-3: the kernel tables of benchmarks/throughput.py (one implementation).
    print(f"1. kernels against the numpy reference (load {_load()})")
    throughput._rates_table(args.quick, repeats)
    print(f"2. under load (load {_load()})")
    throughput._under_load_table(args.quick, repeats)
    print(f"3. N sweep (load {_load()})")
    throughput._sweep_table(args.quick, repeats)
    envs(repeats, args.quick)
    if not args.quick:
        ga_run()
    if args.reproduce:
        reproduce_all(args.reproduce_out)
    print(f"total {time.perf_counter() - t0:.0f} s (load {_load()})")


if __name__ == "__main__":
    main()
