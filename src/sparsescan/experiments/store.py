"""The results store: one SQLite file in WAL mode, one row per finished trial.

Layout
------
``meta``      key/value: the store format and the package that created it.
``specs``     every spec written to the store, by name: its fingerprint and full JSON.
``trials``    one row per finished trial, unique on (config_hash, seed): every input (the config
              as JSON and as columns), the package version, and the result columns of
              :data:`sparsescan.experiments.trial.RESULT_FIELDS`.
``failures``  trials that raised, with the error text; a rerun retries them.
``claims``    trials being computed right now, by whom (host, pid, a random token) and the last
              heartbeat; runs sharing a store skip each other's claimed trials (see below).

Each finished trial is written in its own transaction (WAL, ``synchronous=NORMAL``: a committed
row survives the process being killed), so a run killed with SIGKILL loses only the trials in
flight, and a rerun skips every finished one.

Runs sharing a store
--------------------
Before a trial goes to a worker the runner claims it (one short transaction: not finished, not
claimed by a live run). A run skips trials claimed by others and comes back to them at the end:
they are either finished by then or their claim went stale (no heartbeat for ``claim_stale_s``, or
the claiming process on this host is gone), and then it takes them over. So two runs of one spec on
one store share the work instead of both computing every trial. A store written before claims
existed gets the table on its first writable open; older sparsescan versions ignore it.

Specs and mixing
----------------
A store holds any number of specs, one per name (``reproduce all`` writes every preset into one
file). Running a spec whose *name* is in the store with another *fingerprint* (its grid changed)
raises :class:`SpecMismatchError` unless ``allow_spec_change=True``; then the new fingerprint
replaces the old one for that name. Rows are keyed by the trial config's hash, which holds every
input, so a row is only ever reused for exactly the same inputs, and a report selects the rows of a
spec by the configs the spec expands to: results never mix across specs.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any

from .._version import __version__
from .spec_grid import ExperimentSpec
from .spec_hashing import canonical_json
# The store is split by concern (store_schema, store_connection, store_claims); this module holds the trials.
from .store_claims import StoreClaims
from .store_connection import StoreError, _check_seed
from .store_integrity import check_trial_row, stored_json
from .store_schema import _INPUT_COLUMNS, _RESULT_COLUMNS, _RUN_COLUMNS, TRIAL_COLUMNS


class SpecMismatchError(StoreError):
    """The store holds a spec of this name with another fingerprint."""


@dataclass(frozen=True)
class StoredSpec:
    name: str
    fingerprint: str
    spec: dict
    package_version: str

class ResultStore(StoreClaims):
    """A results store on disk. Use as a context manager, or call :meth:`close`.

    ``ResultStore(path)`` creates the file when it is missing and checks it when it exists; a file
    that is not a SQLite database, or a database that is not a sparsescan store, raises
    :class:`StoreError` naming the path and what is wrong. ``readonly=True`` never creates or
    changes anything (for reports).
    """

    def close(self) -> None:
        self._close_quietly()

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---------------------------------------------------------------- specs

    def specs(self) -> list[StoredSpec]:
        rows = self._db.execute("SELECT name, fingerprint, spec, package_version FROM specs ORDER BY created_unix")
        return [StoredSpec(r["name"], r["fingerprint"], stored_json(r["spec"], what=f"{self.path}: spec {r['name']!r}"),
                           r["package_version"]) for r in rows]

    def stored_spec(self, name: str) -> StoredSpec | None:
        """The spec of this name as the store recorded it.

        Parameters
        ----------
        name
            A spec name.

        Returns
        -------
        StoredSpec or None
            Its stored layout and fingerprint; None when the store has no spec of this name.
        """
        for spec in self.specs():
            if spec.name == name:
                return spec
        return None

    def register_spec(self, spec: ExperimentSpec, *, allow_spec_change: bool = False) -> None:
        """Record ``spec`` in the store.

        Parameters
        ----------
        spec
            The experiment about to run.
        allow_spec_change
            Accept a store that holds another version of a spec of this name (its finished trials
            with identical inputs are reused).

        Raises
        ------
        SpecMismatchError
            The store holds a different spec of this name and ``allow_spec_change`` is False.
        StoreError
            The store is closed or was opened read-only.
        """
        self._writable()
        with self._immediate():
            self._register_spec(spec, allow_spec_change)

    def _register_spec(self, spec: ExperimentSpec, allow_spec_change: bool) -> None:
        stored = self.stored_spec(spec.name)
        now = time.time()
        if stored is not None and stored.fingerprint != spec.fingerprint and not allow_spec_change:
            raise SpecMismatchError(
                f"{self.path} already holds a spec named {spec.name!r} with another grid "
                f"(fingerprint {stored.fingerprint[:12]} there, {spec.fingerprint[:12]} now). Use another store, "
                "rename the spec, or allow the change explicitly (allow_spec_change=True, CLI --allow-spec-change); "
                "rows are matched by their full inputs, so finished trials of unchanged cells are reused.")
        if stored is None:
            self._db.execute(
                "INSERT INTO specs (name, fingerprint, spec, package_version, created_unix, updated_unix) "
                "VALUES (?, ?, ?, ?, ?, ?)",
                (spec.name, spec.fingerprint, canonical_json(spec.to_dict()), __version__, now, now))
        else:
            self._db.execute("UPDATE specs SET fingerprint=?, spec=?, package_version=?, updated_unix=? WHERE name=?",
                             (spec.fingerprint, canonical_json(spec.to_dict()), __version__, now, spec.name))

    # ---------------------------------------------------------------- trials

    def finished_keys(self) -> set[tuple[str, int]]:
        return {(r[0], int(r[1])) for r in self._db.execute("SELECT config_hash, seed FROM trials")}

    def write_trial(self, spec_name: str, config: dict[str, Any], key: str, seed: int,
                    record: dict[str, Any]) -> bool:
        """Store one finished trial in one transaction; the first result of a trial is kept.

        Parameters
        ----------
        spec_name
            The spec that ran it.
        config
            The trial's configuration (its inputs fill the input columns).
        key
            Its config hash.
        seed
            Its seed, 0..2**63 - 1.
        record
            What :func:`~sparsescan.experiments.trial.run_trial` measured; fields without a
            column go to ``extra`` (JSON).

        Returns
        -------
        bool
            False when the row already existed (another run finished the same trial first).

        Raises
        ------
        StoreError
            The store is closed or was opened read-only.
        """
        self._writable()
        _check_seed(seed)
        row: dict[str, object] = {name: None for name, _ in TRIAL_COLUMNS}
        row.update(config_hash=key, seed=int(seed), spec_name=spec_name, package_version=__version__,
                   config=canonical_json(config))
        for name, _ in _INPUT_COLUMNS:
            value = config.get(name)
            row[name] = canonical_json(value) if isinstance(value, (dict, list)) else value
        extra = {}
        known = {name for name, _ in _RESULT_COLUMNS + _RUN_COLUMNS}
        for name, value in record.items():
            if name in known:
                row[name] = int(value) if isinstance(value, bool) else value
            else:
                extra[name] = value
        row["extra"] = canonical_json(extra) if extra else None
        names = [name for name, _ in TRIAL_COLUMNS]
        with self._immediate():
            cursor = self._db.execute(
                f"INSERT OR IGNORE INTO trials ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})",
                [row[name] for name in names])
            self._db.execute("DELETE FROM failures WHERE config_hash=? AND seed=?", (key, int(seed)))
            self._db.execute("DELETE FROM claims WHERE config_hash=? AND seed=?", (key, int(seed)))
        return cursor.rowcount == 1

    def write_failure(self, spec_name: str, config: dict[str, Any], key: str, seed: int, error: str) -> None:
        """Record that a trial raised (the next run tries it again).

        Parameters
        ----------
        spec_name, config, key, seed
            As for :meth:`write_trial`.
        error
            The error's text (its traceback).

        Raises
        ------
        StoreError
            The store is closed or was opened read-only.
        """
        self._writable()
        _check_seed(seed)
        with self._immediate():
            self._db.execute(
                "INSERT OR REPLACE INTO failures (config_hash, seed, spec_name, config, error, package_version, failed_unix) "
                "VALUES (?, ?, ?, ?, ?, ?, ?)",
                (key, int(seed), spec_name, canonical_json(config), error, __version__, time.time()))
            self._db.execute("DELETE FROM claims WHERE config_hash=? AND seed=? AND owner=?", (key, int(seed), self.owner))

    def failures(self, spec_name: str | None = None) -> list[dict[str, Any]]:
        """The trials that raised, with their error text, for one spec or all of them.

        Parameters
        ----------
        spec_name
            Only the failures of this spec (default: every spec's).

        Returns
        -------
        list of dict
            One ``failures`` row per failed attempt, column name to value.
        """
        query = "SELECT * FROM failures" + (" WHERE spec_name=?" if spec_name else "")
        return [dict(r) for r in self._db.execute(query, (spec_name,) if spec_name else ())]

    def rows(self, *, spec_name: str | None = None, keys: set[str] | None = None) -> list[dict[str, Any]]:
        """Finished trials as dicts, selected by the spec that wrote them and/or by config hash.

        Parameters
        ----------
        spec_name
            Only the trials this spec wrote.
        keys
            Only the trials of these config hashes.

        Returns
        -------
        list of dict
            One ``trials`` row per finished trial, in the order they were stored.
        """
        query, args = "SELECT * FROM trials", []
        if spec_name is not None:
            query += " WHERE spec_name=?"
            args.append(spec_name)
        query += " ORDER BY rowid"
        rows = [check_trial_row(dict(r), store=self.path) for r in self._db.execute(query, args)]
        if keys is not None:
            rows = [r for r in rows if r["config_hash"] in keys]
        return rows

    def rows_for(self, spec: ExperimentSpec) -> list[dict[str, Any]]:
        """The rows of exactly the trials ``spec`` expands to (whoever wrote them).

        Parameters
        ----------
        spec
            The experiment whose trials are wanted.

        Returns
        -------
        list of dict
            The finished ones among them, as :meth:`rows` gives them.
        """
        wanted = {(t.key, t.seed) for t in spec.expand()}
        keys = {key for key, _ in wanted}
        return [r for r in self.rows(keys=keys) if (r["config_hash"], r["seed"]) in wanted]

    def count(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM trials").fetchone()[0])
