"""The results store against hostile or awkward situations: read-only folders, odd path
characters, the largest seeds, and several runs sharing one store (claims)."""

from __future__ import annotations

import ctypes
import os
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from sparsescan.experiments import (Budget, ExperimentSpec, ReconstructorSpec, ResultStore, SamplerSpec,
                                    SerialExecutor, SpecError, StoreError, run_experiment)
from sparsescan.experiments.spec_limits import MAX_SEED
from sparsescan.experiments.store_claims import CLAIMED, FINISHED, HELD

TESTS = Path(__file__).resolve().parent
SRC = TESTS.parent / "src"
SUPPORT_TRIAL = "test_experiments_support:timed_trial"


@pytest.fixture(autouse=True)
def tests_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(TESTS))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(TESTS), os.environ.get("PYTHONPATH")])))


def timed_spec(name="timed", *, trials=6, seed=0, **params) -> ExperimentSpec:
    return ExperimentSpec(name=name, scenes=("any",), samplers=(SamplerSpec("knn", "k", params),),
                          budgets=(Budget("xi", 0.1),), reconstructors=(ReconstructorSpec("none"),),
                          trials=trials, seed=seed, trial=SUPPORT_TRIAL)


# ------------------------------------------------------------------------------------ read-only


_PR_CAPBSET_DROP = 24
_CAPS_THAT_IGNORE_PERMISSIONS = (1, 2, 3)  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER


def _without_permission_overrides() -> None:
    """In the child before exec: root ignores file permissions unless these capabilities go from
    its bounding set (then exec leaves them out of its effective set). For others a no-op."""
    if os.geteuid() != 0:
        return
    libc = ctypes.CDLL(None, use_errno=True)
    for capability in _CAPS_THAT_IGNORE_PERMISSIONS:
        if libc.prctl(_PR_CAPBSET_DROP, capability, 0, 0, 0) != 0:
            os._exit(77)


def _run_unprivileged(code: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(SRC), str(TESTS)]))
    result = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True,
                            timeout=120, preexec_fn=_without_permission_overrides)
    if result.returncode == 77:
        pytest.skip("cannot drop the capabilities that let root ignore file permissions")
    return result


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="drops Linux capabilities for the check")
def test_a_store_in_a_read_only_folder_is_read_and_called_read_only(tmp_path):
    folder = tmp_path / "shared"
    folder.mkdir()
    store = folder / "results.sqlite"
    run_experiment(timed_spec(trials=5), store, executor=SerialExecutor())
    before = sorted(p.name for p in folder.iterdir())
    assert before == ["results.sqlite"]  # the last connection folded the WAL in and removed it
    store.chmod(0o444)
    folder.chmod(0o555)
    try:
        probe = _run_unprivileged(f'''
            import os, sys
            from sparsescan.experiments import ResultStore, StoreError
            path = {str(store)!r}
            assert not os.access(os.path.dirname(path), os.W_OK), "the folder is still writable"
            with ResultStore(path, readonly=True) as store:
                print("rows", store.count(), len(store.rows()))
            from sparsescan.experiments import write_report
            summary = write_report(path, {str(tmp_path / "report")!r}, figures=False, panels=False)
            print("report files", len(summary.files))
            try:
                ResultStore(path)
            except StoreError as exc:
                print("write:", exc)
            ''')
    finally:
        folder.chmod(0o755)
        store.chmod(0o644)
    assert probe.returncode == 0, probe.stderr
    assert "rows 5 5" in probe.stdout
    assert "report files" in probe.stdout and (tmp_path / "report" / "timed.csv").exists()
    assert "is read-only" in probe.stdout and "corrupt" not in probe.stdout
    assert sorted(p.name for p in folder.iterdir()) == before


