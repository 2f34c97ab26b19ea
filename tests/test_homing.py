"""Dubins homing with free terminal heading (Algorithm 2.2, Step 5 of 2.4.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.agents.behaviours.homing import Homing, dubins_heading_change
from desim.agents.vehicles import Kinematic2D, Kinematic3D
from desim.world import World


def _fly_home(dest_xy, heading=0.0, V=20.0, w=0.1, dt=1.0, seconds=400.0):
    w_ = World(dt=dt, model=Kinematic2D())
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
    w = World(dt=1.0, model=Kinematic2D())
    w.spawn(id=1, pos=[0.0, 0.0, 0.0], heading=0.0, speed=10.0, turn_rate_max=0.1)
    _, active = Homing().command(_ctx(w), np.array([0]))
    assert not active.any()


def _ctx(w):
    w.start()
    w.env.run(until=1e-9)
    return w.ctx


TEN_DEG = math.radians(10.0)


def _first_arrival(tol, planar, pos, vel_dir, dest, V=12.0, w=TEN_DEG, dt=0.1,
                   seconds=150.0, radius=5.0):
    """First time within ``radius`` of ``dest`` under homing alone (None: never)."""
    w_ = World(dt=dt, model=Kinematic2D() if planar else Kinematic3D())
    u = np.asarray(vel_dir, float) / np.linalg.norm(vel_dir)
    w_.spawn(id=1, pos=pos, vel=V * u, heading=math.atan2(u[1], u[0]), speed=V,
             turn_rate_max=w, sensor_range=1.0, dest=dest)
    w_.add_behaviour(Homing(planar=planar, tolerance=tol))
    hit = []

    def hook(world, t):
        if not hit and np.linalg.norm(world.fleet.pos[0] - np.asarray(dest)) <= radius:
            hit.append(t)

    w_.add_hook(hook)
    w_.run(seconds)
    return hit[0] if hit else None


def test_tolerance_removes_the_sliding_orbit_abeam():
    """A destination abeam at 2 Rmin lies on the boundary of C+: as printed, the law
    flips between C+ and C- every step and slides round the point; with the arrival
    radius as tolerance it follows C+ and arrives after the half circle."""
    r_min = 12.0 / math.radians(10.0)
    args = (True, [2 * r_min, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0])
    half_circle = math.pi * r_min / 12.0
    assert _first_arrival(5.0, *args) == pytest.approx(half_circle, abs=1.0)
    assert _first_arrival(0.0, *args) > 2.5 * half_circle


def test_tolerance_removes_the_sliding_orbit_in_space():
    """A state met in a Table 3.6 run: 12.6 m from the destination, climbing away. As
    printed, the 3-D law loops round the destination at about 2 Rmin for over 150 s."""
    args = (False, [-2.566, -396.288, 11.593], [7.3524, 7.5988, 5.6746], [-5.781, -399.958, 0.0])
    assert _first_arrival(0.0, *args) is None
    assert _first_arrival(5.0, *args) < 60.0


def test_homing_refuses_a_negative_tolerance():
    with pytest.raises(ValueError, match="tolerance"):
        Homing(tolerance=-1.0)
