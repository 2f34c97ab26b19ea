"""Compiled tick kernels: the same results as their Python source and as array formulas."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.agents.mission.prosecution import _prosecute
from desim.agents.mission.search import _search_accel, _search_state
from desim.agents.mission.sightings import dense_sightings as _dense_sightings
from desim.agents.mission.sightings import sightings as _sightings
from desim.agents.mission.state import SEARCH, STRIKE
from desim.agents.strike.intercept import _intercept
from desim.agents.strike.roundabout import _roundabout
from desim.agents.targets import _advance
from desim.agents.vehicles.kinematic2d import ARRAY_SLOTS, Kinematic2D, _step, step_arrays
from desim.fleet import Fleet
from desim.network.dyngraph import _sorted_diff
from desim.network.links import _dense_pairs, link_key, unit_disk_keys, unit_disk_pairs

seeds = st.integers(0, 2**32 - 1)


def py(kernel):
    """The uncompiled source of a kernel (itself when compilation is off)."""
    return getattr(kernel, "py_func", kernel)


def _fleet_arrays(rng, n):
    heading = rng.uniform(-np.pi, np.pi, n)
    speed = rng.uniform(0.0, 30.0, n)
    speed[rng.random(n) < 0.2] = 0.0
    wmax = rng.uniform(0.05, 0.5, n)
    pos = rng.uniform(-500.0, 1500.0, (n, 3))
    vel = np.zeros((n, 3))
    return heading, speed, wmax, pos, vel


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(1, 30))
def test_kinematic_step_matches_its_source_and_the_array_formula(seed, n):
    rng = np.random.default_rng(seed)
    heading, speed, wmax, pos, vel = _fleet_arrays(rng, n)
    slots = np.sort(rng.choice(n, size=rng.integers(1, n + 1), replace=False)).astype(np.int64)
    accel = rng.normal(0.0, 5.0, (slots.size, 3))
    runs = []
    for fn in (_step, py(_step)):
        h, p, v = heading.copy(), pos.copy(), vel.copy()
        fn(h, speed, wmax, p, v, slots, accel, 0.1)
        runs.append((h, p, v))
    for a, b in zip(runs[0], runs[1], strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
    # Eq. (2.1), heading first (Step 6 of 2.4.1), written with arrays
    psi, V = heading[slots], speed[slots]
    a_lat = -np.sin(psi) * accel[:, 0] + np.cos(psi) * accel[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.where(V > 0, a_lat / V, 0.0)
    psi = np.mod(psi + np.clip(rate, -wmax[slots], wmax[slots]) * 0.1 + np.pi, 2 * np.pi) - np.pi
    h, p, _v = runs[0]
    np.testing.assert_allclose(h[slots], psi, atol=1e-12)
    np.testing.assert_allclose(p[slots, 0], pos[slots, 0] + V * np.cos(psi) * 0.1, atol=1e-9)
    np.testing.assert_allclose(p[slots, 1], pos[slots, 1] + V * np.sin(psi) * 0.1, atol=1e-9)
    others = np.setdiff1d(np.arange(n), slots)
    assert np.array_equal(h[others], heading[others])  # only the given slots move


@settings(max_examples=60, deadline=None)
@given(seed=seeds, n=st.integers(1, 80), dt=st.sampled_from([0.01, 0.1, 1.0, 2.5]))
def test_kinematic_step_as_arrays_gives_the_kernels_bits(seed, n, dt):
    rng = np.random.default_rng(seed)
    heading, speed, wmax, pos, vel = _fleet_arrays(rng, n)
    edge = rng.random(n) < 0.3  # headings at the wrap, where the remainder decides
    heading[edge] = rng.choice([np.pi, -np.pi, np.nextafter(np.pi, 0), 0.0, -0.0], edge.sum())
    wmax[rng.random(n) < 0.1] = 0.0
    slots = rng.permutation(n)[: rng.integers(1, n + 1)].astype(np.int64)  # any order
    accel = rng.normal(0.0, 5.0, (slots.size, 3)) * rng.choice([1e-3, 1.0, 1e3], (slots.size, 1))
    runs = []
    for fn in (step_arrays, py(_step), _step):
        h, p, v = heading.copy(), pos.copy(), vel.copy()
        fn(h, speed, wmax, p, v, slots, accel, dt)
        runs.append((h, p, v))
    for other in runs[1:]:
        for a, b in zip(runs[0], other, strict=True):
            assert np.array_equal(a.view(np.int64), b.view(np.int64))  # bit for bit


def test_a_large_fleet_steps_as_arrays_before_numba_loads(monkeypatch):
    import desim.agents.vehicles.kinematic2d as k2d

    calls = []
    monkeypatch.setattr(k2d, "step_arrays", lambda *a: calls.append(len(a[5])))
    monkeypatch.setattr(k2d, "numba_loaded", lambda: False)
    f = Fleet()
    for i in range(ARRAY_SLOTS):
        f.spawn(0.0, pos=[10.0 * i, 0.0, 0.0], heading=0.0, speed=10.0, turn_rate_max=0.2)
    slots = f.live()
    Kinematic2D().step(f, slots, np.zeros((len(slots), 3)), 0.1)
    Kinematic2D().step(f, slots[:-1], np.zeros((len(slots) - 1, 3)), 0.1)  # fewer: the loop
    assert calls == [ARRAY_SLOTS]


def test_kinematic_model_turns_on_the_circle_of_its_rate():
    f = Fleet()
    s = f.spawn(0.0, pos=[0.0, 0.0, 0.0], heading=0.0, speed=10.0, turn_rate_max=0.2)
    a = 10.0 * 0.1  # a = V psi' with psi' = 0.1 rad/s, along the left normal
    for _ in range(round(2 * np.pi / 0.1 / 0.01)):
        psi = f.heading[s]
        accel = np.array([[-np.sin(psi) * a, np.cos(psi) * a, 0.0]])
        Kinematic2D().step(f, np.array([s]), accel, 0.01)
    # one full turn of radius V / psi' = 100 m ends where it started (to O(dt))
    assert np.hypot(*f.pos[s, :2]) < 0.1


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(0, 40), r=st.floats(1.0, 800.0))
def test_dense_pairs_match_brute_force(seed, n, r):
    pos = np.random.default_rng(seed).uniform(0.0, 1000.0, (n, 3))
    want = [[i, j] for i in range(n) for j in range(i + 1, n)
            if np.sum((pos[i] - pos[j]) ** 2) <= r * r]
    assert _dense_pairs(pos, r).tolist() == want
    assert py(_dense_pairs)(pos, r).tolist() == want


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(0, 30), m=st.integers(0, 20))
def test_sightings_match_the_distance_table(seed, n, m):
    rng = np.random.default_rng(seed)
    uav, tgt = rng.uniform(0, 1000, (n, 2)), rng.uniform(0, 1000, (m, 2))
    ranges = rng.uniform(50, 400, n)
    d2 = ((uav[:, None, :] - tgt[None, :, :]) ** 2).sum(axis=2)
    want = np.nonzero(d2 <= (ranges**2)[:, None])
    for fn in (_sightings, _dense_sightings, py(_dense_sightings)):
        rows, cols = fn(uav, ranges, tgt)
        assert rows.tolist() == want[0].tolist()
        assert cols.tolist() == want[1].tolist()


def test_sightings_of_a_large_table_use_the_tree_and_agree():
    rng = np.random.default_rng(3)
    uav, tgt = rng.uniform(0, 1000, (300, 2)), rng.uniform(0, 1000, (40, 2))
    ranges = rng.uniform(50, 150, 300)
    rows, cols = _sightings(uav, ranges, tgt)  # 12000 pairs: the k-d tree path
    want_rows, want_cols = _dense_sightings(uav, ranges, tgt)
    assert rows.tolist() == want_rows.tolist()
    assert cols.tolist() == want_cols.tolist()


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(1, 20))
def test_target_advance_moves_live_movers_and_reflects_at_the_boundary(seed, n):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-50.0, 1050.0, (n, 2))
    heading = rng.uniform(-np.pi, np.pi, n)
    speed = rng.uniform(0.0, 10.0, n)
    alive = rng.random(n) < 0.8
    moving = rng.random(n) < 0.7
    runs = []
    for fn in (_advance, py(_advance)):
        p, h = pos.copy(), heading.copy()
        fn(p, h, speed, alive, moving, 0.1, 0.0, 0.0, 1000.0, 1000.0)
        runs.append((p, h))
    np.testing.assert_allclose(runs[0][0], runs[1][0], atol=1e-12)
    np.testing.assert_allclose(runs[0][1], runs[1][1], atol=1e-12)
    p, h = runs[0]
    v = (speed * alive * moving)[:, None] * np.column_stack([np.cos(heading), np.sin(heading)])
    np.testing.assert_allclose(p, pos + v * 0.1, atol=1e-9)
    c, s = np.cos(heading), np.sin(heading)
    out_x = ((p[:, 0] < 0) & (c < 0)) | ((p[:, 0] > 1000) & (c > 0))
    out_y = ((p[:, 1] < 0) & (s < 0)) | ((p[:, 1] > 1000) & (s > 0))
    np.testing.assert_allclose(np.cos(h), np.where(out_x, -c, c), atol=1e-12)
    np.testing.assert_allclose(np.sin(h), np.where(out_y, -s, s), atol=1e-12)


def _mission_arrays(rng, n):
    heading, speed, wmax, pos, _ = _fleet_arrays(rng, n)
    speed = np.maximum(speed, 1.0)
    pos = rng.uniform(-100.0, 1100.0, (n, 3))
    waypoint = rng.uniform(0.0, 1000.0, (n, 2))
    waypoint[rng.random(n) < 0.2] = np.nan
    return heading, speed, wmax, pos, waypoint


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(1, 25))
def test_search_kernels_match_their_source_and_eqs_4_7_4_8(seed, n):
    rng = np.random.default_rng(seed)
    heading, speed, wmax, pos, waypoint = _mission_arrays(rng, n)
    phase = np.where(rng.random(n) < 0.7, SEARCH, STRIKE).astype(np.int8)
    reach = np.full(n, 150.0)
    slots = np.arange(n, dtype=np.int64)
    active, renew = _search_state(phase, pos, waypoint, reach, slots, SEARCH)
    a2, r2 = py(_search_state)(phase, pos, waypoint, reach, slots, SEARCH)
    assert active.tolist() == a2.tolist() == (phase == SEARCH).tolist()
    gap = np.hypot(*(waypoint - pos[:, :2]).T)
    assert renew.tolist() == r2.tolist() == (active & (np.isnan(gap) | (gap <= 150.0))).tolist()
    waypoint[np.isnan(waypoint)] = 500.0
    out = [np.zeros((n, 3)), np.zeros((n, 3))]
    for fn, acc in zip((_search_accel, py(_search_accel)), out, strict=True):
        fn(pos, heading, speed, wmax, waypoint, slots, active, 1.0, 0.1,
           0.0, 0.0, 1000.0, 1000.0, acc)
    np.testing.assert_allclose(out[0], out[1], atol=1e-12)
    # inside the region: psi' = clip(k (psi_d - psi)) (Eqs. 4.7-4.8), as a lateral command
    x, y = pos[:, 0], pos[:, 1]
    inside = active & (x >= 0) & (x <= 1000) & (y >= 0) & (y <= 1000)
    err = np.mod(np.arctan2(waypoint[:, 1] - y, waypoint[:, 0] - x) - heading + np.pi,
                 2 * np.pi) - np.pi
    rate = np.clip(err, -wmax, wmax)
    a_lat = -np.sin(heading) * out[0][:, 0] + np.cos(heading) * out[0][:, 1]
    np.testing.assert_allclose(a_lat[inside], (speed * rate)[inside], atol=1e-9)
    # outside: the minimum-radius turn (or the exact remainder) toward the centre
    outside = active & ~inside
    assert np.all(np.abs(a_lat[outside]) <= speed[outside] * wmax[outside] + 1e-9)
    assert not out[0][~active].any()


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(1, 25))
def test_prosecution_kernel_matches_its_source(seed, n):
    rng = np.random.default_rng(seed)
    heading, speed, wmax, pos, aim = _mission_arrays(rng, n)
    aim[np.isnan(aim)] = 10.0
    phase = rng.integers(0, 5, n).astype(np.int8)
    turn_r = rng.uniform(20.0, 200.0, n)
    turn_dir = rng.choice([-1, 0, 1], n).astype(np.int8)
    slots = np.arange(n, dtype=np.int64)
    res = []
    for fn in (_prosecute, py(_prosecute)):
        acc, td = np.zeros((n, 3)), turn_dir.copy()
        active = fn(phase, pos, heading, speed, wmax, aim, turn_r, td, slots, 0.1,
                    SEARCH, STRIKE, acc)
        res.append((active, acc, td))
    assert res[0][0].tolist() == res[1][0].tolist() == (phase != SEARCH).tolist()
    np.testing.assert_allclose(res[0][1], res[1][1], atol=1e-12)
    assert res[0][2].tolist() == res[1][2].tolist()
    steering = phase >= STRIKE
    a_lat = -np.sin(heading) * res[0][1][:, 0] + np.cos(heading) * res[0][1][:, 1]
    turning = steering & (res[0][2] != 0)  # still on the turn: at V / R (capped) its way
    want = res[0][2] * np.minimum(speed / turn_r, wmax) * speed
    np.testing.assert_allclose(a_lat[turning], want[turning], atol=1e-9)
    assert not res[0][1][~steering].any()


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(1, 30))
def test_roundabout_kernel_matches_its_source(seed, n):
    rng = np.random.default_rng(seed)
    p = rng.uniform(-100, 100, (n, 2))
    t = rng.uniform(-100, 100, (n, 2))
    psi = rng.uniform(-np.pi, np.pi, n)
    t[: n // 3] = p[: n // 3] + 50.0 * np.column_stack([np.cos(psi), np.sin(psi)])[: n // 3]
    t[-1] = p[-1]  # one at the target, some dead ahead
    R = rng.uniform(5, 80, n)
    loop = rng.random(n) < 0.5
    a = _roundabout(p, psi, R, t, loop, 1e-9)
    b = py(_roundabout)(p, psi, R, t, loop, 1e-9)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(seed=seeds, n=st.integers(0, 90), r=st.floats(10.0, 600.0))
def test_unit_disk_keys_are_the_sorted_keys_of_the_pairs(seed, n, r):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, 1000.0, (n, 3))
    ids = np.sort(rng.choice(10_000, size=n, replace=False)).astype(np.int64)
    pairs = unit_disk_pairs(pos, r)
    want = np.sort(link_key(ids[pairs[:, 0]], ids[pairs[:, 1]])) if n else []
    assert unit_disk_keys(pos, ids, r).tolist() == list(want)


@settings(max_examples=60, deadline=None)
@given(a=st.sets(st.integers(0, 200)), b=st.sets(st.integers(0, 200)))
def test_sorted_diff_is_setdiff_both_ways(a, b):
    x = np.array(sorted(a), dtype=np.int64)
    y = np.array(sorted(b), dtype=np.int64)
    for fn in (_sorted_diff, py(_sorted_diff)):
        only_x, only_y = fn(x, y)
        assert only_x.tolist() == np.setdiff1d(x, y, assume_unique=True).tolist()
        assert only_y.tolist() == np.setdiff1d(y, x, assume_unique=True).tolist()


@settings(max_examples=40, deadline=None)
@given(seed=seeds)
def test_interception_kernel_matches_its_source(seed):
    rng = np.random.default_rng(seed)
    g, i0 = rng.uniform(0, 1000, 2), rng.uniform(0, 1000, 2)
    v = rng.uniform(-10, 10, 2)
    args = (*g, rng.uniform(-np.pi, np.pi), rng.uniform(10, 20), 50.0, *i0, *v,
            rng.uniform(1, 200), 0.1, 64, 1e-9)
    a, b = _intercept(*args), py(_intercept)(*args)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(0, 90), r=st.floats(1.0, 800.0), planar=st.booleans())
def test_close_pairs_are_the_pairs_of_the_tree(seed, n, r, planar):
    """The compiled pass over all pairs and the k-d tree find the same pairs."""
    from scipy.spatial import cKDTree

    from desim.sensing import _all_pairs_within, close_pairs

    pos = np.random.default_rng(seed).uniform(0.0, 1000.0, (n, 3))
    if planar:
        pos[:, 2] = 0.0
    want = sorted(map(tuple, cKDTree(pos).query_pairs(r, output_type="ndarray").tolist()))
    assert sorted(map(tuple, close_pairs(pos, r).tolist())) == want
    out = np.empty((n * (n - 1) // 2, 2), np.int64)
    for fn in (_all_pairs_within, py(_all_pairs_within)):
        k = fn(pos, r, out)
        assert [tuple(p) for p in out[:k].tolist()] == want  # lexicographic


def test_close_pairs_agree_with_the_tree_at_the_boundary():
    """A pair exactly at the range (to the last bit) is in or out for both alike."""
    from scipy.spatial import cKDTree

    from desim.sensing import close_pairs

    rng = np.random.default_rng(5)
    for _ in range(300):
        pos = rng.uniform(-2e5, 2e5, (int(rng.integers(2, 40)), 3))
        a, b = rng.choice(len(pos), 2, replace=False)
        d = pos[a] - pos[b]
        r = float(np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]))
        r *= 1 + rng.integers(-2, 3) * 1e-16
        want = set(map(tuple, cKDTree(pos).query_pairs(r, output_type="ndarray").tolist()))
        assert set(map(tuple, close_pairs(pos, r).tolist())) == want


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(0, 120), radii=st.lists(st.floats(1.0, 900.0), min_size=1,
                                                        max_size=4), states=st.integers(1, 3))
def test_live_pairs_are_the_pairs_of_the_tree_at_every_radius(seed, n, radii, states):
    """One search per fleet state, at the largest radius asked for the state before."""
    from scipy.spatial import cKDTree

    from desim.fleet import Fleet

    rng = np.random.default_rng(seed)
    f = Fleet(capacity=4)
    for _ in range(n):
        f.spawn(0.0, pos=rng.uniform(0.0, 1000.0, 3))
    if n > 2:
        f.remove(int(f.live()[1]))
    for k in range(states):
        f.pos[:] += rng.normal(0.0, 20.0, f.pos.shape)
        f.t_tick = float(k + 1)
        for r in radii:
            slots, pairs = f.live_pairs(r)
            want = cKDTree(f.pos[slots]).query_pairs(r, output_type="ndarray")
            assert sorted(map(tuple, pairs.tolist())) == sorted(map(tuple, want.tolist()))
            # a pair exactly at a radius searched is in or out as for the tree
            if pairs.size:
                a, b = f.pos[slots[pairs[0, 0]]], f.pos[slots[pairs[0, 1]]]
                e = a - b
                edge = float(np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]))
                got = set(map(tuple, f.live_pairs(edge)[1].tolist()))
                assert got == set(map(tuple, cKDTree(f.pos[slots]).query_pairs(
                    edge, output_type="ndarray").tolist()))
        if k and n:
            assert f._pairs[1] >= max(radii)  # searched once, at the largest radius


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(2, 60), m=st.integers(0, 300))
def test_both_ways_sorted_is_the_lexsort_of_both_directions(seed, n, m):
    from desim.sensing import _both_ways_sorted

    rng = np.random.default_rng(seed)
    a = rng.integers(0, n, m)
    b = rng.integers(0, n, m)
    keep = a != b
    pairs = np.unique(np.sort(np.stack([a[keep], b[keep]], 1), axis=1), axis=0)
    pairs = pairs[rng.permutation(len(pairs))]  # the tree's order is no particular one
    i = np.concatenate([pairs[:, 0], pairs[:, 1]])
    j = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.lexsort((j, i))
    for fn in (_both_ways_sorted, py(_both_ways_sorted)):
        gi, gj = np.empty(i.size, np.int64), np.empty(i.size, np.int64)
        fn(pairs.astype(np.int64).reshape(-1, 2), n, gi, gj)
        assert gi.tolist() == i[order].tolist()
        assert gj.tolist() == j[order].tolist()


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(0, 50), m=st.integers(0, 50))
def test_absent_keys_are_those_not_in_the_sorted_set(seed, n, m):
    from desim.metrics import _absent

    rng = np.random.default_rng(seed)
    keys = rng.integers(0, 80, n)
    known = np.unique(rng.integers(0, 80, m))
    assert _absent(keys, known).tolist() == (~np.isin(keys, known)).tolist()


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(0, 64), planar=st.booleans(), mixed=st.booleans())
def test_dense_sensing_is_the_sensing_by_the_tree(seed, n, planar, mixed):
    """A small fleet's sensed pairs from one pass equal those of the k-d tree path."""
    from desim.sensing import _dense_sensed, directed_pairs, sense

    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, 1000.0, (n, 3))
    if planar:
        pos[:, 2] = 0.0
    vel = rng.normal(0.0, 20.0, (n, 3))
    ranges = rng.uniform(50.0, 300.0, n) if mixed else np.full(n, 200.0)
    i, j = directed_pairs(pos, ranges)
    got = sense(pos, vel, ranges)
    assert got.i.tolist() == i.tolist() and got.j.tolist() == j.tolist()
    assert got.dp.tolist() == (pos[j] - pos[i]).tolist()
    assert got.vj.tolist() == vel[j].tolist()
    k, di, dj, ddp, dvj = py(_dense_sensed)(pos, vel, ranges)
    if mixed and n > 1 and np.ptp(ranges) > 0:
        assert k == -1
    else:
        assert di[:k].tolist() == i.tolist() and dj[:k].tolist() == j.tolist()
        assert ddp[:k].tolist() == (pos[j] - pos[i]).tolist()
        assert dvj[:k].tolist() == vel[j].tolist()


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n=st.integers(1, 40), level=st.booleans(), horizontal=st.booleans(),
       r=st.floats(0.0, 300.0))
