"""The results store of a sweep: ``DIR/results.sqlite``.

One row per episode in the table ``episodes``, with its key (``UNIQUE``),
its place in the study (``idx``, ``sample``, ``point``: the swept values),
the RunSpec JSON, ``status`` (``ok``, ``diverged`` or ``error``) and
``message``, the metrics (JSON, with ``cost`` and ``settling_time`` also as
columns), the diagnostics (JSON), the wall time [s] and the worker
(host:pid).  The table ``meta`` holds the spec file's text and the study's
hash (:attr:`mjsat.sweep.specfile.Study.hash`), the table ``plan`` the key
and index of every episode of the study: a row whose key is not in the plan
(one added by hand) is no row of the study, and the readers skip it.

Only drivers write, one transaction per result, with ``INSERT ... ON
CONFLICT(key) DO NOTHING``: a driver killed at any point leaves every
committed row intact (WAL journal) and a resumed write of the same key is a
no-op; two drivers of one study may share a store (the first binds it, in a
``BEGIN IMMEDIATE`` transaction; the second waits, then checks).  A store
belongs to one study: opening it for a study with another hash is refused
(``ParameterError``), so a summary never mixes two studies.

Opening checks the file (``PRAGMA quick_check``) and reading checks every
row's JSON: a damaged or hand-broken store is refused with a
``ParameterError`` that says how to recover.  Readers never write; in a
folder they cannot write they open the store read-only (``mode=ro``, or
``immutable=1`` where SQLite cannot make its WAL index).
"""

from __future__ import annotations

import datetime
import json
import os
import sqlite3
import time
import urllib.parse
from collections.abc import Callable
from typing import Any, TypeVar

from mjsat.errors import MjsatError, ParameterError, SweepFailure
from mjsat.sweep.specfile import Episode, Study

T = TypeVar("T")

