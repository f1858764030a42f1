"""Runs sharing a store: claims on the trials being computed, their heartbeat, and taking over
the claims of a run that is gone."""

from __future__ import annotations

import contextlib
import os
import sqlite3
import threading
import time
from collections.abc import Iterator

from .store_connection import StoreConnection, _check_seed

#: What :meth:`ResultStore.claim` answers.
CLAIMED, FINISHED, HELD = "claimed", "finished", "held"


class StoreClaims(StoreConnection):
    """The claims of a results store (a base of :class:`~sparsescan.experiments.store.ResultStore`)."""

    #: Whether this owner has claimed a trial (else there is nothing to release).
    holds_claims = False

    # ---------------------------------------------------------------- claims

    def claim(self, key: str, seed: int, *, failed_since_unix: float | None = None) -> str:
        """Claim one trial for this store's owner before computing it, in one short transaction.

        Parameters
        ----------
        key, seed
            The trial.
        failed_since_unix
            A failure recorded after this time (by another run) counts as tried during this run.

        Returns
        -------
        str
            :data:`FINISHED` (a row exists, or another run recorded its failure after
            ``failed_since_unix``), :data:`CLAIMED` (it is ours now: unclaimed, already ours, or
            its claim is stale) or :data:`HELD` (a live run computes it).

        Raises
        ------
        StoreError
            The store is closed or was opened read-only.
        """
        self._writable()
        seed, now = _check_seed(seed), time.time()
        with self._immediate():
            db = self._db
            if db.execute("SELECT 1 FROM trials WHERE config_hash=? AND seed=?", (key, seed)).fetchone():
                return FINISHED
            if failed_since_unix is not None and db.execute(
                    "SELECT 1 FROM failures WHERE config_hash=? AND seed=? AND failed_unix>=?",
                    (key, seed, failed_since_unix)).fetchone():
                return FINISHED
            held = db.execute("SELECT owner, host, pid, heartbeat_unix FROM claims WHERE config_hash=? AND seed=?",
                              (key, seed)).fetchone()
            if held is not None and held["owner"] != self.owner and not self._stale(held, now):
                return HELD
            db.execute("INSERT OR REPLACE INTO claims (config_hash, seed, owner, host, pid, claimed_unix, heartbeat_unix) "
                       "VALUES (?, ?, ?, ?, ?, ?, ?)", (key, seed, self.owner, self.host, os.getpid(), now, now))
            self.holds_claims = True
            return CLAIMED

    def _stale(self, claim, now: float) -> bool:
        if now - claim["heartbeat_unix"] > self.claim_stale_s:
            return True
        # A run killed on this host leaves claims behind: no need to wait for the heartbeat to age.
        return claim["host"] == self.host and not _process_alive(claim["pid"])

    def release_claims(self) -> int:
        """Drop this owner's claims (trials it will not finish); returns how many."""
        if self._connection is None or self.readonly or not self.holds_claims:
            return 0
        with self._immediate():
            return self._db.execute("DELETE FROM claims WHERE owner=?", (self.owner,)).rowcount

    def claims(self) -> list[dict]:
        """The claims in the store: who computes which trial right now."""
        return [dict(r) for r in self._db.execute("SELECT * FROM claims ORDER BY claimed_unix")]

    @contextlib.contextmanager
    def heartbeat(self, interval_s: float | None = None) -> Iterator[None]:
        """Keep this owner's claims fresh while the block runs (a thread with its own connection).

        Parameters
        ----------
        interval_s
            Seconds between beats (default: a quarter of ``claim_stale_s``).

        Yields
        ------
        None
            Inside the ``with`` block the claims stay fresh.

        Raises
        ------
        StoreError
            The store is closed or was opened read-only.
        """
        self._writable()
        interval_s = self.claim_stale_s / 4 if interval_s is None else float(interval_s)
        stop = threading.Event()

        def beat():
            db = sqlite3.connect(self.path, timeout=self.timeout_s)
            try:
                while not stop.wait(interval_s):
                    try:
                        with db:
                            db.execute("UPDATE claims SET heartbeat_unix=? WHERE owner=?", (time.time(), self.owner))
                    except sqlite3.Error:  # a busy store: the next beat tries again
                        pass
            finally:
                db.close()

        thread = threading.Thread(target=beat, name="sparsescan-claims-heartbeat", daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join()


def _process_alive(pid) -> bool:
    if os.name == "nt":  # os.kill(pid, 0) would terminate it there; the heartbeat decides alone
        return True
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except (OSError, OverflowError, ValueError):
        return True  # another user's process (PermissionError) or a pid we cannot ask about: assume alive
    return True
