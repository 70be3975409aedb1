"""A/B timing of `dynamics.simulate` against the whole `flock_env` package of another commit.

`benchmarks.ab_kernels` swaps `_kernels.py` alone; where a change spans modules
(`_kernels` and `_grid`, say) the old kernels no longer import against the new
grid. This copies `git show COMMIT:flock_env/...` into a temporary package
`flock_env_old` (imports renamed; numba caches it there), and alternates the
two packages' `simulate` in one process, so that both see the same load:

    .venv/bin/python -m benchmarks.ab_commit 8d9ecc1 [--model topological]
        [--B 64] [--N 100] [--threads 1] [--frames 200] [--repeats 7] [--after 0]

With --after F the timed calls start from the state the new package reaches
after F frames (e.g. --after 800: the default topological reading's flocks
have all collided by then, and their near-coincident agents make key ties).

It prints the largest difference of the final states (0.0 where the change is
bit-identical) and both rates: the best of the alternated calls, their ratio,
and the median of the ratios of the pairs.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from benchmarks.throughput import _params, _state
from flock_env import dynamics

OLD = "flock_env_old"


def _copy_package(commit: str, dest: Path) -> None:
    """flock_env of `commit` as package OLD under dest (without the env registration)."""
    files = subprocess.run(
        ["git", "ls-tree", "-r", "--name-only", commit, "flock_env/"],
        check=True, capture_output=True, text=True,
    ).stdout.split()  # fmt: skip
    for name in files:
        if not name.endswith(".py"):
            continue
        text = subprocess.run(
            ["git", "show", f"{commit}:{name}"], check=True, capture_output=True, text=True
        ).stdout
        text = re.sub(r"\bflock_env\b", OLD, text)
        if name == "flock_env/__init__.py":  # no gym ids registered twice
            text = re.sub(r"^.*register_envs.*$", "", text, flags=re.M)
        path = dest / OLD / name.removeprefix("flock_env/")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("commit", help="the older commit (any git revision)")
    ap.add_argument("--model", choices=("metric", "topological"), default="topological")
    ap.add_argument("--B", type=int, default=64)
    ap.add_argument("--N", type=int, default=100)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--after", type=int, default=0, help="start after this many frames (0)")
    args = ap.parse_args(argv)
    numba.set_num_threads(args.threads)
    with tempfile.TemporaryDirectory() as tmp:
        _copy_package(args.commit, Path(tmp))
        sys.path.insert(0, tmp)
        old_dynamics = __import__(f"{OLD}.dynamics", fromlist=["simulate"])
        old_params = __import__(f"{OLD}.params", fromlist=["MetricParams"])
        p_new = _params(args.model, args.N)
        p_old = getattr(old_params, type(p_new).__name__)(n_agents=args.N)
        X, V, J, r0 = _state(p_new, args.B, 0)
        if args.after > 0:
            first = dynamics.simulate(X, V, J, p_new, args.after, r0)
            X, V = first.X, first.V
        F = args.frames

        def new() -> object:
            return dynamics.simulate(X, V, J, p_new, F, r0)

        def old() -> object:
            return old_dynamics.simulate(X, V, J, p_old, F, r0)

        a, b = new(), old()  # also compiles both
        print(f"load {os.getloadavg()[0]:.2f}; {args.model}, B = {args.B}, N = {args.N}, "
              f"{F} frames per call after {args.after}, {args.threads} thread(s), "
              f"against {args.commit}")  # fmt: skip
        print(f"max |X new - X old| {np.abs(a.X - b.X).max():.2e}, "  # type: ignore[attr-defined]
              f"|V| {np.abs(a.V - b.V).max():.2e}")  # type: ignore[attr-defined]  # fmt: skip
        t_old, t_new = [], []
        for _ in range(args.repeats):  # alternated: both see the same load
            for fn, times in ((old, t_old), (new, t_new)):
                t = time.perf_counter()
                fn()
                times.append(time.perf_counter() - t)
        to, tn = np.array(t_old), np.array(t_new)
        work = args.B * F
        print(f"old {work / to.min():,.0f}  new {work / tn.min():,.0f} flock-frames/s; "
              f"new/old {to.min() / tn.min():.3f} (best), {np.median(to / tn):.3f} "
              f"(median of the pairs)")  # fmt: skip
        print(f"load after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
