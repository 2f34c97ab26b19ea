"""Link geometry: unit-disk pairs, the convexity of the invariance prediction, exact times."""

import math

import numpy as np
import pytest
import simpy
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.network.links import link_key, split_key, stays_in_range, unit_disk_pairs, within
from desim.network.timing import LATE, URGENT, call_at, exact_delay

coord = st.floats(-1e3, 1e3, allow_nan=False)
vec3 = st.tuples(coord, coord, coord)


def brute_pairs(pos, r):
    n = len(pos)
    return [
        [i, j] for i in range(n) for j in range(i + 1, n)
        if np.sum((pos[i] - pos[j]) ** 2) <= r * r
    ]


@settings(max_examples=60, deadline=None)
@given(
    pts=st.lists(st.tuples(st.floats(0, 10), st.floats(0, 10)), min_size=0, max_size=40),
    r=st.floats(0.1, 5),
)
def test_unit_disk_pairs_match_brute_force(pts, r):
    pos = np.array(pts, dtype=float).reshape(-1, 2)
    assert unit_disk_pairs(pos, r).tolist() == brute_pairs(pos, r)


def test_unit_disk_pairs_include_the_boundary():
    pos = np.array([[0.0, 0.0], [3.0, 4.0]])
    assert unit_disk_pairs(pos, 5.0).tolist() == [[0, 1]]
    assert unit_disk_pairs(pos, math.nextafter(5.0, 0.0)).tolist() == []


@settings(max_examples=200, deadline=None)
@given(dp=vec3, dv=st.tuples(*[st.floats(-50, 50)] * 3), T=st.floats(0, 100))
def test_squared_distance_is_convex_so_end_points_bound_it(dp, dv, T):
    """f(s) = |dp + dv s|^2 never exceeds max(f(0), f(T)) on [0, T]."""
    dp, dv = np.array(dp), np.array(dv)
    s = np.linspace(0.0, T, 201)
    f = np.sum((dp + dv * s[:, None]) ** 2, axis=1)
    ends = max(f[0], f[-1])
    assert np.all(f <= ends * (1 + 1e-9) + 1e-9)
    # closed form f(s) = |dp|^2 + 2 s dp.dv + s^2 |dv|^2, whose f'' = 2 |dv|^2 >= 0
    quad = dp @ dp + 2 * s * (dp @ dv) + s**2 * (dv @ dv)
    scale = dp @ dp + 2 * T * np.abs(dp) @ np.abs(dv) + T**2 * (dv @ dv) + 1
    assert np.allclose(f, quad, rtol=0, atol=1e-9 * scale)


@settings(max_examples=200, deadline=None)
@given(dp=vec3, dv=st.tuples(*[st.floats(-50, 50)] * 3), T=st.floats(0, 100),
       r=st.floats(1, 2e3))
def test_stays_in_range_equals_dense_check(dp, dv, T, r):
    dp, dv = np.array(dp), np.array(dv)
    s = np.linspace(0.0, T, 401)
    f = np.sum((dp + dv * s[:, None]) ** 2, axis=1)
    got = bool(stays_in_range(dp, dv, r, T))
    if abs(np.max(f) - r * r) > 1e-6 * r * r:  # away from the boundary
        assert got == bool(np.all(f <= r * r))


def test_stays_in_range_vectorises():
    dp = np.array([[1.0, 0, 0], [1.0, 0, 0], [3.0, 0, 0]])
    dv = np.array([[0.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0]])
    assert stays_in_range(dp, dv, 2.0, 5.0).tolist() == [True, False, False]
    assert stays_in_range(dp, dv, 2.0, 0.0).tolist() == [True, True, False]


def test_within_is_inclusive():
    assert within(4.0, 2.0)
    assert not within(math.nextafter(4.0, 5.0), 2.0)


@given(a=st.integers(0, 2**31 - 1), b=st.integers(0, 2**31 - 1))
def test_link_key_is_symmetric_and_invertible(a, b):
    k = link_key(a, b)
    assert k == link_key(b, a)
    assert isinstance(k, int)
    lo, hi = split_key(np.array([k]))
    assert (int(lo[0]), int(hi[0])) == (min(a, b), max(a, b))
    assert link_key(np.array([a]), np.array([b]))[0] == k


@settings(max_examples=300)
@given(now=st.floats(0, 1e6), d=st.floats(0, 1e4), h=st.integers(0, 20))
def test_exact_delay_lands_on_the_target(now, d, h):
    t = now + h * d
    assert now + exact_delay(now, t) == t
    assert exact_delay(now, t) >= 0


def test_exact_delay_rejects_the_past():
    with pytest.raises(ValueError, match="before now"):
        exact_delay(1.0, 0.5)


