"""How many threads a compiled parallel region may use. Private: for `_kernels` and `_measure`.

A parallel region of numba (a prange over flocks) ends when its last thread
is done. On a machine whose CPUs are all taken by other processes, one of our
threads is descheduled for a scheduler time slice (milliseconds) at a time,
and a region waits for it. For a short region this wait is most of its time;
a long one still gains from the second thread. Measured on this project's
2-core machine under load 9-12 (docs/PERFORMANCE.md), wall clock: a 20-frame
call of 16 metric flocks (~4 ms of work) ran at 0.90-0.92x the rate of one
thread on two, a batch measurement of 64 flocks (~3 ms) at 0.63x; 50-frame
calls of 64 flocks (~40 ms) at 1.4-1.5x, and observation intervals of 64
flocks (20 frames and the measurement, ~20 ms) at 1.2-1.6x. With two busy
processes (load about 2 besides ours; `make bench`, 15 December) the metric
intervals of 64 flocks (~19 ms) gave 0.91 and then 0.84, the 50-frame metric
calls (~38 ms) 0.99-1.05 and the topological intervals (~35 ms) 1.36-1.42: the
threshold is set between them, so that no measured row is slower than one
thread. Session 15's faster topological selection brought its intervals of 64
flocks to about 26 ms (23 ms of frames by `_kernels.PAIR_COST_S`, 3 ms of
measurement), which gave 0.83 on two threads under load in that session's
`make bench` and 1.05-1.25 in session 14's: the threshold went to 30 ms.
In session 16's `make bench` (a fast host phase: the kernels ran 1.4-1.8x
faster than the cost model says) the 50-frame metric calls of 64 flocks
(38 ms by the model, about 27 ms of real one-thread work) gave 0.86. Two
busy processes and one thread of ours share 2 CPUs as 3 tasks, and the
scheduler often leaves our thread a CPU of its own; two threads of ours make
4 tasks, 2 per CPU, so they get about one CPU between them and gain little
over one thread at best, while every region still waits for the descheduled
one. The threshold is now 100 ms: every row of that table but the last (a
topological interval of 512 flocks, about 0.2 s) runs on the free CPU under
load. The rule:

    free = usable CPUs - (runnable tasks of other processes)
    threads <= all usable CPUs           if the region's estimated work >= LONG_REGION_S
    threads <= max(1, round(free))       otherwise

"Runnable tasks of other processes" is sampled from /proc/loadavg (the running
count of the whole machine) minus this process's own running threads
(/proc/self/task/*/stat), at most every SAMPLE_EVERY_S seconds, and smoothed
over the last few samples (SMOOTHING), so that one busy moment does not
switch the threads. Where /proc is not readable (not Linux) the count is 0.
The estimated work is the one-thread time of the region (the callers' cost
models, `_kernels.region_work`, `_measure.MEASURE_COST_S`). The choice never
changes results: every driver and thread count gives bit-identical output.
"""

from __future__ import annotations

import os
import time

import numba

#: Seconds between two samples of the other processes' load.
SAMPLE_EVERY_S: float = 0.5
#: Weight of a new sample in the smoothed load (an exponential moving average).
SMOOTHING: float = 0.5
#: Regions of at least this much one-thread work (s) use every usable CPU even under load.
LONG_REGION_S: float = 0.100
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


def region_threads(B: int, work_s: float) -> int:
    """Threads for a prange over B flocks of estimated one-thread work work_s (s).

    numba's setting, at most B, and unless the region is long (work_s >=
    LONG_REGION_S) at most the CPUs left free by other processes (`free_cpus`).
    """
    cap = usable_cpus() if work_s >= LONG_REGION_S else free_cpus()
    return max(1, min(numba.get_num_threads(), cap, max(B, 1)))
