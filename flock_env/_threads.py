"""How many threads a compiled parallel region may use. Private: for `_kernels` and `_measure`.

A parallel region of numba (a prange over flocks) ends when its last thread
is done. On a machine whose CPUs are all taken by other processes, one of our
threads is descheduled for a scheduler time slice (milliseconds) at a time,
and every region waits for it: measured on this project's 2-core machine under
load 9-10, a 20-frame call of 16 metric flocks ran at 14-17k flock-frames/s on
two threads against 62-67k on one (docs/PERFORMANCE.md). So a region uses at most
as many threads as there are CPUs left free by the other processes:

    free = usable CPUs - (runnable tasks of other processes)
    threads <= max(1, round(free))

"Runnable tasks of other processes" is sampled from /proc/loadavg (the running
count of the whole machine) minus this process's own running threads
(/proc/self/task/*/stat), at most every SAMPLE_EVERY_S seconds, and smoothed
over the last few samples (SMOOTHING), so that one busy moment does not
switch the threads. Where /proc is not readable (not Linux) the count is 0:
the thread count is then the CPUs alone. The choice never changes results:
every driver and thread count gives bit-identical output (`_kernels`).
"""

from __future__ import annotations

import os
import time

import numba

#: Seconds between two samples of the other processes' load.
SAMPLE_EVERY_S: float = 0.5
#: Weight of a new sample in the smoothed load (an exponential moving average).
SMOOTHING: float = 0.5
#: False: ignore the other processes (threads from the CPUs alone), e.g. to time
#: two threads on a loaded machine (benchmarks/throughput.py does).
LOAD_AWARE: bool = True

_state = {"t": -1.0e9, "others": 0.0}  # time of the last sample (monotonic s), its value


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return max(1, os.cpu_count() or 1)


def _own_running() -> int:
    """This process's threads in state R (running or runnable) now."""
    count = 0
    try:
        tasks = os.listdir("/proc/self/task")
    except OSError:
        return 1
    for tid in tasks:
        try:
            with open(f"/proc/self/task/{tid}/stat", "rb") as f:
                stat = f.read()
        except OSError:
            continue
        # The state follows the command name in parentheses, which may hold spaces.
        if stat[stat.rfind(b")") + 2 : stat.rfind(b")") + 3] == b"R":
            count += 1
    return max(count, 1)  # the thread reading this is running


def other_load() -> float:
    """The smoothed number of runnable tasks of other processes on the machine (>= 0)."""
    now = time.monotonic()
    if now - _state["t"] < SAMPLE_EVERY_S:
        return _state["others"]
    try:
        with open("/proc/loadavg") as f:
            running = int(f.read().split()[3].split("/")[0])
    except (OSError, ValueError, IndexError):
        return 0.0
    sample = max(0.0, float(running - _own_running()))
    if _state["t"] > 0.0:  # not the first sample: smooth
        sample = (1.0 - SMOOTHING) * _state["others"] + SMOOTHING * sample
    _state["others"] = sample
    _state["t"] = now
    return _state["others"]


def free_cpus() -> int:
    """max(1, round(usable CPUs - other_load())): the CPUs a parallel region may use."""
    if not LOAD_AWARE:
        return usable_cpus()
    return max(1, round(usable_cpus() - other_load()))


def region_threads(B: int) -> int:
    """Threads for a prange over B flocks: numba's setting, the free CPUs, at most B."""
    return max(1, min(numba.get_num_threads(), free_cpus(), max(B, 1)))
