"""The Verlet list's validity test (network/neighbours.py): its compiled pass is the
array test, its bound never exceeds what the exact test allows, and a query of one
slot is the query of many."""

from __future__ import annotations

from types import SimpleNamespace
from unittest import mock

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import desim.network.neighbours as neighbours
from desim.network.neighbours import NeighbourIndex, _moved_within


def _array_test(index, pos, vel, h, live, ref, skin):
    """NeighbourIndex._valid's array path on these arrays (Numba not asked)."""
    f = SimpleNamespace(pos=pos, vel=vel, t_tick=0.0, changes=0,
                        alive=np.ones(len(pos), dtype=bool),
                        positions_at=lambda t, s: pos[s] if t == 0.0 else pos[s] + vel[s] * t)
    index.fleet, index._members, index._live, index._ref = f, (0, id(f.alive)), live, ref
    index.skin = skin
    with mock.patch.object(neighbours, "numba_loaded", return_value=False):
        return index._valid(h)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40), st.sampled_from([0.0, 0.05, 0.7, 3.0]))
def test_the_compiled_validity_pass_is_the_array_test(seed, n, h):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-1e3, 1e3, (n + 3, 3))
    vel = rng.normal(0.0, 20.0, (n + 3, 3))
    live = np.sort(rng.choice(n + 3, size=n, replace=False)).astype(np.int64)
    ref = pos[live] + rng.normal(0.0, 5.0, (n, 3))
    d = (pos[live] + vel[live] * h if h else pos[live]) - ref
    d2 = (d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) + d[:, 2] * d[:, 2]
    index = NeighbourIndex(SimpleNamespace(), 100.0)
    edge = 2.0 * float(np.sqrt(d2.max()))
    for skin in (edge, np.nextafter(edge, 0.0), np.nextafter(edge, np.inf),
                 2.0 * float(np.sqrt(np.median(d2))), 3.0 * edge):  # to the last bit, too
        limit2 = 0.25 * skin * skin  # as NeighbourIndex._valid
        want = bool(d2.max() <= limit2)
        assert _moved_within(pos, vel, h, live, ref, limit2) == want
        assert _array_test(index, pos, vel, h, live, ref, skin) == want


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40), st.floats(-5.0, 5.0),
       st.sampled_from([0.0, 1e-3, 1.0, 30.0]))
def test_the_displacement_bound_holds(seed, n, h, speed):
    """``_moved_at_most`` is at least every UAV's distance from its reference position."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-1e4, 1e4, (n + 3, 3))
    vel = rng.normal(0.0, speed, (n + 3, 3))
    live = np.sort(rng.choice(n + 3, size=n, replace=False)).astype(np.int64)
    ref = pos[live] + rng.normal(0.0, 5.0, (n, 3))
    index = NeighbourIndex(SimpleNamespace(), 100.0)
    index.fleet = SimpleNamespace(pos=pos, vel=vel, t_tick=2.0, changes=0)
    index._live, index._ref = live, ref
    d = pos[live] + vel[live] * h - ref
    assert index._moved_at_most(2.0 + h) >= float(np.sqrt(np.einsum("ij,ij->i", d, d).max()))


def test_a_query_of_one_slot_is_the_query_of_many():
    from desim.fleet import Fleet

    rng = np.random.default_rng(3)
    f = Fleet()
    for _ in range(60):
        f.spawn(0.0, pos=[*rng.uniform(0.0, 500.0, 2), 0.0], heading=rng.uniform(-3, 3),
                speed=20.0)
    f.remove(np.array([4, 17]))
    index = NeighbourIndex(f, 120.0)
    for t in (0.0, 0.4, 3.0):  # the list rebuilt on the way, the bound failing at 3 s
        for s in range(len(f.alive)):
            nbrs, d2 = index.query_one(s, t)
            many, _bounds = index.query(np.array([s]), t)
            assert nbrs.tolist() == many.tolist()
            d = f.positions_at(t, nbrs) - f.positions_at(t, s)
            assert d2.tolist() == np.einsum("ij,ij->i", d, d).tolist()
            if not f.alive[s]:
                assert nbrs.size == 0
    assert index.builds >= 2