def test_at_destination_is_the_array_test(seed, n, level, horizontal, r):
    """The compiled pass for level gaps and the array code (``sq_norms``) agree."""
    from desim.fleet import Fleet

    rng = np.random.default_rng(seed)
    f = Fleet(capacity=4)
    for _ in range(n):
        dest = rng.uniform(0.0, 500.0, 3)
        f.spawn(0.0, pos=dest + rng.normal(0.0, 150.0, 3), dest=dest)
    if level:
        f.pos[:, 2] = f.dest[:, 2]
    f.dest[rng.random(f.capacity) < 0.1] = np.nan
    slots = f.live()
    gap = f.pos[slots] - f.dest[slots]
    if horizontal:
        gap[:, 2] = 0.0
    want = slots[(gap[:, 0] ** 2 + gap[:, 1] ** 2) + gap[:, 2] ** 2 <= np.float64(r) ** 2]
    assert f.at_destination(r, horizontal=horizontal).tolist() == want.tolist()
    assert f.at_destination(np.full(f.capacity, r), horizontal=horizontal).tolist() == \
        want.tolist()


def _boundary_range():
    """A range r whose square is the coordinate-order sum of (0.72, 0.23, 0.95)'s
    squares, 1.4737999999999998, one ulp below the sum einsum takes for five rows or
    more ((x^2 + z^2) + y^2 = 1.4738): a vector exactly at the boundary."""
    d2 = (0.72 * 0.72 + 0.23 * 0.23) + 0.95 * 0.95
    r = float(np.sqrt(d2))
    for _ in range(8):  # the float whose square is d2 (exists for this value)
        if r * r == d2:
            return r, d2
        r = float(np.nextafter(r, np.inf if r * r < d2 else -np.inf))
    raise AssertionError("no float range squares to the boundary")


