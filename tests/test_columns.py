"""Arrow columns built without pandas equal pyarrow's own (desim/columns.py)."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.columns import arrow_array, arrow_from_parts, equals_text, numpy_column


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


def _part(kind, values):
    """A part of ``arrow_from_parts``: the values as a list, an array, or one repeated."""
    n = len(values)
    if kind == "one" and values:
        return (n, values[0]), [values[0]] * n
    if kind == "array" and not isinstance(values[0] if values else "", str):
        return (n, np.array(values)), list(values)
    return (n, list(values)), list(values)


@settings(deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["one", "list", "array"]),
                          st.lists(st.text(), max_size=4)), max_size=5),
       st.lists(st.tuples(st.sampled_from(["one", "list", "array"]),
                          st.lists(st.integers(-2**63, 2**63 - 1), max_size=4)), max_size=5),
       st.lists(st.tuples(st.sampled_from(["one", "list", "array"]),
                          st.lists(st.floats(allow_nan=False), max_size=4)), max_size=5))
def test_parts_give_the_array_of_their_values_in_turn(texts, ints, floats):
    for parts, type in ((texts, pa.string()), (ints, pa.int64()), (floats, pa.float64())):
        made = [_part(kind, values) for kind, values in parts]
        expected = [x for _, values in made for x in values]
        got = arrow_from_parts([p for p, _ in made], type)
        assert got.equals(arrow_array(expected, type)), (parts, type)


@settings(deadline=None)
@given(st.lists(st.sampled_from(["recv", "send", "rec", "recv!", "", "é", "drop"])),
       st.sampled_from(["recv", "send", "", "é"]), st.integers(0, 3))
def test_equals_text_reads_the_buffers(values, value, cut):
    column = arrow_array(values, pa.string())[min(cut, len(values)):]  # an offset slice too
    expected = np.array([v == value for v in values[min(cut, len(values)):]], dtype=bool)
    assert np.array_equal(equals_text(column, value), expected)
    chunked = pa.chunked_array([column, column], type=pa.string())
    assert np.array_equal(equals_text(chunked, value), np.concatenate([expected, expected]))
