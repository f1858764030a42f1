"""Where trials run: in this process, on local worker processes, or on a Dask cluster.

Every executor takes an iterable of :class:`~sparsescan.experiments.spec.Trial` and yields
``(trial, outcome)`` as trials finish, in completion order. ``outcome`` is a :class:`Outcome`:
the record, or the error text of a trial that raised (one failing trial never stops a run).
Executors keep only a few trials in flight (about two per worker), so that stopping a run (Ctrl-C,
SIGKILL) loses only those, and the caller writes each finished trial before asking for more.
"""

from __future__ import annotations

import contextlib
import importlib.util
import ctypes
import itertools
import multiprocessing
import multiprocessing.connection
import os
import signal
import socket
import struct
import sys
import threading
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Iterable, Iterator, Protocol

from .._validate import check_positive_int
from ..limits import MAX_WORKERS
from .spec_grid import Trial
from .trial import execute


class Executor(Protocol):
    """What runs trials: :class:`SerialExecutor`, :class:`ProcessExecutor`, :class:`DaskExecutor`."""

    def run(self, trials: Iterable[Trial]) -> Iterator[tuple[Trial, Outcome]]:
        """Each trial with its outcome, in the order they finish.

        Parameters
        ----------
        trials
            The trials to compute; read lazily, one as each worker is free.

        Yields
        ------
        tuple
            ``(trial, Outcome)``.
        """
        ...

    def close(self) -> None:
        """Release the workers (idempotent)."""
        ...

    def describe(self) -> str:
        """A short description for the run summary ("processes x2", "dask tcp://...")."""
        ...


class ExecutorError(RuntimeError):
    """The executor itself failed (a worker process died, the scheduler went away)."""


class DaskNotInstalledError(ExecutorError, ImportError):
    """The Dask executor was asked for but ``distributed`` is not installed (it is the optional
    extra ``sparsescan[dask]``)."""


def require_dask() -> None:
    """Raise :class:`DaskNotInstalledError` unless ``dask.distributed`` can be imported."""
    if importlib.util.find_spec("distributed") is None:
        raise DaskNotInstalledError("the Dask executor (--scheduler / --dask-workers) needs Dask, an optional "
                                    "dependency: pip install 'sparsescan[dask]'")


def max_local_workers() -> int:
    """The most worker processes this machine is asked to start: 4 per core, at least 8. Each is a
    Python interpreter with numpy (about 100 MB); more than this only queues for the cores. Never
    more than ``sparsescan.limits.MAX_WORKERS``."""
    return min(MAX_WORKERS, max(8, 4 * (os.cpu_count() or 1)))


def _check_worker_count(value, *, name: str) -> int:
    value = check_positive_int(value, name=name)
    if value > max_local_workers():
        raise ValueError(f"{name} must be at most {max_local_workers()} on this machine (4 per core, at least 8); "
                         f"got {value}")
    return value


@dataclass(frozen=True)
class Outcome:
    record: dict | None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def execute_safely(config: dict[str, Any], seed: int) -> Outcome:
    """Run a trial and catch its errors, so that a failure travels back as text (an exception of
    a user's trial function may not unpickle on the client).

    Parameters
    ----------
    config, seed
        The trial.

    Returns
    -------
    Outcome
        Its record, or its error's traceback.
    """
    try:
        return Outcome(execute(config, seed))
    except Exception as exc:  # a failing trial is data for the store, not a crash of the run
        text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        return Outcome(None, f"{text}\n{traceback.format_exc(limit=8)}")


