"""The results store of a sweep: Parquet part files under ``results/<name>/``.

Layout of a results folder::

    sweep.json               what was swept: name, grid keys, metrics, units, linked keys
    part-000001-1a2b3c4d.parquet
    part-000002-5e6f7a8b.parquet
    ...
    runs/                    run folders, only with ``desim sweep --keep-runs``

Each part file holds the rows of runs that finished together (one row per
run: ``sweep``, one column per grid key named as the key, ``seed``, the
metrics, ``wall_time_s``, ``error``, ``version``). Part files are written to a
temporary name and renamed, so a killed sweep leaves whole part files and
perhaps a hidden ``.part-*.tmp`` file, which readers ignore and the next sweep
deletes. A run is identified by its grid values and seed; when a run appears
more than once (a failed run retried), the row of the newest part file wins.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from desim.atomic import atomic_path, write_json
from desim.errors import ScenarioError

MANIFEST = "sweep.json"
_PART = re.compile(r"^part-(\d+)-[0-9a-f]+\.parquet$")


def part_files(folder: str | os.PathLike[str]) -> list[Path]:
    """The finished part files of a results folder, oldest first (temp files never count)."""
    folder = Path(folder)
    found = []
    for p in folder.iterdir() if folder.is_dir() else ():
        m = _PART.match(p.name)
        if m and p.is_file():
            found.append((int(m.group(1)), p.name, p))
    return [p for *_, p in sorted(found)]


def read_manifest(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """``sweep.json`` of a results folder.

    Raises
    ------
    ScenarioError
        When the folder is not a results folder.
    """
    path = Path(folder) / MANIFEST
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError):
        raise ScenarioError(str(folder), "", f"a sweep results folder (with {MANIFEST}; "
                            "made by desim sweep)") from None
    ok = (isinstance(manifest, dict) and isinstance(manifest.get("sweep"), str)
          and all(isinstance(manifest.get(k), list) for k in ("grid", "metrics")))
    if not ok:
        raise ScenarioError(str(path), "", "the manifest desim sweep writes (sweep, grid, "
                            "metrics)")
    return manifest


def read_results(folder: str | os.PathLike[str], *, history: bool = False) -> pd.DataFrame:
    """All rows of a results folder as one DataFrame.

    Parameters
    ----------
    folder : path-like
        ``results/<name>/``.
    history : bool
        Keep every row ever written (a retried run appears once per attempt),
        oldest first. By default each run appears once: its newest row.

    Returns
    -------
    pandas.DataFrame
        One row per run, sorted by grid values and seed. ``df.attrs`` holds
        ``sweep``, ``grid`` (the grid keys), ``metrics`` and ``units``.
        ``error`` is missing (None/NaN) for runs that were fine.
    """
    manifest = read_manifest(folder)
    grid, metrics = list(manifest["grid"]), list(manifest["metrics"])
    columns = ["sweep", *grid, "seed", *metrics, "wall_time_s", "error", "version"]
    tables = []
    for p in part_files(folder):
        try:
            tables.append(pq.read_table(p))
        except (OSError, pa.ArrowException) as exc:
            raise ScenarioError(str(p), "", f"a readable Parquet part file ({exc})") from None
    if tables:
        df = pa.concat_tables(tables, promote_options="permissive").to_pandas()
    else:
        df = pd.DataFrame({c: pd.Series(dtype=object) for c in columns})
    df = df[[c for c in columns if c in df.columns]]
    keys = [*grid, "seed"]
    if not history:
        df = df.drop_duplicates(subset=keys, keep="last")
        df = df.sort_values(keys, kind="stable") if len(df) else df
    df = df.reset_index(drop=True)
    linked = manifest.get("linked", [])
    linked = [list(g) for g in linked if isinstance(g, list) and set(g) <= set(grid)] \
        if isinstance(linked, list) else []
    df.attrs.update(sweep=manifest["sweep"], grid=grid, metrics=metrics,
                    units=dict(manifest.get("units", {})), linked=linked)
    return df


def failed(df: pd.DataFrame) -> pd.Series:
    """Mask of the rows whose run raised (``error`` set and not empty)."""
    err = df["error"]
    return err.notna() & (err.astype(object) != "")


class ResultStore:
    """Appends rows to a results folder; use :meth:`open`.

    Only one sweep writes a folder at a time: :meth:`open` takes an exclusive
    lock on ``.lock`` (released by the system if the process dies).
    """

    def __init__(self, folder: Path, manifest: dict[str, Any], types: dict[str, pa.DataType]):
        self.folder = folder
        self.manifest = manifest
        self.types = {"sweep": pa.string(), "seed": pa.int64(), "wall_time_s": pa.float64(),
                      "error": pa.string(), "version": pa.string(), **types}
        parts = part_files(folder)
        self._seq = max((int(_PART.match(p.name).group(1)) for p in parts), default=0)

    @classmethod
    @contextlib.contextmanager
    def open(cls, folder: str | os.PathLike[str], manifest: dict[str, Any],
             types: dict[str, pa.DataType] | None = None) -> Iterator[ResultStore]:
        """Lock ``folder``, check or write its manifest, remove torn temp files.

        Parameters
        ----------
        folder : path-like
        manifest : dict
            :meth:`desim.sweeps.spec.Sweep.manifest`. A folder holding rows of another
            sweep (other grid keys or metrics) is refused.
        types : dict of str to pyarrow.DataType, optional
            Column types to write (grid keys); others are inferred.

        Raises
        ------
        ScenarioError
            When the folder holds another sweep or another sweep is writing it.
        """
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        with _lock(folder):
            path = folder / MANIFEST
            if path.exists() and part_files(folder):  # rows exist: they fix the columns
                old = read_manifest(folder)
                for k in ("sweep", "grid", "metrics"):
                    if old.get(k) != manifest[k]:
                        raise ScenarioError(
                            str(folder), "", f"results of the same sweep; it holds {k} = "
                            f"{old.get(k)!r}, this sweep has {manifest[k]!r} (choose another "
                            "--out or sweep.name)")
                if old != manifest:  # same runs; the file's other details (linked, units) may move
                    write_json(path, manifest)
            else:
                write_json(path, manifest)
            for tmp in folder.glob(".part-*.tmp"):
                tmp.unlink(missing_ok=True)
            yield cls(folder, manifest, dict(types or {}))

    def finished(self) -> set[tuple[Any, ...]]:
        """Keys (grid values..., seed) of runs whose newest row has no error."""
        df = read_results(self.folder)
        if df.empty:
            return set()
        ok = df[~failed(df)]
        cols = [*self.manifest["grid"], "seed"]
        return set(zip(*(ok[c].tolist() for c in cols), strict=True))

    def append(self, rows: list[dict[str, Any]]) -> Path | None:
        """Write ``rows`` as one new part file (atomically); returns its path."""
        if not rows:
            return None
        self._seq += 1
        dest = self.folder / f"part-{self._seq:06d}-{uuid.uuid4().hex[:8]}.parquet"
        table = pa.table({c: _column([r.get(c) for r in rows], self.types.get(c))
                          for c in rows[0]})
        with atomic_path(dest) as tmp:
            pq.write_table(table, tmp)
        return dest


def _column(values: list[Any], type_: pa.DataType | None) -> pa.Array:
    if type_ is not None:
        return pa.array(values, type=type_)
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed types in a metric: keep as text
        return pa.array([None if v is None else str(v) for v in values], type=pa.string())


def arrow_type(values: tuple[Any, ...]) -> pa.DataType:
    """Column type of a grid key's values (ints mixed with floats make a float column)."""
    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return pa.int64()
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return pa.float64()
    return pa.string()


@contextlib.contextmanager
def _lock(folder: Path) -> Iterator[None]:
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    with open(folder / ".lock", "a+") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise ScenarioError(str(folder), "", "a results folder no other sweep is writing "
                                "(another desim sweep holds its lock)") from None
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
