"""The sweep driver: spec file -> episodes -> engine -> store, resumably.

The driver builds every episode first (a bad spec fails before anything
runs), binds the store to the study, skips every key already stored, sends
the rest to the engine and writes each row as it returns, in its own
transaction.  Killed at any point and started again, it runs exactly the
episodes that have no row yet.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any

from tqdm import tqdm

from mjsat.errors import ParameterError, check_choice
from mjsat.sweep import specfile
from mjsat.sweep.engine import ENGINES, Engine
from mjsat.sweep.local import LocalEngine
from mjsat.sweep.rayengine import RayEngine
from mjsat.sweep.store import Store

#: Statuses counted as failed.
FAILED = ("diverged", "error")


def make_engine(name: str, workers: int | None = None, address: str | None = None) -> Engine:
    """The engine ``name`` (``local`` or ``ray``) with ``workers`` worker
    processes (default: the machine's CPUs; for Ray on an existing cluster,
    its CPUs); ``address`` is a Ray cluster to join.  Ray is imported here,
    so a missing extra fails before anything runs."""
    check_choice("sweep engine", name, ENGINES)
    if name == "ray":
        return RayEngine(workers, address)
    if address is not None:
        raise ParameterError(f"--address {address!r} is for --engine ray")
    return LocalEngine(workers)


def run_sweep(
    spec_path: str,
    out: str,
    engine: str | Engine = "local",
    workers: int | None = None,
    address: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the study in ``spec_path`` into the store in folder ``out``.

    Args:
        engine: ``local``, ``ray`` or an :class:`Engine`.
        workers, address: As :func:`make_engine`.
        overrides: Fields set on top of the file's [base].
        progress: Show a progress bar on stderr (when it is a terminal).

    Returns:
        ``sweep`` (name), ``episodes``, ``ran`` (run now), ``reused``
        (already stored), ``failed`` (diverged or error, all rows),
        ``store`` (path) and ``rows`` (``key``, ``status``, ``message``,
        ``sample``, ``point``, ``spec``, ``metrics``), in study order.
    """
    study = specfile.load(spec_path, overrides)
    runner = make_engine(engine, workers, address) if isinstance(engine, str) else engine
    with Store(out, create=True) as store:
        store.bind(study, spec_path)
        done = store.keys()
        todo = [e for e in study.episodes if e.key not in done]
        ran = _run(store, runner, todo, len(study.episodes), progress)
        rows = store.rows()
    return {
        "sweep": study.name,
        "episodes": len(study.episodes),
        "ran": ran,
        "reused": len(study.episodes) - len(todo),
        "failed": sum(r["status"] in FAILED for r in rows),
        "store": store.path,
        "rows": [_public(r) for r in rows],
    }


def _run(
    store: Store, engine: Engine, todo: list[specfile.Episode], total: int, progress: bool
) -> int:
    """Send ``todo`` to ``engine`` and store each row; returns rows written."""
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
    written = failed = 0
    try:
        for row in engine.run((e.key, e.spec.to_json()) for e in todo):
            written += store.insert(by_key[row["key"]], row)
            failed += row["status"] in FAILED
            bar.set_postfix(failed=failed, refresh=False)
            bar.update(1)
    finally:
        bar.close()
    return written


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
