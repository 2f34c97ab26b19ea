"""The compiled geometry of one frame (network/offsets.py) gives the array code's bits.

Each kernel is checked three ways on random fleets, planar and 3-D: compiled, as
its Python source (what a run uses before Numba is loaded) and against the array
expression it replaces (``positions_at``, differences, ``sq_norms``, ``within``),
to the last bit and at the range boundary. Then whole contended floods run as
Python and compiled must write the same trace.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.network import offsets
from desim.network.links import stays_in_range, within
from desim.vectors import sq_norms
from tests.golden import ROOT, SCENARIOS


def _fleet(rng, n, three_d, h):
    from types import SimpleNamespace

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


def _both(name, *args):
    """A kernel's result compiled and as Python, which must be equal."""
    k = getattr(offsets, name)
    py, jit = k.py_func(*args), k(*args)
    for x, y in zip(py if isinstance(py, tuple) else (py,),
                    jit if isinstance(jit, tuple) else (jit,), strict=True):
        np.testing.assert_array_equal(x, y)
    return jit


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 30), three_d=st.booleans(),
       h=st.sampled_from([0.0, 1e-4, 0.05, 0.7]))
def test_the_kernels_are_the_array_code(seed, n, three_d, h):
    rng = np.random.default_rng(seed)
    f, t = _fleet(rng, n, three_d, h)
    a = rng.choice(n, size=rng.integers(1, min(n, 5) + 1), replace=False).astype(np.int64)
    b = rng.choice(n, size=rng.integers(1, n + 1), replace=False).astype(np.int64)
    want = sq_norms(_positions(f, t, b)[None, :, :] - _positions(f, t, a)[:, None, :])
    # a range on a pair's distance (or an ulp above, or well inside): the boundary
    r = float(np.sqrt(want.flat[rng.integers(want.size)])) * rng.choice([1.0, 1 + 1e-16, 0.7])
    hh = float(t - f.t_tick)

    np.testing.assert_array_equal(_both("_sq_dists", f.pos, f.vel, hh, a, b), want)
    np.testing.assert_array_equal(offsets.sq_dists(f, t, a, b), want)
    hit = within(want, r).any(axis=1)
    np.testing.assert_array_equal(_both("_hits", f.pos, f.vel, hh, a, b, r), hit)
    np.testing.assert_array_equal(_both("_meets", f.pos, f.vel, hh, a, b, r),
                                  np.where(np.isin(a, b), 1, np.where(hit, 2, 0)))

    s, cand = int(a[0]), b[b != a[0]]
    d = _positions(f, t, cand) - _positions(f, t, s)
    full = sq_norms(d)
    keep, d2 = _both("_near", f.pos, f.vel, hh, s, cand, r)
    np.testing.assert_array_equal(keep, cand[within(full, r)])
    np.testing.assert_array_equal(d2, full[within(full, r)])
    # a unit-disk frame's receivers: the neighbours, with rules 1, 3 and 4 by slot
    alive, failed = rng.random(n) < 0.8, rng.random(n) < 0.2
    over = b[rng.random(len(b)) < 0.3]
    got, got_d2, code = _both("_receivers", f.pos, f.vel, hh, alive, failed, s, cand, r, over)
    np.testing.assert_array_equal(got, keep)
    np.testing.assert_array_equal(got_d2, d2)
    near_over = np.zeros(len(keep), dtype=bool)
    if len(over):
        d_over = _positions(f, t, over)[None, :, :] - _positions(f, t, keep)[:, None, :]
        near_over = within(sq_norms(d_over), r).any(axis=1)
    want_code = np.select([~alive[keep], failed[keep], np.isin(keep, over), near_over],
                          [2, 1, 4, 5], 0)
    np.testing.assert_array_equal(code, want_code)
    if len(keep):
        f.alive, f.failed = alive, failed
        np.testing.assert_array_equal(offsets.receivers(f, t, s, cand, r, over)[2], want_code)
    for duration in (0.0, float(rng.uniform(0.0, 20.0))):
        np.testing.assert_array_equal(
            _both("_stays", f.pos, f.vel, hh, s, cand, duration, r),
            stays_in_range(d, f.vel[cand] - f.vel[s], r, duration))


def test_sq_norms_adds_in_coordinate_order():
    """(x^2 + y^2) + z^2, which einsum does not give on every machine: a case where
    the orders differ in the last bit."""
    d = np.array([[0.72, 0.23, 0.95]])
    assert sq_norms(d)[0] == (0.72 * 0.72 + 0.23 * 0.23) + 0.95 * 0.95 == 1.4737999999999998
    assert (0.72 * 0.72 + 0.95 * 0.95) + 0.23 * 0.23 == 1.4738


@pytest.mark.parametrize("a", [np.array([[1.0, -3.0], [2.0, 0.5]]), np.zeros((2, 3)),
                               np.array([[1.0, np.nan, 7.0]])])
def test_abs_max(a):
    from desim import jit

    jit.load()
    want, got = np.abs(a).max(), offsets.abs_max(a)
    assert got == want or (np.isnan(want) and np.isnan(got))


_RUN = """
import sys
{load}
from desim.scenarios import load
from tests.golden import digest
run = load(sys.argv[1]).run()
import pyarrow as pa
print(digest(pa.Table.from_pandas(run.trace, preserve_index=False)))
"""


@pytest.mark.parametrize(("name", "three_d"), [("flood-csma-disk.toml", False),
                                               ("flood-csma-disk.toml", True),
                                               ("flood-csma.toml", True)])
def test_a_contended_flood_writes_the_same_trace_as_python_and_compiled(name, three_d,
                                                                        tmp_path):
    """The frame path with every kernel run as Python, then compiled: one trace."""
    path = SCENARIOS / name
    if three_d:  # every other UAV 30 m higher
        k = iter(range(10**6))
        text = re.sub(r"pos = \[([^,\]]+), ([^,\]]+)\]",
                      lambda m: f"pos = [{m[1]}, {m[2]}, {30.0 * (next(k) % 2)}]",
                      path.read_text())
        path = tmp_path / name
        path.write_text(text)
    out = []
    for env, load in (({"NUMBA_DISABLE_JIT": "1"}, ""), ({}, "import desim.jit; desim.jit.load()")):
        res = subprocess.run([sys.executable, "-c", _RUN.format(load=load), str(path)],
                             cwd=ROOT, capture_output=True, text=True, timeout=600,
                             env={**os.environ, **env})
        assert res.returncode == 0, res.stderr[-2000:]
        out.append(res.stdout.split()[-1])
    assert out[0] == out[1]
