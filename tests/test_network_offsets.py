"""The compiled geometry of one frame (network/offsets.py) gives the array paths' bits.

Each kernel is checked three ways on random fleets, planar and not: compiled, as
its Python source (what a run uses before Numba is loaded) and against the array
expression it replaces. A level fleet must give the same values to the last bit;
an offset with a vertical part must send the caller back to its array path.
Then whole contended floods run with the kernels and with the array paths alone,
and must write the same trace.
"""

from __future__ import annotations

import re
from types import SimpleNamespace
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.network import channel, contention, neighbours, offsets
from desim.network.links import stays_in_range, within
from tests.golden import SCENARIOS


def _fleet(rng, n, three_d, h):
    pos = rng.uniform(-400.0, 400.0, (n, 3))
    vel = rng.normal(0.0, 15.0, (n, 3))
    if three_d:
        pos[:, 2] = rng.uniform(0.0, 50.0, n)
    else:  # level: one altitude (not 0), no climb
        pos[:, 2] = 120.0
        vel[:, 2] = 0.0
    return SimpleNamespace(pos=pos, vel=vel, t_tick=5.0), 5.0 + h


def _positions(f, t, slots):
    """Fleet.positions_at."""
    h = t - f.t_tick
    return f.pos[slots] if h == 0.0 else f.pos[slots] + f.vel[slots] * h


def _table(f, t, a, b):
    """The array path's squared distances, rows ``a``, columns ``b``."""
    d = _positions(f, t, b)[None, :, :] - _positions(f, t, a)[:, None, :]
    return np.einsum("ijk,ijk->ij", d, d)


def _three_ways(name, *args):
    """A kernel's results compiled and interpreted, which must be equal."""
    k = getattr(offsets, name)
    py, jit = k.py_func(*args), k(*args)
    assert py[0] == jit[0]
    if jit[0]:  # not level: the rest is incomplete and unused
        for x, y in zip(py[1:], jit[1:], strict=True):
            np.testing.assert_array_equal(x, y)
    return jit


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 30), three_d=st.booleans(),
       h=st.sampled_from([0.0, 1e-4, 0.05, 0.7]))
def test_the_kernels_are_the_array_paths(seed, n, three_d, h):
    rng = np.random.default_rng(seed)
    f, t = _fleet(rng, n, three_d, h)
    a = rng.choice(n, size=rng.integers(1, min(n, 5) + 1), replace=False).astype(np.int64)
    b = rng.choice(n, size=rng.integers(1, n + 1), replace=False).astype(np.int64)
    want = _table(f, t, a, b)
    # a range on a pair's distance (and an ulp either side): the boundary, to the bit
    r = float(np.sqrt(want.flat[rng.integers(want.size)])) * rng.choice([1.0, 1 + 1e-16, 0.7])
    hh = float(t - f.t_tick)

    dz = _positions(f, t, b)[None, :, 2] - _positions(f, t, a)[:, None, 2]
    level, d2 = _three_ways("_sq_dists", f.pos, f.vel, hh, a, b)
    assert level == (not dz.any())
    if level:
        np.testing.assert_array_equal(d2, want)
        assert offsets.sq_dists(f, t, a, b) is not None
    else:
        assert offsets.sq_dists(f, t, a, b) is None

    level, hit = _three_ways("_hits", f.pos, f.vel, hh, a, b, r)
    if level:
        np.testing.assert_array_equal(hit, within(want, r).any(axis=1))

    level, met = _three_ways("_meets", f.pos, f.vel, hh, a, b, r)
    if level:
        member = np.isin(a, b)
        expect = np.where(member, 1, np.where(within(want, r).any(axis=1), 2, 0))
        np.testing.assert_array_equal(met, expect)

    s, cand = int(a[0]), b[b != a[0]]
    level, keep, d2 = _three_ways("_near", f.pos, f.vel, hh, s, cand, r)
    d = _positions(f, t, cand) - _positions(f, t, s)
    full = np.einsum("ij,ij->i", d, d)
    if cand.size and level:
        np.testing.assert_array_equal(keep, cand[within(full, r)])
        np.testing.assert_array_equal(d2, full[within(full, r)])

    for duration in (0.0, float(rng.uniform(0.0, 20.0))):
        level, up = _three_ways("_stays", f.pos, f.vel, hh, s, cand, duration, r)
        if level:
            np.testing.assert_array_equal(
                up, stays_in_range(d, f.vel[cand] - f.vel[s], r, duration))
        else:
            assert three_d and cand.size