def test_sensing_and_arrival_use_the_one_sum_at_the_boundary():
    """3-D vectors exactly at the range: the heterogeneous-range sensing filter and the
    arrival test add the squares in coordinate order, as the KD-tree and the compiled
    passes do, whatever the number of rows (einsum's order changes at five)."""
    from desim.fleet import Fleet
    from desim.sensing import directed_pairs

    r, d2 = _boundary_range()
    offset = np.array([0.72, 0.23, 0.95])
    assert (offset[0] ** 2 + offset[1] ** 2) + offset[2] ** 2 == d2 == r * r
    # an observer at the origin with a neighbour exactly at its range r, and five more
    # pairs well inside the others' range of 2 (so the filter takes more than five
    # rows, and the ranges differ: the filtered path)
    base = np.arange(6)[:, None] * np.array([100.0, 0.0, 0.0])
    pos = np.concatenate([base, base + offset])
    ranges = np.full(12, 2.0)
    ranges[0] = r
    i, j = directed_pairs(pos, ranges)
    assert set(zip(i.tolist(), j.tolist(), strict=True)) >= {(k, k + 6) for k in range(6)}
    f = Fleet(capacity=8)
    for k in range(6):  # the first exactly at r from its destination, the others inside
        f.spawn(0.0, pos=base[k] + offset * (1.0 if k == 0 else 0.5), dest=base[k])
    assert f.at_destination(r).tolist() == f.live().tolist()


