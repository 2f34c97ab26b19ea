"""Kinematic vehicle models: Eq. (2.1) in the plane, the point mass in space."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.agents.vehicles import Kinematic2D, Kinematic3D
from desim.fleet import Fleet


def _fleet(heading=0.0, speed=10.0, rate=0.1, vel=None):
    f = Fleet()
    kw = {"vel": vel} if vel is not None else {}
    s = f.spawn(0.0, pos=[0.0, 0.0, 0.0], heading=heading, speed=speed, turn_rate_max=rate, **kw)
    return f, np.array([s])


def test_2d_straight_flight():
    f, s = _fleet(heading=math.pi / 3)
    m = Kinematic2D()
    for _ in range(10):
        m.step(f, s, np.zeros((1, 3)), 1.0)
    np.testing.assert_allclose(f.pos[0], [50.0, 50.0 * math.sqrt(3), 0.0], atol=1e-9)


def test_2d_turn_is_saturated_at_turn_rate_max():
    f, s = _fleet(rate=0.1)
    Kinematic2D().step(f, s, np.array([[0.0, 1e6, 0.0]]), 1.0)
    assert f.heading[0] == pytest.approx(0.1)


def test_2d_constant_turn_follows_the_circle():
    """Heading first, then position (Step 6 of 2.4.1): a polygon inscribed near the circle."""
    V, w, dt = 10.0, 0.05, 0.01
    f, s = _fleet(speed=V, rate=w)
    m = Kinematic2D()
    n = round(2 * math.pi / w / dt)
    for _ in range(n):
        h = f.heading[0]
        m.step(f, s, np.array([[-math.sin(h) * V * w, math.cos(h) * V * w, 0.0]]), dt)
    # full circle of radius V/w back to the start (to O(dt))
    assert np.linalg.norm(f.pos[0, :2]) < V * dt * 2
    centre = np.array([0.0, V / w])
    assert np.linalg.norm(f.pos[0, :2] - centre) == pytest.approx(V / w, rel=1e-3)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.lists(st.floats(-50, 50), min_size=3, max_size=3),
)
def test_3d_keeps_speed_and_respects_the_acceleration_limit(direction, accel):
    d = np.array(direction)
    if np.linalg.norm(d) < 1e-3:
        return
    V, w = 20.0, 0.2
    v0 = V * d / np.linalg.norm(d)
    f, s = _fleet(speed=V, rate=w, vel=v0)
    Kinematic3D().step(f, s, np.array([accel]), 0.5)
    v1 = f.vel[0]
    assert np.linalg.norm(v1) == pytest.approx(V, rel=1e-12)
    turned = math.acos(np.clip(np.dot(v0, v1) / V**2, -1, 1))
    assert turned <= w * 0.5 + 1e-9  # |a| <= V^2/Rmin = V w


def test_3d_planar_command_equals_2d_model():
    """In the horizontal plane the point mass turns exactly like Eq. (2.1)."""
    V, w = 15.0, 0.08
    f2, s2 = _fleet(speed=V, rate=w, heading=0.4)
    f3, s3 = _fleet(speed=V, rate=w, heading=0.4)
    m2, m3 = Kinematic2D(), Kinematic3D()
    for k in range(200):
        a = 0.7 * V * w * math.sin(k / 17.0)
        for f, s, m in ((f2, s2, m2), (f3, s3, m3)):
            h = f.heading[0]
            m.step(f, s, np.array([[-math.sin(h) * a, math.cos(h) * a, 0.0]]), 0.5)
    np.testing.assert_allclose(f3.pos[0], f2.pos[0], atol=1e-6)
    assert f3.heading[0] == pytest.approx(f2.heading[0], abs=1e-9)


def test_3d_pull_up_leaves_the_plane():
    V, w = 15.0, 0.1
    f, s = _fleet(speed=V, rate=w)
    m = Kinematic3D()
    for _ in range(10):
        u = f.vel[0] / V
        up = np.array([0.0, 0.0, 1.0]) - u[2] * u  # the normal in the vertical plane
        m.step(f, s, (V * w * up / np.linalg.norm(up))[None], 1.0)
    assert f.pos[0, 2] > 0
    assert f.vel[0, 2] == pytest.approx(V * math.sin(1.0), rel=1e-9)
