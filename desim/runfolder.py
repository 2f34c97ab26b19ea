"""A run and its folder: ``trace.parquet``, ``states.parquet``, ``summary.json``.

:class:`Run` is what :meth:`desim.Scenario.run` returns and what
:meth:`Run.read` gives back from a folder. Writing is atomic for the folder as
a whole: the three files are written into a hidden sibling folder, which then
replaces the target in one rename (an earlier run there is moved aside first
and deleted after). A reader therefore finds either the old run or the new
one, never a mix, and a killed writer leaves at most a hidden ``.*.tmp``
folder beside it. ``summary.json`` also records the SHA-256 of the two Parquet
files (``files``), and :meth:`Run.read` checks them, so a folder assembled by
hand from two runs is refused too.

>>> import tempfile, pyarrow as pa
>>> from desim.trace import Trace
>>> tr = Trace(); tr.event(0.0, "spawn", uav=1)
>>> folder = Run({"seed": 1}, tr.to_arrow(), None).write(tempfile.mkdtemp() + "/run")
>>> again = Run.read(folder)
>>> again.summary["seed"], again.trace["kind"].tolist(), again.states is None
(1, ['spawn'], True)
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pyarrow as pa

from desim.atomic import _umask, write_json
from desim.errors import RunFolderError
from desim.trace import SCHEMA, write_table

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from desim.world import World

TRACE_FILE, STATES_FILE, SUMMARY_FILE = "trace.parquet", "states.parquet", "summary.json"


@dataclass
class Run:
    """What one run produced.

    Attributes
    ----------
    summary : dict
        Metrics, timings, parameters, seed and package version (``summary.json``).
    trace_table : pyarrow.Table
        The event trace, one row per event (``trace.parquet``).
    states_table : pyarrow.Table or None
        Fleet-state samples (``states.parquet``); None when none were taken.
    path : Path or None
        The run folder, when written or read.
    world : World or None
        The finished world, for inspection (only for a run made in this process).
    """

    summary: dict[str, Any]
    trace_table: pa.Table
    states_table: pa.Table | None
    path: Path | None = None
    world: World | None = None
    _frames: dict[str, Any] = field(default_factory=dict, repr=False)

    # -- as pandas ----------------------------------------------------------
    @property
    def trace(self) -> pd.DataFrame:
        """The trace as a DataFrame (``data`` as JSON text; see :meth:`data`)."""
        if "trace" not in self._frames:
            self._frames["trace"] = self.trace_table.to_pandas()
        return self._frames["trace"]

    @property
    def states(self) -> pd.DataFrame | None:
        """The fleet samples as a DataFrame, or None when the run sampled nothing."""
        if self.states_table is None or self.states_table.num_rows == 0:
            return None
        if "states" not in self._frames:
            self._frames["states"] = self.states_table.to_pandas()
        return self._frames["states"]

    def data(self, kind: str | None = None) -> pd.DataFrame:
        """Trace rows (of one ``kind``, or all) with ``data`` decoded into ``data.*`` columns."""
        from desim.trace import decode_data

        frame = self.trace if kind is None else self.trace[self.trace["kind"] == kind]
        return decode_data(frame)

    def to_pandas(self) -> pd.DataFrame:
        """The trace as a DataFrame (as :attr:`trace`)."""
        return self.trace

    # -- folder ---------------------------------------------------------------
    def write(self, out: str | os.PathLike[str]) -> Path:
        """Write the run folder ``out`` as a whole, atomically (module notes).

        Returns the folder's path; sets :attr:`path`.
        """
        dest = Path(out)
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent))
        try:
            os.chmod(tmp, 0o777 & ~_umask())
            write_table(self.trace_table, tmp / TRACE_FILE)
            states = self.states_table if self.states_table is not None else _empty_states()
            write_table(states, tmp / STATES_FILE)
            summary = dict(self.summary)
            summary["files"] = {n: _sha256(tmp / n) for n in (TRACE_FILE, STATES_FILE)}
            write_json(tmp / SUMMARY_FILE, summary)
            _replace_folder(tmp, dest)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        self.summary = summary
        self.path = dest
        return dest

    @classmethod
    def read(cls, folder: str | os.PathLike[str], *, verify: bool = True) -> Run:
        """Read a run folder.

        Parameters
        ----------
        folder : path-like
        verify : bool
            Check the Parquet files against the digests ``summary.json``
            records (folders written by older versions have none and pass).

        Raises
        ------
        RunFolderError
            When a file is missing, unreadable, of another schema, or from
            another run than the summary; the message names the file.
        """
        path = Path(folder)
        if not path.is_dir():
            raise RunFolderError(str(path), "", "a run folder (trace.parquet, summary.json)")
        summary = read_summary(path)
        trace = _read_parquet(path / TRACE_FILE)
        missing = [c for c in SCHEMA.names if c not in trace.column_names]
        if missing:
            raise RunFolderError(str(path / TRACE_FILE), "",
                                 f"a desim trace (no column {missing[0]})")
        states = _read_parquet(path / STATES_FILE) if (path / STATES_FILE).exists() else None
        if verify:
            for name, digest in (summary.get("files") or {}).items():
                if (path / name).exists() and _sha256(path / name) != digest:
                    raise RunFolderError(str(path / name), "",
                                         "the file of the run summary.json describes "
                                         "(its SHA-256 differs: the folder mixes two runs)")
        return cls(summary, trace, states, path)


def check_writable(out: str | os.PathLike[str]) -> Path:
    """Refuse a run folder that cannot be written, before the run: a file in the way,
    a parent that cannot be created, a folder without write access.

    Raises
    ------
    RunFolderError
    """
    dest = Path(out)
    try:
        if dest.exists() and not dest.is_dir():
            raise RunFolderError(str(dest), "", "a folder, or a path that does not exist yet "
                                 "(a file is in the way)")
        parent = dest.parent
        for p in [parent, *parent.parents]:
            if p.exists():
                if not p.is_dir():
                    raise RunFolderError(str(dest), "", f"a path whose parent {p} is a folder "
                                         "(it is a file)")
                break
        parent.mkdir(parents=True, exist_ok=True)
        probe = tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".probe", dir=parent)
        os.rmdir(probe)
    except RunFolderError:
        raise
    except (OSError, ValueError) as exc:
        raise RunFolderError(str(dest), "", f"a folder this process can write "
                             f"({getattr(exc, 'strerror', None) or exc})") from None
    return dest


def is_run_folder(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` has a trace and a summary (not checked further)."""
    p = Path(path)
    return (p / TRACE_FILE).is_file() and (p / SUMMARY_FILE).is_file()