@settings(max_examples=60, deadline=None)
@given(seed=seeds, n=st.integers(2, 40), m=st.integers(1, 80), kept=st.floats(0.0, 1.0))
def test_near_miss_entries_kernel_is_the_array_code(seed, n, m, kept):
    """Pair keys sorted, and the pairs new since the last tick in the order of their keys."""
    from desim.metrics import _absent, _entries, pair_keys

    rng = np.random.default_rng(seed)
    every = np.array([(a, b) for a in range(n) for b in range(a + 1, n)], dtype=np.int64)
    pairs = every[rng.permutation(len(every))[:m]]
    ids = rng.permutation(np.arange(1, 10 * n))[:n].astype(np.int64)
    a, b = ids[pairs[:, 0]], ids[pairs[:, 1]]
    keys = pair_keys(np.minimum(a, b), np.maximum(a, b))
    inside = np.sort(np.concatenate([keys[rng.random(keys.size) < kept],
                                     pair_keys(np.array([10 * n]), np.array([10 * n + 1]))]))
    new = _absent(keys, inside)
    for fn in (_entries, py(_entries)):
        got_keys, order = np.empty(keys.size, np.int64), np.empty(keys.size, np.int64)
        k = fn(pairs, ids, inside, got_keys, order)
        assert got_keys.tolist() == np.sort(keys).tolist()
        assert order[:k].tolist() == np.flatnonzero(new)[np.argsort(keys[new])].tolist()


