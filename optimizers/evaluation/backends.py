"""Where a batch of flock observations runs: in process, in worker processes, or on Ray.

`FlockObjective` turns a batch of candidates x trials into one `BatchTask` (the
initial states and weights of B independent flocks) and hands it to a backend.
Flocks never interact and the kernels compute every flock independently of the
others (flock_env/_kernels.py), so cutting the batch into chunks changes no
per-flock number: the same task gives bit-identical outcomes on every backend
and for any number of workers.

Backends (registry names of `make_backend`):
    local    in-process, one batched call (the default).
    process  a persistent `concurrent.futures.ProcessPoolExecutor` (spawn start
             method) with `workers` processes (default 2); each worker's numba
             pool gets one thread so that the workers do not oversubscribe the
             cores.
    ray      Ray remote tasks, one per chunk. Constructing the backend starts
             nothing (it only checks that the address answers); the first
             batch calls `ray.init(address=address)` when Ray is not
             initialised yet (address None starts a local Ray), and `close()`
             shuts down the Ray it started (a Ray the caller started stays up).
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any, Protocol

from optimizers.common.validation import check_int
from optimizers.evaluation.ray_backend import RayBackend, check_ray_address
from optimizers.evaluation.task import BatchOutcome, BatchTask, simulate_batch

__all__ = [
    "BACKENDS",
    "Backend",
    "BatchOutcome",
    "BatchTask",
    "LocalBackend",
    "ProcessBackend",
    "RayBackend",
    "check_ray_address",
    "make_backend",
    "simulate_batch",
]

BACKENDS: tuple[str, ...] = ("local", "process", "ray")


class Backend(Protocol):
    """Runs a `BatchTask`; every backend returns the same outcome for the same task."""

    name: str

    def run(self, task: BatchTask) -> BatchOutcome:
        """Simulate the task's flocks and return their outcomes in order."""
        ...

    def close(self) -> None:
        """Release workers (idempotent)."""
        ...


class LocalBackend:
    """In-process: one batched call of the compiled kernel (which is itself threaded)."""

    name = "local"

    def run(self, task: BatchTask) -> BatchOutcome:
        """Simulate the task in this process.

        Args:
            task: The flocks to simulate.

        Returns:
            Their outcomes.
        """
        return simulate_batch(task)

    def close(self) -> None:
        """Nothing to release."""


def _init_worker(threads: int) -> None:
    """Give a worker's numba pool `threads` threads (runs once per worker process)."""
    os.environ["NUMBA_NUM_THREADS"] = str(threads)
    import numba

    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))


class ProcessBackend:
    """A pool of `workers` processes; the batch is cut into one chunk per worker.

    Args:
        workers: Number of worker processes (>= 1).
        threads_per_worker: numba threads in each worker; None means
            max(1, cpu_count // workers).
    """

    name = "process"

    def __init__(self, workers: int = 2, threads_per_worker: int | None = None) -> None:
        self.workers = check_int("workers", workers, 1)
        cpus = os.cpu_count() or 1
        self.threads_per_worker = threads_per_worker or max(1, cpus // workers)
        self._pool: Executor | None = None

    def _executor(self) -> Executor:
        if self._pool is None:
            # spawn, not fork: the parent may already run numba's thread pool,
            # and forking a threaded process is unsafe.
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker,
                initargs=(self.threads_per_worker,),
            )
        return self._pool

    def run(self, task: BatchTask) -> BatchOutcome:
        """Simulate the task's chunks in the worker processes.

        Args:
            task: The flocks to simulate.

        Returns:
            Their outcomes, in the task's order.
        """
        chunks = task.split(self.workers)
        pool = self._executor()
        return BatchOutcome.concatenate(list(pool.map(simulate_batch, chunks)))

    def close(self) -> None:
        """Shut the pool down (idempotent)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: nothing left to release
            pass


def make_backend(
    name: str, *, workers: int | None = None, address: str | None = None, **kwargs: Any
) -> Backend:
    """Build a backend by name.

    Args:
        name: "local", "process" or "ray".
        workers: Worker processes of "process" (None: 2); chunks per batch of
            "ray" (None: the cluster's CPU count).
        address: Ray address of "ray" (None: local Ray).
        **kwargs: Extra arguments of the backend's constructor (ray: of ray.init).

    Returns:
        The backend.

    Raises:
        ValueError: On an unknown name.
    """
    if name == "local":
        return LocalBackend()
    if name == "process":
        return ProcessBackend(workers=2 if workers is None else workers, **kwargs)
    if name == "ray":
        return RayBackend(address=address, chunks=workers, **kwargs)
    raise ValueError(f"unknown backend {name!r}; choose one of {', '.join(BACKENDS)}")
