"""The event trace: one flat row per event, in the schema of the README's "Trace schema".

Columns: ``t, kind, uav, other, target, msg, origin, mtype, hops_left, data``.
``data`` is a JSON object (keys sorted) with kind-specific details. Rows are
kept in append order, which is simulation-time order because every producer
runs on the one SimPy clock.
"""

from __future__ import annotations

import itertools
import json
import json.encoder
import math
import os
from collections.abc import Iterable
from operator import itemgetter
from typing import TYPE_CHECKING, Any, NamedTuple, TypeGuard

import numpy as np
import pyarrow as pa

from desim.atomic import atomic_path
from desim.columns import arrow_array, arrow_from_parts, arrow_table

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
    if not keys:
        return ["{}"] * n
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


#: From this many rows of ``events(fields=...)`` in a trace, they are exported as
#: columns (:meth:`Trace.to_arrow`); fewer become rows like the others.
BULK_ROWS = 2000

#: From this many rows, a ``Trace.block`` call is kept as columns; fewer become rows.
BLOCK_ROWS = 32

#: ``|x|`` in ``[_POSITIONAL_LO, _POSITIONAL_HI)`` (or 0): Arrow's shortest text of a
#: float64 is Python's ``repr`` of it, but for the ``.0`` of an integral value.
_POSITIONAL_LO, _POSITIONAL_HI = 1e-4, 1e10


def _plain_numbers(
    fields: dict[str, Any], n: int
) -> tuple[tuple[str, ...], list[np.ndarray]] | None:
    """``fields`` as sorted keys and copies of their columns, if each is float64 and
    finite or integer, ``n`` long, with str keys; None otherwise."""
    keys = tuple(sorted(fields))
    if not keys:
        return None
    arrays = []
    for k in keys:
        a = fields[k]
        if type(k) is not str or not isinstance(a, np.ndarray) or a.shape != (n,):
            return None
        if a.dtype.kind not in "iu" and (a.dtype != np.float64 or not np.isfinite(a).all()):
            return None
        arrays.append(a.copy())
    return keys, arrays


def _number_texts(a: np.ndarray) -> pa.Array:
    """The JSON text of each number of a finite float64 or integer array.

    Returns an Arrow string array whose value ``k`` is what ``repr`` (``str``
    for an integer) gives for ``a[k]``. Arrow converts the array (shortest
    round-trip digits, as ``repr``); where its text differs from ``repr``'s --
    integral floats, which it writes without ``.0``, and ``|x|`` below 1e-4 or
    from 1e10 up, which it writes in another exponent form -- ``repr`` gives
    the text. About six times faster than ``repr`` for many values.
    """
    import pyarrow.compute as pc

    n = a.size
    kind = pa.float64() if a.dtype.kind == "f" else pa.int64()
    values = np.ascontiguousarray(a, dtype=np.float64 if a.dtype.kind == "f" else np.int64)
    if a.dtype.kind == "u" and n and a.max() > np.iinfo(np.int64).max:
        return arrow_array(list(map(str, a.tolist())), pa.string())
    text = pa.Array.from_buffers(kind, n, [None, pa.py_buffer(values)]).cast(pa.string())
    if a.dtype.kind != "f":
        return text
    mag = np.abs(values)
    fix = (np.floor(values) == values) | (mag < _POSITIONAL_LO) | (mag >= _POSITIONAL_HI)
    if not fix.any():
        return text
    return pc.replace_with_mask(text, arrow_array(fix, pa.bool_()),
                                arrow_array(list(map(repr, values[fix].tolist())), pa.string()))


