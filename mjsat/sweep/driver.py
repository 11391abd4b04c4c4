"""The sweep driver: spec file -> episodes -> engine -> store, resumably.

The driver builds and checks every episode first (a bad spec fails before
anything runs), binds the store to the study, skips every key already
stored, sends the rest to the engine and writes each row as it returns, in
its own transaction.  Killed at any point and started again, it runs
exactly the episodes that have no row yet.

The engine gets at most as many workers as there are episodes to run and,
on this machine, CPUs to run them (more only contend: 24 workers on 2 cores
ran 7 times slower); each episode gets ``timeout`` seconds
(:data:`mjsat.sweep.engine.DEFAULT_TIMEOUT` unless the spec file or the
caller sets one).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping
from typing import Any

from tqdm import tqdm

from mjsat.errors import ParameterError, check_choice
from mjsat.sweep import specfile
from mjsat.sweep.engine import DEFAULT_TIMEOUT, ENGINES, Engine
from mjsat.sweep.local import LocalEngine
from mjsat.sweep.rayengine import RayEngine
from mjsat.sweep.store import Store

#: Statuses counted as failed.
FAILED = ("diverged", "error")


def make_engine(
    name: str,
    workers: int | None = None,
    address: str | None = None,
    timeout: float | None = DEFAULT_TIMEOUT,
) -> Engine:
    """The engine ``name`` (``local`` or ``ray``) with ``workers`` worker
    processes (default: the machine's CPUs; for Ray on an existing cluster,
    its CPUs), each episode limited to ``timeout`` seconds; ``address`` is a
    Ray cluster to join.  Ray is imported here."""
    check_engine(name, address)
    if name == "ray":
        return RayEngine(workers, address, timeout=timeout)
    return LocalEngine(workers, timeout=timeout)


def check_engine(name: str, address: str | None) -> None:
    """ParameterError for an engine name or address that cannot be used."""
    check_choice("sweep engine", name, ENGINES)
    if name != "ray" and address is not None:
        raise ParameterError(f"--address {address!r} is for --engine ray")


def cpu_count() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def worker_count(
    requested: int | None, episodes: int, remote: bool = False
) -> tuple[int | None, str | None]:
    """(workers, note): ``requested`` (None: the engine's default) capped at
    the ``episodes`` to run and, unless the workers are on a ``remote``
    cluster, at :func:`cpu_count`; the note says why when a requested count
    was cut."""
    cpus = cpu_count()
    limits = [(max(1, episodes), f"the {episodes} episodes to run")]
    if not remote:
        limits.append((cpus, f"the {cpus} CPUs here"))
    limit, why = min(limits, key=lambda item: item[0])
    if requested is None:
        return (None if remote else min(cpus, limit)), None
    if requested <= limit:
        return requested, None
    return limit, f"--workers {requested} capped at {limit} ({why})"


def run_sweep(
    spec_path: str,
    out: str,
    engine: str | Engine = "local",
    workers: int | None = None,
    address: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    progress: bool = True,
    timeout: float | None = None,
    notify: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the study in ``spec_path`` into the store in folder ``out``.

    Args:
        engine: ``local``, ``ray`` or an :class:`Engine` (used as it is).
        workers: As :func:`make_engine`, capped (:func:`worker_count`).
        address: As :func:`make_engine`.
        overrides: Fields set on top of the file's [base].
        progress: Show progress bars on stderr (when it is a terminal).
        timeout: Seconds one episode may run (default: ``[sweep] timeout``
            of the file, else DEFAULT_TIMEOUT).
        notify: Called with a one-line note for the user (a capped
            worker count).

    Returns:
        ``sweep`` (name), ``episodes``, ``ran`` (run by this call),
        ``reused`` (already stored when it started), ``failed`` (diverged
        or error, all rows), ``workers`` and ``timeout`` [s] (None for an
        engine given), ``store`` (path) and ``rows`` (``key``, ``status``,
        ``message``, ``sample``, ``point``, ``spec``, ``metrics``), in
        study order.
    """
    if isinstance(engine, str):
        check_engine(engine, address)
    study = specfile.load(spec_path, overrides, progress=progress)
    limit = timeout or study.timeout or DEFAULT_TIMEOUT
    with Store(out, create=True) as store:
        store.bind(study, spec_path)
        done = store.keys()
        todo = [e for e in study.episodes if e.key not in done]
        if isinstance(engine, str):
            count, note = worker_count(workers, len(todo), remote=address is not None)
            if note and notify:
                notify(note)
            runner = make_engine(engine, count, address, limit)
        else:
            runner = engine
        ran = _run(store, runner, todo, len(study.episodes), progress)
        rows = store.rows()
    return {
        "sweep": study.name,
        "episodes": len(study.episodes),
        "ran": ran,
        "reused": len(study.episodes) - len(todo),
        "failed": sum(r["status"] in FAILED for r in rows),
        "workers": getattr(runner, "workers", None) or None,
        "timeout": limit if isinstance(engine, str) else None,
        "store": store.path,
        "rows": [_public(r) for r in rows],
    }


def _run(
    store: Store, engine: Engine, todo: list[specfile.Episode], total: int, progress: bool
) -> int:
    """Send ``todo`` to ``engine`` and store each row; returns the rows it
    ran (a row another driver of the study stored first is not written
    again, but was run here all the same)."""
    if not todo:
        return 0  # no engine started (a Ray cluster takes seconds)
    by_key = {e.key: e for e in todo}
    bar = tqdm(
        total=total,
        initial=total - len(todo),
        unit="episode",
        file=sys.stderr,
        disable=not (progress and sys.stderr.isatty()),
        dynamic_ncols=True,
        desc=f"sweep ({engine.name})",
    )
    ran = failed = 0
    rows = engine.run((e.key, e.spec.to_json()) for e in todo)
    try:
        for row in rows:
            store.insert(by_key[row["key"]], row)
            ran += 1
            failed += row["status"] in FAILED
            bar.set_postfix(failed=failed, refresh=False)
            bar.update(1)
    finally:
        bar.close()
        # stop the engine now (its workers), also when Ctrl-C came while a row was stored
        close = getattr(rows, "close", None)
        if close is not None:
            close()
    return ran


def _public(row: dict[str, Any]) -> dict[str, Any]:
    """A stored row as ``--json`` shows it."""
    return {
        "key": row["key"],
        "status": row["status"],
        "message": row["message"],
        "sample": row["sample"],
        "point": row["point"],
        "spec": row["spec"],
        "metrics": row["metrics"],
    }
