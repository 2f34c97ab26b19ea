"""Dubins homing with free terminal heading (Algorithm 2.2, Step 5 of 2.4.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.behaviours.homing import Homing, dubins_heading_change
from desim.world import World


def _fly_home(dest_xy, heading=0.0, V=20.0, w=0.1, dt=1.0, seconds=400.0):
    w_ = World(dt=dt)
    w_.spawn(id=1, pos=[0.0, 0.0, 0.0], heading=heading, speed=V, turn_rate_max=w,
             sensor_range=1.0, dest=[*dest_xy, 0.0])
    w_.add_behaviour(Homing())
    best = [math.inf, None]

    def hook(world, t):
        d = float(np.linalg.norm(world.fleet.pos[0, :2] - np.asarray(dest_xy)))
        if d < best[0]:
            best[0], best[1] = d, t

    w_.add_hook(hook)
    w_.run(seconds)
    return best


def test_dead_ahead_goes_straight():
    d, t = _fly_home((1000.0, 0.0))
    assert d == pytest.approx(0.0, abs=1e-9)
    assert t == pytest.approx(50.0)


@pytest.mark.parametrize("dest", [(0.0, 1000.0), (-800.0, 300.0), (-500.0, -500.0),
                                  (300.0, -900.0)])
def test_reaches_destinations_all_around(dest):
    d, _ = _fly_home(dest)
    assert d < 20.0  # within one step of travel


@pytest.mark.parametrize("dest", [(0.0, 150.0), (50.0, -120.0), (-30.0, 60.0)])
def test_reaches_a_destination_inside_the_turn_circle(dest):
    """Rmin = V/w = 200 m; these points lie strictly inside C+ (Fig. 2.5(b))."""
    V, w = 20.0, 0.1
    r_min = V / w
    side = 1.0 if dest[1] > 0 else -1.0
    assert math.hypot(dest[0], dest[1] - side * r_min) < r_min
    d, _ = _fly_home(dest, V=V, w=w)
    assert d < V * 1.0


def test_left_turn_when_destination_is_left():
    dpsi = dubins_heading_change(
        np.array([[0.0, 0.0]]), np.array([0.0]), np.array([[0.0, 5000.0]]),
        np.array([200.0]), np.array([0.1]), 1.0,
    )
    assert dpsi[0] == pytest.approx(0.1)


def test_turns_away_when_inside_c_plus():
    # destination 100 m to the left: inside C+ (radius 200 m) -> turn right along C-
    dpsi = dubins_heading_change(
        np.array([[0.0, 0.0]]), np.array([0.0]), np.array([[0.0, 100.0]]),
        np.array([200.0]), np.array([0.1]), 1.0,
    )
    assert dpsi[0] == pytest.approx(-0.1)


@settings(max_examples=60, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-2000, 2000), st.floats(-2000, 2000))
def test_heading_change_within_turn_limit(h, x, y):
    dpsi = dubins_heading_change(
        np.array([[0.0, 0.0]]), np.array([h]), np.array([[x, y]]),
        np.array([200.0]), np.array([0.1]), 1.0,
    )
    assert abs(dpsi[0]) <= 0.1 + 1e-12


def test_homing_inactive_without_destination():
    w = World(dt=1.0)
    w.spawn(id=1, pos=[0.0, 0.0, 0.0], heading=0.0, speed=10.0, turn_rate_max=0.1)
    _, active = Homing().command(_ctx(w), np.array([0]))
    assert not active.any()


def _ctx(w):
    w.start()
    w.env.run(until=1e-9)
    return w.ctx