@settings(max_examples=200, deadline=None)
@given(seed=seeds, n=st.integers(2, 64), planar=st.booleans(), lattice=st.booleans(),
       gone=st.floats(0.0, 0.5))
def test_the_closest_pair_pass_names_the_trees_pair(seed, n, planar, lattice, gone):
    """MinSeparation's compiled pass gives the k-d tree's distance and pair, or says
    the tree must choose (ties, UAVs at one point), on random and lattice fleets
    (where ties are many) with some slots not flying."""
    from scipy.spatial import cKDTree

    from desim.metrics import _closest

    rng = np.random.default_rng(seed)
    pos = (rng.integers(0, 4, (n, 3)).astype(float) * 50.0 if lattice
           else rng.uniform(-1000.0, 1000.0, (n, 3)))
    if planar:
        pos[:, 2] = 0.0
    slots = np.flatnonzero(rng.random(n) >= gone).astype(np.int64)
    if slots.size < 2:
        return
    dist, i, k, unique = py(_closest)(pos, slots)
    assert (dist, i, k, unique) == _closest(pos, slots)
    d, j = cKDTree(pos[slots]).query(pos[slots], k=2)
    row = int(np.argmin(d[:, 1]))
    assert dist == d[row, 1]  # the least distance, always
    if unique:
        assert (i, k) == (row, j[row, 1])
    else:  # a tie at the nearest, or two UAVs at one point
        near = np.sqrt(((pos[slots][:, None] - pos[slots][None]) ** 2).sum(axis=2))
        np.fill_diagonal(near, np.inf)
        assert dist == 0.0 or (near[i] == dist).sum() > 1


def test_min_separation_small_and_large_fleets_agree():
    """The same fleet watched through the compiled pass (64 UAVs) and through the
    tree (the same UAVs with far-away ones added beyond 64): the same record."""
    from types import SimpleNamespace

    from desim.metrics import MinSeparation

    rng = np.random.default_rng(7)
    small, large = Fleet(capacity=64), Fleet(capacity=96)
    for _ in range(64):
        p = rng.uniform(0.0, 5000.0, 3)
        small.spawn(0.0, pos=p, dest=p)
        large.spawn(0.0, pos=p, dest=p)
    for k in range(20):  # far from everyone and from each other
        p = np.array([1e7 * (k + 1), 0.0, 0.0])
        large.spawn(0.0, pos=p, dest=p)
    a, b = MinSeparation(), MinSeparation()
    for t in range(5):
        small.pos[:64] += rng.normal(0.0, 30.0, (64, 3))
        large.pos[:64] = small.pos[:64]
        small.t_tick = large.t_tick = float(t)  # a new tick: the tree is built again
        a(SimpleNamespace(fleet=small), float(t))
        b(SimpleNamespace(fleet=large), float(t))
    assert (a.distance, a.t, a.pair) == (b.distance, b.t, b.pair)
