"""A sweep's rows as one flat table: CSV (stdlib) or Parquet (pyarrow).

One record per episode, in study order: ``key``, ``idx``, ``sample``,
``status``, ``message``; the run's fields (``plant``, ``controller``,
``scenario``, ``preset``, ``seed``, ``reference``, ``duration``,
``impulse``) and parameters (``EI``, ``J``, ...); any other swept field
(``config.NAME``, ``data.NAME``) as the spec holds it; every metric; the
diagnostics as ``diagnostics.NAME``; ``wall_time``, ``worker``, ``finished``
and the whole spec as JSON (``spec``).
"""

from __future__ import annotations

import csv
import json
import os
from typing import Any

from mjsat.errors import MissingExtraError, ParameterError
from mjsat.spec import canonical_json
from mjsat.sweep.store import Store

FORMATS = {".csv": "csv", ".parquet": "parquet"}
RUN_FIELDS = (
    "plant",
    "controller",
    "scenario",
    "preset",
    "seed",
    "reference",
    "duration",
    "impulse",
)
INSTALL_HINT = "install the parquet extra: pip install 'mjsat[parquet]'"


def export(directory: str, path: str) -> dict[str, Any]:
    """Write the rows of the sweep in ``directory`` to ``path`` (``.csv`` or
    ``.parquet``); returns ``path``, ``format`` and ``rows``."""
    fmt = _format(path)
    with Store(directory) as store:
        rows, meta = store.rows(), store.meta()
    records = records_of(rows, json.loads(meta.get("swept", "[]")))
    (_write_parquet if fmt == "parquet" else _write_csv)(records, path)
    return {"path": path, "format": fmt, "rows": len(records)}


def _format(path: str) -> str:
    ext = os.path.splitext(path)[1].lower()
    if ext not in FORMATS:
        raise ParameterError(f"export file {path!r} must end in .csv or .parquet")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ParameterError(f"export file {path!r}: folder {folder!r} does not exist")
    if os.path.isdir(path):
        raise ParameterError(f"export file {path!r} is a directory")
    return FORMATS[ext]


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


def _write_parquet(records: list[dict[str, Any]], path: str) -> None:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise MissingExtraError(f"pyarrow is not installed; {INSTALL_HINT}") from None
    columns = _columns(records)
    table = pa.Table.from_pylist([{c: r.get(c) for c in columns} for r in records])
    pq.write_table(table, path)
