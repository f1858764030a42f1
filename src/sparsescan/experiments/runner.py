"""Run a spec into a results store: skip what is finished, write each trial as it finishes."""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any
from pathlib import Path

from .. import limits
from .executors import Executor, SerialExecutor, make_executor
from .spec_grid import ExperimentSpec, Trial
from .store import ResultStore, StoreError
from .store_claims import CLAIMED, FINISHED

logger = logging.getLogger(__name__)

#: How often a run waiting for trials another run has claimed looks at the store again.
CLAIM_POLL_S = 0.5


@dataclass(frozen=True)
class Progress:
    """What a progress callback receives: after the start, then after every finished trial."""

    spec_name: str
    total: int  # trials this run has to do (finished ones excluded)
    done: int  # of total: computed here (finished or failed) or finished meanwhile by another run
    failed: int
    skipped: int  # trials already in the store when the run started
    elapsed_s: float
    trial: Trial | None = None
    error: str | None = None
    by_others: int = 0  # of done: finished by another run sharing the store


@dataclass(frozen=True)
class RunSummary:
    spec_name: str
    store: str
    executor: str
    planned: int  # every trial of the spec
    skipped: int
    completed: int
    failed: int
    interrupted: bool
    wall_s: float
    by_others: int = 0  # trials another run on the same store finished while this one ran

    @property
    def remaining(self) -> int:
        return self.planned - self.skipped - self.completed - self.by_others


class ExperimentInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run: every finished trial is stored; ``summary`` says how far it got."""

    def __init__(self, summary: RunSummary) -> None:
        super().__init__(f"interrupted after {summary.completed} trials; {summary.remaining} remain")
        self.summary = summary


def run_experiment(spec: ExperimentSpec, store: ResultStore | str | os.PathLike[str], *,
                   executor: Executor | None = None, progress: Callable[[Progress], None] | None = None,
                   allow_spec_change: bool = False) -> RunSummary:
    """Run every trial of ``spec`` that ``store`` does not hold yet.

    Trials that raise are recorded in the store's ``failures`` table and retried by the next run.

    Parameters
    ----------
    spec
        The experiment.
    store
        A :class:`ResultStore` or the path of one (created when missing).
    executor
        From :mod:`sparsescan.experiments.executors`; default local processes, one per core.
    progress
        ``progress(Progress)``, called once at the start and after every finished trial.
    allow_spec_change
        Accept a store that holds another version of this spec's name.

    Returns
    -------
    RunSummary
        What ran: trials planned, skipped (already in the store), completed, failed, and the time.

    Raises
    ------
    TypeError
        ``spec`` is not an :class:`ExperimentSpec`, or ``progress`` is not callable.
    ExperimentInterrupted
        On Ctrl-C (a ``KeyboardInterrupt``), after the executor was shut down; it carries the
        summary of what finished.
    """
    if not isinstance(spec, ExperimentSpec):
        raise TypeError(f"spec must be an ExperimentSpec; got {type(spec).__name__}")
    if progress is not None and not callable(progress):
        raise TypeError("progress must be callable or None")
    owns_store = not isinstance(store, ResultStore)
    results = store if isinstance(store, ResultStore) else ResultStore(Path(store))
    executor = executor if executor is not None else make_executor()
    started, started_unix = time.perf_counter(), time.time()
    counts = {"completed": 0, "failed": 0, "by_others": 0}
    planned = skipped = 0
    try:
        results.register_spec(spec, allow_spec_change=allow_spec_change)
        finished = results.finished_keys()
        todo = []
        for trial in spec.iter_trials():
            planned += 1
            if (trial.key, trial.seed) not in finished:
                todo.append(trial)
        del finished
        skipped = planned - len(todo)

        def report(trial=None, error=None):
            if progress is not None:
                done = counts["completed"] + counts["failed"] + counts["by_others"]
                progress(Progress(spec.name, len(todo), done, counts["failed"], skipped,
                                  time.perf_counter() - started, trial, error, counts["by_others"]))

        def claimed(trials: list[Trial], held: list[Trial]) -> Iterator[Trial]:
            """The trials this run may compute, claimed one by one as the executor asks for them;
            those another live run holds go to ``held`` for later."""
            for trial in trials:
                state = results.claim(trial.key, trial.seed, failed_since_unix=started_unix)
                if state == CLAIMED:
                    yield trial
                elif state == FINISHED:
                    counts["by_others"] += 1
                    report(trial)
                else:
                    held.append(trial)

        report()
        try:
            with results.heartbeat():
                remaining = todo
                while remaining:
                    held: list[Trial] = []
                    for trial, outcome in executor.run(claimed(remaining, held)):
                        if outcome.error is None:
                            assert outcome.record is not None  # execute_safely: a record exactly when no error
                            results.write_trial(spec.name, trial.config, trial.key, trial.seed, outcome.record)
                            counts["completed"] += 1
                        else:
                            results.write_failure(spec.name, trial.config, trial.key, trial.seed, outcome.error)
                            counts["failed"] += 1
                        report(trial, outcome.error)
                    remaining = _wait_for_held(results, held, started_unix, counts, report)
        except KeyboardInterrupt:
            executor.close()
            raise ExperimentInterrupted(_summary(spec, results, executor, planned, skipped, counts, True,
                                                 started)) from None
        return _summary(spec, results, executor, planned, skipped, counts, False, started)
    finally:
        try:
            results.release_claims()
        except StoreError as exc:  # a store locked by another process: the claims go stale by themselves
            logger.warning("%s", exc)
        if owns_store:
            results.close()


def _wait_for_held(store: ResultStore, held: list, started_unix: float, counts: dict, report) -> list:
    """Wait until the trials other runs held are finished (counted as theirs) or claimable by this
    run (their claim went stale); returns the ones this run must compute now, claimed.

    The wait says whom it waits for (the claims table's host and pid) and ends with a
    :class:`StoreError` when none of those trials moves for ``limits.STORE_WAIT_S`` seconds (a
    live but hung run keeps its claims fresh forever)."""
    deadline, announced = time.monotonic() + limits.STORE_WAIT_S, False
    while held:
        ours, waiting = [], []
        for trial in held:
            state = store.claim(trial.key, trial.seed, failed_since_unix=started_unix)
            if state == CLAIMED:
                ours.append(trial)
            elif state == FINISHED:
                counts["by_others"] += 1
                report(trial)
            else:
                waiting.append(trial)
        if ours:
            # What is still held goes round again behind them: claimed when the executor asks.
            return ours + waiting
        if len(waiting) < len(held):
            deadline = time.monotonic() + limits.STORE_WAIT_S  # progress: another run finished one
        held = waiting
        if not held:
            break
        if not announced:
            logger.warning("%s: waiting for %d trial(s) that %s computes (at most %g s without progress)",
                           store.path, len(held), _holders(store, held), limits.STORE_WAIT_S)
            announced = True
        if time.monotonic() > deadline:
            raise StoreError(f"{store.path}: {len(held)} trial(s) stayed claimed by {_holders(store, held)} for "
                             f"{limits.STORE_WAIT_S:g} s without progress; stop that run or wait for it, "
                             "then run again")
        time.sleep(CLAIM_POLL_S)
    return []


def _holders(store: ResultStore, held: list) -> str:
    """Who holds the claims on ``held``, from the claims table: "host h, pid p" for each owner."""
    keys = {(trial.key, trial.seed) for trial in held}
    owners = sorted({(claim["host"], claim["pid"]) for claim in store.claims()
                     if (claim["config_hash"], claim["seed"]) in keys})
    shown = ", ".join(f"host {host}, pid {pid}" for host, pid in owners[:3])
    return (f"another run ({shown}{', ...' if len(owners) > 3 else ''})" if owners else "another run")


def _summary(spec, store: ResultStore, executor, planned, skipped, counts, interrupted, started) -> RunSummary:
    return RunSummary(spec.name, str(store.path), executor.describe(), planned, skipped, counts["completed"],
                      counts["failed"], interrupted, time.perf_counter() - started, counts["by_others"])


def run_serial(spec: ExperimentSpec, store: ResultStore | str | os.PathLike[str], **kwargs: Any) -> RunSummary:
    """Shorthand for ``run_experiment(spec, store, executor=SerialExecutor())``.

    Parameters
    ----------
    spec, store
        As for :func:`run_experiment`.
    **kwargs
        ``progress`` and ``allow_spec_change`` of :func:`run_experiment`.

    Returns
    -------
    RunSummary
        As :func:`run_experiment` returns it.
    """
    return run_experiment(spec, store, executor=SerialExecutor(), **kwargs)
