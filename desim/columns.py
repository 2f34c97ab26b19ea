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


__all__ = ["arrow_array", "arrow_table", "numpy_column"]
