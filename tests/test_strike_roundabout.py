"""Roundabout path, Eqs. (4.11)-(4.15): closed forms, continuity and growth in R."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from desim.agents.strike import roundabout_eta, roundabout_path, roundabout_pose

coord = st.floats(min_value=-2000.0, max_value=2000.0, allow_nan=False)
angle = st.floats(min_value=-np.pi, max_value=np.pi, allow_nan=False)
radius = st.floats(min_value=1.0, max_value=500.0)
speed = st.floats(min_value=1.0, max_value=50.0)


def lateral(p, psi, t):
    """Target's offset to the left of the heading line, m."""
    return -np.sin(psi) * (t[0] - p[0]) + np.cos(psi) * (t[1] - p[1])


def off_line(p, psi, t):
    """Clearly off the heading line (well beyond the dead-ahead tolerance)."""
    return abs(lateral(p, psi, t)) > 1e-6 * (1.0 + np.hypot(*(t - p)))


@pytest.mark.parametrize("R", [1.0, 50.0, 400.0])
@pytest.mark.parametrize("psi", [0.0, 0.7, -2.5, np.pi])
def test_dead_ahead_is_the_straight_line_time(R, psi):
    p = np.array([100.0, -30.0])
    t = p + 750.0 * np.array([np.cos(psi), np.sin(psi)])
    assert float(roundabout_eta(p, psi, 15.0, R, t)) == pytest.approx(50.0, rel=1e-12)


@pytest.mark.parametrize("R", [1.0, 50.0, 400.0])
def test_target_abeam_on_the_right(R):
    # Heading +x, target at (0, -D): CCW circle centred (0, R), Eq. (4.11).
    D = 300.0
    path = roundabout_path([0.0, 0.0], 0.0, R, [0.0, -D])
    theta1 = np.arccos(R / (R + D))
    assert int(path.turn) == 1
    np.testing.assert_allclose(path.center, [0.0, R])
    assert float(path.arc) == pytest.approx(2 * np.pi - theta1)
    assert float(path.straight) == pytest.approx(R * np.tan(theta1))


@pytest.mark.parametrize("R", [1.0, 50.0, 400.0])
def test_target_abeam_on_the_left_mirrors(R):
    right = roundabout_path([0.0, 0.0], 0.0, R, [0.0, -300.0])
    left = roundabout_path([0.0, 0.0], 0.0, R, [0.0, 300.0])
    assert int(left.turn) == -1
    np.testing.assert_allclose(left.center, [0.0, -R])             # Eq. (4.12)
    assert float(left.length) == pytest.approx(float(right.length))


@pytest.mark.parametrize("R", [1.0, 50.0, 400.0])
def test_target_dead_astern(R):
    D = 500.0
    path = roundabout_path([0.0, 0.0], 0.0, R, [-D, 0.0])
    assert float(path.length) == pytest.approx(R * (np.pi + 2 * np.arctan(R / D)) + D)


def printed_arc(p, psi, R, t, case):
    """Eqs. (4.13)-(4.15) as printed, in the frame where angles run the other way."""
    path = roundabout_path(p, psi, R, t)
    pm, tm, psim = p * [1, -1], t * [1, -1], -psi
    c = path.center * [1, -1]
    th1 = np.arccos(R / np.hypot(*(tm - c)))
    th2 = np.pi / 2 - psim
    th3 = np.arctan2(tm[1] - c[1], tm[0] - c[0])
    del pm
    if case == 1:
        return 2 * np.pi - (th1 - (np.pi - (th2 + th3)))           # Eq. (4.14)
    return 2 * np.pi - (th1 - (th2 + th3))                         # Eq. (4.15)


@settings(max_examples=300, deadline=None)
@given(coord, coord, angle, radius, coord, coord)
def test_arc_agrees_with_the_printed_equations(x, y, psi, R, tx, ty):
    p, t = np.array([x, y]), np.array([tx, ty])
    assume(off_line(p, psi, t))
    path = roundabout_path(p, psi, R, t)
    printed = np.mod(printed_arc(p, psi, R, t, int(path.turn)), 2 * np.pi)
    diff = abs(printed - float(path.arc))
    assert min(diff, 2 * np.pi - diff) < 1e-7


@settings(max_examples=300, deadline=None)
@given(coord, coord, angle, radius, coord, coord)
def test_path_ends_at_the_target_heading_at_it(x, y, psi, R, tx, ty):
    p, t = np.array([x, y]), np.array([tx, ty])
    path = roundabout_path(p, psi, R, t)
    end = roundabout_pose(p, psi, R, t, float(path.length))
    np.testing.assert_allclose(end.position, t, atol=1e-6 * (1 + np.abs(t).max()))
    assert np.hypot(*(path.tangent_point - path.center)) == pytest.approx(R)
    if float(path.straight) > 1e-6:
        to_target = (t - path.tangent_point) / float(path.straight)
        np.testing.assert_allclose(to_target, [np.cos(path.exit_heading),
                                               np.sin(path.exit_heading)], atol=1e-6)
    if off_line(p, psi, t):
        assert np.pi - 1e-9 <= float(path.arc) <= 2 * np.pi


@settings(max_examples=300, deadline=None)
@given(coord, coord, angle, radius, coord, coord)
def test_the_path_turns_away_from_the_target(x, y, psi, R, tx, ty):
    # A short distance in, the UAV has turned away: the target's lateral offset grew.
    p, t = np.array([x, y]), np.array([tx, ty])
    b = lateral(p, psi, t)
    assume(off_line(p, psi, t))
    start = roundabout_pose(p, psi, R, t, 1e-3 * R)
    turned = np.mod(start.heading - psi + np.pi, 2 * np.pi) - np.pi
    assert np.sign(turned) == -np.sign(b)


@settings(max_examples=300, deadline=None)
@given(coord, coord, angle, speed, radius, coord, coord)
def test_eta_is_continuous_and_increasing_in_the_radius(x, y, psi, v, R, tx, ty):
    p, t = np.array([x, y]), np.array([tx, ty])
    assume(off_line(p, psi, t))
    radii = np.linspace(R, 3.0 * R, 401)
    eta = roundabout_eta(p, psi, v, radii, t)
    step = np.diff(eta)
    assert np.all(step > 0.0)
    # d(length)/dR never exceeds 2 pi + 1 here, so no step may jump.
    assert np.all(step <= (2 * np.pi + 1.0) * (radii[1] - radii[0]) / v * (1 + 1e-9))


def test_broadcasts_like_a_loop_of_scalars():
    rng = np.random.default_rng(0)
    p = rng.uniform(-500, 500, (7, 2))
    psi = rng.uniform(-np.pi, np.pi, 7)
    t = rng.uniform(-500, 500, (5, 1, 2))
    eta = roundabout_eta(p, psi, 12.0, 40.0, t)
    assert eta.shape == (5, 7)
    for i in range(5):
        for j in range(7):
            one = roundabout_eta(p[j], psi[j], 12.0, 40.0, t[i, 0])
            assert eta[i, j] == pytest.approx(float(one))


def test_at_the_target_and_bad_input():
    assert float(roundabout_eta([3.0, 4.0], 1.0, 10.0, 50.0, [3.0, 4.0])) == 0.0
    with pytest.raises(ValueError, match="radius"):
        roundabout_eta([0.0, 0.0], 0.0, 10.0, 0.0, [1.0, 0.0])
    with pytest.raises(ValueError, match="speed"):
        roundabout_eta([0.0, 0.0], 0.0, 0.0, 10.0, [1.0, 0.0])
