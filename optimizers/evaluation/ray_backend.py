"""The Ray backend: a remote task per chunk; Ray starts with the first batch, stops at `close`."""

from __future__ import annotations

import math
import socket
from typing import Any

from optimizers.evaluation.task import BatchOutcome, BatchTask, simulate_batch

__all__ = ["RAY_CONNECT_TIMEOUT", "RayBackend", "check_ray_address"]


class RayBackend:
    """Ray remote tasks, one per chunk.

    Args:
        address: Ray cluster address for `ray.init(address=...)` ("auto" joins a
            running cluster); None starts a local Ray when none is running.
        chunks: Number of chunks per batch; None means the cluster's CPU count.
        init_kwargs: Extra keyword arguments of `ray.init` (e.g. num_cpus=2,
            include_dashboard=False).

    Ray is started by the first `run` (not here) and shut down by `close` if
    this backend started it.
    """

    name = "ray"

    def __init__(
        self,
        address: str | None = None,
        chunks: int | None = None,
        **init_kwargs: Any,
    ) -> None:
        try:
            import ray
        except ImportError as exc:  # pragma: no cover - depends on the install
            raise ImportError(
                "the ray backend needs Ray: install flock-opt[ray] (pip install 'flock-opt[ray]')"
            ) from exc
        self._ray = ray
        self._address = address
        self._init_kwargs = {"include_dashboard": False, "log_to_driver": False, **init_kwargs}
        self.chunks = chunks
        self._owns_ray = False
        self._remote: Any = None
        if not ray.is_initialized():
            check_ray_address(address)  # fail fast, before anything is started

    def _start(self) -> None:
        """Initialise Ray (if nobody has) and the remote function, once."""
        if self._remote is not None:
            return
        ray = self._ray
        if not ray.is_initialized():
            ray.init(address=self._address, **self._init_kwargs)
            self._owns_ray = True
        if self.chunks is None:
            self.chunks = max(1, math.floor(ray.cluster_resources().get("CPU", 1.0)))
        self._remote = ray.remote(num_cpus=1)(simulate_batch)

    def run(self, task: BatchTask) -> BatchOutcome:
        """Simulate the task's chunks as Ray tasks.

        Args:
            task: The flocks to simulate.

        Returns:
            Their outcomes, in the task's order.
        """
        self._start()
        assert self.chunks is not None
        refs = [self._remote.remote(chunk) for chunk in task.split(self.chunks)]
        return BatchOutcome.concatenate(list(self._ray.get(refs)))

    def close(self) -> None:
        """Shut down the Ray this backend started; leave a Ray started by the caller."""
        if self._owns_ray:
            self._ray.shutdown()
            self._owns_ray = False
        self._remote = None


#: Seconds to wait for a TCP connection to a Ray head before giving up.
RAY_CONNECT_TIMEOUT = 10.0


def check_ray_address(address: str | None, timeout: float = RAY_CONNECT_TIMEOUT) -> None:
    """Fail fast on a Ray address that nothing listens on.

    `ray.init(address="host:port")` retries the GCS for minutes when nothing
    answers; a TCP connection attempt answers within `timeout` seconds.
    None (start a local Ray) and "auto" (Ray's own lookup, which fails at
    once without a cluster) are not checked.

    Args:
        address: "host:port", "ray://host:port", "auto" or None.
        timeout: Seconds for the connection attempt.

    Raises:
        ConnectionError: If nothing accepts a connection at host:port.
        ValueError: If the address is not of one of these forms.
    """
    if address is None or address in ("auto", "local"):
        return
    hostport = address.split("://", 1)[1] if "://" in address else address
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(
            f"Ray address must look like HOST:PORT or ray://HOST:PORT, got {address!r}"
        )
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except OSError as exc:
        raise ConnectionError(
            f"cannot reach a Ray cluster at {address} ({exc.strerror or exc}); start one with "
            "`ray start --head --port=6379` and pass --ray-address HEAD_IP:6379"
        ) from None
