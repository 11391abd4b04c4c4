"""The Ray engine: every episode a Ray core task, on a local or remote cluster.

Without an address a local cluster of ``workers`` CPUs is started
(``ray.init(address="local")``: never one that someone else started) and
shut down at the end; with one, the driver joins that cluster, ships its own
copy of the ``mjsat`` package to it (``py_modules``, so the workers run the
driver's code) and disconnects at the end.  When Ray is already initialized
in this process (a caller's cluster) it is used as it is and left running.

Tasks are ``@ray.remote(max_retries=MAX_RETRIES)``: Ray reruns a task whose
worker process died.  The workers are started and warmed (the episode code
imported) first; then one task per worker is in flight (``ray.wait``), so a
task starts when it is sent and its timeout counts from then: a task still
running ``timeout`` seconds after it was sent is stopped (``ray.cancel(ref,
force=True)`` kills its worker) and is an ``error`` row.  Each row is handed
on as it returns.

An address is probed (a TCP connection, ``CONNECT_TIMEOUT``) before
``ray.init``, which would otherwise retry an address where no cluster
answers for minutes.  A local cluster gets a reaper
(:mod:`mjsat.sweep.reaper`) that kills what is left of it when the driver
dies, even by SIGKILL.  Ray is imported only here, so that it stays an
optional extra (``mjsat[ray]``).
"""

from __future__ import annotations

import collections
import contextlib
import logging
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterable, Iterator
from typing import Any

import mjsat
from mjsat.errors import MissingExtraError, ParameterError
from mjsat.sweep import reaper
from mjsat.sweep.engine import DEFAULT_TIMEOUT, MAX_RETRIES, Task, lost_row, timeout_message
from mjsat.sweep.worker import run_episode, worker_env

INSTALL_HINT = "install the ray extra: pip install 'mjsat[ray]'"
#: Seconds to wait for a TCP connection to a cluster's address.
CONNECT_TIMEOUT = 5.0
#: Seconds to wait for the workers to start before the first episode.
WARM_UP_TIMEOUT = 120.0


def _ray():
    """The ray module, or a MissingExtraError with the install hint."""
    try:
        import ray
    except ImportError:
        raise MissingExtraError(f"ray is not installed; {INSTALL_HINT}") from None
    return ray