@contextlib.contextmanager
def _workers_ignore_sigint():
    """Start worker processes with SIGINT ignored from birth.

    An ignored disposition survives fork and exec, and Python keeps it (it installs its
    KeyboardInterrupt handler only over the default one), so a Ctrl-C that reaches a worker still
    importing numpy cannot print a traceback. Only the main thread may change handlers; elsewhere
    the initializer below is the only guard.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _init_worker() -> None:
    """What every local worker process does first."""
    # Ctrl-C goes to the whole process group; only the parent decides how to stop, so workers
    # neither die mid-trial with a traceback nor break the pool.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _exit_with_parent()


_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _exit_with_parent() -> None:
    """Make this worker exit when its parent dies, however it dies.

    A pool worker waits on a task queue whose other end it holds itself, so a parent killed with
    SIGKILL (or by the OOM killer) would leave it, and through it the resource tracker, waiting
    forever. Two guards: on Linux the kernel sends SIGTERM when the parent goes (PR_SET_PDEATHSIG;
    it fires even while a trial holds the GIL); everywhere a thread waits on the pipe that
    multiprocessing keeps open from the parent, which reads end-of-file only once the parent is gone.
    """
    parent = multiprocessing.parent_process()
    if parent is None:
        return
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):  # no prctl in this libc: the thread below still guards
            pass
        if os.getppid() != parent.pid:  # the parent died before the request above was made
            os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent.sentinel,), name="sparsescan-parent-watch",
                     daemon=True).start()


def _watch_parent(sentinel: int) -> None:
    while True:
        multiprocessing.connection.wait([sentinel])
        try:
            if os.read(sentinel, 1) == b"":  # end of file: every copy of the parent's end is closed
                break
        except OSError:
            break
    os._exit(1)


class SerialExecutor:
    """Runs every trial in the calling process (debugging, tiny grids, profiling)."""

    name = "serial"
    workers = 1

    def run(self, trials: Iterable[Trial]) -> Iterator[tuple[Trial, Outcome]]:
        """See :meth:`Executor.run`: one after another, in this process."""
        for trial in trials:
            yield trial, execute_safely(trial.config, trial.seed)

    def close(self) -> None:
        pass

    def describe(self) -> str:
        return "serial (this process)"


class ProcessExecutor:
    """Local worker processes (``spawn``: a clean interpreter per worker, one BLAS thread each)."""

    name = "processes"

    def __init__(self, *, jobs: int | None = None) -> None:
        self.workers = _check_worker_count(jobs if jobs is not None else (os.cpu_count() or 1), name="jobs")
        self._pool: ProcessPoolExecutor | None = None

    def run(self, trials: Iterable[Trial]) -> Iterator[tuple[Trial, Outcome]]:
        """See :meth:`Executor.run`: on local worker processes (spawned, one BLAS thread each)."""
        # Workers inherit the environment at spawn; one thread each keeps N workers on N cores.
        for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(variable, "1")
        self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_init_worker)
        pending = {}
        source = iter(trials)
        limit = 2 * self.workers
        try:
            # The pool spawns a worker per submission until it has them all: the first ones.
            with _workers_ignore_sigint():
                for trial in itertools.islice(source, limit):
                    pending[self._pool.submit(execute_safely, trial.config, trial.seed)] = trial
            exhausted = len(pending) < limit
            while True:
                while not exhausted and len(pending) < limit:
                    upcoming = next(source, None)
                    if upcoming is None:
                        exhausted = True
                        break
                    pending[self._pool.submit(execute_safely, upcoming.config, upcoming.seed)] = upcoming
                if not pending:
                    return
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    trial = pending.pop(future)
                    try:
                        outcome = future.result()
                    except BrokenProcessPool as exc:
                        raise ExecutorError(f"a worker process died while running {trial.label} ({exc}); "
                                            "finished trials are stored, rerun to resume") from None
                    yield trial, outcome
        finally:
            self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def describe(self) -> str:
        return f"{self.workers} local process{'es' if self.workers != 1 else ''}"


class DaskExecutor:
    """A Dask distributed cluster: an existing scheduler (``address``) or a local cluster of
    ``workers`` single-threaded worker processes bound to 127.0.0.1.

    Workers must import sparsescan (and the trial's module) and see the data (``SPARSESCAN_DATA``
    on each worker; a local cluster inherits this process's environment).
    """

    name = "dask"

    def __init__(self, *, address: str | None = None, workers: int | None = None, timeout_s: float = 20.0) -> None:
        require_dask()
        if address is not None and (not isinstance(address, str) or not address.strip()):
            raise ValueError(f"address must be a scheduler address such as 'tcp://host:8786'; got {address!r}")
        if address is not None and workers is not None:
            raise ValueError("give either address (an existing scheduler) or workers (a local cluster), not both")
        from .._validate import check_positive_real

        self.timeout_s = check_positive_real(timeout_s, name="timeout_s")
        self.address = address
        self.workers: int | None = (_check_worker_count(workers if workers is not None else 2, name="workers")
                                    if address is None else None)
        self._client: Any = None
        self._cluster: Any = None

    def _connect(self) -> Any:
        from distributed import Client, LocalCluster

        try:
            if self.address is None:
                with _workers_ignore_sigint():
                    self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                                 host="127.0.0.1", dashboard_address=None, silence_logs=40)
                self._client = Client(self._cluster)
            else:
                check_dask_scheduler(self.address, timeout_s=self.timeout_s)
                self._client = Client(self.address, timeout=f"{self.timeout_s}s")
        except (OSError, TimeoutError) as exc:
            self.close()
            raise ExecutorError(f"cannot reach the Dask scheduler {self.address or '(local cluster)'}: {exc}") from None
        if self.workers is None:
            self.workers = max(1, sum(w.get("nthreads", 1) for w in self._client.scheduler_info()["workers"].values()))
        return self._client

    def run(self, trials: Iterable[Trial]) -> Iterator[tuple[Trial, Outcome]]:
        """See :meth:`Executor.run`: on the Dask cluster's workers."""
        from distributed import as_completed

        client = self._connect()
        source = iter(trials)
        futures = {}
        limit = 2 * max(1, self.workers or 1)

        def submit(trial):
            future = client.submit(execute_safely, trial.config, trial.seed, pure=False,
                                   key=f"sparsescan-trial-{trial.key[:16]}-{trial.seed}")
            futures[future.key] = trial
            return future

        try:
            first = [submit(t) for t in (next(source, None) for _ in range(limit)) if t is not None]
            if not first:
                return
            queue = as_completed(first)
            for future in queue:
                trial = futures.pop(future.key)
                if future.status == "error":
                    exc = future.exception()
                    outcome = Outcome(None, f"the Dask worker failed: {type(exc).__name__}: {exc}")
                else:
                    outcome = future.result()
                future.release()
                yield trial, outcome
                upcoming = next(source, None)
                if upcoming is not None:
                    queue.add(submit(upcoming))
        finally:
            self.close()

    def close(self) -> None:
        if self._client is not None:
            try:
                self._client.close()
            except Exception:  # pragma: no cover - a scheduler already gone
                pass
            self._client = None
        if self._cluster is not None:
            try:
                self._cluster.close()
            except Exception:  # pragma: no cover
                pass
            self._cluster = None

    def describe(self) -> str:
        if self.address:
            return f"Dask scheduler {self.address}"
        return f"Dask local cluster, {self.workers} workers on 127.0.0.1"


#: A Dask scheduler's first message (its handshake) takes a few hundred bytes.
_HANDSHAKE_MAX_BYTES = 1 << 20
_HANDSHAKE_MAX_FRAMES = 64


def check_dask_scheduler(address: str, *, timeout_s: float) -> None:
    """Refuse an address that does not answer like a Dask scheduler, before a client connects.

    The Dask client reads an 8-byte length first and allocates that much: a server speaking
    another protocol ("HTTP/1.1 ...") makes it ask for about 3 EiB. A scheduler sends its
    handshake as soon as it accepts a connection (8-byte total length, 8-byte frame count, the
    frame lengths, the frames), so this reads that message with a timeout, allocating at most
    :data:`_HANDSHAKE_MAX_BYTES`, and checks its framing. Only plain ``tcp://`` (or schemeless)
    addresses are checked; TLS and other transports have their own handshakes.

    Parameters
    ----------
    address
        The scheduler's address (``tcp://host:port``).
    timeout_s
        Seconds to wait for the connection and the handshake.

    Raises
    ------
    ExecutorError
        A malformed address, an unreachable one, or a server that does not answer like a Dask
        scheduler.
    """
    scheme, _, rest = address.strip().rpartition("://")
    if scheme not in ("", "tcp"):
        return
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    if not host or not port.isdigit():
        raise ExecutorError(f"the Dask scheduler address must be tcp://HOST:PORT; got {address!r}")

    def refuse(why: str):
        return ExecutorError(f"{address} does not answer like a Dask scheduler ({why}); check the address and port")

    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s) as connection:
            connection.settimeout(timeout_s)

            def read(count: int) -> bytes:
                chunks, left = [], count
                while left:
                    chunk = connection.recv(min(left, 65536))
                    if not chunk:
                        raise refuse(f"it closed the connection after {count - left} of {count} bytes")
                    chunks.append(chunk)
                    left -= len(chunk)
                return b"".join(chunks)

            try:
                (total,) = struct.unpack("<Q", read(8))
                if not 16 <= total <= _HANDSHAKE_MAX_BYTES:
                    raise refuse(f"its first message declares {total} bytes; a scheduler's handshake is "
                                 f"under {_HANDSHAKE_MAX_BYTES} bytes")
                message = read(total)
            except socket.timeout:
                raise refuse(f"no handshake within {timeout_s:g} s") from None
    except ExecutorError:
        raise
    except OSError as exc:
        raise ExecutorError(f"cannot reach the Dask scheduler {address}: {exc}") from None
    (frames,) = struct.unpack_from("<Q", message, 0)
    if not 1 <= frames <= _HANDSHAKE_MAX_FRAMES or 8 * (1 + frames) > total:
        raise refuse(f"its first message declares {frames} frames")
    lengths = struct.unpack_from(f"<{frames}Q", message, 8)
    # The length covers the prelude and the leading frames (large buffers may follow apart).
    covered, body = 0, total - 8 * (1 + frames)
    for length in lengths:
        if covered == body:
            break
        covered += length
    if covered != body:
        raise refuse("its first message's frame lengths do not add up to its length")


