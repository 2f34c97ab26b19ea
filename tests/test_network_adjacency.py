"""The links of a fleet at rest (network/adjacency.py) answer as the per-frame kernels do.

A contending channel over a hovering fleet takes a frame's receivers, carrier
sense and the invariance of its links from links computed once. Each answer
is checked against the kernel it replaces (network/offsets.py, compiled or as
Python: the same bits) on random fleets at rest, with UAVs placed exactly at
the range and UAVs not flying; then whole floods with and without the kept
links must write the same trace, and a UAV that moves is refused.
"""

from __future__ import annotations

import tomllib
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.network import offsets
from desim.network.adjacency import StaticLinks
from tests.golden import SCENARIOS


def _fleet(rng, n, r):
    """``n`` UAVs at rest, some pairs exactly ``r`` apart, a few slots not flying."""
    pos = np.zeros((n + 3, 3))
    pos[:n, :2] = np.round(rng.uniform(0.0, 4 * r, (n, 2)) / (r / 4)) * (r / 4)  # on a grid
    pos[:n, 2] = rng.choice([0.0, 50.0], n)
    alive = np.zeros(n + 3, dtype=bool)
    alive[:n] = rng.random(n) < 0.9
    failed = alive & (rng.random(n + 3) < 0.1)
    ids = np.arange(1, n + 4, dtype=np.int64)
    live = np.flatnonzero(alive)
    f = SimpleNamespace(pos=pos, vel=np.zeros((n + 3, 3)), t_tick=2.0, alive=alive,
                        failed=failed, ids=ids, changes=0, live=lambda: live)
    return f, live


@settings(max_examples=120, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 40),
       r=st.sampled_from([10.0, 25.0, 100.0]), h=st.sampled_from([0.0, 0.3]))
def test_the_kept_links_answer_as_the_kernels(seed, n, r, h):
    rng = np.random.default_rng(seed)
    f, live = _fleet(rng, n, r)
    links = StaticLinks(f, r)
    assert links.current()
    t = f.t_tick + h
    for s in live.tolist():
        others = live[live != s]
        nbrs, d2 = links.neighbours(s)
        k_nbrs, k_d2 = offsets.near(f, t, s, others, r)
        np.testing.assert_array_equal(nbrs, k_nbrs)
        np.testing.assert_array_equal(d2, k_d2)  # the same floats
        over = rng.choice(live, size=min(len(live), int(rng.integers(0, 6))), replace=False)
        k_nbrs, k_d2, k_codes = offsets.receivers(f, t, s, others, r, over.astype(np.int64))
        assert links.codes(nbrs, set(over.tolist()), f.alive, f.failed) == k_codes.tolist()
        b = rng.choice(live, size=min(len(live), 5), replace=False).astype(np.int64)
        np.testing.assert_array_equal(links.linked(s, b), offsets.stays(f, t, s, b, 7.5, r))
        one = np.array([s], dtype=np.int64)
        air = [q for q in b.tolist() if q != s]
        hit = bool(offsets.hits(f, t, one, np.array(air, dtype=np.int64), r)[0]) if air else False
        assert links.any_linked(s, air) == hit
    assert links.neighbours(len(f.alive) + 5)[0].size == 0  # a slot never flown


def test_the_links_hold_for_one_membership_and_a_moving_uav_is_refused():
    f, live = _fleet(np.random.default_rng(1), 10, 25.0)
    links = StaticLinks(f, 25.0)
    assert links.current() and links.current()
    links.check_at_rest(3.0)
    f.changes = 1  # a spawn or a removal: the general queries from then on
    assert not links.current()
    f.vel[live[3], 1] = 0.5
    with pytest.raises(RuntimeError, match=rf"UAV {int(f.ids[live[3]])} moves at t = 4 s"):
        links.check_at_rest(4.0)


def _grid8(failures: bool) -> dict:
    """An 8 x 8 grid at rest (8 neighbours each: the diagonals are linked), 3 floods
    under CSMA; with two UAVs failing."""
    uavs = [{"id": 8 * r + c + 1, "pos": [100.0 * c, 100.0 * r]} for r in range(8)
            for c in range(8)]
    doc = {"scenario": {"kind": "broadcast", "name": "g8", "seed": 3, "dt": 0.5,
                        "duration": 4.0},
           "network": {"mode": "limited", "comm_range": 150.0, "hmax": 20,
                       "hop_delay": 0.05, "mac": "csma", "cw": 4, "cw_max": 16},
           "uavs": uavs,
           "broadcasts": [{"t": 0.5 + 0.01 * k, "uav": u, "mtype": "request",
                           "go_ahead_after": 3.0} for k, u in enumerate((1, 36, 64))]}
    if failures:
        doc["failures"] = [{"uav": 20, "t": 0.52}, {"uav": 45, "t": 0.6}]
    return doc


@pytest.mark.parametrize("failures", [False, True])
def test_a_flood_at_rest_writes_the_trace_of_the_general_queries(tmp_path, failures):
    from desim.scenarios import broadcast, load_document
    from desim.scenarios import execute as run

    doc = _grid8(failures)
    a = run(load_document(doc, "g8.toml"), tmp_path / "kept")
    assert a.summary["mac_collisions"] > 0 and a.summary["mac_busy"] > 0
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(broadcast, "at_rest", lambda si: False)
        b = run(load_document(doc, "g8.toml"), tmp_path / "general")
    assert (tmp_path / "kept" / "trace.parquet").read_bytes() == \
        (tmp_path / "general" / "trace.parquet").read_bytes()
    assert a.summary["dropped_failed"] == b.summary["dropped_failed"] > (0 if failures else -1)


def test_which_broadcast_studies_are_at_rest():
    from desim.scenarios import load, load_document
    from desim.scenarios.broadcast import at_rest

    grid = SCENARIOS / "flood-grid.toml"
    assert at_rest(load(grid).si)
    doc = tomllib.loads(grid.read_text())
    doc["uavs"][7]["speed"] = 0.1
    assert not at_rest(load_document(doc, "moving.toml").si)
    assert at_rest(load(SCENARIOS / "flood-csma.toml").si)  # hovering, log distance
    assert not at_rest({"behaviours": [{"name": "search"}], "uavs": []})  # a behaviour flies
