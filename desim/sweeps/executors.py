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
        or running raised.
    """
    from desim.scenarios.loader import load_document

    t0 = time.perf_counter()
    metrics: dict[str, Any] = dict.fromkeys(job.metrics)
    error = None
    missing: list[str] = []
    available: list[str] = []
    try:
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


class LocalExecutor:
    """Local worker processes (:class:`concurrent.futures.ProcessPoolExecutor`).

    Parameters
    ----------
    workers : int, optional
        Number of processes (default :func:`os.cpu_count`).
    """

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or os.cpu_count() or 1
        self.description = f"{self.workers} local process{'es' if self.workers > 1 else ''}"
        self._pool = cf.ProcessPoolExecutor(self.workers)

    def submit(self, job: Job) -> cf.Future[Outcome]:
        return self._pool.submit(run_job, job)

    def wait(self, pending: set[Any], timeout: float | None) -> set[Any]:
        done, _ = cf.wait(pending, timeout=timeout, return_when=cf.FIRST_COMPLETED)
        return done

    def outcome(self, handle: cf.Future[Outcome]) -> Outcome:
        return handle.result()

    def close(self, cancel: bool = False) -> None:
        self._pool.shutdown(wait=True, cancel_futures=cancel)


class DaskExecutor:
    """Jobs on a Dask distributed cluster.

    Workers import ``desim`` and ``scenarios`` themselves: start them from an
    environment where this package is installed (or on ``PYTHONPATH``).

    Parameters
    ----------
    scheduler : str or dask.distributed.Client
        A scheduler address (``tcp://host:port``) to connect to, or a client
        to use (left open on close).
    """

    def __init__(self, scheduler: Any) -> None:
        from dask.distributed import Client

        if isinstance(scheduler, str):
            self.client = Client(scheduler, timeout=10)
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


def make_executor(workers: int | None = None, scheduler: Any = None) -> Executor:
    """The executor for ``--workers`` / ``--scheduler``.

    Parameters
    ----------
    workers : int, optional
        Local processes (default CPU count); 0 runs the jobs in this process.
    scheduler : str or dask.distributed.Client, optional
        Run on Dask instead.
    """
    if scheduler is not None:
        return DaskExecutor(scheduler)
    if workers == 0:
        return InlineExecutor()
    return LocalExecutor(workers)