def read_summary(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """``summary.json`` of a run folder; :class:`RunFolderError` when missing or not JSON."""
    p = Path(folder) / SUMMARY_FILE
    try:
        obj = json.loads(p.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise RunFolderError(str(p), "", "the run's summary (file missing)") from None
    except OSError as exc:
        raise RunFolderError(str(p), "", f"a readable file ({exc.strerror})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunFolderError(str(p), "", f"JSON text ({type(exc).__name__})") from None
    if not isinstance(obj, dict):
        raise RunFolderError(str(p), "", "a JSON object")
    return obj


def _read_parquet(path: Path) -> pa.Table:
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path)
    except FileNotFoundError:
        raise RunFolderError(str(path), "", "a Parquet file (file missing)") from None
    except OSError as exc:
        raise RunFolderError(str(path), "", f"a readable file ({exc})") from None
    except pa.ArrowException as exc:
        raise RunFolderError(str(path), "",
                             f"a Parquet file ({type(exc).__name__}: {exc})") from None


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _replace_folder(new: Path, dest: Path) -> None:
    """Put folder ``new`` at ``dest``; an old ``dest`` is moved aside, then deleted."""
    if not dest.exists() and not dest.is_symlink():
        os.rename(new, dest)
        return
    if not dest.is_dir() or dest.is_symlink():
        raise RunFolderError(str(dest), "", "a folder, or a path that does not exist yet")
    old = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".old", dir=dest.parent))
    os.rename(dest, old / "run")
    try:
        os.rename(new, dest)
    except BaseException:
        os.rename(old / "run", dest)
        raise
    shutil.rmtree(old, ignore_errors=True)


def _empty_states() -> pa.Table:
    from desim.sampling import StateSampler

    return StateSampler(1.0).to_arrow()  # no rows, the schema of every states file


__all__ = ["Run", "check_writable", "is_run_folder", "read_summary"]