def _spans(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Indices of the ranges ``[starts[k], starts[k] + lengths[k])``, one after another."""
    ends = np.cumsum(lengths)
    return np.arange(int(ends[-1]) if ends.size else 0) + np.repeat(starts - (ends - lengths),
                                                                      lengths)


def _join(pieces: list[str | pa.Array], n: int) -> pa.Array:
    """An Arrow string array whose row ``k`` is the pieces' texts of row ``k`` in turn.

    A piece is a literal (the same text in every row) or an Arrow string
    array of ``n`` texts. The pieces' texts are taken row by row into one
    array, whose bytes are then the rows' texts one after another: its every
    ``len(pieces)``-th offset bounds a row.
    """
    import pyarrow.compute  # noqa: F401  (Array.take needs it loaded)

    arrays = []
    for piece in pieces:
        if isinstance(piece, str):
            b = piece.encode()
            piece = pa.Array.from_buffers(pa.string(), n, [
                None, pa.py_buffer(np.arange(n + 1, dtype=np.int32) * np.int32(len(b))),
                pa.py_buffer(b * n)])
        arrays.append(piece)
    p = len(arrays)
    order = (np.arange(n, dtype=np.int64)[:, None] + n * np.arange(p, dtype=np.int64)).ravel()
    rows = pa.concat_arrays(arrays).take(arrow_array(order, pa.int64()))
    _, off, data = rows.buffers()
    offsets = np.frombuffer(off, dtype=np.int32, count=n * p + 1, offset=rows.offset * 4)
    return pa.Array.from_buffers(pa.string(), n, [None, pa.py_buffer(
        np.ascontiguousarray(offsets[::p] - offsets[0])), data[int(offsets[0]):] if n else data])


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


def _int_vector(values: Any) -> TypeGuard[np.ndarray]:
    """Whether ``values`` is a one-dimensional integer array."""
    return isinstance(values, np.ndarray) and values.ndim == 1 and values.dtype.kind in "iu"


def _plain(obj: Any) -> Any:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"cannot put {type(obj).__name__} in a trace row")


class _Batch(NamedTuple):
    """The rows of one ``Trace.events(fields=...)`` call, as columns."""

    at: int  # index of its first row in the trace
    t: float
    kind: str
    uav: np.ndarray
    other: np.ndarray
    keys: tuple[str, ...]
    columns: list[np.ndarray]


class _Block(NamedTuple):
    """The rows of one ``Trace.block`` call: per column a value or one per row."""

    at: int  # rows of ``Trace._rows`` before it
    n: int
    columns: tuple[Any, ...]  # per schema column: a scalar, a list or a 1-d ndarray


def _column_values(v: Any, n: int) -> Iterable[Any]:
    """The ``n`` values of a block's column (its scalar repeated, or its items)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, list):
        return v
    return itertools.repeat(v, n)


def _block_tuples(n: int, columns: tuple[Any, ...]) -> Iterable[tuple[Any, ...]]:
    """The rows of a block as tuples, what ``extend`` takes (:func:`_column_values` of
    each column, written out: a block of a few rows is the frequent case)."""
    return zip(*[v.tolist() if isinstance(v, np.ndarray) else v if isinstance(v, list)
                 else itertools.repeat(v, n) for v in columns], strict=True)


def one_or_each(values: list[Any], at: list[int] | None = None) -> Any:
    """A column for :meth:`Trace.block`: ``values[0]`` when every value is the same
    (one value for all rows), else the values, taken at ``at`` when given."""
    if values.count(values[0]) == len(values):
        return values[0]
    return values if at is None else [values[k] for k in at]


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
        # the rows of ``events(fields=...)`` calls, kept as columns until export
        self._batches: list[_Batch] = []
        self._batch_rows = 0
        # the rows of ``block`` calls, kept as columns until export
        self._blocks: list[_Block] = []
        self._block_rows = 0
        # the last export, reused while no row was appended (rows are never changed)
        self._table: pa.Table | None = None

    def __len__(self) -> int:
        return len(self._rows) + self._batch_rows + self._block_rows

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

    def block(self, n: int, *columns: Any) -> None:
        """Append ``n`` rows given as columns, the path of producers that write many rows.

        ``columns`` are the ten of the schema in order (``t, kind, uav, other,
        target, msg, origin, mtype, hops_left, data``), each a single value for
        every row or a list or one-dimensional array of ``n`` values; the values
        are what :meth:`extend` takes (``data`` already encoded by
        :func:`encode`). Nothing is converted or checked: the rows are those of
        ``extend(zip(...))`` over the same columns, without a tuple per row.
        """
        if n >= BLOCK_ROWS:
            self._blocks.append(_Block(len(self._rows), n, columns))
            self._block_rows += n
        elif n:  # a few rows: as tuples (a column part per block would cost more on export)
            self._rows.extend(_block_tuples(n, columns))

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
        if fields is not None and _int_vector(uav) and (other is None or _int_vector(other)):
            n = uav.size
            batch = _plain_numbers(fields, n) if n else None
            if batch is not None and (other is None or other.size == n):
                other_ids = (np.full(n, -1, np.int64) if other is None
                             else np.asarray(other).astype(np.int64))
                self._batches.append(_Batch(len(self), float(t), kind, uav.astype(np.int64),
                                            other_ids, *batch))
                self._batch_rows += n
                return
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
        the schema says); the rows of ``events(fields=...)`` calls, kept as
        columns, are converted as columns when there are many
        (:data:`BULK_ROWS`), and put in their places. The table is kept and
        returned again until a row is appended, so a run that summarises and
        then writes its trace converts it once.
        """
        table = self._table
        if table is not None and table.num_rows == len(self):
            return table
        if not self._batches:
            table = self._own_table()
        elif self._batch_rows < BULK_ROWS:
            table = _rows_table(self._merged_rows())
        else:
            table = self._bulk_table()
        self._table = table
        return table

    def _own_pieces(self) -> list[list[tuple[Any, ...]] | _Block]:
        """The rows of ``event``, ``extend`` and ``block`` calls in order: runs of row
        tuples and the blocks between them."""
        pieces: list[list[tuple[Any, ...]] | _Block] = []
        start = 0
        for b in self._blocks:
            if b.at > start:
                pieces.append(self._rows[start:b.at])
            pieces.append(b)
            start = b.at
        if len(self._rows) > start:
            pieces.append(self._rows[start:])
        return pieces

    def _own_rows(self) -> list[tuple[Any, ...]]:
        """The rows of ``event``, ``extend`` and ``block`` calls in order, as tuples."""
        if not self._blocks:
            return self._rows
        rows: list[tuple[Any, ...]] = []
        for p in self._own_pieces():
            rows.extend(_block_tuples(p.n, p.columns) if isinstance(p, _Block) else p)
        return rows

    def _own_table(self) -> pa.Table:
        """The table of the rows of ``event``, ``extend`` and ``block`` calls, in order,
        built a column at a time from the rows' values and the blocks' columns
        (:func:`~desim.columns.arrow_from_parts`; no tuple per row of a block)."""
        if not self._blocks:
            return _rows_table(self._rows)
        pieces = self._own_pieces()
        columns = []
        for i, field in enumerate(SCHEMA):
            get = itemgetter(i)
            columns.append(arrow_from_parts(
                [(p.n, p.columns[i]) if isinstance(p, _Block) else (len(p), list(map(get, p)))
                 for p in pieces], field.type))
        return pa.Table.from_arrays(columns, schema=SCHEMA)

    def _merged_rows(self) -> list[tuple[Any, ...]]:
        """Every row as a tuple, the batches' in their places (their data as :func:`encode`)."""
        rows: list[tuple[Any, ...]] = []
        own = iter(self._own_rows())
        for b in self._batches:
            rows.extend(itertools.islice(own, b.at - len(rows)))
            datas = _encode_fields(dict(zip(b.keys, b.columns, strict=True)), b.uav.size)
            rows.extend((b.t, b.kind, u, o, -1, -1, -1, "", -1, d)
                        for u, o, d in zip(b.uav.tolist(), b.other.tolist(), datas,
                                           strict=True))
        rows.extend(own)
        return rows

    def _bulk_table(self) -> pa.Table:
        """The table from the rows and the batches' columns, each batch in its place.

        The batches with the same keys form one table, their data text made
        for all their rows at once (:func:`_number_texts`, :func:`_join`); the
        tables of the rows and of each key set are then taken in row order.
        """
        import pyarrow.compute  # noqa: F401  (Table.take needs it loaded)

        n = len(self)
        groups: dict[tuple[str, ...], list[_Batch]] = {}
        for b in self._batches:
            groups.setdefault(b.keys, []).append(b)
        own = self._own_table()
        tables, order = [own], np.empty(n, dtype=np.int64)
        mine = np.ones(n, dtype=bool)
        start = own.num_rows
        for keys, batches in groups.items():
            sizes = np.array([b.uav.size for b in batches], dtype=np.int64)
            m = int(sizes.sum())
            at = _spans(np.array([b.at for b in batches], dtype=np.int64), sizes)
            mine[at] = False
            order[at] = start + np.arange(m)
            start += m
            pieces: list[str | pa.Array] = []
            for c, k in enumerate(keys):
                pieces.append(f'{"{" if c == 0 else ","}"{k}":')
                pieces.append(_number_texts(np.concatenate([b.columns[c] for b in batches])))
            pieces.append("}")
            minus = np.full(m, -1, dtype=np.int64)
            kinds = [b.kind for b in batches for _ in range(b.uav.size)]
            tables.append(arrow_table([
                np.repeat([b.t for b in batches], sizes), kinds,
                np.concatenate([b.uav for b in batches]),
                np.concatenate([b.other for b in batches]),
                minus, minus, minus, [""] * m, minus, _join(pieces, m)], SCHEMA))
        order[mine] = np.arange(own.num_rows)
        table = pa.concat_tables(tables).take(arrow_array(order, pa.int64()))
        return table.combine_chunks()

    def to_pandas(self) -> pd.DataFrame:
        """The trace as a DataFrame (one row per event)."""
        return self.to_arrow().to_pandas()

    def count(self, kind: str) -> int:
        """Number of events of ``kind``."""
        return (sum(1 for row in self._rows if row[1] == kind)
                + sum(b.uav.size for b in self._batches if b.kind == kind)
                + sum(b.n if isinstance(b.columns[1], str) and b.columns[1] == kind
                      else sum(1 for k in _column_values(b.columns[1], b.n) if k == kind)
                      for b in self._blocks))

    def write(self, path: str | os.PathLike[str]) -> None:
        """Write ``trace.parquet`` atomically."""
        write_table(self.to_arrow(), path)


def _rows_table(rows: list[tuple[Any, ...]]) -> pa.Table:
    """The table of row tuples, a column per pass, as ``pa.table`` would build it
    without importing pandas (:mod:`desim.columns`); a number column straight into
    its array, without a list of its values."""
    n = len(rows)
    return arrow_table([np.fromiter(map(itemgetter(i), rows), dtype=_NUMBERS[f.type], count=n)
                        if f.type in _NUMBERS else list(map(itemgetter(i), rows))
                        for i, f in enumerate(SCHEMA)], SCHEMA)


#: The trace's number columns' Arrow types and the NumPy types that hold them.
_NUMBERS = {pa.float64(): np.float64, pa.int64(): np.int64}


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


__all__ = ["COLUMNS", "SCHEMA", "Trace", "decode_data", "one_or_each", "read_trace",
           "write_table"]
