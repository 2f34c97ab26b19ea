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