@pytest.mark.parametrize("folder_name", ["a#b", "what?", "50%", "x?mode=rwc#y"])
def test_odd_characters_in_a_store_path_open_read_only_without_stray_files(tmp_path, folder_name):
    folder = tmp_path / folder_name
    store = folder / "r#1?.sqlite"
    run_experiment(timed_spec(trials=3), store, executor=SerialExecutor())
    listing = {str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")}
    with ResultStore(store, readonly=True) as opened:
        assert opened.count() == 3
    with pytest.raises(StoreError, match="does not exist"):
        ResultStore(folder / "missing#.sqlite", readonly=True)
    # A reader of a WAL database leaves its -wal and -shm beside it (SQLite's own files); nothing
    # else may appear, such as the file a truncated URI path would name.
    ours = {f"{folder_name}/{store.name}-wal", f"{folder_name}/{store.name}-shm"}
    assert {str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")} - ours == listing


# ------------------------------------------------------------------------------------ seeds


def test_the_largest_seeds_are_stored_and_larger_ones_refused_by_name(tmp_path):
    spec = timed_spec("big-seeds", trials=2, seed=MAX_SEED - 1)
    run_experiment(spec, tmp_path / "s.sqlite", executor=SerialExecutor())
    with ResultStore(tmp_path / "s.sqlite") as store:
        assert sorted(r["seed"] for r in store.rows()) == [MAX_SEED - 1, MAX_SEED]
        assert len(store.rows_for(spec)) == 2
    for seed, trials in ((2**63, 1), (MAX_SEED, 2), (10**30, 1)):
        with pytest.raises(SpecError, match="seed must leave room .* 2\\*\\*63 - 1"):
            timed_spec(trials=trials, seed=seed)
    with ResultStore(tmp_path / "s.sqlite") as store:  # the store's own guard, for callers without a spec
        trial = spec.expand()[0]
        for seed in (2**63, -1):
            with pytest.raises(StoreError, match=r"seed must be an integer in \[0, 2\*\*63 - 1\]"):
                store.write_trial(spec.name, trial.config, trial.key, seed, {})
        assert store.count() == 2


# ------------------------------------------------------------------------------------ claims


def test_a_claim_is_held_while_its_run_lives_and_taken_over_when_it_is_stale(tmp_path):
    path = tmp_path / "c.sqlite"
    spec = timed_spec(trials=3)
    trial = spec.expand()[0]
    with ResultStore(path) as first, ResultStore(path) as second:
        first.register_spec(spec)
        assert first.claim(trial.key, trial.seed) == CLAIMED
        assert first.claim(trial.key, trial.seed) == CLAIMED  # already ours
        assert second.claim(trial.key, trial.seed) == HELD  # a live owner with a fresh heartbeat
        with first._db:  # no heartbeat for longer than the stale limit
            first._db.execute("UPDATE claims SET heartbeat_unix=heartbeat_unix-?", (first.claim_stale_s + 1,))
        assert second.claim(trial.key, trial.seed) == CLAIMED
        assert first.claim(trial.key, trial.seed) == HELD  # and now it is the other's
        second.write_trial(spec.name, trial.config, trial.key, trial.seed, {"psnr": 1.0})
        assert first.claim(trial.key, trial.seed) == FINISHED
        assert second.claims() == []  # a finished trial holds no claim

        # A claim of a process on this host that is gone is taken over at once.
        gone = subprocess.Popen([sys.executable, "-c", "pass"])
        gone.wait()
        other = spec.expand()[1]
        with first._db:
            first._db.execute("INSERT INTO claims VALUES (?, ?, ?, ?, ?, ?, ?)",
                              (other.key, other.seed, f"{first.host}:{gone.pid}:dead", first.host, gone.pid,
                               time.time(), time.time()))
        assert second.claim(other.key, other.seed) == CLAIMED
        assert first.release_claims() == 0 and second.release_claims() == 1


def test_heartbeat_keeps_claims_fresh(tmp_path):
    spec = timed_spec(trials=1)
    trial = spec.expand()[0]
    with ResultStore(tmp_path / "h.sqlite", claim_stale_s=0.4) as store:
        store.register_spec(spec)
        store.claim(trial.key, trial.seed)
        claimed = store.claims()[0]["heartbeat_unix"]
        with store.heartbeat():
            time.sleep(0.5)
        assert store.claims()[0]["heartbeat_unix"] > claimed


def test_a_store_from_before_claims_gets_the_table_and_old_readers_still_open_it(tmp_path):
    path = tmp_path / "old.sqlite"
    run_experiment(timed_spec(trials=2), path, executor=SerialExecutor())
    import sqlite3

    with sqlite3.connect(path) as db:
        db.execute("DROP TABLE claims")
    with ResultStore(path, readonly=True) as store:  # reading needs no claims table
        assert store.count() == 2
    summary = run_experiment(timed_spec(trials=4), path, executor=SerialExecutor(), allow_spec_change=True)
    assert (summary.completed, summary.skipped) == (2, 2)


def _start_run(spec_file: Path, store: Path, jobs: int) -> subprocess.Popen:
    code = "import sys; from sparsescan.commands.experiments import experiment; experiment(sys.argv[1:])"
    return subprocess.Popen([sys.executable, "-c", code, str(spec_file), "--store", str(store), "--jobs", str(jobs)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


@pytest.mark.parametrize("jobs", [1, 2])
def test_two_processes_on_one_store_share_the_work(tmp_path, jobs):
    trials = 48
    spec_file = tmp_path / "shared.toml"
    spec_file.write_text(f'''
name = "shared"
scenes = ["any"]
trials = {trials}
trial = "{SUPPORT_TRIAL}"
budgets = {{ xi = [0.1] }}
[[samplers]]
name = "knn"
params = {{ sleep_s = 0.25 }}
[[reconstructors]]
method = "none"
''')
    store = tmp_path / "shared.sqlite"  # new: both create it at once
    runs = [_start_run(spec_file, store, jobs) for _ in range(2)]
    computed = []
    for run in runs:
        _, err = run.communicate(timeout=120)
        assert run.returncode == 0, err
        assert "Traceback" not in err
        found = re.search(r"shared: (\d+) run, (\d+) already stored, 0 failed", err)
        assert found, err
        # "already stored" counts what the other run had finished before this one planned: under
        # load one run can start a trial or more behind the other. What each ran is what it did.
        computed.append(int(found.group(1)))
    with ResultStore(store) as opened:
        rows = opened.rows()
        assert opened.claims() == []
    assert len(rows) == len({(r["config_hash"], r["seed"]) for r in rows}) == trials
    # Every trial computed once: what the two runs report adds up to the grid, and each did part.
    assert sum(computed) == trials, computed
    assert all(0 < count < trials for count in computed), computed


def _hold_lock(path, seconds):
    """Another process's write lock on ``path`` for ``seconds`` (a thread with its own connection)."""
    import sqlite3
    import threading

    ready = threading.Event()

    def hold():
        db = sqlite3.connect(path, isolation_level=None)
        db.execute("BEGIN EXCLUSIVE")
        ready.set()
        time.sleep(seconds)
        db.execute("ROLLBACK")
        db.close()

    thread = threading.Thread(target=hold)
    thread.start()
    ready.wait()
    return thread


def test_opening_a_store_waits_while_another_process_holds_its_lock(tmp_path):
    path = tmp_path / "busy.sqlite"
    thread = _hold_lock(path, 0.4)
    try:
        start = time.monotonic()
        with ResultStore(path, timeout_s=10) as store:
            assert store.count() == 0
        assert time.monotonic() - start >= 0.3  # it waited for the lock, not failed on it
    finally:
        thread.join()


def test_a_store_locked_longer_than_the_timeout_is_called_locked_not_corrupt(tmp_path):
    path = tmp_path / "busy.sqlite"
    thread = _hold_lock(path, 1.5)
    try:
        with pytest.raises(StoreError, match="stayed locked by another process for 0.3 s"):
            ResultStore(path, timeout_s=0.3)
    finally:
        thread.join()
