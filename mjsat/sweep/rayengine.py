"""The Ray engine: every episode a Ray core task, on a local or remote cluster.

Without an address a local cluster of ``workers`` CPUs is started
(``ray.init(address="local")``: never one that someone else started) and
shut down at the end; with one, the driver joins that cluster, ships its own
copy of the ``mjsat`` package to it (``py_modules``, so the workers run the
driver's code) and disconnects at the end.  When Ray is already initialized
in this process (a caller's cluster) it is used as it is and left running.

Tasks are ``@ray.remote(max_retries=MAX_RETRIES)``: Ray reruns a task whose
worker process died.  At most ``IN_FLIGHT_PER_WORKER`` tasks per worker are
in flight (``ray.wait``), and each row is handed on as it returns.  Ray is
imported only here, so that it stays an optional extra (``mjsat[ray]``).
"""

from __future__ import annotations

import collections
import contextlib
import logging
import os
import sys
import time
from collections.abc import Iterable, Iterator
from typing import Any

import mjsat
from mjsat.errors import MissingExtraError
from mjsat.sweep.engine import IN_FLIGHT_PER_WORKER, MAX_RETRIES, Task, lost_row
from mjsat.sweep.worker import run_episode, worker_env

INSTALL_HINT = "install the ray extra: pip install 'mjsat[ray]'"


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
        self, workers: int | None = None, address: str | None = None, max_retries: int = MAX_RETRIES
    ) -> None:
        self.ray = _ray()
        self.address = address
        self.workers = workers or 0
        self.max_retries = max_retries
        #: Seconds ray.init took (0 when Ray was already initialized).
        self.startup = 0.0

    def run(self, tasks: Iterable[Task]) -> Iterator[dict[str, Any]]:
        """The rows of ``tasks`` as they complete (see the module docstring)."""
        ray = self.ray
        started = self._connect()
        # Ray's driver prints its workers' failures ("(raylet) A worker
        # died ...") to sys.stdout, which belongs to --json: send them to stderr.
        with contextlib.redirect_stdout(sys.stderr):
            try:
                yield from self._tasks(tasks)
            finally:
                if started:
                    ray.shutdown()

    def _tasks(self, tasks: Iterable[Task]) -> Iterator[dict[str, Any]]:
        ray = self.ray
        workers = self.workers or int(ray.cluster_resources().get("CPU", 1))
        remote = ray.remote(max_retries=self.max_retries)(run_episode).options(
            runtime_env={"env_vars": worker_env()}
        )
        queue = collections.deque(tasks)
        pending: dict[Any, Task] = {}
        while queue or pending:
            while queue and len(pending) < IN_FLIGHT_PER_WORKER * workers:
                task = queue.popleft()
                pending[remote.remote(*task)] = task
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                yield self._row(ref, pending.pop(ref))

    def _connect(self) -> bool:
        """Initialize Ray unless it is; True if this call did."""
        ray = self.ray
        if ray.is_initialized():
            return False
        quiet = {
            "include_dashboard": False,
            "log_to_driver": False,
            "logging_level": logging.WARNING,
            "configure_logging": True,
        }
        clock = time.perf_counter()
        if self.address:
            ray.init(
                address=self.address,
                runtime_env={"py_modules": [os.path.dirname(mjsat.__file__)]},
                **quiet,
            )
        else:
            ray.init(address="local", num_cpus=self.workers or os.cpu_count() or 1, **quiet)
        self.startup = time.perf_counter() - clock
        return True

    def _row(self, ref: Any, task: Task) -> dict[str, Any]:
        """The row of a finished task; an ``error`` row if Ray could not
        run it (its worker died more than ``max_retries`` times, ...)."""
        ray = self.ray
        try:
            return ray.get(ref)
        except ray.exceptions.RayError as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            return lost_row(task[0], f"{type(exc).__name__}: {first}")
