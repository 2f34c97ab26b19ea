"""Arrow columns built without pandas equal pyarrow's own (desim/columns.py)."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.columns import arrow_array, numpy_column


@settings(deadline=None)  # the first pa.array of a process imports pandas
@given(st.lists(st.text()))
def test_string_columns_equal_pyarrows(values):
    assert arrow_array(values, pa.string()).equals(pa.array(values, type=pa.string()))


@settings(deadline=None)  # the first pa.array of a process imports pandas
@given(st.lists(st.text(alphabet=st.characters(max_codepoint=127))))
def test_ascii_string_columns_equal_pyarrows(values):
    assert arrow_array(values, pa.string()).equals(pa.array(values, type=pa.string()))


@settings(deadline=None)  # the first pa.array of a process imports pandas
@given(st.lists(st.floats(allow_nan=False)), st.lists(st.integers(-2**63, 2**63 - 1)),
       st.lists(st.booleans()))
def test_numeric_columns_equal_pyarrows(floats, ints, bools):
    assert arrow_array(floats, pa.float64()).equals(pa.array(floats, type=pa.float64()))
    assert arrow_array(ints, pa.int64()).equals(pa.array(ints, type=pa.int64()))
    assert arrow_array(bools, pa.bool_()).equals(pa.array(bools, type=pa.bool_()))


@settings(deadline=None)  # the first pa.array of a process imports pandas
@given(st.lists(st.lists(st.floats(allow_nan=False), max_size=5), max_size=4))
def test_numpy_column_reads_every_chunk(chunks):
    column = pa.chunked_array([pa.array(c, type=pa.float64()) for c in chunks],
                              type=pa.float64())
    expected = np.array([x for c in chunks for x in c], dtype=np.float64)
    assert np.array_equal(numpy_column(column), expected)
    assert np.array_equal(numpy_column(column.slice(1)), expected[1:])