class RayEngine:
    """Ray tasks on a cluster at ``address`` (default: a new local one of
    ``workers`` CPUs, default the CPU count)."""

    name = "ray"

    def __init__(
        self,
        workers: int | None = None,
        address: str | None = None,
        max_retries: int = MAX_RETRIES,
        timeout: float | None = DEFAULT_TIMEOUT,
    ) -> None:
        self.ray = _ray()
        self.address = address
        self.workers = workers or 0
        self.max_retries = max_retries
        self.timeout = timeout
        #: Seconds ray.init took (0 when Ray was already initialized).
        self.startup = 0.0

    def run(self, tasks: Iterable[Task]) -> Iterator[dict[str, Any]]:
        """The rows of ``tasks`` as they complete (see the module docstring)."""
        ray = self.ray
        # Ray's driver prints its workers' failures ("(raylet) A worker
        # died ...") to sys.stdout, which belongs to --json: send them to stderr.
        with contextlib.redirect_stdout(sys.stderr):
            guard = self._connect()
            try:
                yield from self._tasks(tasks)
            finally:
                if guard is not None:
                    ray.shutdown()
                    _stop(guard)

    def _tasks(self, tasks: Iterable[Task]) -> Iterator[dict[str, Any]]:
        ray = self.ray
        workers = self.workers or int(ray.cluster_resources().get("CPU", 1))
        remote = ray.remote(max_retries=self.max_retries)(run_episode).options(
            runtime_env={"env_vars": worker_env()}
        )
        queue = collections.deque(tasks)
        self._warm_up(workers)
        pending: dict[Any, tuple[Task, float]] = {}

        def refill() -> None:
            while queue and len(pending) < workers:
                task = queue.popleft()
                deadline = time.monotonic() + self.timeout if self.timeout else float("inf")
                pending[remote.remote(*task)] = (task, deadline)

        while queue or pending:
            refill()
            first = min(deadline for _, deadline in pending.values())
            wait = None if first == float("inf") else max(0.0, first - time.monotonic())
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=wait)
            done = [(ref, pending.pop(ref)[0]) for ref in ready]
            refill()  # the next episodes before the rows are stored: no worker waits
            for ref, task in done:
                yield self._row(ref, task)
            now = time.monotonic()
            for ref in [r for r, (_, deadline) in pending.items() if deadline <= now]:
                ray.cancel(ref, force=True)
                yield lost_row(pending.pop(ref)[0][0], timeout_message(self.timeout))

    def _warm_up(self, workers: int) -> None:
        """Start ``workers`` workers and import the episode code in each (one
        task each, untimed), so that the timeout of an episode, counted from
        when it is sent, does not count a worker's start-up (seconds on a
        busy machine).  A worker started later, to replace one that died,
        counts its own."""
        ray = self.ray
        warm = ray.remote(_warm).options(runtime_env={"env_vars": worker_env()})
        refs = [warm.remote() for _ in range(workers)]
        ray.wait(refs, num_returns=len(refs), timeout=WARM_UP_TIMEOUT)

    def _connect(self) -> subprocess.Popen | None:
        """Initialize Ray unless it is; the reaper of the local cluster this
        call started, if it did."""
        ray = self.ray
        if ray.is_initialized():
            return None
        quiet = {
            "include_dashboard": False,
            "log_to_driver": False,
            "logging_level": logging.WARNING,
            "configure_logging": True,
        }
        clock = time.perf_counter()
        if self.address:
            probe(self.address)
            ray.init(
                address=self.address,
                runtime_env={"py_modules": [os.path.dirname(mjsat.__file__)]},
                **quiet,
            )
            self.startup = time.perf_counter() - clock
            return None
        watch = os.path.isdir("/proc")  # the reaper reads /proc (Linux)
        before = {pid for pid, _ in reaper.children().get(os.getpid(), [])} if watch else set()
        ray.init(address="local", num_cpus=self.workers or os.cpu_count() or 1, **quiet)
        self.startup = time.perf_counter() - clock
        if not watch:  # pragma: no cover
            return None
        started = [pid for pid, _ in reaper.children().get(os.getpid(), []) if pid not in before]
        return subprocess.Popen(
            [sys.executable, reaper.__file__, *map(str, started)],
            stdin=subprocess.PIPE,
            start_new_session=True,  # apart from the terminal's Ctrl-C
        )

    def _row(self, ref: Any, task: Task) -> dict[str, Any]:
        """The row of a finished task; an ``error`` row if Ray could not
        run it (its worker died more than ``max_retries`` times, ...)."""
        ray = self.ray
        try:
            return ray.get(ref)
        except ray.exceptions.RayError as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            return lost_row(task[0], f"{type(exc).__name__}: {first}")


def _stop(guard: subprocess.Popen) -> None:
    """Close the reaper's stdin (it kills what is left of the cluster and
    exits) and reap it."""
    try:
        guard.communicate(timeout=10)
    except subprocess.TimeoutExpired:  # pragma: no cover - it only reads /proc and kills
        guard.kill()
        guard.wait()


def _warm() -> int:
    """A task that only loads the episode code into its worker."""
    import mjsat.sweep.worker  # noqa: F401 - imported for its side effect

    return os.getpid()


def probe(address: str) -> None:
    """ParameterError unless a TCP connection to ``address`` (``HOST:PORT``
    or ``ray://HOST:PORT``; other forms, such as ``auto``, are left to Ray)
    opens within ``CONNECT_TIMEOUT`` seconds."""
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), CONNECT_TIMEOUT).close()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ParameterError(
            f"--address {address!r}: no Ray cluster answers there ({reason}); "
            "start one with 'ray start --head' or leave --address out for a local one"
        ) from None
