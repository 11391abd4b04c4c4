"""What an engine is: the interface the local and Ray engines share.

An engine takes (key, RunSpec JSON) tasks and yields each episode's row
(:func:`mjsat.sweep.worker.run_episode`) as it completes, in any order.  It
retries an episode whose worker process died (at most ``MAX_RETRIES``
times; after that the episode is an ``error`` row, :func:`lost_row`) and
gives every worker the same environment
(:func:`mjsat.sweep.worker.worker_env`).
"""

from __future__ import annotations

import os
import socket
from collections.abc import Iterable, Iterator
from typing import Any, Protocol

ENGINES = ("local", "ray")
#: Times an episode is rerun after its worker process died.
MAX_RETRIES = 3
#: Tasks in flight per worker: enough that no worker waits for the driver.
IN_FLIGHT_PER_WORKER = 2

Task = tuple[str, str]


class Engine(Protocol):
    """Runs episodes somewhere; see the module docstring."""

    name: str
    workers: int

    def run(self, tasks: Iterable[Task]) -> Iterator[dict[str, Any]]:
        """The rows of ``tasks``, as they complete."""
        ...  # pragma: no cover


def lost_row(key: str, message: str) -> dict[str, Any]:
    """The ``error`` row of an episode whose worker never returned."""
    return {
        "key": key,
        "status": "error",
        "message": message,
        "metrics": {},
        "diagnostics": {},
        "wall_time": 0.0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
