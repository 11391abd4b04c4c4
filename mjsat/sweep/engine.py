"""What an engine is: the interface the local and Ray engines share.

An engine takes (key, RunSpec JSON) tasks and yields each episode's row
(:func:`mjsat.sweep.worker.run_episode`) as it completes, in any order.  It
retries an episode whose worker process died (at most ``MAX_RETRIES``
times; after that the episode is an ``error`` row, :func:`lost_row`), stops
an episode that runs longer than its timeout (``DEFAULT_TIMEOUT`` unless
the sweep sets one; an ``error`` row, :func:`timeout_message`), and gives
every worker the same environment (:func:`mjsat.sweep.worker.worker_env`).
"""

from __future__ import annotations

import os
import socket
from collections.abc import Iterable, Iterator
from typing import Any, Protocol

ENGINES = ("local", "ray")
#: Times an episode is rerun after its worker process died.
MAX_RETRIES = 3
#: Seconds one episode may run before it is stopped (an ``error`` row): about
#: 70 times a paper-length (150 s) MuJoCo DeePC run with noise, the slowest
#: kind (8.7 s wall for ``mjsat run --plant mujoco --controller deepc
#: --scenario noise`` on a loaded 2-core machine), so that only a hang or a
#: far longer episode reaches it (set ``[sweep] timeout`` or ``--timeout``).
DEFAULT_TIMEOUT = 600.0

Task = tuple[str, str]


class Engine(Protocol):
    """Runs episodes somewhere; see the module docstring."""

    name: str
    workers: int

    def run(self, tasks: Iterable[Task]) -> Iterator[dict[str, Any]]:
        """The rows of ``tasks``, as they complete."""
        ...  # pragma: no cover


def timeout_message(timeout: float | None) -> str:
    """The message of an episode stopped at ``timeout`` seconds."""
    return (
        f"timed out: the episode ran longer than the sweep's timeout of {timeout:g} s "
        "([sweep] timeout in the spec file, or --timeout)"
    )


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