FILENAME = "results.sqlite"
#: Version of the tables' layout (2 added ``plan``; a store of version 1
#: gets its plan when a driver next binds it).
SCHEMA = 2
#: Seconds a connection waits for another one's lock before it gives up.
LOCK_TIMEOUT = 30.0
#: A run's own fields of a stored spec (the columns of an export).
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
#: Keys a stored spec must have for the readers (the rest they pass through).
SPEC_KEYS = (*RUN_FIELDS, "params")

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
CREATE TABLE IF NOT EXISTS plan (key TEXT PRIMARY KEY, idx INTEGER NOT NULL);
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
    """The SQLite store in folder ``directory``.  ``create``: a driver's
    store, read and written (the folder and the tables are made if need
    be); else a reader's, read-only, and the store must exist."""

    def __init__(self, directory: str, create: bool = False) -> None:
        self.directory = directory
        self.path = os.path.join(directory, FILENAME)
        self.writable = create
        if create:
            _make_folder(directory)
        elif not os.path.isfile(self.path):
            raise ParameterError(f"{directory!r} holds no sweep results ({FILENAME})")
        try:
            self.db = _retry(self._open)
        except sqlite3.DatabaseError as exc:
            raise self._damaged(exc) from None

    def _open(self) -> sqlite3.Connection:
        """The connection, set up and checked (raises sqlite3 errors)."""
        if self.writable:
            db = sqlite3.connect(self.path, timeout=LOCK_TIMEOUT, isolation_level=None)
        else:
            db = _connect_readonly(self.path)
        try:
            _check_integrity(db)
            if self.writable:
                db.execute("PRAGMA journal_mode=WAL")
                # WAL + NORMAL: a commit survives the process being killed
                # (not a power cut) without an fsync per row.
                db.execute("PRAGMA synchronous=NORMAL")
                db.executescript(_TABLES)
            else:
                missing = {"meta", "episodes"} - _tables(db)
                if missing:
                    raise sqlite3.DatabaseError(f"no table {sorted(missing)[0]!r}")
        except BaseException:
            db.close()
            raise
        return db

    def _damaged(self, exc: sqlite3.DatabaseError) -> MjsatError:
        """The error for a store that cannot be used, with the way out."""
        text = " ".join(str(exc).split())
        if _locked(exc):
            return SweepFailure(
                f"{self.path!r} stayed locked by another process for {LOCK_TIMEOUT:g} s: {text}"
            )
        if isinstance(exc, sqlite3.OperationalError) and "unable to open" in text:
            return ParameterError(f"{self.path!r} cannot be opened: {text}")
        if isinstance(exc, sqlite3.OperationalError) and ("full" in text or "I/O" in text):
            return SweepFailure(
                f"{self.path!r} could not be read or written ({text}); the rows stored so far "
                "are kept: make room and run the same command again"
            )
        return ParameterError(
            f"{self.path!r} is not a usable sweep store ({text}): move it away and run the "
            "sweep again to recompute it, or salvage its rows first with "
            f"'sqlite3 {self.path} .recover | sqlite3 recovered.sqlite'"
        )

    def close(self) -> None:
        self.db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _query(self, sql: str, args: tuple = ()) -> list[tuple]:
        """All rows of ``sql``; a damaged page found now is refused as at open."""
        try:
            return self.db.execute(sql, args).fetchall()
        except sqlite3.DatabaseError as exc:
            raise self._damaged(exc) from None

    # -- the study ---------------------------------------------------------
    def meta(self) -> dict[str, str]:
        """The meta table as a dict."""
        return dict(self._query("SELECT name, value FROM meta"))

    def bind(self, study: Study, source: str) -> None:
        """Record ``study`` (read from file ``source``) as this store's, or
        check that it is the one already recorded (and give an older store
        its plan)."""
        try:
            _retry(lambda: self._bind(study, source))
        except sqlite3.DatabaseError as exc:
            raise self._damaged(exc) from None

    def _bind(self, study: Study, source: str) -> None:
        db = self.db
        db.execute("BEGIN IMMEDIATE")  # the write lock first: two drivers bind one at a time
        try:
            meta = self.meta()
            if not meta:
                if db.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]:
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
                db.executemany("INSERT INTO meta VALUES (?, ?)", values.items())
            elif meta.get("hash") != study.hash:
                raise ParameterError(
                    f"{self.directory!r} holds the sweep {meta.get('name')!r} "
                    f"({meta.get('episodes')} episodes, hash {meta.get('hash')}, from "
                    f"{meta.get('source')!r}); {source!r} is another study (hash "
                    f"{study.hash}): write it to another --out folder"
                )
            if not db.execute("SELECT 1 FROM plan LIMIT 1").fetchone():
                db.executemany(
                    "INSERT INTO plan VALUES (?, ?)", ((e.key, e.index) for e in study.episodes)
                )
                db.execute("INSERT OR REPLACE INTO meta VALUES ('schema', ?)", (str(SCHEMA),))
            db.execute("COMMIT")
        except BaseException:
            db.execute("ROLLBACK")
            raise

    # -- rows --------------------------------------------------------------
    def keys(self) -> set[str]:
        """Keys of the episodes already stored."""
        return {key for (key,) in self._query("SELECT key FROM episodes")}

    def _planned(self) -> bool:
        return "plan" in _tables(self.db) and bool(self._query("SELECT 1 FROM plan LIMIT 1"))

    def foreign(self) -> int:
        """Rows whose key is no episode of the store's study (added by hand):
        the readers skip them."""
        if not self._planned():
            return 0
        sql = "SELECT COUNT(*) FROM episodes WHERE key NOT IN (SELECT key FROM plan)"
        return int(self._query(sql)[0][0])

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
        try:
            return _retry(lambda: self.db.execute(_INSERT, values).rowcount == 1)
        except sqlite3.DatabaseError as exc:
            raise self._damaged(exc) from None

    def rows(self) -> list[dict[str, Any]]:
        """The rows of the study (JSON columns decoded and checked), in
        study order; rows added by hand (see :meth:`foreign`) are skipped."""
        names = ", ".join(f"episodes.{c}" for c in COLUMNS)
        where = " WHERE key IN (SELECT key FROM plan)" if self._planned() else ""
        return [
            self._decode(dict(zip(COLUMNS, values, strict=True)))
            for values in self._query(f"SELECT {names} FROM episodes{where} ORDER BY idx")
        ]

    def _decode(self, row: dict[str, Any]) -> dict[str, Any]:
        """``row`` with its JSON columns decoded; a ParameterError naming the
        row where one is not the JSON object the readers need."""
        for name in _JSON:
            try:
                row[name] = value = json.loads(row[name])
                if not isinstance(value, dict):
                    raise ValueError(f"not a JSON object: {_cut(row[name])}")
                if name == "spec":
                    missing = [k for k in SPEC_KEYS if k not in value]
                    if missing or not isinstance(value["params"], dict):
                        raise ValueError(f"a spec without {(missing or ['params'])[0]!r}")
            except (TypeError, ValueError) as exc:
                raise ParameterError(
                    f"{self.path!r}: the row of episode {_cut(row['key'])!r} has a bad {name} "
                    f'column ({_cut(str(exc))}); delete it (sqlite3 {self.path} "DELETE FROM '
                    f"episodes WHERE key = '{_cut(row['key'])}'\") and run the sweep again to "
                    "recompute it"
                ) from None
        return row


