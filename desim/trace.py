"""The event trace: one flat row per event, in the schema of the README's "Trace schema".

Columns: ``t, kind, uav, other, target, msg, origin, mtype, hops_left, data``.
``data`` is a JSON object (keys sorted) with kind-specific details. Rows are
kept in append order, which is simulation-time order because every producer
runs on the one SimPy clock.
"""

from __future__ import annotations

import json
import json.encoder
import math
import os
from collections.abc import Iterable
from operator import itemgetter
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa

from desim.atomic import atomic_path
from desim.columns import arrow_table

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

COLUMNS: tuple[str, ...] = (
    "t", "kind", "uav", "other", "target", "msg", "origin", "mtype", "hops_left", "data",
)

SCHEMA = pa.schema(
    [
        ("t", pa.float64()),
        ("kind", pa.string()),
        ("uav", pa.int64()),
        ("other", pa.int64()),
        ("target", pa.int64()),
        ("msg", pa.int64()),
        ("origin", pa.int64()),
        ("mtype", pa.string()),
        ("hops_left", pa.int64()),
        ("data", pa.string()),
    ]
)


_encode_str = json.encoder.encode_basestring  # the escaping json.dumps uses (ensure_ascii off)


def _scalar(v: Any) -> str | None:
    """JSON text of a plain scalar as json.dumps writes it, or None if not plain."""
    t = type(v)
    if t is float:
        return repr(v) if math.isfinite(v) else None
    if t is int:
        return str(v)
    if t is str:
        return None
    if t is bool:
        return "true" if v else "false"
    if v is None:
        return "null"
    return None


def _dumps(data: dict[str, Any] | None) -> str:
    """Sorted-key compact JSON; a fast path for flat dicts of plain scalars."""
    if not data:
        return "{}"
    parts = []
    for k in sorted(data):
        v = data[k]
        text = _scalar(v)
        if text is None:
            if type(v) is str and type(k) is str:
                text = _encode_str(v)
            else:
                return json.dumps(data, sort_keys=True, separators=(",", ":"), default=_plain,
                                  ensure_ascii=False)
        if type(k) is not str:
            return json.dumps(data, sort_keys=True, separators=(",", ":"), default=_plain,
                              ensure_ascii=False)
        parts.append(_encode_str(k) + ":" + text)
    return "{" + ",".join(parts) + "}"


def encode(data: dict[str, Any] | None) -> str:
    """The ``data`` column's text for ``data``: sorted-key compact JSON."""
    return _dumps(data)


def _encode_fields(fields: dict[str, np.ndarray], n: int) -> list[str]:
    """JSON objects, one per row, from columns of numbers (keys sorted, as ``_dumps``)."""
    keys = sorted(fields)
    arrays = [np.asarray(fields[k]) for k in keys]
    cols = [a.tolist() for a in arrays]
    if any(len(c) != n for c in cols):
        raise ValueError("every field must have one value per event")
    if not all(_numbers(a, c) for a, c in zip(arrays, cols, strict=True)):
        return [_dumps(dict(zip(keys, row, strict=True))) for row in zip(*cols, strict=True)]
    # float and int repr are what json.dumps writes for finite numbers
    head = ["{" if i == 0 else "," for i in range(len(keys))]
    row_format = "".join(f'{h}"{k}":%r' for h, k in zip(head, keys, strict=True)) + "}"
    return [row_format % row for row in zip(*cols, strict=True)]


def _numbers(array: np.ndarray, values: list[Any]) -> bool:
    """Every one of ``values`` (``array.tolist()``) an int or a finite float."""
    if array.dtype.kind in "biu":
        return True
    if array.dtype.kind == "f":
        return bool(np.isfinite(array).all())
    return all(isinstance(x, int) or math.isfinite(x) for x in values)


def _ints(values: Iterable[int]) -> list[int]:
    """``[int(v) for v in values]``; an integer array converts in one call."""
    if isinstance(values, np.ndarray) and values.dtype.kind in "iu" and values.ndim == 1:
        return values.tolist()
    return [int(v) for v in values]


def _plain(obj: Any) -> Any:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"cannot put {type(obj).__name__} in a trace row")


