"""Simultaneous strike (4.3): the bisection on the turn radius meets the coalition time."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.agents.strike import roundabout_eta, roundabout_path, strike_radius

coord = st.floats(min_value=-2000.0, max_value=2000.0, allow_nan=False)
angle = st.floats(min_value=-np.pi, max_value=np.pi, allow_nan=False)
radius = st.floats(min_value=5.0, max_value=300.0)
speed = st.floats(min_value=5.0, max_value=40.0)
extra = st.floats(min_value=0.0, max_value=3000.0)


@settings(max_examples=300, deadline=None)
@given(coord, coord, angle, speed, radius, coord, coord, extra)
def test_bisection_hits_the_coalition_time_within_a_tenth_of_a_second(
        x, y, psi, v, rmin, tx, ty, wait):
    p, t = np.array([x, y]), np.array([tx, ty])
    fastest = float(roundabout_eta(p, psi, v, rmin, t))
    path = roundabout_path(p, psi, rmin, t)
    if int(path.turn) == 0:
        # Dead ahead (or there already): lengthening starts with a full loop.
        fastest += 2.0 * np.pi * rmin / v
    tau = fastest + wait
    plan = strike_radius(p, psi, v, rmin, t, tau, tol=0.1)
    assert bool(plan.on_time)
    assert abs(float(plan.eta) - tau) <= 0.1
    assert float(plan.radius) >= rmin
    flown = roundabout_path(p, psi, plan.radius, t, loop_ahead=plan.loop).length / v
    assert float(flown) == pytest.approx(float(plan.eta))


def test_time_shorter_than_the_minimum_eta_flies_the_minimum_radius_late():
    p, t = np.array([0.0, 0.0]), np.array([0.0, -400.0])
    fastest = float(roundabout_eta(p, 0.0, 10.0, 50.0, t))
    plan = strike_radius(p, 0.0, 10.0, 50.0, t, fastest - 5.0)
    assert float(plan.radius) == 50.0
    assert not bool(plan.on_time)
    assert float(plan.error) == pytest.approx(5.0)


def test_dead_ahead_loops_once_or_takes_the_nearer_time():
    p, t = np.array([0.0, 0.0]), np.array([400.0, 0.0])
    straight, loop = 40.0, 40.0 + 2 * np.pi * 50.0 / 10.0
    on_line = strike_radius(p, 0.0, 10.0, 50.0, t, straight)
    assert bool(on_line.on_time) and not bool(on_line.loop)
    longer = strike_radius(p, 0.0, 10.0, 50.0, t, loop + 30.0)
    assert bool(longer.on_time) and bool(longer.loop)
    assert float(longer.radius) > 50.0
    just_early = strike_radius(p, 0.0, 10.0, 50.0, t, straight + 5.0)
    assert not bool(just_early.loop) and float(just_early.error) == pytest.approx(-5.0)
    just_late = strike_radius(p, 0.0, 10.0, 50.0, t, loop - 5.0)
    assert bool(just_late.loop) and float(just_late.error) == pytest.approx(5.0)


def test_vectorised_over_a_coalition():
    rng = np.random.default_rng(4)
    p = rng.uniform(-800, 800, (6, 2))
    psi = rng.uniform(-np.pi, np.pi, 6)
    v = rng.uniform(8, 18, 6)
    target = np.array([100.0, 50.0])
    eta = roundabout_eta(p, psi, v, 50.0, target)
    tau = float(eta.max())
    plan = strike_radius(p, psi, v, 50.0, target, tau)
    assert plan.radius.shape == (6,)
    assert np.all(plan.on_time)
    assert np.all(np.abs(plan.eta - tau) <= 0.01)
    # The last UAV to arrive keeps its minimum radius; the others widen theirs.
    slowest = int(np.argmax(eta))
    assert plan.radius[slowest] == 50.0
    assert np.all(np.delete(plan.radius, slowest) > 50.0)


def test_rejects_bad_input():
    with pytest.raises(ValueError, match="positive"):
        strike_radius([0, 0], 0.0, 10.0, 0.0, [100, 0], 50.0)
    with pytest.raises(ValueError, match="finite"):
        strike_radius([0, 0], 0.0, 10.0, 50.0, [100, 0], np.inf)
