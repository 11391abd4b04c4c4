"""What every benchmark shares: timing helpers, machine information, the
targets and their check, run sizes, JSON output.

A benchmark module (``bench_*.py``, collected by ``run.py``) exposes
``run(size: str) -> dict`` (its part of the result, keyed as in the JSON
object; ``size`` one of :data:`SIZES`), ``report(result) -> list[str]`` and
``KEYS``, the dotted paths of the keys it documents; it uses mjsat's public
API only.  A standalone script (``python benchmarks/NAME.py``) prints one
JSON object, takes ``--smoke`` (:class:`SizedParser`) and declares its
``KEYS`` the same way.  ``benchmarks/smoke.py`` checks both against
``KEYS`` (a ``*`` in a path stands for every item of a list or dict) and
``OPTIONAL`` (the paths that may be ``null``, each with the module whose
absence allows it, or ``None``: always allowed).
"""

from __future__ import annotations

import os
import sys

# One BLAS thread for the in-process timings: on a shared 2-core machine
# OpenBLAS's second thread made a 100 × 123 by 123 × 123 product 12× slower
# (1.1 ms against 93 µs) instead of faster.  The end-to-end subprocesses run
# with the environment as it was (SUBPROCESS_ENV).  OpenBLAS reads the
# setting once, when numpy loads: an import order that loads numpy first
# (as an import sorter once made run.py do) would silently time with the
# default threads, so it is an error.
if "numpy" in sys.modules:
    raise RuntimeError(
        "benchmarks/harness.py must be imported before numpy (it sets the BLAS threads)"
    )
#: The checkout the benchmarks belong to: its mjsat is the one measured, in
#: process (first on sys.path) and in the subprocesses (run from it).
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
SUBPROCESS_ENV = dict(os.environ)
from mjsat import threads  # noqa: E402  (imports no numpy)

for _name, _value in threads.ONE_THREAD_ENV.items():
    os.environ.setdefault(_name, _value)

import argparse
import dataclasses
import datetime
import json
import math
import platform
import statistics
import subprocess
import time
from collections.abc import Callable
from typing import Any

import numpy as np

#: The ``mjsat`` command line of this checkout.
MJSAT = [sys.executable, "-m", "mjsat"]
ONE_THREAD_ENV = {**SUBPROCESS_ENV, "OPENBLAS_NUM_THREADS": "1"}


# -------------------------------------------------------------- sizes
#: Run sizes: ``smoke`` (tiny, seconds: that the benchmark runs and gives
#: every key; its figures mean little), ``quick`` and ``full``.
SIZES = ("smoke", "quick", "full")


def pick(size: str, smoke: Any, quick: Any, full: Any) -> Any:
    """The value for run size ``size`` (one of :data:`SIZES`)."""
    return {"smoke": smoke, "quick": quick, "full": full}[size]