def test_late_events_follow_ordinary_ones_and_urgent_precede_them():
    env = simpy.Environment()
    order = []
    call_at(env, 1.0, lambda _e: order.append("late"), priority=LATE)
    call_at(env, 1.0, lambda _e: order.append("normal"))
    call_at(env, 1.0, lambda _e: order.append("urgent"), priority=URGENT)

    def chain():
        yield env.timeout(1.0)
        order.append("process")
        yield env.timeout(0)
        order.append("process again")

    env.process(chain())
    env.run()
    assert order == ["urgent", "normal", "process", "process again", "late"]
    assert env.now == 1.0


def test_dense_and_tree_unit_disk_pairs_agree():
    from desim.network import links

    rng = np.random.default_rng(11)
    pos = rng.uniform(0, 1000, size=(60, 2))
    dense = links.unit_disk_pairs(pos, 200.0)
    old, links._DENSE_MAX = links._DENSE_MAX, 0
    try:
        tree = links.unit_disk_pairs(pos, 200.0)
    finally:
        links._DENSE_MAX = old
    np.testing.assert_array_equal(dense, tree)


def _all_pairs_within(pos, r):
    """Every pair's squared distance as the array paths sum it, then the predicate."""
    i, j = np.triu_indices(len(pos), k=1)
    d = pos[i] - pos[j]
    keep = within(np.einsum("ij,ij->i", d, d), r)
    return np.stack([i[keep], j[keep]], axis=1)


def _by_tree(pos, r):
    from unittest import mock

    from desim.network import links

    with mock.patch.object(links, "cell_pairs", return_value=None):
        return links.unit_disk_pairs(pos, r)


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(65, 260),
       layout=st.sampled_from(["uniform", "clustered", "lattice", "3-d", "far", "column"]),
       r=st.floats(1.0, 300.0))
def test_the_grid_of_cells_gives_the_pairs_of_every_pair(seed, n, layout, r):
    """Beyond the dense size the pairs come from a grid of cells: the same pairs, in
    the same order, as the predicate over all pairs and as the KD-tree, boundary
    included (a lattice of spacing r puts its neighbours exactly at r)."""
    from desim.network.links import cell_pairs

    rng = np.random.default_rng(seed)
    if layout == "lattice":
        k = np.arange(n)
        pos = np.stack([r * (k % 13), r * (k // 13), np.zeros(n)], axis=1)
    elif layout == "column":  # stacked: one horizontal cell, many heights
        pos = np.stack([rng.uniform(0.0, r / 2, n), rng.uniform(0.0, r / 2, n),
                        np.sort(rng.uniform(0.0, 0.8 * r * n / 4, n))], axis=1)
    elif layout == "clustered":
        pos = rng.normal(0.0, r, (n, 3)) + rng.choice([0.0, 5 * r], (n, 1))
        pos[:, 2] = 0.0
        pos[: n // 4] = pos[0]  # coincident UAVs
    else:
        pos = rng.uniform(-2000.0, 2000.0, (n, 3))
        if layout != "3-d":
            pos[:, 2] = 0.0
        if layout == "far":  # far from the origin, within the grid's reach (1e5 cells)
            pos[:, :2] += 5e4 * r
    want = _all_pairs_within(pos, r)
    got = unit_disk_pairs(pos, r)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(_by_tree(pos, r), want)
    cand = cell_pairs(pos, r)
    assert cand is not None and (cand[:, 0] < cand[:, 1]).all()
    assert len(np.unique(cand, axis=0)) == len(cand)  # each pair once


def test_coordinates_the_cells_cannot_hold_go_to_the_tree():
    from desim.network.links import cell_pairs

    rng = np.random.default_rng(3)
    pos = rng.uniform(0.0, 500.0, (80, 3))
    far = pos.copy()
    far[0, 0] = 1e9  # 1e7 cells of 100 m from the origin
    assert cell_pairs(far, 100.0) is None
    np.testing.assert_array_equal(unit_disk_pairs(far, 100.0), _all_pairs_within(far, 100.0))
    bad = pos.copy()
    bad[5, 1] = np.nan
    assert cell_pairs(bad, 100.0) is None
    with pytest.raises(ValueError, match="finite"):  # the KD-tree's own refusal, as before
        unit_disk_pairs(bad, 100.0)


def test_a_tall_column_is_binned_in_space():
    """UAVs stacked over one horizontal cell are binned in cubes: their candidates
    are those of the neighbouring heights, not every pair."""
    from desim.network.links import cell_pairs

    n = 400
    pos = np.stack([np.full(n, 5.0), np.full(n, 7.0), 60.0 * np.arange(n)], axis=1)
    cand = cell_pairs(pos, 100.0)
    assert len(cand) <= 3 * n  # not n (n - 1) / 2 = 79,800
    np.testing.assert_array_equal(unit_disk_pairs(pos, 100.0), _all_pairs_within(pos, 100.0))
