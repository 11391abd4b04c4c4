"""One episode in a worker process: a RunSpec in, a row of numbers out.

Workers never touch the store: they return a plain dict (the metrics, not
the trajectory, so a study of thousands of episodes stays small) and the
driver writes it.  A diverged run (:class:`mjsat.errors.SimulationError`) is
a ``diverged`` row and any other exception an ``error`` row with its
message; only a worker process that dies loses its episode (the engines
retry it).  Warnings raised while an episode runs (numpy's RuntimeWarning,
scipy's LinAlgWarning on an ill-conditioned plant) go into its row's
diagnostics (``warnings``), not to the driver's terminal.
"""

from __future__ import annotations

import math
import os
import socket
import time
import warnings
from typing import Any

from mjsat import experiment
from mjsat.errors import SimulationError
from mjsat.spec import RunSpec
from mjsat.threads import ONE_THREAD_ENV

#: One BLAS/OpenMP thread per worker: several workers share the cores, and
#: the same thread count in every engine keeps summation order, hence the
#: last bits of every row, the same.
THREAD_ENV = ONE_THREAD_ENV

#: Fault injection for the tests: a folder; a worker given an episode whose
#: key names a file there does what the file says: ``once`` (it deletes the
#: file, then exits at once, as a worker killed mid-episode would; the retry
#: runs), ``always`` (it exits, every time), ``hang`` (it sleeps, for good),
#: ``raise`` (the episode raises RuntimeError) or ``warn`` (it warns, a
#: RuntimeWarning, then runs).
FAULT_ENV = "MJSAT_SWEEP_FAULT_DIR"
FAULTS = ("once", "always", "hang", "raise", "warn")
#: Distinct warnings kept in a row, and characters of each.
MAX_WARNINGS, WARNING_CHARS = 10, 200

STATUSES = ("ok", "diverged", "error")


def worker_env() -> dict[str, str]:
    """Environment variables every worker process gets."""
    env = dict(THREAD_ENV)
    if os.environ.get(FAULT_ENV):
        env[FAULT_ENV] = os.environ[FAULT_ENV]
    return env


def run_episode(key: str, spec_json: str) -> dict[str, Any]:
    """Run the episode ``spec_json`` (RunSpec JSON whose key is ``key``);
    returns its row: ``key``, ``status``, ``message``, ``metrics``,
    ``diagnostics``, ``wall_time`` [s] and ``worker`` (host:pid)."""
    start = time.perf_counter()
    metrics: dict[str, Any] = {}
    diagnostics: dict[str, Any] = {}
    status, message = "ok", None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            _inject_fault(key)
            spec = RunSpec.from_json(spec_json)
            if spec.key != key:
                raise RuntimeError(
                    f"spec key {spec.key} != {key}: driver and worker run different versions "
                    "of mjsat"
                )
            metrics, diagnostics = execute(spec)
        except SimulationError as exc:
            status, message = "diverged", str(exc)
        except Exception as exc:  # noqa: BLE001 - any failure is the episode's row
            status, message = "error", f"{type(exc).__name__}: {exc}"
    if caught:
        diagnostics["warnings"] = _warning_lines(caught)
    return {
        "key": key,
        "status": status,
        "message": message,
        "metrics": metrics,
        "diagnostics": diagnostics,
        "wall_time": time.perf_counter() - start,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


def _warning_lines(caught: list[warnings.WarningMessage]) -> list[str]:
    """The distinct warnings of ``caught`` as "Category: message" lines."""
    lines = dict.fromkeys(
        f"{w.category.__name__}: {' '.join(str(w.message).split())}"[:WARNING_CHARS] for w in caught
    )
    return list(lines)[:MAX_WARNINGS]


def execute(spec: RunSpec) -> tuple[dict[str, Any], dict[str, Any]]:
    """(metrics, diagnostics) of the run ``spec``, as plain JSON values;
    the trajectory is dropped here."""
    result = experiment.run(spec)
    return plain(result.metrics), plain(result.diagnostics)


def plain(value: Any) -> Any:
    """``value`` as strict JSON values: numpy scalars and arrays as Python
    numbers and lists, tuples as lists, non-finite floats as None."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if hasattr(value, "tolist"):
        return plain(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _inject_fault(key: str) -> None:
    folder = os.environ.get(FAULT_ENV)
    if not folder:
        return
    path = os.path.join(folder, key)
    try:
        with open(path) as handle:
            fault = handle.read().strip()
    except FileNotFoundError:
        return
    if fault == "raise":
        raise RuntimeError(f"injected fault ({FAULT_ENV})")
    if fault == "warn":
        warnings.warn(f"injected warning ({FAULT_ENV})", RuntimeWarning, stacklevel=2)
        return
    if fault == "hang":
        while True:
            time.sleep(60.0)
    if fault == "once":
        os.unlink(path)
    os._exit(1)