class Trace:
    """Append-only event log.

    Examples
    --------
    >>> tr = Trace()
    >>> tr.event(1.5, "spawn", uav=3, data={"x": 0.0})
    >>> tr.to_pandas()[["t", "kind", "uav"]].values.tolist()
    [[1.5, 'spawn', 3]]
    """

    def __init__(self) -> None:
        # one tuple per row (one append per event); columns are formed on export
        self._rows: list[tuple[Any, ...]] = []
        # the last export, reused while no row was appended (rows are never changed)
        self._table: pa.Table | None = None

    def __len__(self) -> int:
        return len(self._rows)

    def event(
        self,
        t: float,
        kind: str,
        *,
        uav: int = -1,
        other: int = -1,
        target: int = -1,
        msg: int = -1,
        origin: int = -1,
        mtype: str = "",
        hops_left: int = -1,
        data: dict[str, Any] | None = None,
    ) -> None:
        """Append one event.

        Parameters
        ----------
        t : float, s
            Simulation time of the event.
        kind : str
            Event kind (``spawn``, ``arrive``, ``conflict``, ``send``, ...).
        uav, other, target, msg, origin, hops_left : int
            Ids per the trace schema; -1 when not applicable.
        mtype : str
            Message type for network events, else ``""``.
        data : dict, optional
            Kind-specific details, stored as sorted-key JSON.
        """
        self._rows.append((float(t), kind, int(uav), int(other), int(target), int(msg),
                           int(origin), mtype, int(hops_left), _dumps(data)))

    def extend(self, rows: Iterable[tuple[Any, ...]]) -> None:
        """Append prebuilt rows, the batch path of producers that write many rows.

        Each row is ``(t, kind, uav, other, target, msg, origin, mtype,
        hops_left, data)`` with ``t`` a float, the ids Python ints, ``mtype`` a
        str and ``data`` already encoded by :func:`encode` -- what
        :meth:`event` would store. Nothing is converted or checked.
        """
        self._rows.extend(rows)

    def events(
        self,
        t: float,
        kind: str,
        uav: Iterable[int],
        other: Iterable[int] | None = None,
        data: Iterable[dict[str, Any]] | None = None,
        *,
        fields: dict[str, np.ndarray] | None = None,
    ) -> None:
        """Append several events of one kind at one time (vectorised producers).

        Parameters
        ----------
        t : float, s
        kind : str
        uav : iterable of int
        other : iterable of int, optional
            Same length as ``uav``; -1 for all when omitted.
        data : iterable of dict, optional
            Same length as ``uav``.
        fields : dict of str to ndarray, optional
            Columnar alternative to ``data`` for numeric details: one array per
            key, same length as ``uav``. Encoded to the same JSON as ``data``
            would give, much faster.
        """
        uavs = _ints(uav)
        n = len(uavs)
        if n == 0:
            return
        others = [-1] * n if other is None else _ints(other)
        if fields is not None:
            datas = _encode_fields(fields, n)
        elif data is not None:
            datas = [_dumps(d) for d in data]
        else:
            datas = ["{}"] * n
        if len(others) != n or len(datas) != n:
            raise ValueError("uav, other and data must have the same length")
        t = float(t)
        self._rows.extend((t, kind, u, o, -1, -1, -1, "", -1, d)
                          for u, o, d in zip(uavs, others, datas, strict=True))

    def to_arrow(self) -> pa.Table:
        """The trace as a :class:`pyarrow.Table` with the fixed schema.

        Built one column at a time from the rows (a column per pass, typed as
        the schema says); the table is kept and returned again until a row is
        appended, so a run that summarises and then writes its trace converts
        it once.
        """
        rows = self._rows
        table = self._table
        if table is None or table.num_rows != len(rows):
            # as pa.table would build it, without importing pandas (desim.columns)
            table = self._table = arrow_table(
                [list(map(itemgetter(i), rows)) for i in range(len(SCHEMA))], SCHEMA)
        return table

    def to_pandas(self) -> pd.DataFrame:
        """The trace as a DataFrame (one row per event)."""
        return self.to_arrow().to_pandas()

    def count(self, kind: str) -> int:
        """Number of events of ``kind``."""
        return sum(1 for row in self._rows if row[1] == kind)

    def write(self, path: str | os.PathLike[str]) -> None:
        """Write ``trace.parquet`` atomically."""
        write_table(self.to_arrow(), path)


def write_table(table: pa.Table, path: str | os.PathLike[str]) -> None:
    """Write a Parquet file atomically and deterministically (no timestamps)."""
    import pyarrow.parquet as pq

    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd", write_statistics=True)


def read_trace(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a ``trace.parquet`` into a DataFrame."""
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pandas()


def decode_data(frame: pd.DataFrame) -> pd.DataFrame:
    """Expand the ``data`` JSON column into columns (``data.<key>``).

    Parameters
    ----------
    frame : DataFrame
        Rows of a trace.

    Returns
    -------
    DataFrame
        ``frame`` without ``data``, joined with one column per data key.
    """
    import pandas as pd

    details = pd.json_normalize([json.loads(s) for s in frame["data"]]).add_prefix("data.")
    details.index = frame.index
    return pd.concat([frame.drop(columns="data"), details], axis=1)


__all__ = ["COLUMNS", "SCHEMA", "Trace", "decode_data", "read_trace", "write_table"]
