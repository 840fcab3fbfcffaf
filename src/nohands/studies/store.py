"""The result store: an SQLite catalogue of cases plus one run folder per case.

A store is a directory with ``catalogue.sqlite`` and ``runs/<case id>/`` (run folders as
written by ``Solution.save``). A case's id is a hash of its spec, so the same case is never
computed twice. Status of a case: ``pending``, ``running`` (claimed by a worker, ``owner``
``host:pid``), ``converged``, ``not-calibrated`` (converged, but the target RMS was missed),
``not-converged`` (finished: a solve that ran to its end) and ``failed`` (an error; retried
only when asked); an interrupted case goes back to ``pending``. A claim is a lease: the
worker renews ``updated`` every ``HEARTBEAT_S`` while it computes, and ``release_stale``
returns a claim to ``pending`` when its owner process on this host is gone or its lease is
older than ``LEASE_S``. The run folder is written before its row says finished, and SQLite
(WAL journal, immediate transactions) keeps concurrent workers safe, so a killed process
loses at most the cases it was computing.
"""
from __future__ import annotations

import json
import os
import socket
import sqlite3
import time
from contextlib import contextmanager
from pathlib import Path

__all__ = ["FINISHED", "HEARTBEAT_S", "LEASE_S", "Store"]

FINISHED = ("converged", "not-calibrated", "not-converged")
HEARTBEAT_S = 5.0  # a worker renews its claim this often while it computes
LEASE_S = 60.0  # a claim not renewed for this long is stale (its owner is gone or stuck)
SCHEMA = """
CREATE TABLE IF NOT EXISTS cases (
    id TEXT PRIMARY KEY,
    study TEXT NOT NULL,
    spec TEXT NOT NULL,
    status TEXT NOT NULL DEFAULT 'pending',
    metrics TEXT,
    timings TEXT,
    outcome TEXT,
    verification TEXT,
    run TEXT,
    error TEXT,
    attempts INTEGER NOT NULL DEFAULT 0,
    owner TEXT,
    updated REAL NOT NULL
);
CREATE INDEX IF NOT EXISTS cases_study ON cases (study);
"""
ADDED_COLUMNS = ("outcome", "verification")
JSON_COLUMNS = ("spec", "metrics", "timings", *ADDED_COLUMNS)


def owner_tag() -> str:
    """``host:pid`` of this process."""
    return f"{socket.gethostname()}:{os.getpid()}"