def make_executor(*, jobs: int | None = None, scheduler: str | None = None,
                  dask_workers: int | None = None) -> Executor:
    """The executor the CLI options ask for.

    Parameters
    ----------
    jobs
        Local worker processes (default: one per core); 1 runs the trials in this process.
    scheduler
        The address of a running Dask scheduler (``tcp://host:8786``).
    dask_workers
        Start a local Dask cluster of this many single-threaded workers instead.

    Returns
    -------
    Executor
        A :class:`DaskExecutor`, :class:`SerialExecutor` or :class:`ProcessExecutor`.

    Raises
    ------
    ValueError
        Both ``scheduler`` and ``dask_workers``, or a count that is not a positive integer.
    DaskNotInstalledError
        A Dask executor was asked for and the ``sparsescan[dask]`` extra is not installed.
    ExecutorError
        The Dask scheduler cannot be reached.
    """
    if scheduler is not None and dask_workers is not None:
        raise ValueError("give either scheduler (a Dask address) or dask_workers (a local cluster), not both")
    if scheduler is not None:
        return DaskExecutor(address=scheduler)
    if dask_workers is not None:
        return DaskExecutor(workers=dask_workers)
    if jobs is not None and _check_worker_count(jobs, name="jobs") == 1:
        return SerialExecutor()
    return ProcessExecutor(jobs=jobs)
