"""Earliest interception of a constant-velocity target, Algorithm 5.1, against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from desim.agents.strike import intercept_point, region_exit, roundabout_eta

REGION = (0.0, 0.0, 2000.0, 2000.0)
inside = st.floats(min_value=1.0, max_value=1999.0)
angle = st.floats(min_value=-np.pi, max_value=np.pi, allow_nan=False)


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def brute_force(g, psi, v, rmin, i0, vel, region, samples=20001):
    """Earliest sampled time at which the UAV can be where the target is.

    A point dead ahead counts with one loop (tracks along the heading line,
    where flying straight meets the target, are tested on their own).
    """
    if np.array_equal(g, i0):
        return 0.0, 0.0
    t_exit = region_exit(i0, vel, region)
    times = np.linspace(0.0, t_exit, samples)
    eta = roundabout_eta(g, psi, v, rmin, i0 + times[:, None] * vel, loop_ahead=True)
    ok = eta <= times
    return (float(times[np.argmax(ok)]), times[1] - times[0]) if ok.any() else (None, 0.0)


@settings(max_examples=200, deadline=None)
@given(inside, inside, angle, st.floats(min_value=10.0, max_value=30.0),
       st.floats(min_value=20.0, max_value=150.0), inside, inside, angle,
       st.floats(min_value=0.5, max_value=8.0))
def test_agrees_with_a_brute_force_time_search(gx, gy, psi, v, rmin, tx, ty, course, vt):
    g, i0 = np.array([gx, gy]), np.array([tx, ty])
    vel = vt * np.array([np.cos(course), np.sin(course)])
    h = np.array([np.cos(psi), np.sin(psi)])
    assume(abs(cross(h, i0 - g)) > 1e-6 or abs(cross(h, vel)) > 1e-6)
    hit = intercept_point(g, psi, v, rmin, i0, vel, REGION, tol=0.01)
    best, step = brute_force(g, psi, v, rmin, i0, vel, REGION)
    if best is None:
        assert hit is None
        return
    assert hit is not None
    assert abs(hit.time - best) <= step + 0.01 / vt + 1e-9
    np.testing.assert_allclose(hit.point, i0 + hit.time * vel)
    # The UAV is not later than the target, and only just earlier.
    assert hit.time - 0.05 <= hit.eta <= hit.time


@pytest.mark.parametrize(
    ("start", "velocity", "expected"),
    [
        ((500.0, 0.0), (5.0, 0.0), 500.0 / 15.0),     # chase: target ahead, running away
        ((500.0, 0.0), (-5.0, 0.0), 500.0 / 25.0),    # head-on
        ((-100.0, 0.0), (30.0, 0.0), 100.0 / 10.0),   # overtaken from behind
    ],
)
def test_tracks_along_the_heading_line_meet_in_closed_form(start, velocity, expected):
    region = (-1e3, -1e3, 2e3, 1e3)
    hit = intercept_point([0, 0], 0.0, 20.0, 50.0, start, velocity, region, tol=1e-6)
    assert hit.time == pytest.approx(expected)
    np.testing.assert_allclose(hit.point, [20.0 * expected, 0.0], atol=1e-9)
    assert hit.eta == pytest.approx(hit.time)


def test_passing_through_the_uav_from_behind_is_no_straight_meeting():
    # A slower target passes the UAV's start after 1 s; the UAV left it at once.
    hit = intercept_point([2, 1], 0.0, 10.0, 20.0, [1, 1], [1, 0], REGION, tol=1e-3)
    assert hit.time > 2 * np.pi * 20.0 / 10.0 / 2


def test_target_leaving_before_the_uav_arrives_gives_none():
    # The target is 50 s from the edge; the UAV needs well over 100 s to get there.
    assert intercept_point([0, 0], 0.0, 10.0, 50.0, [1900, 1000], [2, 0], REGION) is None


def test_target_outside_the_region_gives_none():
    assert intercept_point([0, 0], 0.0, 10.0, 50.0, [2100, 100], [-1, 0], REGION) is None


def test_still_target_is_intercepted_where_it_stands():
    hit = intercept_point([100, 100], 0.3, 10.0, 50.0, [900, 400], [0, 0], REGION)
    eta = float(roundabout_eta([100, 100], 0.3, 10.0, 50.0, [900, 400]))
    np.testing.assert_array_equal(hit.point, [900, 400])
    assert hit.time == eta == hit.eta
    assert hit.exit_time == np.inf


def test_uav_already_on_the_target():
    hit = intercept_point([500, 500], 0.0, 10.0, 50.0, [500, 500], [3, 0], REGION)
    assert hit.time == 0.0


@pytest.mark.parametrize(
    ("pos", "vel", "expected"),
    [
        ((1000, 1000), (10, 0), 100.0),
        ((1000, 1000), (-10, 5), 100.0),
        ((1000, 1900), (3, 4), 25.0),
        ((1000, 1000), (0, 0), np.inf),
        ((2500, 1000), (-1, 0), 0.0),
        ((2000, 1000), (1, 0), 0.0),
    ],
)
def test_region_exit(pos, vel, expected):
    assert region_exit(pos, vel, REGION) == pytest.approx(expected)


def test_region_must_be_ordered():
    with pytest.raises(ValueError, match="x_min"):
        region_exit((0, 0), (1, 0), (10, 0, 0, 10))
