"""The result store: an SQLite catalogue of cases plus one run folder per case.

A store is a directory with ``catalogue.sqlite`` and ``runs/<case id>/`` (run folders as
written by ``Solution.save``). A case's id is a hash of its spec, so the same case is never
computed twice. Status of a case: ``pending``, ``running`` (claimed by a worker),
``converged``, ``not-calibrated`` (converged, but the target RMS was missed) and
``not-converged`` (finished: a solve that ran to its end) and ``failed``
(an error or an interruption; retried only when asked). The run folder is written before
its row says finished, and SQLite (WAL journal, immediate transactions) keeps concurrent
workers safe, so a killed process loses at most the cases it was computing.
"""
from __future__ import annotations

import json
import os
import socket
import sqlite3
import time
from contextlib import contextmanager
from pathlib import Path

__all__ = ["FINISHED", "Store"]

FINISHED = ("converged", "not-calibrated", "not-converged")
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

    def release_stale(self) -> int:
        """Return ``running`` cases whose owner process on this host is gone to ``pending``."""
        host = socket.gethostname()
        stale = []
        with self._transaction() as db:
            for row in db.execute("SELECT id, owner FROM cases WHERE status = 'running'"):
                owner_host, _, pid = (row["owner"] or ":").partition(":")
                if owner_host == host and not _alive(int(pid or 0)):
                    stale.append(row["id"])
            db.executemany("UPDATE cases SET status = 'pending', owner = NULL WHERE id = ?",
                           [(cid,) for cid in stale])
        return len(stale)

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

    def rows(self, study: str | None = None, where: str | None = None) -> list[dict]:
        """Cases (optionally of one study, filtered by an SQL ``where`` clause on the
        columns or on ``json_extract(spec|outcome|metrics|verification, '$.key')``), oldest
        first."""
        query = "SELECT * FROM cases"
        clauses, params = [], []
        if study is not None:
            clauses.append("study = ?")
            params.append(study)
        if where:
            clauses.append(f"({where})")
        if clauses:
            query += " WHERE " + " AND ".join(clauses)
        with self._connect() as db:
            try:
                found = db.execute(query + " ORDER BY rowid", params).fetchall()
            except sqlite3.Error as exc:
                from nohands.errors import InputError

                raise InputError(f"bad --where clause {where!r}: {exc}") from None
        return [_decoded(row) for row in found]

    def run_folder(self, case_id: str) -> Path:
        """Where a case's run folder goes."""
        return self.runs / case_id


def _decoded(row: sqlite3.Row) -> dict:
    out = dict(row)
    for key in JSON_COLUMNS:
        out[key] = json.loads(out[key]) if out[key] else None
    return out


def _alive(pid: int) -> bool:
    """Whether a process runs (a zombie left by a killed parent does not)."""
    import psutil

    try:
        return pid > 0 and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False
