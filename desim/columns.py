"""Arrow arrays from Python values and NumPy arrays, without pandas.

``pyarrow.array`` and ``pyarrow.table`` import pandas (about 0.4 s) the first
time they are called in a process, to ask whether their input is a pandas
object. The trace and the state samples never are, so their columns are
assembled here from raw buffers (:meth:`pyarrow.Array.from_buffers`), which
gives the same arrays and imports nothing.

>>> import pyarrow as pa
>>> arrow_array([1.5, 2.0], pa.float64()).to_pylist()
[1.5, 2.0]
>>> arrow_array(["a", "bc"], pa.string()).to_pylist()
['a', 'bc']
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pyarrow as pa

#: Largest total of UTF-8 bytes a ``string`` array (32-bit offsets) holds.
_STRING_BYTES = 2**31 - 1

_NUMPY = {pa.float64(): np.float64, pa.int64(): np.int64, pa.int8(): np.int8,
          pa.bool_(): np.bool_}


def arrow_array(values: Sequence[Any] | np.ndarray, type: pa.DataType) -> pa.Array:
    """An Arrow array of ``type`` holding ``values`` (no nulls).

    Parameters
    ----------
    values : sequence or ndarray
        Numbers for a numeric ``type`` (converted as ``numpy.asarray`` would),
        str for ``pa.string()``.
    type : pyarrow.DataType
        ``float64``, ``int64``, ``int8``, ``bool`` or ``string``; any other
        type goes through :func:`pyarrow.array`.

    Returns
    -------
    pyarrow.Array
        Equal to ``pyarrow.array(values, type=type)``.
    """
    n = len(values)
    if type == pa.string():
        text = "".join(values)
        data = text.encode("utf-8")
        if len(data) == len(text):  # all ASCII: a value's bytes are its characters
            lengths = np.fromiter(map(len, values), dtype=np.int64, count=n)
        else:
            encoded = [s.encode("utf-8") for s in values]
            lengths = np.fromiter(map(len, encoded), dtype=np.int64, count=n)
        if len(data) <= _STRING_BYTES:
            offsets = np.zeros(n + 1, dtype=np.int32)
            np.cumsum(lengths, out=offsets[1:])
            return pa.Array.from_buffers(pa.string(), n, [None, pa.py_buffer(offsets),
                                                          pa.py_buffer(data)])
    elif type == pa.bool_():
        bits = np.packbits(np.asarray(values, dtype=np.bool_), bitorder="little")
        return pa.Array.from_buffers(type, n, [None, pa.py_buffer(bits)])
    elif type in _NUMPY:
        data = np.ascontiguousarray(np.asarray(values, dtype=_NUMPY[type]))
        return pa.Array.from_buffers(type, n, [None, pa.py_buffer(data)])
    return pa.array(values, type=type)  # anything else (or a string column over 2 GiB)


def arrow_table(columns: Sequence[Any], schema: pa.Schema) -> pa.Table:
    """A table of ``schema`` from one sequence of values per field (see :func:`arrow_array`)."""
    return pa.Table.from_arrays(
        [c if isinstance(c, pa.Array) else arrow_array(c, f.type)
         for c, f in zip(columns, schema, strict=True)], schema=schema)


def arrow_from_parts(parts: Sequence[tuple[int, Any]], type: pa.DataType) -> pa.Array:
    """One Arrow array of ``type`` from parts laid end to end, without a list of them all.

    Parameters
    ----------
    parts : sequence of (int, value)
        ``(n, values)`` with ``values`` a list or one-dimensional array of ``n``
        values, or a single value standing for ``n`` equal ones.
    type : pyarrow.DataType
        ``float64``, ``int64`` or ``string`` (other types go through
        :func:`arrow_array` of the values listed).

    Returns
    -------
    pyarrow.Array
        Equal to ``arrow_array`` of the parts' values in turn.
    """
    if type == pa.string():
        data, lengths = [], []
        for n, v in parts:
            if isinstance(v, str):
                b = v.encode("utf-8")
                data.append(b * n)
                lengths.append(np.full(n, len(b), dtype=np.int64))
                continue
            text = "".join(v)
            b = text.encode("utf-8")
            data.append(b)
            lengths.append(np.fromiter(map(len, v if len(b) == len(text) else
                                           (x.encode("utf-8") for x in v)),
                                       dtype=np.int64, count=n))
        size = sum(map(len, data))
        if size <= _STRING_BYTES:
            total = sum(n for n, _ in parts)
            offsets = np.zeros(total + 1, dtype=np.int32)
            if total:
                np.cumsum(np.concatenate(lengths), out=offsets[1:])
            return pa.Array.from_buffers(pa.string(), total, [None, pa.py_buffer(offsets),
                                                              pa.py_buffer(b"".join(data))])
    elif type in (pa.float64(), pa.int64()):
        dtype = _NUMPY[type]
        arrays = [np.full(n, v, dtype=dtype) if np.ndim(v) == 0 else np.asarray(v, dtype=dtype)
                  for n, v in parts]
        data = np.concatenate(arrays) if arrays else np.empty(0, dtype=dtype)
        return pa.Array.from_buffers(type, len(data), [None, pa.py_buffer(data)])
    values: list[Any] = []
    for n, v in parts:
        values.extend(v if isinstance(v, list) else
                      v.tolist() if isinstance(v, np.ndarray) else [v] * n)
    return arrow_array(values, type)


def numpy_column(column: pa.ChunkedArray | pa.Array) -> np.ndarray:
    """A numeric Arrow column without nulls as a NumPy array (a copy), without pandas.

    ``to_numpy`` of pyarrow imports pandas the first time it runs; this reads
    the value buffers of each chunk instead.

    >>> numpy_column(arrow_array([1.5, 2.0], pa.float64()))
    array([1.5, 2. ])
    """
    chunks = column.chunks if isinstance(column, pa.ChunkedArray) else [column]
    dtype = _NUMPY.get(column.type)
    if dtype is None or column.type == pa.bool_() or column.null_count:
        raise TypeError(f"not a numeric column without nulls: {column.type}")
    parts = [np.frombuffer(c.buffers()[1], dtype=dtype, count=len(c), offset=c.offset
                           * np.dtype(dtype).itemsize) for c in chunks]
    return np.concatenate(parts) if parts else np.empty(0, dtype=dtype)


def equals_text(column: pa.ChunkedArray | pa.Array, value: str) -> np.ndarray:
    """Which values of a string column without nulls are ``value`` (bool array).

    Read from the column's buffers, without a Python object per value (nor
    ``pyarrow.compute``, whose import takes about 0.3 s).

    >>> equals_text(arrow_array(["recv", "send", "recv!", ""], pa.string()), "recv")
    array([ True, False, False, False])
    """
    chunks = column.chunks if isinstance(column, pa.ChunkedArray) else [column]
    want = np.frombuffer(value.encode("utf-8"), dtype=np.uint8)
    parts = []
    for c in chunks:
        if c.type != pa.string() or c.null_count:
            raise TypeError(f"not a string column without nulls: {c.type}")
        n = len(c)
        off = np.frombuffer(c.buffers()[1], dtype=np.int32, count=n + 1, offset=c.offset * 4)
        buf = c.buffers()[2]
        raw = np.frombuffer(buf, dtype=np.uint8) if buf is not None else np.empty(0, np.uint8)
        start = off[:-1]
        idx = np.flatnonzero((off[1:] - start) == want.size)  # values of the right length
        at = start[idx]
        for j, byte in enumerate(want.tolist()):  # then byte by byte, over fewer each time
            hit = raw[at + j] == byte
            idx, at = idx[hit], at[hit]
        same = np.zeros(n, dtype=bool)
        same[idx] = True
        parts.append(same)
    return np.concatenate(parts) if parts else np.empty(0, dtype=bool)


__all__ = ["arrow_array", "arrow_from_parts", "arrow_table", "equals_text", "numpy_column"]