def _make_folder(directory: str) -> None:
    """Make the store's folder, or a ParameterError naming it."""
    if os.path.exists(directory) and not os.path.isdir(directory):
        raise ParameterError(f"--out {directory!r} is a file, not a folder")
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as exc:
        raise ParameterError(f"--out {directory!r} cannot be created: {exc.strerror}") from None


def _connect_readonly(path: str) -> sqlite3.Connection:
    """A connection for reading ``path``.  In a folder this process can
    write, a plain one (nothing is written through it; closed as the last
    connection, it folds the WAL back and tidies its files away, which a
    ``mode=ro`` connection cannot); else ``mode=ro``, or ``immutable=1``
    where SQLite could not make the WAL index it needs (nothing can write
    the store there while it is read)."""
    folder = os.path.dirname(os.path.abspath(path))
    if _writable(folder):
        return sqlite3.connect(path, timeout=LOCK_TIMEOUT)
    uri = "file:" + urllib.parse.quote(os.path.abspath(path))
    db = sqlite3.connect(uri + "?mode=ro", uri=True, timeout=LOCK_TIMEOUT)
    try:
        db.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
        return db
    except sqlite3.OperationalError:
        db.close()
    return sqlite3.connect(uri + "?immutable=1", uri=True)


def _writable(folder: str) -> bool:
    """Whether a file can be made in ``folder`` (tried: ``os.access`` says
    yes to root on a read-only file system)."""
    try:
        with open(os.path.join(folder, f".mjsat-probe-{os.getpid()}"), "w") as handle:
            os.unlink(handle.name)
        return True
    except OSError:
        return False


def _check_integrity(db: sqlite3.Connection) -> None:
    """sqlite3.DatabaseError unless ``PRAGMA quick_check`` passes."""
    problems = [text for (text,) in db.execute("PRAGMA quick_check")]
    if problems != ["ok"]:
        raise sqlite3.DatabaseError(f"quick_check: {'; '.join(problems[:3])}")


def _tables(db: sqlite3.Connection) -> set[str]:
    return {name for (name,) in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}


def _locked(exc: sqlite3.DatabaseError) -> bool:
    text = str(exc)
    return isinstance(exc, sqlite3.OperationalError) and ("locked" in text or "busy" in text)


def _retry(action: Callable[[], T]) -> T:
    """``action()``, tried again while the database is locked by another
    connection (set-up statements such as ``journal_mode`` do not wait on
    the busy timeout), for up to LOCK_TIMEOUT seconds."""
    deadline = time.monotonic() + LOCK_TIMEOUT
    while True:
        try:
            return action()
        except sqlite3.OperationalError as exc:
            if not _locked(exc) or time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def _cut(text: str, limit: int = 80) -> str:
    """``text`` cut to ``limit`` characters (a message stays one short line)."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _json(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
