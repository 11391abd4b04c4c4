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

import contextlib
import dataclasses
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


@dataclasses.dataclass(frozen=True)
class Launch:
    """How a sweep's episodes run (the same for ``sweep``, ``evaluate`` and
    ``leaderboard``).

    Attributes:
        engine: ``local``, ``ray`` or an :class:`Engine` (used as it is).
        workers: As :func:`make_engine` (None: the engine's default),
            capped by :func:`worker_count`.
        address: A Ray cluster to join (``engine="ray"`` alone).
        timeout: Seconds one episode may run (None: ``[sweep] timeout`` of
            the first study, else DEFAULT_TIMEOUT).
        progress: Show progress bars on stderr (when it is a terminal).
        notify: Called with a one-line note for the user (a capped worker
            count).
    """

    engine: str | Engine = "local"
    workers: int | None = None
    address: str | None = None
    timeout: float | None = None
    progress: bool = True
    notify: Callable[[str], None] | None = None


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
    overrides: Mapping[str, Any] | None = None,
    launch: Launch | None = None,
) -> dict[str, Any]:
    """Run the study in ``spec_path`` into the store in folder ``out``, with
    the fields ``overrides`` set on top of the file's [base], as ``launch``
    says (default :class:`Launch`).

    Returns:
        ``sweep`` (name), ``episodes``, ``ran`` (run by this call),
        ``reused`` (already stored when it started), ``failed`` (diverged
        or error, all rows), ``workers`` and ``timeout`` [s] (None for an
        engine given), ``store`` (path) and ``rows`` (``key``, ``status``,
        ``message``, ``sample``, ``point``, ``spec``, ``metrics``), in
        study order.
    """
    launch = launch or Launch()
    if isinstance(launch.engine, str):
        check_engine(launch.engine, launch.address)
    study = specfile.load(spec_path, overrides, progress=launch.progress)
    (result,) = run_studies([(study, out, spec_path)], launch)
    return result


def run_studies(
    plans: list[tuple[specfile.Study, str, str]], launch: Launch | None = None
) -> list[dict[str, Any]]:
    """Run several studies, each into its own store, through one engine
    (one pool of workers, or one Ray session, for all of them), as
    ``launch`` says (default :class:`Launch`; its workers are capped at the
    episodes of every plan, its default timeout is the first study's).

    ``plans`` are (study, store folder, source) triples; ``source`` is what
    the store records the study came from (a file's path, a track's name).
    Returns one :func:`run_sweep` result per plan, in order.
    """
    launch = launch or Launch()
    engine, address = launch.engine, launch.address
    if isinstance(engine, str):
        check_engine(engine, address)
    if not plans:
        return []
    limit = launch.timeout or plans[0][0].timeout or DEFAULT_TIMEOUT
    with contextlib.ExitStack() as stack:
        stores = [stack.enter_context(Store(out, create=True)) for _, out, _ in plans]
        todos = []
        for store, (study, _, source) in zip(stores, plans, strict=True):
            store.bind(study, source)
            done = store.keys()
            todos.append([e for e in study.episodes if e.key not in done])
        pending = sum(len(t) for t in todos)
        if isinstance(engine, str):
            count, note = worker_count(launch.workers, pending, remote=address is not None)
            if note and launch.notify:
                launch.notify(note)
            runner = make_engine(engine, count, address, limit)
        else:
            runner = engine
        total = sum(len(study.episodes) for study, _, _ in plans)
        ran = _run(list(zip(stores, todos, strict=True)), runner, total, launch.progress)
        results = []
        for store, (study, _, _), todo, count_ran in zip(stores, plans, todos, ran, strict=True):
            rows = store.rows()
            results.append(
                {
                    "sweep": study.name,
                    "episodes": len(study.episodes),
                    "ran": count_ran,
                    "reused": len(study.episodes) - len(todo),
                    "failed": sum(r["status"] in FAILED for r in rows),
                    "workers": getattr(runner, "workers", None) or None,
                    "timeout": limit if isinstance(engine, str) else None,
                    "store": store.path,
                    "rows": [_public(r) for r in rows],
                }
            )
        return results


def _run(
    plan: list[tuple[Store, list[specfile.Episode]]], engine: Engine, total: int, progress: bool
) -> list[int]:
    """Send every (store, episodes to run) pair's episodes to ``engine`` in
    one call and store each row in its store; returns the rows each pair
    ran (a row another driver of the study stored first is not written
    again, but was run here all the same)."""
    counts = [0] * len(plan)
    todo = [(i, e) for i, (_, episodes) in enumerate(plan) for e in episodes]
    if not todo:
        return counts  # no engine started (a Ray cluster takes seconds)
    by_key = {e.key: (i, e) for i, e in todo}
    if len(by_key) != len(todo):
        raise ParameterError("two studies of one run share an episode key: give each its own")
    bar = tqdm(
        total=total,
        initial=total - len(todo),
        unit="episode",
        file=sys.stderr,
        disable=not (progress and sys.stderr.isatty()),
        dynamic_ncols=True,
        desc=f"sweep ({engine.name})",
    )
    failed = 0
    rows = engine.run((e.key, e.spec.to_json()) for _, e in todo)
    try:
        for row in rows:
            i, episode = by_key[row["key"]]
            plan[i][0].insert(episode, row)
            counts[i] += 1
            failed += row["status"] in FAILED
            bar.set_postfix(failed=failed, refresh=False)
            bar.update(1)
    finally:
        bar.close()
        # stop the engine now (its workers), also when Ctrl-C came while a row was stored
        close = getattr(rows, "close", None)
        if close is not None:
            close()
    return counts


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