class SizedParser(argparse.ArgumentParser):
    """An argument parser with ``--smoke`` and size options whose default
    depends on it (:meth:`add_size`); an option given explicitly wins."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._sizes: dict[str, tuple[Any, Any]] = {}
        self.add_argument(
            "--smoke",
            action="store_true",
            help="tiny sizes, a few seconds, the same JSON keys (checks that it runs)",
        )

    def add_size(self, flag: str, full: Any, smoke: Any, help: str) -> None:
        """Add ``flag`` of the type of ``full``: ``full`` by default, ``smoke``
        with ``--smoke``."""
        dest = flag.lstrip("-").replace("-", "_")
        self._sizes[dest] = (full, smoke)
        self.add_argument(
            flag, type=type(full), default=None, help=f"{help} (default {full}; --smoke {smoke})"
        )

    def parse_args(self, args: Any = None, namespace: Any = None) -> Any:
        ns = super().parse_args(args, namespace)
        for dest, (full, smoke) in self._sizes.items():
            if getattr(ns, dest) is None:
                setattr(ns, dest, smoke if ns.smoke else full)
        return ns


# ------------------------------------------------------------- timing
def median_us(times: list[float]) -> float | None:
    """The median of ``times`` [s] in µs (None when empty)."""
    return 1e6 * statistics.median(times) if times else None


def per_call_us(
    fn: Callable[[], Any], count: int, repeats: int, clock: Callable[[], float] = time.perf_counter
) -> float:
    """Median over ``repeats`` of the mean time [µs] of ``count`` calls, by
    ``clock`` (wall; ``time.process_time`` for CPU time)."""
    out = []
    for _ in range(repeats):
        t0 = clock()
        for _ in range(count):
            fn()
        out.append((clock() - t0) / count)
    return 1e6 * statistics.median(out)


def timed(fn: Callable[[], Any], repeats: int) -> dict:
    """Wall and CPU time [s] of ``repeats`` calls of ``fn``: their medians
    (``s``, ``cpu_s``) and every wall time (``runs``).  On a loaded machine
    the CPU time is the steadier figure; the wall time is the one a user
    waits."""
    walls, cpus = [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return {"s": statistics.median(walls), "cpu_s": statistics.median(cpus), "runs": walls}


def spread(timing: dict) -> dict:
    """A :func:`timed` result as a benchmark's ``min_s``, ``median_s``, ``max_s`` (wall
    time [s]) and ``median_cpu_s`` (CPU time [s])."""
    runs = timing["runs"]
    return {
        "min_s": min(runs),
        "median_s": timing["s"],
        "max_s": max(runs),
        "median_cpu_s": timing["cpu_s"],
    }


def compared(rates: dict[str, list[float]], labels: dict[str, str], speedup: str) -> dict:
    """Two contenders timed in turn: ``rates`` holds each one's steps/s,
    one per repeat, under the names of ``labels`` (the ratio's numerator
    first, then its denominator).  For each, ``LABEL_steps_per_s`` (its
    best repeat: other jobs on a shared machine only ever slow a repeat
    down) and ``LABEL_steps_per_s_all``; ``SPEEDUP`` (``speedup``), the
    ratio of the bests, and ``SPEEDUP_median``, that of the medians."""
    (numerator, denominator), out = labels, {}
    for name, label in labels.items():
        out[f"{label}_steps_per_s"] = max(rates[name])
    top, bottom = (out[f"{labels[name]}_steps_per_s"] for name in (numerator, denominator))
    out[speedup] = top / bottom
    top, bottom = (statistics.median(rates[name]) for name in (numerator, denominator))
    out[f"{speedup}_median"] = top / bottom
    for name, label in labels.items():
        out[f"{label}_steps_per_s_all"] = rates[name]
    return out


def verdict(seconds: float, target: float, smoke: bool) -> dict:
    """A one-target benchmark's last keys: ``target_s`` (the target [s]),
    ``pass`` (whether ``seconds`` [s] beat it) and ``smoke`` (a smoke run)."""
    return {"target_s": target, "pass": seconds < target, "smoke": smoke}


def wall(cmd: list[str], repeats: int, env: dict | None = None) -> dict:
    """Median wall time [s] of a subprocess (output discarded), run in
    ``env`` (default: the environment the benchmarks were started in), and
    the CPU time of its children (user + system)."""
    times, cpus = [], []
    for _ in range(repeats):
        before = os.times()
        t0 = time.perf_counter()
        proc = subprocess.run(
            cmd,
            capture_output=True,
            text=True,
            env=env or SUBPROCESS_ENV,
            cwd=ROOT,
        )
        times.append(time.perf_counter() - t0)
        after = os.times()
        cpus.append(
            after.children_user
            - before.children_user
            + after.children_system
            - before.children_system
        )
        if proc.returncode != 0:
            return {"s": None, "error": proc.stderr.strip().splitlines()[-1:]}
    return {"s": statistics.median(times), "cpu_s": statistics.median(cpus), "runs": times}


# ------------------------------------------------------------ machine
def load_average() -> float:
    """The 1-minute load average (other work on the machine)."""
    return os.getloadavg()[0]


def machine() -> dict:
    """Where and with what the numbers were measured."""
    import mujoco
    import osqp
    import scipy

    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import cvxpy

        cvxpy_version = cvxpy.__version__
    except ImportError:
        cvxpy_version = None
    return {
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "blas_threads_in_process": os.environ["OPENBLAS_NUM_THREADS"],
        "nproc": os.cpu_count(),
        "cpu": cpu,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "mujoco": mujoco.__version__,
        "osqp": osqp.__version__,
        "cvxpy": cvxpy_version,
    }


# ------------------------------------------------------------ targets
@dataclasses.dataclass(frozen=True)
class Target:
    """A limit on one measured value: ``path`` into the result (keys, or a
    function of the result for ratios), ``limit`` and ``kind`` (``max``:
    value <= limit; ``min``: value >= limit)."""

    name: str
    path: tuple[str, ...] | Callable[[dict], float | None]
    limit: float
    kind: str = "max"
    what: str = ""

    def value(self, result: dict) -> float | None:
        if callable(self.path):
            try:
                return self.path(result)
            except (KeyError, TypeError, ZeroDivisionError):
                return None
        value: Any = result
        for key in self.path:
            if not isinstance(value, dict) or value.get(key) is None:
                return None
            value = value[key]
        return float(value)

    def check(self, result: dict) -> dict:
        value = self.value(result)
        ok = (
            None
            if value is None or not math.isfinite(value)
            else (value <= self.limit if self.kind == "max" else value >= self.limit)
        )
        return {
            "value": value,
            "limit": self.limit,
            "kind": self.kind,
            "pass": ok,
            "what": self.what,
        }


def check_targets(result: dict, targets: list[Target]) -> dict:
    """Each target: the measured value, the limit and whether it is met
    (None when it was not measured)."""
    return {t.name: t.check(result) for t in targets}


def ratio(result: dict, top: tuple[str, ...], bottom: tuple[str, ...]) -> float | None:
    """result[top] / result[bottom] (None when either is missing)."""
    a, b = Target("", top, 0).value(result), Target("", bottom, 0).value(result)
    return None if a is None or not b else a / b


# ------------------------------------------------------------- output
def to_json(result: dict) -> str:
    """The result as one line of JSON (numpy scalars as numbers)."""
    return json.dumps(result, default=float)


def fmt(v: Any) -> str:
    """A value for the printed report."""
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)
