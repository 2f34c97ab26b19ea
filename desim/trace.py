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


#: Deferred ``fields`` rows kept unencoded until the trace is exported; fewer are
#: encoded as they come (a batch of many converts at once, :func:`_number_texts`).
BULK_ROWS = 2000

#: ``|x|`` in ``[_POSITIONAL_LO, _POSITIONAL_HI)`` (or 0): Arrow's shortest text of a
#: float64 is Python's ``repr`` of it, but for the ``.0`` of an integral value.
_POSITIONAL_LO, _POSITIONAL_HI = 1e-4, 1e10


def _plain_numbers(
    fields: dict[str, Any], n: int
) -> tuple[tuple[str, ...], list[np.ndarray]] | None:
    """``fields`` as sorted keys and copies of their columns, if each is float64 and
    finite or integer, ``n`` long, with str keys; None otherwise."""
    keys = tuple(sorted(fields))
    arrays = []
    for k in keys:
        a = fields[k]
        if type(k) is not str or not isinstance(a, np.ndarray) or a.shape != (n,):
            return None
        if a.dtype.kind in "iu" or (a.dtype == np.float64 and np.isfinite(a).all()):
            arrays.append(a.copy())
        else:
            return None
    return keys, arrays


def _number_texts(a: np.ndarray) -> list[str]:
    """JSON text of each number of a finite float64 or integer array, as ``repr`` gives.

    Integers are ``str``; floats are converted by Arrow (shortest round-trip
    digits, as ``repr``) where Arrow writes them as ``repr`` does, ``|x|`` from
    1e-4 up to 1e10 (``.0`` added to integral values), and by ``repr``
    elsewhere. About six times faster than ``repr`` for many values.
    """
    if a.dtype.kind != "f":
        return list(map(str, a.tolist()))
    mag = np.abs(a)
    odd = np.flatnonzero((mag != 0.0) & ((mag < _POSITIONAL_LO) | (mag >= _POSITIONAL_HI)))
    if odd.size * 4 > a.size:
        return list(map(repr, a.tolist()))
    import pyarrow.compute  # noqa: F401  (Array.cast needs it loaded)

    texts = pa.Array.from_buffers(pa.float64(), a.size, [None, pa.py_buffer(
        np.ascontiguousarray(a))]).cast(pa.string()).to_pylist()
    for k in np.flatnonzero(np.floor(a) == a).tolist():  # integral: "100" -> "100.0"
        texts[k] += ".0"
    for k in odd.tolist():
        texts[k] = repr(float(a[k]))
    return texts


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
        # rows of ``events(fields=...)`` whose data text is made on export, all at
        # once: (first row, sorted keys, columns); their rows hold None meanwhile
        self._deferred: list[tuple[int, tuple[str, ...], list[np.ndarray]]] = []
        self._deferred_rows = 0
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
        batch = None if fields is None else _plain_numbers(fields, n)
        if batch is not None:
            if len(others) != n:
                raise ValueError("uav, other and data must have the same length")
            self._deferred.append((len(self._rows), *batch))
            self._deferred_rows += n
            t = float(t)
            self._rows.extend((t, kind, u, o, -1, -1, -1, "", -1, None)
                              for u, o in zip(uavs, others, strict=True))
            return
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
        self._encode_deferred()
        rows = self._rows
        table = self._table
        if table is None or table.num_rows != len(rows):
            # as pa.table would build it, without importing pandas (desim.columns)
            table = self._table = arrow_table(
                [list(map(itemgetter(i), rows)) for i in range(len(SCHEMA))], SCHEMA)
        return table

    def _encode_deferred(self) -> None:
        """Write the data text of the deferred rows into them (see :meth:`events`).

        The numbers of all deferred batches with the same keys are converted
        together (:func:`_number_texts`); the text is what :func:`encode` gives.
        """
        if not self._deferred:
            return
        groups: dict[tuple[str, ...], list[tuple[int, list[np.ndarray]]]] = {}
        for first, keys, arrays in self._deferred:
            groups.setdefault(keys, []).append((first, arrays))
        rows = self._rows
        for keys, batches in groups.items():
            columns = [np.concatenate([b[1][c] for b in batches]) for c in range(len(keys))]
            if self._deferred_rows < BULK_ROWS:
                texts = [list(map(repr, c.tolist())) if c.dtype.kind == "f" else
                         list(map(str, c.tolist())) for c in columns]
            else:
                texts = [_number_texts(c) for c in columns]
            head = ["{" if i == 0 else "," for i in range(len(keys))]
            row_format = "".join(f'{h}"{k}":%s' for h, k in zip(head, keys, strict=True)) + "}"
            datas = [row_format % row for row in zip(*texts, strict=True)]
            at = 0
            for first, arrays in batches:
                for r in range(first, first + arrays[0].size):
                    row = rows[r]
                    rows[r] = (*row[:9], datas[at])
                    at += 1
        self._deferred.clear()
        self._deferred_rows = 0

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
