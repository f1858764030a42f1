"""Opening a results store: the SQLite connection (writable, or read-only without changing a
byte), the check of an existing file against the layout, the creation of a new one, and the
write transaction."""

from __future__ import annotations

import contextlib
import logging
import numbers
import os
import platform
import secrets
import sqlite3
import time
from pathlib import Path

from .._version import __version__
from ..files import FileRefusedError, check_input, check_name, check_output
from ..limits import STORE_LOCK_WAIT_S
from .spec_limits import MAX_SEED
from .store_schema import _CLAIMS_SCHEMA, _EXPECTED_TABLES, _SCHEMA, STORE_FORMAT, STORE_VERSION, TRIAL_COLUMNS

logger = logging.getLogger(__name__)

#: A claim without a heartbeat for this long is taken over (its run is gone or hung).
CLAIM_STALE_S = 60.0
#: How long a write first waits for the store's lock before it says who holds it (ms).
_FIRST_TRY_MS = 500


class StoreError(RuntimeError):
    """The file is not a usable results store (corrupt, foreign, or of another format version)."""


class StoreConnection:
    """The open SQLite file of a results store, checked against the layout (the base of
    :class:`~sparsescan.experiments.store.ResultStore`)."""

    def __init__(self, path: str | os.PathLike[str], *, readonly: bool = False, timeout_s: float = STORE_LOCK_WAIT_S,
                 claim_stale_s: float = CLAIM_STALE_S) -> None:
        self.path = Path(path)
        self.readonly = bool(readonly)
        self.timeout_s = float(timeout_s)
        self.claim_stale_s = float(claim_stale_s)
        self.host = platform.node()
        # The pid alone could be reused after a crash; the token makes every opened store its own owner.
        self.owner = f"{self.host}:{os.getpid()}:{secrets.token_hex(6)}"
        self._connection: sqlite3.Connection | None = None
        self._check_file()
        try:
            if readonly:
                self._connection = self._connect_readonly()
            else:
                self._connection = sqlite3.connect(self.path, timeout=timeout_s)
            self._db.row_factory = sqlite3.Row
            self._check_or_create_waiting()
        except sqlite3.DatabaseError as exc:
            self._close_quietly()
            if _is_locked_error(exc):
                raise StoreError(f"results store {self.path} stayed locked by another process for "
                                 f"{self.timeout_s:g} s while opening it ({exc}); try again when that run has "
                                 "opened it, or pass another path") from None
            if _is_readonly_error(exc):
                raise StoreError(
                    f"results store {self.path} is read-only (the file or its folder cannot be written: {exc}); "
                    "a run writes to its store: copy it to a writable folder or pass another path "
                    "(a report reads a read-only store as it is)") from None
            if _is_cantopen_error(exc):
                raise StoreError(f"cannot open results store {self.path}: {exc} (check that its folder exists "
                                 "and can be read)") from None
            raise StoreError(f"{self.path} is not a readable results store: {exc} "
                             "(a corrupt or foreign file; move it away or pass another path)") from None

    def _check_file(self) -> None:
        """The store's file, and the -wal, -shm and -journal files SQLite keeps beside it, before
        SQLite opens anything (:mod:`sparsescan.files`): a store read is a regular file; a store
        written is a regular file or a new name, never a link, device or pipe, and neither is any
        of its companions."""
        try:
            if self.readonly:
                check_input(self.path, what="results store")
            else:
                check_name(self.path, what="results store")
                if not self.path.parent.exists():
                    try:
                        self.path.parent.mkdir(parents=True, exist_ok=True)
                    except OSError as exc:
                        raise StoreError(f"cannot create the folder of results store {self.path}: "
                                         f"{exc.strerror or exc}") from None
                check_output(self.path, what="results store")
                for suffix in ("-wal", "-shm", "-journal"):
                    check_output(self.path.with_name(self.path.name + suffix), what="results store's companion")
        except FileRefusedError as exc:
            raise StoreError(str(exc)) from None

    def _connect_readonly(self) -> sqlite3.Connection:
        """A connection that never creates or changes a file.

        The path goes into a ``file:`` URI percent-encoded (a ``#`` or ``?`` in a folder name would
        otherwise end the path and drop ``mode=ro``). A WAL store in a folder this process cannot
        write cannot get its shared-memory index, so SQLite refuses even to read it; then, when no
        write-ahead log is pending (the usual state after a run closed cleanly), it is opened as
        immutable. A run writing it meanwhile would need its own -wal file there, so a store in a
        folder without one is a finished store (a snapshot, shared read-only).
        """
        uri = self.path.resolve().as_uri()
        db = sqlite3.connect(f"{uri}?mode=ro", uri=True, timeout=self.timeout_s)
        try:
            db.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
            return db
        except sqlite3.OperationalError as exc:
            db.close()
            if not (_is_readonly_error(exc) or _is_cantopen_error(exc)):
                raise
        wal = self.path.with_name(self.path.name + "-wal")
        if wal.exists() and wal.stat().st_size > 0:
            raise StoreError(f"results store {self.path} is in a folder that cannot be written and its write-ahead "
                             f"log {wal.name} holds trials not yet folded in; copy the store with its -wal and -shm "
                             "files to a writable folder to read it")
        return sqlite3.connect(f"{uri}?mode=ro&immutable=1", uri=True, timeout=self.timeout_s)

    @property
    def _db(self) -> sqlite3.Connection:
        """The open connection; a closed store says so instead of failing on ``None``."""
        if self._connection is None:
            raise StoreError(f"results store {self.path} is closed")
        return self._connection

    # ---------------------------------------------------------------- opening

    def _check_or_create_waiting(self) -> None:
        """:meth:`_check_or_create`, again while another process holds the file's lock.

        Two runs that open one new store at once race to switch it to WAL and create its tables;
        SQLite answers some of those lock conflicts at once with "database is locked" instead of
        waiting for the connection's timeout (so that two connections cannot deadlock), so the
        open waits here, up to ``timeout_s``, instead of calling the file corrupt.
        """
        deadline = time.monotonic() + self.timeout_s
        pause = 0.01
        while True:
            try:
                self._check_or_create()
                return
            except sqlite3.OperationalError as exc:
                if not _is_locked_error(exc) or time.monotonic() + pause > deadline:
                    raise
            time.sleep(pause)
            pause = min(2 * pause, 0.25)

    def _check_or_create(self) -> None:
        db = self._db
        if not self.readonly:
            mode = db.execute("PRAGMA journal_mode=WAL").fetchone()[0]
            if str(mode).lower() != "wal":
                raise StoreError(f"{self.path}: cannot switch the store to WAL mode (got {mode!r})")
            db.execute("PRAGMA synchronous=NORMAL")
        tables = self._tables()
        if not tables:
            if self.readonly:
                raise StoreError(f"{self.path} is an empty database, not a results store")
            # One transaction, so a crash while creating leaves an empty file, never half a schema;
            # the tables are looked at again under the write lock, since another run may have
            # created them meanwhile.
            with self._immediate():
                tables = self._tables()
                if not tables:
                    for statement in _SCHEMA.strip().split(";"):
                        if statement.strip():
                            db.execute(statement)
                    db.execute(_CLAIMS_SCHEMA)
                    db.executemany("INSERT INTO meta (key, value) VALUES (?, ?)", [
                        ("format", STORE_FORMAT), ("version", str(STORE_VERSION)),
                        ("created_by", f"sparsescan {__version__}"), ("created_unix", repr(time.time())),
                    ])
                    return
        missing = _EXPECTED_TABLES - tables
        if missing:
            raise StoreError(f"{self.path} is a SQLite database but not a sparsescan results store "
                             f"(missing tables {sorted(missing)})")
        meta = dict(db.execute("SELECT key, value FROM meta").fetchall())
        if meta.get("format") != STORE_FORMAT:
            raise StoreError(f"{self.path} is not a sparsescan results store (format {meta.get('format')!r})")
        if meta.get("version") != str(STORE_VERSION):
            raise StoreError(f"{self.path} is a results store of format version {meta.get('version')}; "
                             f"this sparsescan reads version {STORE_VERSION}")
        columns = [row[1] for row in db.execute("PRAGMA table_info(trials)")]
        expected = [name for name, _ in TRIAL_COLUMNS]
        if columns != expected:
            absent, unexpected = sorted(set(expected) - set(columns)), sorted(set(columns) - set(expected))
            raise StoreError(f"{self.path}: the trials table does not have this version's columns "
                             f"(missing {absent}, unexpected {unexpected}); it was not written by this sparsescan")
        check = db.execute("PRAGMA quick_check").fetchone()[0]
        if check != "ok":
            raise StoreError(f"{self.path} is damaged (SQLite quick_check: {check})")
        if not self.readonly and "claims" not in tables:
            with self._immediate():
                db.execute(_CLAIMS_SCHEMA)

    def _tables(self) -> set[str]:
        return {row[0] for row in self._db.execute("SELECT name FROM sqlite_master WHERE type='table'")}

    @contextlib.contextmanager
    def _immediate(self):
        """One write transaction, taking the write lock at its start (no lost check-then-insert race).

        When another process holds the lock, a warning names who (the runs with claims on the store,
        from its claims table) and the wait is at most ``timeout_s``; then a :class:`StoreError`."""
        self._begin_immediate()
        try:
            yield
        except BaseException:
            self._db.rollback()
            raise
        self._db.commit()

    def _begin_immediate(self) -> None:
        db = self._db
        try:
            db.execute(f"PRAGMA busy_timeout = {_FIRST_TRY_MS}")
            try:
                db.execute("BEGIN IMMEDIATE")
                return
            except sqlite3.OperationalError as exc:
                if not _is_locked_error(exc):
                    raise
            holders = self.lock_holders()
            logger.warning("results store %s is locked by %s; waiting at most %g s", self.path, holders, self.timeout_s)
            db.execute(f"PRAGMA busy_timeout = {max(1, int(1000 * self.timeout_s) - _FIRST_TRY_MS)}")
            try:
                db.execute("BEGIN IMMEDIATE")
            except sqlite3.OperationalError as exc:
                if not _is_locked_error(exc):
                    raise
                raise StoreError(f"results store {self.path} stayed locked by {self.lock_holders()} for "
                                 f"{self.timeout_s:g} s; wait for that run to finish or stop it, or pass another "
                                 "path") from None
        finally:
            db.execute(f"PRAGMA busy_timeout = {int(1000 * self.timeout_s)}")

    def lock_holders(self) -> str:
        """Who holds this store, as its claims table knows: "another process (host h, pid p, ...)"
        for the runs with live claims, or a plain "another process" when no run holds one."""
        try:
            rows = self._db.execute("SELECT host, pid, MAX(heartbeat_unix) FROM claims GROUP BY owner "
                                    "ORDER BY 3 DESC LIMIT 4").fetchall()
        except sqlite3.Error:
            rows = []
        now = time.time()
        runs = [f"host {row[0]}, pid {row[1]}, heartbeat {max(0.0, now - float(row[2])):.0f} s ago" for row in rows[:3]]
        if not runs:
            return "another process (no run holds claims on it)"
        return f"another process (runs with claims: {'; '.join(runs)}{'; ...' if len(rows) > 3 else ''})"

    def _close_quietly(self) -> None:
        db = getattr(self, "_connection", None)
        if db is not None:
            try:
                db.close()
            except sqlite3.Error:
                pass
            self._connection = None

    def _writable(self) -> None:
        if self._connection is None:
            raise StoreError(f"results store {self.path} is closed")
        if self.readonly:
            raise StoreError(f"results store {self.path} was opened read-only")


def _is_readonly_error(exc: sqlite3.Error) -> bool:
    name = getattr(exc, "sqlite_errorname", "") or ""
    return name.startswith("SQLITE_READONLY") or "readonly database" in str(exc)


def _is_locked_error(exc: sqlite3.Error) -> bool:
    name = getattr(exc, "sqlite_errorname", "") or ""
    return name.startswith(("SQLITE_BUSY", "SQLITE_LOCKED")) or "database is locked" in str(exc)


def _is_cantopen_error(exc: sqlite3.Error) -> bool:
    name = getattr(exc, "sqlite_errorname", "") or ""
    return name.startswith("SQLITE_CANTOPEN") or "unable to open database file" in str(exc)


def _check_seed(seed) -> int:
    """A seed as the store keeps it: SQLite integers are signed 64-bit."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= int(seed) <= MAX_SEED:
        raise StoreError(f"seed must be an integer in [0, 2**63 - 1] to be stored; got {seed!r}")
    return int(seed)