class Store:
    """A result store at ``root`` (created on first use)."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.runs = self.root / "runs"
        self.runs.mkdir(parents=True, exist_ok=True)
        self.path = self.root / "catalogue.sqlite"
        _check_catalogue(self.path)
        with self._connect() as db:
            db.executescript(SCHEMA)
            columns = {row["name"] for row in db.execute("PRAGMA table_info(cases)")}
            for column in ADDED_COLUMNS:
                if column not in columns:  # a store of an earlier version
                    db.execute(f"ALTER TABLE cases ADD COLUMN {column} TEXT")

    @contextmanager
    def _connect(self):
        db = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
        try:
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("PRAGMA busy_timeout=60000")
            db.row_factory = sqlite3.Row
            yield db
        finally:
            db.close()

    @contextmanager
    def _transaction(self):
        with self._connect() as db:
            db.execute("BEGIN IMMEDIATE")
            try:
                yield db
            except BaseException:
                db.execute("ROLLBACK")
                raise
            db.execute("COMMIT")

    def add(self, study: str, cases: dict[str, dict]) -> None:
        """Register cases (id -> spec) of ``study``; known ids are left as they are."""
        now = time.time()
        with self._transaction() as db:
            db.executemany(
                "INSERT OR IGNORE INTO cases (id, study, spec, updated) VALUES (?, ?, ?, ?)",
                [(cid, study, json.dumps(spec, sort_keys=True), now)
                 for cid, spec in cases.items()])

    def release_stale(self, lease: float = LEASE_S) -> int:
        """Return to ``pending`` the ``running`` cases whose owner process on this host is gone
        or whose lease (last heartbeat) is older than ``lease`` seconds; returns how many."""
        host, now = socket.gethostname(), time.time()
        stale = []
        with self._transaction() as db:
            for row in db.execute("SELECT id, owner, updated FROM cases "
                                  "WHERE status = 'running'"):
                owner_host, _, pid = (row["owner"] or ":").rpartition(":")
                gone = owner_host == host and not _alive(_pid(pid))
                if gone or row["updated"] < now - lease:
                    stale.append((f"claim of {row['owner']} released "
                                  f"({'process gone' if gone else 'lease expired'})", now,
                                  row["id"]))
            db.executemany("UPDATE cases SET status = 'pending', owner = NULL, error = ?, "
                           "updated = ? WHERE id = ? AND status = 'running'", stale)
        return len(stale)

    def heartbeat(self, case_id: str) -> bool:
        """Renew this process's claim on a case; whether it still holds it."""
        with self._transaction() as db:
            cursor = db.execute("UPDATE cases SET updated = ? WHERE id = ? AND "
                                "status = 'running' AND owner = ?",
                                (time.time(), case_id, owner_tag()))
            return cursor.rowcount == 1

    def statuses(self, ids) -> dict[str, dict]:
        """Case id -> ``{"status", "owner", "updated"}`` of the given cases."""
        ids = list(ids)
        found = {}
        with self._connect() as db:
            for start in range(0, len(ids), 500):
                chunk = ids[start:start + 500]
                for row in db.execute("SELECT id, status, owner, updated FROM cases WHERE id "
                                      f"IN ({', '.join('?' * len(chunk))})", chunk):
                    found[row["id"]] = {k: row[k] for k in ("status", "owner", "updated")}
        return found

    def claim(self, case_id: str, retry_failed: bool = False) -> bool:
        """Mark a case as running by this process, if it still needs computing."""
        allowed = ("pending", "failed") if retry_failed else ("pending",)
        with self._transaction() as db:
            cursor = db.execute(
                f"UPDATE cases SET status = 'running', owner = ?, attempts = attempts + 1, "
                f"updated = ? WHERE id = ? AND status IN ({', '.join('?' * len(allowed))})",
                (owner_tag(), time.time(), case_id, *allowed))
            return cursor.rowcount == 1

    def finish(self, case_id: str, status: str, *, outcome: dict | None = None,
               metrics: dict | None = None, verification: dict | None = None,
               timings: dict | None = None, run: str | None = None,
               error: str | None = None) -> None:
        """Record the result of a case: the solve's outcome, metrics, verification and
        timings (each its own column), its run folder, or the error."""
        def encoded(value):
            return json.dumps(value) if value is not None else None

        with self._transaction() as db:
            db.execute(
                "UPDATE cases SET status = ?, outcome = ?, metrics = ?, verification = ?, "
                "timings = ?, run = ?, error = ?, owner = NULL, updated = ? WHERE id = ?",
                (status, encoded(outcome), encoded(metrics), encoded(verification),
                 encoded(timings), run, error, time.time(), case_id))

    def rows(self, study: str | None = None, where: str | None = None,
             params: tuple = ()) -> list[dict]:
        """Cases (optionally of one study, filtered by an SQL ``where`` clause with ``?``
        placeholders bound to ``params``; user text goes through
        ``nohands.studies.results.parse_where``, never in here), oldest first. Every case
        of the study is read, so a corrupt one is an error whether the filter keeps it or
        not (SQLite's JSON functions read it as NULL, which no filter matches)."""
        scope, scope_params = ("WHERE study = ?", [study]) if study is not None else ("", [])
        with self._connect() as db:
            found = db.execute(f"SELECT * FROM cases {scope} ORDER BY rowid",
                               scope_params).fetchall()
            kept = None
            if where:
                joined = f"{scope} AND ({where})" if scope else f"WHERE ({where})"
                try:
                    kept = {row[0] for row in db.execute(
                        f"SELECT id FROM cases {joined}", [*scope_params, *params])}
                except sqlite3.Error as exc:
                    from nohands.errors import InputError

                    raise InputError(f"store {self.root}: the query failed ({exc})") from None
        rows = [_decoded(row, self.root) for row in found]
        return rows if kept is None else [row for row in rows if row["id"] in kept]

    def run_folder(self, case_id: str) -> Path:
        """Where a case's run folder goes."""
        return self.runs / case_id


def _decoded(row: sqlite3.Row, root: Path | None = None) -> dict:
    out = dict(row)
    for key in JSON_COLUMNS:
        try:
            out[key] = json.loads(out[key]) if out[key] else None
        except (TypeError, ValueError) as exc:
            from nohands.errors import InputError

            raise InputError(f"store {root}: case {out.get('id')} has invalid JSON in its "
                             f"{key} column ({exc})") from None
        if key == "spec" and out[key] is not None and not isinstance(out[key], dict):
            from nohands.errors import InputError

            raise InputError(f"store {root}: case {out.get('id')}'s spec is not a table")
    return out


SQLITE_HEADER = b"SQLite format 3\x00"


def _check_catalogue(path: Path) -> None:
    """An existing catalogue must be an SQLite database with nohands' ``cases`` table (or
    none yet); anything else is reported, never written over."""
    from nohands.errors import InputError

    if path.is_dir():
        raise InputError(f"{path} is a folder, not a result store's catalogue")
    if not path.exists() or path.stat().st_size == 0:
        return
    with path.open("rb") as handle:
        header = handle.read(len(SQLITE_HEADER))
    if header != SQLITE_HEADER:
        raise InputError(f"{path} is not an SQLite database: not a nohands result store")
    try:
        db = sqlite3.connect(path, timeout=60.0)
        try:
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master "
                                                 "WHERE type = 'table'")}
        finally:
            db.close()
    except sqlite3.DatabaseError as exc:
        raise InputError(f"{path} is a damaged SQLite database ({exc})") from None
    if tables and "cases" not in tables:
        raise InputError(f"{path} is an SQLite database without a cases table: not a "
                         "nohands result store")


def _pid(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        return 0


def _alive(pid: int) -> bool:
    """Whether a process runs (a zombie left by a killed parent does not; a reused pid does,
    until the claim's lease expires)."""
    import psutil

    try:
        return pid > 0 and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False
    except psutil.AccessDenied:  # another user's: it runs; its lease decides
        return True
