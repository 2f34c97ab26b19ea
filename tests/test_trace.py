"""The event trace: schema, fast columnar encoding, atomic writing."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.atomic import atomic_path, write_json
from desim.trace import BLOCK_ROWS, BULK_ROWS, COLUMNS, SCHEMA, Trace, _number_texts, decode_data


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True),
                          st.integers(-10**12, 10**12)), min_size=1, max_size=8))
def test_columnar_fields_encode_like_json(rows):
    a, b = Trace(), Trace()
    xs = np.array([r[0] for r in rows], dtype=float)
    ks = np.array([r[1] for r in rows], dtype=np.int64)
    a.events(1.0, "k", range(len(rows)), fields={"zem": xs, "n": ks})
    b.events(1.0, "k", range(len(rows)),
             data=[{"zem": float(x), "n": int(k)} for x, k in zip(xs, ks, strict=True)])
    assert a.to_pandas().equals(b.to_pandas())
    for s in a.to_pandas()["data"]:
        json.loads(s)


finite = st.floats(allow_nan=False, allow_infinity=False)
#: around the ends of the band where Arrow's text is repr's, integral values, zeros
edges = st.sampled_from([0.0, -0.0, 1e-4, -1e-4, 9.999999999999999e-05, 1e10, 9999999999.999998,
                         1e10 - 1, 100.0, -3.0, 5e-324, 1.7976931348623157e308, 2.0**53])


@settings(max_examples=200, deadline=None)
@given(st.lists(finite | edges, min_size=1, max_size=50),
       st.sampled_from([-12, -5, -4, 0, 3, 9, 10, 16]))
def test_bulk_number_text_is_repr(xs, exp):
    with np.errstate(over="ignore"):
        a = np.array(xs) * 10.0 ** exp
    a = a[np.isfinite(a)]
    assert _number_texts(a).to_pylist() == [repr(x) for x in a.tolist()]
    k = np.array([int(x) for x in np.clip(a, -1e18, 1e18)], dtype=np.int64)
    assert _number_texts(k).to_pylist() == [str(x) for x in k.tolist()]


@settings(max_examples=20, deadline=None)
@given(st.lists(finite | edges, min_size=1, max_size=20), st.integers(1, 3))
def test_deferred_fields_encode_like_json(xs, scale):
    """Enough rows to take the bulk path, in batches interleaved with other rows."""
    a, b = Trace(), Trace()
    rng = np.random.default_rng(len(xs))
    zem = np.resize(np.array(xs), BULK_ROWS * scale // 7 + 1)
    for t in range(7):
        with np.errstate(over="ignore"):
            x = zem * rng.uniform(0.5, 2.0) if t % 2 else zem
        n = np.arange(x.size, dtype=np.int64) - 3
        for tr in (a, b):
            tr.event(float(t), "spawn", uav=t, data={"t": t})
        a.events(float(t), "conflict", n, n[::-1], fields={"zem": x, "n": n})
        b.events(float(t), "conflict", n, n[::-1],
                 data=[{"zem": float(v), "n": int(k)} for v, k in zip(x, n, strict=True)])
        if t % 3 == 0:  # another set of keys, between
            a.events(float(t), "near_miss", n[:5], fields={"x": x[:5] / 3, "d": x[:5]})
            b.events(float(t), "near_miss", n[:5],
                     data=[{"x": float(v) / 3, "d": float(v)} for v in x[:5]])
        zem[0] = -zem[-1]  # the producer reuses its array: the trace kept its own copy
    ta, tb = a.to_arrow(), b.to_arrow()
    assert ta.equals(tb)
    assert a.to_arrow() is ta  # encoded once
    a.events(9.0, "conflict", [1], fields={"zem": np.array([0.5])})
    assert a.to_arrow().column("data").to_pylist()[-1] == '{"zem":0.5}'


def test_schema_and_defaults(tmp_path):
    tr = Trace()
    tr.event(0.5, "send", uav=1, msg=7, origin=1, mtype="request", hops_left=2,
             data={"go_ahead": 3.0})
    tr.event(1.0, "spawn", uav=2)
    tr.write(tmp_path / "trace.parquet")
    table = pq.read_table(tmp_path / "trace.parquet")
    assert table.schema.equals(SCHEMA)
    df = table.to_pandas()
    assert list(df.columns) == list(COLUMNS)
    assert df.loc[1, "other"] == -1 and df.loc[1, "mtype"] == "" and df.loc[1, "data"] == "{}"
    wide = decode_data(df)
    assert wide.loc[0, "data.go_ahead"] == 3.0


def test_bad_data_is_refused_at_once():
    tr = Trace()
    with pytest.raises(TypeError, match="cannot put object"):
        tr.event(0.0, "spawn", uav=1, data={"bad": object()})
    assert len(tr) == 0


def test_interrupted_write_leaves_the_old_file(tmp_path):
    dest = tmp_path / "summary.json"
    write_json(dest, {"a": 1})
    def killed_mid_write() -> None:
        with atomic_path(dest) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")

    with pytest.raises(RuntimeError):
        killed_mid_write()
    assert json.loads(dest.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_summary_json_writes_nan_as_null(tmp_path):
    write_json(tmp_path / "s.json", {"x": float("nan"), "y": [1.0, float("inf")]})
    assert json.loads((tmp_path / "s.json").read_text()) == {"x": None, "y": [1.0, None]}


json_scalar = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False), st.integers(-10**18, 10**18),
    st.text(max_size=12), st.booleans(), st.none(),
)


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.text(max_size=8),
                       st.one_of(json_scalar, st.lists(json_scalar, max_size=3)), max_size=6))
def test_fast_row_encoding_equals_json_dumps(d):
    from desim.trace import _dumps

    expected = json.dumps(d, sort_keys=True, separators=(",", ":"), ensure_ascii=False) if d \
        else "{}"
    assert _dumps(d) == expected


def test_export_is_reused_until_a_row_is_appended():
    tr = Trace()
    tr.event(0.5, "send", uav=1, msg=7, origin=1, mtype="request", hops_left=2)
    table = tr.to_arrow()
    assert tr.to_arrow() is table
    tr.extend([(1.0, "recv", 2, 1, -1, 7, 1, "request", 2, "{}")])
    again = tr.to_arrow()
    assert again.num_rows == 2 and again.schema.equals(SCHEMA)
    assert again.slice(0, 1).equals(table)
    assert again.column("kind").to_pylist() == ["send", "recv"]


def test_no_fields_give_empty_objects_on_both_paths():
    for n in (3, BULK_ROWS + 1):
        tr = Trace()
        tr.events(0.0, "conflict", np.arange(n, dtype=np.int64), fields={})
        tr.events(1.0, "conflict", np.arange(n, dtype=np.int64), fields={"x": np.ones(n)})
        data = tr.to_arrow().column("data").to_pylist()
        assert data == ["{}"] * n + ['{"x":1.0}'] * n


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([0, 1, 5, BLOCK_ROWS - 1, BLOCK_ROWS, BLOCK_ROWS + 7]),
                          st.booleans(), st.booleans()), max_size=8),
       st.sampled_from([3, BULK_ROWS]))
def test_blocks_are_the_rows_of_extend(blocks, batch):
    """Blocks between single rows and ``events(fields=...)`` batches, small and bulk."""
    a, b = Trace(), Trace()
    for k, (n, scalar_kind, arrays) in enumerate(blocks):
        for tr in (a, b):
            tr.event(float(k), "spawn", uav=k, data={"k": k})
        ids = np.arange(n, dtype=np.int64) + k
        kinds = "recv" if scalar_kind else ["recv" if i % 2 else "drop" for i in range(n)]
        datas = ["{}"] * n if not scalar_kind else "{}"
        msg = ids * 3 if arrays else (ids * 3).tolist()
        a.block(n, float(k), kinds, ids, -1, 7, msg, 1, "req", ids - 1, datas)
        b.extend(zip(itertools.repeat(float(k), n),
                     itertools.repeat(kinds, n) if scalar_kind else kinds,
                     ids.tolist(), itertools.repeat(-1, n), itertools.repeat(7, n),
                     (ids * 3).tolist(), itertools.repeat(1, n), itertools.repeat("req", n),
                     (ids - 1).tolist(), itertools.repeat("{}", n), strict=False))
        if k % 3 == 1:
            x = np.linspace(0.5, 2.0, batch)
            for tr in (a, b):
                tr.events(float(k), "conflict", np.arange(batch, dtype=np.int64), fields={"z": x})
    assert len(a) == len(b)
    assert a.to_arrow().equals(b.to_arrow())
    assert [a.count(kind) for kind in ("recv", "drop", "spawn", "conflict")] == [
        b.count(kind) for kind in ("recv", "drop", "spawn", "conflict")]
