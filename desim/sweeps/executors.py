"""Where sweep jobs run: in this process, in local worker processes, or on Dask.

Every executor takes :class:`~desim.sweeps.spec.Job` objects and runs
:func:`run_job` on each; they differ only in where. :func:`run_job` never
raises for a failing run: the error string is part of its outcome, so one bad
run cannot stop a sweep.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from desim.scenarios import execute as run
from desim.version import __version__

if TYPE_CHECKING:  # pragma: no cover
    from desim.sweeps.spec import Job


@dataclass
class Outcome:
    """What one job returns.

    Attributes
    ----------
    row : dict
        The store row: ``sweep``, the grid values, ``seed``, the metrics,
        ``wall_time_s``, ``error`` (``None`` when the run was fine), ``version``.
    missing : list of str
        Metrics the run's summary lacks (or holds as a non-scalar).
    available : list of str
        The summary's scalar keys, to say what would have been accepted.
    """

    row: dict[str, Any]
    missing: list[str] = field(default_factory=list)
    available: list[str] = field(default_factory=list)


def run_job(job: Job) -> Outcome:
    """Load the job's scenario with its overrides and seed, run it, pick the metrics.

    Parameters
    ----------
    job : Job

    Returns
    -------
    Outcome
        With ``row["error"]`` set to ``"ExceptionType: message"`` when loading
        or running raised, or when the job was made by a process that runs NumPy
        without its AVX-512 paths and this one runs them (:mod:`desim.simd`: its
        results could differ in the last bits from the others').
    """
    from desim.scenarios.loader import load_document
    from desim.simd import pinned, setting

    t0 = time.perf_counter()
    metrics: dict[str, Any] = dict.fromkeys(job.metrics)
    error = None
    missing: list[str] = []
    available: list[str] = []
    try:
        if job.pinned and not pinned():
            raise RuntimeError(
                "this worker's NumPy runs its AVX-512 routines (NumPy was imported before "
                "desim) and the sweep's does not: its runs could differ in the last bits; "
                f"start it with `desim worker` in place of `dask worker`, or with {setting()}")
        sc = load_document(job.document, job.source, path=Path(job.path),
                           overrides={**job.point, "scenario.seed": job.seed})
        summary = run(sc, job.run_dir).summary
        available = sorted(k for k, v in summary.items() if _scalar(v) is not None)
        for m in job.metrics:
            v = _scalar(summary.get(m))
            if v is None:
                missing.append(m)
            else:
                metrics[m] = v
    except Exception as exc:  # a failing run is a result, not the end of the sweep
        error = f"{type(exc).__name__}: {exc}".rstrip(": ")
    row = {"sweep": job.sweep, **job.point, "seed": job.seed, **metrics,
           "wall_time_s": time.perf_counter() - t0, "error": error,
           "version": __version__}
    return Outcome(row, missing, available if missing else [])


def _scalar(v: Any) -> Any:
    """``v`` as a plain Python scalar, or None when it is not one."""
    if hasattr(v, "item") and getattr(v, "ndim", 1) == 0:
        v = v.item()
    return v if isinstance(v, bool | int | float | str) else None


def failed_outcome(job: Job, exc: BaseException) -> Outcome:
    """The outcome of a job whose worker failed before it could report (crash, lost worker)."""
    row = {"sweep": job.sweep, **job.point, "seed": job.seed, **dict.fromkeys(job.metrics),
           "wall_time_s": float("nan"), "error": f"{type(exc).__name__}: {exc}".rstrip(": "),
           "version": __version__}
    return Outcome(row)


class Executor(Protocol):
    """Submit jobs, wait for some to finish, fetch their outcomes, close."""

    description: str

    def submit(self, job: Job) -> Any: ...

    def wait(self, pending: set[Any], timeout: float | None) -> set[Any]: ...

    def outcome(self, handle: Any) -> Outcome: ...

    def close(self, cancel: bool = False) -> None: ...


class InlineExecutor:
    """Runs each job in this process when waited for (``--workers 0``; for debugging)."""

    description = "this process"

    def __init__(self) -> None:
        self._order: list[_Inline] = []

    def submit(self, job: Job) -> _Inline:
        handle = _Inline(job)
        self._order.append(handle)
        return handle

    def wait(self, pending: set[Any], timeout: float | None) -> set[Any]:
        for handle in self._order:
            if handle in pending:
                handle.result = run_job(handle.job)
                self._order.remove(handle)
                return {handle}
        return set()

    def outcome(self, handle: _Inline) -> Outcome:
        assert handle.result is not None
        return handle.result

    def close(self, cancel: bool = False) -> None:
        self._order.clear()


class _Inline:
    def __init__(self, job: Job) -> None:
        self.job = job
        self.result: Outcome | None = None


def _die_with_parent(parent: int) -> None:
    """Worker initialiser: end this worker when the sweep process that started it ends,
    however it ends (``kill -9`` and the OOM killer included).

    On Linux the kernel delivers SIGKILL when the parent exits (``prctl
    PR_SET_PDEATHSIG``); everywhere a daemon thread also checks once a second
    that the parent is still the one that started the worker.
    """
    import ctypes
    import signal
    import sys
    import threading

    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the thread remains
            pass
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="desim-parent-watch", daemon=True).start()


class LocalExecutor:
    """Local worker processes (:class:`concurrent.futures.ProcessPoolExecutor`).

    Workers are started fresh (the ``spawn`` method), so they inherit no open file
    of the sweep process (not the results store's lock), and they die with the
    sweep process (:func:`_die_with_parent`): a killed sweep leaves no worker
    behind, and running it again resumes at once.

    Parameters
    ----------
    workers : int, optional
        Number of processes (default :func:`os.cpu_count`).
    """

    def __init__(self, workers: int | None = None) -> None:
        import multiprocessing

        self.workers = workers or os.cpu_count() or 1
        self.description = f"{self.workers} local process{'es' if self.workers > 1 else ''}"
        self._pool = cf.ProcessPoolExecutor(
            self.workers, mp_context=multiprocessing.get_context("spawn"),
            initializer=_die_with_parent, initargs=(os.getpid(),))

    def submit(self, job: Job) -> cf.Future[Outcome]:
        return self._pool.submit(run_job, job)

    def wait(self, pending: set[Any], timeout: float | None) -> set[Any]:
        done, _ = cf.wait(pending, timeout=timeout, return_when=cf.FIRST_COMPLETED)
        return done

    def outcome(self, handle: cf.Future[Outcome]) -> Outcome:
        return handle.result()

    def close(self, cancel: bool = False) -> None:
        self._pool.shutdown(wait=True, cancel_futures=cancel)


#: Address schemes a scheduler may be given with.
SCHEMES = ("tcp", "tls")


def check_address(address: str) -> str:
    """A Dask scheduler address ``tcp://host:port`` or ``tls://host:port``, checked.

    >>> check_address("tcp://127.0.0.1:8786")
    'tcp://127.0.0.1:8786'

    Raises
    ------
    ScenarioError
        Naming ``--scheduler`` and what was expected.
    """
    from desim.errors import ScenarioError

    scheme, sep, rest = str(address).partition("://")
    host, colon, port = rest.rpartition(":")
    ok = (sep and scheme in SCHEMES and colon and host and port.isdigit()
          and 0 < int(port) < 65536 and not any(c.isspace() for c in rest))
    if not ok:
        raise ScenarioError("--scheduler", "", "an address tcp://HOST:PORT or "
                            "tls://HOST:PORT (with --tls-ca-file, --tls-cert, --tls-key)",
                            address)
    return address


class DaskExecutor:
    """Jobs on a Dask distributed cluster.

    Workers import ``desim`` themselves: start them from an environment where
    this package is installed (or on ``PYTHONPATH``). A scheduler runs whatever
    it is sent (the jobs travel pickled): connect only to schedulers you trust,
    and across machines use ``tls://`` with a security configuration.

    Parameters
    ----------
    scheduler : str or dask.distributed.Client
        A scheduler address (``tcp://host:port`` or ``tls://host:port``) to
        connect to, or a client to use (left open on close).
    security : dask.distributed.Security, optional
        TLS certificates for a ``tls://`` address.
    """

    def __init__(self, scheduler: Any, security: Any = None) -> None:
        from dask.distributed import Client

        if isinstance(scheduler, str):
            check_address(scheduler)
            self.client = Client(scheduler, timeout=10, security=security)
            self._own = True
        else:
            self.client = scheduler
            self._own = False
        self.description = f"Dask at {self.client.scheduler.address}"
        self._run = uuid.uuid4().hex[:8]
        self._n = 0

    def submit(self, job: Job) -> Any:
        self._n += 1
        return self.client.submit(run_job, job, pure=False,
                                  key=f"desim-sweep-{self._run}-{self._n}")

    def wait(self, pending: set[Any], timeout: float | None) -> set[Any]:
        from dask.distributed import wait

        try:
            done, _ = wait(list(pending), timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:
            return {f for f in pending if f.done()}
        return set(done)

    def outcome(self, handle: Any) -> Outcome:
        return handle.result()

    def close(self, cancel: bool = False) -> None:
        if self._own:
            self.client.close()


def tls_security(ca_file: str | None, cert: str | None, key: str | None) -> Any:
    """A :class:`dask.distributed.Security` for ``tls://`` from certificate files
    (None when none is given)."""
    if not (ca_file or cert or key):
        return None
    from dask.distributed import Security

    from desim.errors import ScenarioError

    for opt, path in (("--tls-ca-file", ca_file), ("--tls-cert", cert), ("--tls-key", key)):
        if path is None or not Path(path).is_file():
            raise ScenarioError(opt, "", "a readable certificate file (TLS needs "
                                "--tls-ca-file, --tls-cert and --tls-key)", path or "missing")
    return Security(tls_ca_file=ca_file, tls_client_cert=cert, tls_client_key=key,
                    require_encryption=True)


def make_executor(workers: int | None = None, scheduler: Any = None,
                  security: Any = None) -> Executor:
    """The executor for ``--workers`` / ``--scheduler``.

    Parameters
    ----------
    workers : int, optional
        Local processes (default CPU count); 0 runs the jobs in this process.
    scheduler : str or dask.distributed.Client, optional
        Run on Dask instead.
    security : dask.distributed.Security, optional
        For a ``tls://`` scheduler (:func:`tls_security`).
    """
    if scheduler is not None:
        return DaskExecutor(scheduler, security)
    if workers == 0:
        return InlineExecutor()
    return LocalExecutor(workers)
