"""A sweep's rows as one flat table: CSV (stdlib) or Parquet (pyarrow).

One record per episode, in study order: ``key``, ``idx``, ``sample``,
``status``, ``message``; the run's fields (``plant``, ``controller``,
``scenario``, ``preset``, ``seed``, ``reference``, ``duration``,
``impulse``) and parameters (``EI``, ``J``, ...); any other swept field
(``config.NAME``, ``data.NAME``) as the spec holds it; every metric; the
diagnostics as ``diagnostics.NAME``; ``wall_time``, ``worker``, ``finished``
and the whole spec as JSON (``spec``).

The readers' output files (this table, :mod:`mjsat.sweep.figures`) are
checked before the store is read (:func:`check_target`: the folder exists
and takes a new file) and written whole or not at all
(:func:`write_whole`: a temporary file beside the target, renamed onto it).
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import tempfile
from collections.abc import Callable
from typing import Any

from mjsat.errors import MissingExtraError, ParameterError, SweepFailure
from mjsat.spec import canonical_json
from mjsat.sweep.store import RUN_FIELDS, Store

FORMATS = {".csv": "csv", ".parquet": "parquet"}
INSTALL_HINT = "install the parquet extra: pip install 'mjsat[parquet]'"


def export(directory: str, path: str) -> dict[str, Any]:
    """Write the rows of the sweep in ``directory`` to ``path`` (``.csv`` or
    ``.parquet``); returns ``path``, ``format`` and ``rows``."""
    fmt = _format(path)
    with Store(directory) as store:
        rows, meta = store.rows(), store.meta()
    records = records_of(rows, json.loads(meta.get("swept", "[]")))
    write = _write_parquet if fmt == "parquet" else _write_csv
    write_whole(path, lambda target: write(records, target))
    return {"path": path, "format": fmt, "rows": len(records)}


def _format(path: str) -> str:
    ext = os.path.splitext(path)[1].lower()
    if ext not in FORMATS:
        raise ParameterError(f"export file {path!r} must end in .csv or .parquet")
    if FORMATS[ext] == "parquet":
        _pyarrow()  # a missing extra fails before anything is read
    check_target(path, "export file")
    return FORMATS[ext]


def check_target(path: str, what: str) -> None:
    """ParameterError unless a file can be written at ``path``: its folder
    exists, it is no folder, and a file can be made beside it (tried, as
    permissions do not bind root and a read-only mount ignores them)."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ParameterError(f"{what} {path!r}: folder {folder!r} does not exist")
    if os.path.isdir(path):
        raise ParameterError(f"{what} {path!r} is a directory")
    try:
        tempfile.TemporaryFile(dir=folder).close()
    except OSError as exc:
        raise ParameterError(
            f"{what} {path!r} cannot be written: folder {folder!r}: {exc.strerror}"
        ) from None


def write_whole(path: str, write: Callable[[str], None]) -> str:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename
    it onto ``path``: a write that fails (a full disk) leaves ``path`` as it
    was and raises SweepFailure (exit status 1)."""
    folder, name = os.path.split(os.path.abspath(path))
    handle, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=".part")
    os.close(handle)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # as open() would have made it, not mkstemp's 0600
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise SweepFailure(
            f"writing {path!r} failed: {exc.strerror or exc}; nothing was written there"
        ) from None
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def records_of(rows: list[dict[str, Any]], swept: list[str]) -> list[dict[str, Any]]:
    """The flat records of stored ``rows`` (see the module docstring)."""
    records = []
    for row in rows:
        spec = row["spec"]
        record: dict[str, Any] = {k: row[k] for k in ("key", "idx", "sample", "status", "message")}
        record.update({k: spec[k] for k in RUN_FIELDS})
        record.update(spec["params"])
        for name in swept:
            if name not in record:
                record[name] = spec_value(spec, name)
        record.update(row["metrics"])
        record.update(_flat(row["diagnostics"], "diagnostics."))
        record.update({k: row[k] for k in ("wall_time", "worker", "finished")})
        record["spec"] = canonical_json(spec)
        records.append(record)
    return records


def spec_value(spec: dict[str, Any], name: str) -> Any:
    """The value of flat field ``name`` (``EI``, ``config.kp``, ...) in a
    spec's dict, or None where the spec has no such field (a config field of
    another controller)."""
    head, dot, tail = name.partition(".")
    if dot:
        value = spec.get(head, {}).get(tail)
    else:
        value = spec["params"].get(name, spec.get(name))
    return json.dumps(value) if isinstance(value, (list, dict)) else value


def _flat(values: dict[str, Any], prefix: str) -> dict[str, Any]:
    """Nested dicts as dotted names, lists as JSON text (one value per cell)."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{name}."))
        else:
            out[prefix + name] = json.dumps(value) if isinstance(value, list) else value
    return out


def _columns(records: list[dict[str, Any]]) -> list[str]:
    """Every record's keys, in order of first appearance."""
    return list(dict.fromkeys(k for r in records for k in r))


def _write_csv(records: list[dict[str, Any]], path: str) -> None:
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=_columns(records), restval="")
        writer.writeheader()
        writer.writerows(records)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _pyarrow():
    """(pyarrow, pyarrow.parquet), or a MissingExtraError with the install hint."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise MissingExtraError(f"pyarrow is not installed; {INSTALL_HINT}") from None
    return pa, pq


def _write_parquet(records: list[dict[str, Any]], path: str) -> None:
    pa, pq = _pyarrow()
    columns = _columns(records)
    table = pa.Table.from_pylist([{c: r.get(c) for c in columns} for r in records])
    pq.write_table(table, path)
