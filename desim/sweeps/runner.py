"""Run a sweep: every (grid point, seed) job not yet in the results store.

Rows are appended to the store as runs finish (one part file per batch, at
most ``flush_every`` seconds apart), so a sweep that is killed loses at most
the runs of its last batch, and running it again resumes: runs whose newest
row has no error are skipped, failed runs are retried.
"""

from __future__ import annotations

import itertools
import os
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from desim.errors import ScenarioError
from desim.sweeps.executors import Executor, failed_outcome, make_executor
from desim.sweeps.spec import Sweep
from desim.sweeps.store import ResultStore, arrow_type


@dataclass
class SweepReport:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    sweep : str
    folder : Path
        The results folder.
    total : int
        Jobs of the sweep (grid points x seeds).
    skipped : int
        Jobs already in the store without error (not run again).
    finished, failed : int
        Jobs run now that succeeded / raised.
    wall_s : float, s
    executor : str
        Where the jobs ran.
    errors : Counter
        Error string -> number of runs that failed with it.
    """

    sweep: str
    folder: Path
    total: int
    skipped: int = 0
    finished: int = 0
    failed: int = 0
    wall_s: float = 0.0
    executor: str = ""
    errors: Counter[str] = field(default_factory=Counter)

    def line(self) -> str:
        """One line for the terminal."""
        return (f"{self.sweep}: {self.total} runs; {self.skipped} done before, "
                f"{self.finished} finished, {self.failed} failed "
                f"({self.executor or 'nothing to run'}, {self.wall_s:.1f} s) -> {self.folder}")


def run_sweep(
    sweep: Sweep,
    out: str | os.PathLike[str] | None = None,
    *,
    workers: int | None = None,
    scheduler: Any = None,
    executor: Executor | None = None,
    keep_runs: bool = False,
    flush_every: float = 2.0,
    progress: bool | None = None,
    security: Any = None,
) -> SweepReport:
    """Run the jobs of ``sweep`` that the results store does not hold yet.

    Parameters
    ----------
    sweep : Sweep
        From :func:`desim.sweeps.spec.load_sweep`.
    out : path-like, optional
        Results root (default ``results``); rows go to ``OUT/<sweep.name>/``.
    workers : int, optional
        Local worker processes (default CPU count; 0 = in this process).
    scheduler : str or dask.distributed.Client, optional
        Run on a Dask cluster instead (``tcp://host:port``).
    executor : Executor, optional
        Use this executor (overrides ``workers`` and ``scheduler``).
    keep_runs : bool
        Also write each run folder under ``OUT/<name>/runs/``.
    flush_every : float, s
        Longest time finished rows wait in memory before a part file is
        written (0: one part file per finished run).
    progress : bool, optional
        Show a progress bar on stderr (default: when stderr is a terminal).
    security : dask.distributed.Security, optional
        TLS for a ``tls://`` scheduler.

    Returns
    -------
    SweepReport

    Raises
    ------
    ScenarioError
        When the first finished run's summary lacks a metric, the results
        folder holds another sweep, or the scheduler cannot be reached.
    """
    t0 = time.perf_counter()
    folder = Path(out if out is not None else "results") / sweep.name
    types = {k: arrow_type(v) for k, v in sweep.grid.items()}
    with ResultStore.open(folder, sweep.manifest(), types) as store:
        done = store.finished()
        skipped = sum(1 for key in done if _in_sweep(sweep, key))
        todo = (j for j in sweep.jobs(folder / "runs" if keep_runs else None)
                if j.key not in done)
        report = SweepReport(sweep.name, folder, sweep.n_jobs, skipped)
        left = sweep.n_jobs - skipped
        if left <= 0:
            return report
        exe = executor or _connect(workers, scheduler, security)
        report.executor = exe.description
        bar = _Progress(sys.stderr.isatty() if progress is None else progress, left,
                        f"{sweep.name} ({exe.description})")
        handles: dict[Any, Any] = {}
        pending: set[Any] = set()

        def refill() -> None:  # jobs are made and submitted as others finish
            for job in itertools.islice(todo, max(0, IN_FLIGHT - len(pending))):
                h = exe.submit(job)
                handles[h] = job
                pending.add(h)

        buffer: list[dict[str, Any]] = []
        last = time.monotonic()
        seen_ok = False
        try:
            refill()
            while pending:
                timeout = max(0.0, flush_every - (time.monotonic() - last)) if buffer else None
                for h in exe.wait(pending, timeout):
                    pending.discard(h)
                    job = handles.pop(h)
                    try:
                        oc = exe.outcome(h)
                    except Exception as exc:  # the worker died or the job never ran
                        oc = failed_outcome(job, exc)
                    row = oc.row
                    if oc.missing and row["error"] is None:
                        if not seen_ok:
                            raise ScenarioError(
                                sweep.source, "sweep.metrics", "names of scalar keys of the run "
                                "summary: " + ", ".join(oc.available), list(sweep.metrics))
                        row["error"] = "missing metrics: " + ", ".join(oc.missing)
                    if row["error"] is None:
                        seen_ok = True
                        report.finished += 1
                    else:
                        report.failed += 1
                        report.errors[row["error"]] += 1
                    buffer.append(row)
                    bar.advance(row["error"] is not None)
                refill()
                if buffer and time.monotonic() - last >= flush_every:
                    store.append(buffer)
                    buffer, last = [], time.monotonic()
        finally:
            store.append(buffer)  # finished rows are kept on Ctrl-C or an abort too
            exe.close(cancel=bool(pending))
            bar.close()
    report.wall_s = time.perf_counter() - t0
    return report


#: Jobs submitted ahead of the ones running: enough to keep every worker busy, few
#: enough that a sweep of a million runs holds only these in memory.
IN_FLIGHT = 256


def _in_sweep(sweep: Sweep, key: tuple[Any, ...]) -> bool:
    """Whether a stored run's key (grid values..., seed) is one of this sweep's runs
    (a linked group's values must be one of its tuples, not any mix of its values)."""
    *values, seed = key
    return seed in sweep.seeds and sweep.contains(tuple(values))


def _connect(workers: int | None, scheduler: Any, security: Any = None) -> Executor:
    try:
        return make_executor(workers, scheduler, security)
    except (OSError, TimeoutError) as exc:
        raise ScenarioError("--scheduler", "", f"a reachable Dask scheduler ({exc})",
                            scheduler) from None


class _Progress:
    """A rich progress bar on stderr with done/total, failures and ETA (or nothing)."""

    def __init__(self, enabled: bool, total: int, description: str) -> None:
        self._bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._bar = Progress(
            TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
            TextColumn("[red]{task.fields[failed]} failed"), TimeElapsedColumn(),
            TextColumn("ETA"), TimeRemainingColumn(), console=Console(stderr=True),
        )
        self._task = self._bar.add_task(description, total=total, failed=0)
        self._failed = 0
        self._bar.start()

    def advance(self, failed: bool) -> None:
        if self._bar is not None:
            self._failed += failed
            self._bar.update(self._task, advance=1, failed=self._failed)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
