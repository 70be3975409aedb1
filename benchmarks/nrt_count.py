"""Atomic reference counts (numba's NRT_incref / NRT_decref) per flock-frame, counted by gdb.

numba counts the references of an array's memory with atomic instructions
(`lock inc`, `lock dec`). Where a compiled loop binds arrays anew on every
iteration (an inlined call per agent, say) these cost more than the physics;
a profile shows them as two hot instructions in `NRT_incref` and `NRT_decref`.
This counts them: gdb puts a breakpoint on both, lets each hit pass and
counts it, for a call of --frames frames and one of 3x as many, of one flock
(one thread, after a warm-up call); the difference over the extra frames is
the count per flock-frame. Needs gdb:

    gdb -batch -x benchmarks/nrt_count.py --args .venv/bin/python \\
        benchmarks/nrt_count.py [--model topological] [--N 100] [--frames 10]

(run from the repository root). Under gdb the file sets the breakpoints and
runs the program; run by Python it makes the calls.
"""

from __future__ import annotations

import sys

#: Frames of the short call (the long one has 3x as many).
FRAMES = 10

try:
    import gdb  # type: ignore[import-not-found]
except ImportError:
    gdb = None


def _count_under_gdb() -> None:
    """Count the hits of both breakpoints between the program's three os.getppid() marks."""
    hits = {"n": 0}
    marks: list[int] = []

    class Counter(gdb.Breakpoint):  # type: ignore[misc, name-defined]
        def stop(self) -> bool:
            hits["n"] += 1
            return False

    class Mark(gdb.Breakpoint):  # type: ignore[misc, name-defined]
        def stop(self) -> bool:
            marks.append(hits["n"])
            return False

    gdb.execute("set breakpoint pending on")
    Counter("NRT_incref")
    Counter("NRT_decref")
    Mark("getppid")  # the program calls os.getppid() between its calls
    gdb.execute("run")
    if len(marks) != 3:
        print(f"nrt_count: expected 3 marks, got {len(marks)}")
        return
    short, long = marks[1] - marks[0], marks[2] - marks[1]
    words = str(gdb.parameter("args")).split()
    frames = int(words[words.index("--frames") + 1]) if "--frames" in words else FRAMES
    print(
        f"nrt_count: atomic reference counts {short} ({frames} frames), {long} "
        f"({3 * frames} frames): {(long - short) / (2 * frames):.1f} per flock-frame"
    )


def _program(argv: list[str]) -> None:
    import argparse
    import os

    import numba

    from benchmarks.throughput import _params, _state
    from flock_env import dynamics

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", choices=("metric", "topological"), default="topological")
    ap.add_argument("--N", type=int, default=100)
    ap.add_argument("--frames", type=int, default=FRAMES)
    args = ap.parse_args(argv)
    numba.set_num_threads(1)
    p = _params(args.model, args.N)
    X, V, J, r0 = _state(p, 1, 0)
    dynamics.simulate(X, V, J, p, 2, r0)  # compiled (or loaded) before counting
    os.getppid()
    dynamics.simulate(X, V, J, p, args.frames, r0)
    os.getppid()
    dynamics.simulate(X, V, J, p, 3 * args.frames, r0)
    os.getppid()
    print(f"nrt_count: {args.model}, N = {args.N}, one flock, one thread")


if gdb is not None:
    _count_under_gdb()
elif __name__ == "__main__":
    sys.path.insert(0, ".")
    _program(sys.argv[1:])
