"""Constants, comparisons and helpers shared by the test modules.

The tolerance policy (tests/README.md) is written here once: every numeric comparison in
the suite is one of four kinds, and each kind has its tolerance below, with its reason.
"""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys

import numpy as np

from mjsat.params import Params
from mjsat.sweep.store import Store

#: Parameter sets besides the paper's, used where a result must hold generally.
OTHER_PARAMS = [
    Params(EI=60.0, J=150.0, rho=8.0, L=3.0),
    Params(EI=500.0, J=2000.0, rho=35.0, L=7.5),
]

#: Kind 2, two code paths of the same mathematics (a fast path and the stepped loop, a
#: batched product and one-at-a-time steps, a vector env and sync envs), as a fraction of
#: the signal's range.  They sum the same terms in another order, so they differ by
#: rounding: about n·ε ≈ 1e-13 of the range for mjsat's sizes (123 states, 3000 steps).
#: Measured: at most 2.6e-13 of the range under the SkylakeX, Haswell and Sandybridge
#: OpenBLAS kernels.  A real mistake (a term dropped, an index or a step out of place)
#: moves a signal by 1e-4 of its range or more.  1e-9 is 4000× above the rounding and
#: 1e5× below a mistake.
PATHS = 1e-9

#: Kind 3, a pinned closed-loop output (tests/data/*.json), relative to the pinned value.
#: Such outputs go through BLAS and MuJoCo, and another OpenBLAS kernel or a MuJoCo release
#: moves their last bits; through 3000 steps of feedback, and a DeePC data matrix whose SVD
#: is cut at a numerical rank, the move grows.  Measured against tests/data/pinned_cli.json
#: (``python -m tests.test_pinned --drift``): mujoco 4.0.1 -> 4.1.0 moves nothing (bit for
#: bit); the Haswell and Sandybridge kernels against this machine's SkylakeX move a DeePC
#: run's final error by 3.5e-10 and the Lyapunov and free runs by <= 7e-12; an AMD EPYC
#: moved a flexcomp convergence figure by 2e-9.  1e-7 is 50× the largest of these, and a
#: change that is meant to move a number moves it by 1e-6 or more.
PIN_RTOL = 1e-7

#: Kind 3, the absolute floor of a pinned value at or near zero, in the value's own unit:
#: a relative frequency error of 6e-8 (the FE mode 1 against the analytic one) moves by
#: 1e-10 under another kernel; 1e-9 is 10× that and 60× below the value itself.
PIN_ATOL = 1e-9


def scale_of(expected) -> float:
    """The range (max − min) of ``expected``; its largest magnitude where it is constant,
    1 where it is all zeros: what a kind-2 tolerance is a fraction of."""
    e = np.asarray(expected, dtype=float)
    if e.size == 0:
        return 1.0
    span = float(np.ptp(e))
    return span or float(np.max(np.abs(e))) or 1.0


def assert_same_path(actual, expected, tol: float = PATHS, err_msg: str = "") -> None:
    """Kind 2: ``actual`` equals ``expected`` to ``tol`` of ``expected``'s range, element
    by element (not relative to each element: a signal that crosses zero has elements whose
    own rounding is relative to the signal's size, not to theirs)."""
    a, e = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    assert a.shape == e.shape, f"{err_msg}: shape {a.shape} != {e.shape}"
    np.testing.assert_allclose(a, e, rtol=0, atol=tol * scale_of(e), err_msg=err_msg)


#: A table shown to four significant digits (the leaderboard, a scorecard): a value that
#: moves by its kind's tolerance can still cross a rounding boundary and change the last
#: shown digit by one unit, 1e-3 of the value at most; a real change moves it by more.
SHOWN_RTOL = 1e-3


def assert_same_table(actual: list[dict], expected: list[dict], drop: tuple = ()) -> None:
    """Two tables of shown values (rows of {header: cell}) agree: the same rows in the
    same order, text cells equal, number cells within :data:`SHOWN_RTOL`; the headers in
    ``drop`` (timings) are not compared."""
    assert len(actual) == len(expected), (actual, expected)
    for a, e in zip(actual, expected, strict=True):
        assert set(a) == set(e), (a, e)
        for key in a:
            if key in drop:
                continue
            try:
                x, y = float(a[key]), float(e[key])
            except ValueError:
                assert a[key] == e[key], (key, a, e)
                continue
            assert abs(x - y) <= SHOWN_RTOL * abs(y) + 1e-12, (key, a, e)


# -- the command line in a subprocess, and a sweep's folder ------------------------------


def mjsat_command(*args: str) -> list[str]:
    """The argv of ``python -m mjsat ARGS`` (the child finds this checkout through
    PYTHONPATH)."""
    return [sys.executable, "-m", "mjsat", *args]


def run_headless(code: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run Python ``code`` in a new interpreter without MUJOCO_GL or DISPLAY (as on a
    machine with no display and nothing set), its output captured as text; ``timeout``
    [s] ends a run that hangs."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, env=env
    )


def run_mjsat(*args: str, timeout: float = 300, **kwargs) -> subprocess.CompletedProcess:
    """Run ``python -m mjsat ARGS``, its output captured as text; ``timeout`` [s] ends a
    run that hangs, ``kwargs`` (``cwd``, ``env``, ...) go to :func:`subprocess.run`."""
    return subprocess.run(
        mjsat_command(*args), capture_output=True, text=True, timeout=timeout, **kwargs
    )


def start_sweep(spec: str, out, **kwargs) -> subprocess.Popen:
    """``mjsat sweep SPEC --out OUT --workers 2 --json`` started in a subprocess;
    ``kwargs`` (its pipes) go to :class:`subprocess.Popen`."""
    return subprocess.Popen(
        mjsat_command("sweep", spec, "--out", str(out), "--workers", "2", "--json"), **kwargs
    )


def fault_folder(tmp_path, faults: dict[str, str]):
    """``tmp_path``/faults holding a worker's fault file (``worker.FAULT_ENV``) per episode
    key of ``faults``, with its fault ("once", "always", "raise", "warn", "hang")."""
    folder = tmp_path / "faults"
    folder.mkdir()
    for key, fault in faults.items():
        (folder / key).write_text(fault)
    return folder


def write(folder, text: str, name: str = "study.toml") -> str:
    """Write ``text`` to ``folder``/``name``; returns the file's path."""
    path = folder / name
    path.write_text(text)
    return str(path)


def stored(folder) -> dict:
    """key -> (status, metrics) of every row of the sweep store in ``folder``."""
    with Store(str(folder)) as store:
        return {r["key"]: (r["status"], r["metrics"]) for r in store.rows()}


def count_rows(db) -> int:
    """The episodes stored in the sweep database ``db`` so far (0 before its tables)."""
    try:
        with sqlite3.connect(db) as conn:
            return conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
    except sqlite3.OperationalError:  # not created yet
        return 0


def alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie has exited)."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False
