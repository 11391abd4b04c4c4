"""The results store of a sweep: ``DIR/results.sqlite``.

One row per episode in the table ``episodes``, with its key (``UNIQUE``),
its place in the study (``idx``, ``sample``, ``point``: the swept values),
the RunSpec JSON, ``status`` (``ok``, ``diverged`` or ``error``) and
``message``, the metrics (JSON, with ``cost`` and ``settling_time`` also as
columns), the diagnostics (JSON), the wall time [s] and the worker
(host:pid).  The table ``meta`` holds the spec file's text and the study's
hash (:attr:`mjsat.sweep.specfile.Study.hash`).

Only the driver writes, one transaction per result, with ``INSERT ... ON
CONFLICT(key) DO NOTHING``: a driver killed at any point leaves every
committed row intact (WAL journal) and a resumed write of the same key is a
no-op.  A store belongs to one study: opening it for a study with another
hash is refused (``ParameterError``), so a summary never mixes two studies.
"""

from __future__ import annotations

import datetime
import json
import os
import sqlite3
from typing import Any

from mjsat.errors import ParameterError
from mjsat.sweep.specfile import Episode, Study

FILENAME = "results.sqlite"
#: Version of the tables' layout.
SCHEMA = 1

_TABLES = """
CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS episodes (
    key TEXT NOT NULL UNIQUE,
    idx INTEGER NOT NULL,
    sample INTEGER NOT NULL,
    point TEXT NOT NULL,
    spec TEXT NOT NULL,
    controller TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('ok', 'diverged', 'error')),
    message TEXT,
    cost REAL,
    settling_time REAL,
    metrics TEXT NOT NULL,
    diagnostics TEXT NOT NULL,
    wall_time REAL NOT NULL,
    worker TEXT NOT NULL,
    finished TEXT NOT NULL
);
"""
COLUMNS = (
    "key",
    "idx",
    "sample",
    "point",
    "spec",
    "controller",
    "status",
    "message",
    "cost",
    "settling_time",
    "metrics",
    "diagnostics",
    "wall_time",
    "worker",
    "finished",
)
_INSERT = (
    f"INSERT INTO episodes ({', '.join(COLUMNS)}) VALUES "
    f"({', '.join('?' * len(COLUMNS))}) ON CONFLICT(key) DO NOTHING"
)
#: Columns stored as JSON text.
_JSON = ("point", "spec", "metrics", "diagnostics")


class Store:
    """The SQLite store in folder ``directory``; ``create`` makes the folder
    and the tables, else the store must exist."""

    def __init__(self, directory: str, create: bool = False) -> None:
        self.directory = directory
        self.path = os.path.join(directory, FILENAME)
        if create:
            if os.path.exists(directory) and not os.path.isdir(directory):
                raise ParameterError(f"--out {directory!r} is a file, not a folder")
            try:
                os.makedirs(directory, exist_ok=True)
            except OSError as exc:
                raise ParameterError(
                    f"--out {directory!r} cannot be created: {exc.strerror}"
                ) from None
        elif not os.path.isfile(self.path):
            raise ParameterError(f"{directory!r} holds no sweep results ({FILENAME})")
        try:
            self.db = sqlite3.connect(self.path, timeout=30.0)
            self.db.execute("PRAGMA journal_mode=WAL")
            # WAL + NORMAL: a commit survives the process being killed (not
            # a power cut) without an fsync per row.
            self.db.execute("PRAGMA synchronous=NORMAL")
            with self.db:
                self.db.executescript(_TABLES)
        except sqlite3.DatabaseError as exc:
            raise ParameterError(f"{self.path!r} is not a sweep store: {exc}") from None

    def close(self) -> None:
        self.db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the study ---------------------------------------------------------
    def meta(self) -> dict[str, str]:
        """The meta table as a dict."""
        return dict(self.db.execute("SELECT name, value FROM meta"))

    def bind(self, study: Study, source: str) -> None:
        """Record ``study`` (read from file ``source``) as this store's, or
        check that it is the one already recorded."""
        with self.db:
            meta = self.meta()
            if not meta:
                if self.db.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]:
                    raise ParameterError(f"{self.path!r} has rows but no study")
                values = {
                    "schema": str(SCHEMA),
                    "name": study.name,
                    "hash": study.hash,
                    "episodes": str(len(study.episodes)),
                    "source": source,
                    "spec_text": study.text,
                    "swept": json.dumps(study.swept),
                    "created": _now(),
                }
                self.db.executemany("INSERT INTO meta VALUES (?, ?)", values.items())
                return
        if meta.get("hash") != study.hash:
            raise ParameterError(
                f"{self.directory!r} holds the sweep {meta.get('name')!r} "
                f"({meta.get('episodes')} episodes, hash {meta.get('hash')}, from "
                f"{meta.get('source')!r}); {source!r} is another study (hash "
                f"{study.hash}): write it to another --out folder"
            )

    # -- rows --------------------------------------------------------------
    def keys(self) -> set[str]:
        """Keys of the episodes already stored."""
        return {key for (key,) in self.db.execute("SELECT key FROM episodes")}

    def insert(self, episode: Episode, row: dict[str, Any]) -> bool:
        """Store ``row`` (a worker's result) of ``episode`` in its own
        transaction; False if its key was already there."""
        metrics = row["metrics"]
        values = (
            episode.key,
            episode.index,
            episode.sample,
            _json(episode.point),
            episode.spec.to_json(),
            episode.spec.controller,
            row["status"],
            row["message"],
            metrics.get("cost"),
            metrics.get("settling_time"),
            _json(metrics),
            _json(row["diagnostics"]),
            row["wall_time"],
            row["worker"],
            _now(),
        )
        with self.db:
            return self.db.execute(_INSERT, values).rowcount == 1

    def rows(self) -> list[dict[str, Any]]:
        """Stored rows (JSON columns decoded), in study order."""
        cursor = self.db.execute(f"SELECT {', '.join(COLUMNS)} FROM episodes ORDER BY idx")
        out = []
        for values in cursor:
            row = dict(zip(COLUMNS, values, strict=True))
            for name in _JSON:
                row[name] = json.loads(row[name])
            out.append(row)
        return out


def _json(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