def test_a_vertical_offset_sends_the_caller_to_its_array_path():
    f = SimpleNamespace(pos=np.array([[0.0, 0, 100], [10, 0, 100], [20, 0, 101]]),
                        vel=np.zeros((3, 3)), t_tick=0.0)
    level = np.array([0, 1], dtype=np.int64)
    assert offsets.sq_dists(f, 0.0, level[:1], level[1:]).tolist() == [[100.0]]
    assert offsets.near(f, 0.0, 0, np.array([1]), 15.0)[0].tolist() == [1]
    for cand in (np.array([2]), np.array([1, 2])):
        assert offsets.near(f, 0.0, 0, cand, 50.0) is None
        assert offsets.stays(f, 0.0, 0, cand, 1.0, 50.0) is None
        assert offsets.hits(f, 0.0, np.array([0]), cand[::-1], 50.0) is None
        assert offsets.meets(f, 0.0, np.array([0]), cand[::-1], 50.0) is None
    f.vel[2, 2] = 0.0
    f.vel[1, 2] = 1.0  # level now, climbing away within the look-ahead
    assert offsets.stays(f, 0.0, 0, np.array([1]), 0.0, 50.0).tolist() == [True]
    assert offsets.stays(f, 0.0, 0, np.array([1]), 1.0, 50.0) is None


@pytest.mark.parametrize("a", [np.array([[1.0, -3.0], [2.0, 0.5]]), np.zeros((2, 3)),
                               np.array([[1.0, np.nan, 7.0]])])
def test_abs_max(a):
    from desim import jit

    jit.load()
    want, got = np.abs(a).max(), offsets.abs_max(a)
    assert got == want or (np.isnan(want) and np.isnan(got))


def _without_kernels():
    """Every caller of the offsets kernels made to take its array path."""
    none = mock.MagicMock(return_value=None)
    return [mock.patch.object(contention, "meets", none),
            mock.patch.object(contention, "hits", none),
            mock.patch.object(contention, "sq_dists", none),
            mock.patch.object(neighbours, "near", none),
            mock.patch.object(channel, "stays", none)]


@pytest.mark.parametrize(("name", "three_d"), [("flood-csma-disk.toml", False),
                                           ("flood-csma-disk.toml", True),
                                           ("flood-csma.toml", False)])
def test_a_contended_flood_writes_the_same_trace_with_the_kernels(name, three_d, tmp_path):
    """The frame path with the kernels, then with the array paths alone: one trace."""
    import pandas as pd

    from desim.scenarios import load

    path = SCENARIOS / name
    if three_d:  # every other UAV 30 m higher: every kernel then falls back
        k = iter(range(10**6))
        text = re.sub(r"pos = \[([^,\]]+), ([^,\]]+)\]",
                      lambda m: f"pos = [{m[1]}, {m[2]}, {30.0 * (next(k) % 2)}]",
                      path.read_text())
        path = tmp_path / name
        path.write_text(text)

    def run(patches):
        for p in patches:
            p.start()
        try:
            return load(path).run().trace
        finally:
            for p in patches:
                p.stop()

    with_kernels, arrays = run([]), run(_without_kernels())
    pd.testing.assert_frame_equal(with_kernels, arrays, check_exact=True)
    assert (with_kernels["kind"] == "collision").any()
