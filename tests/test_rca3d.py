"""RCA-3D-O and RCA-3D-I (2.4.2-2.4.3) and 3-D homing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from desim.agents.avoidance import METHODS
from desim.agents.avoidance.base import OwnState
from desim.agents.avoidance.rca2d import RCA2D
from desim.agents.avoidance.rca3d import (
    RCA3DI,
    RCA3DO,
    RCA3DIMiss,
    RCA3DOMiss,
    RCA3DOSplit,
    collision_plane_normal,
)
from desim.agents.behaviours.avoidance import Avoidance
from desim.agents.behaviours.homing import Homing, dubins_accel_3d, dubins_heading_change
from desim.agents.vehicles import Kinematic3D
from desim.sensing import sense
from desim.world import World
from tests.conftest import MILE, V500

W5 = math.radians(5.0)
angle = st.floats(-math.pi, math.pi)
#: 2 to 6 level UAVs as (x mi, y mi, heading rad), for :func:`_planar`
planar_uavs = st.lists(st.tuples(st.floats(-8, 8), st.floats(-8, 8), angle), min_size=2,
                       max_size=6)


def _own(pos, headings, climb=None):
    pos = np.asarray(pos, float)
    h = np.asarray(headings, float)
    g = np.zeros_like(h) if climb is None else np.asarray(climb, float)
    vel = V500 * np.stack([np.cos(h) * np.cos(g), np.sin(h) * np.cos(g), np.sin(g)], 1)
    n = h.size
    return OwnState(pos=pos, vel=vel, heading=h, speed=np.full(n, V500),
                    r_min=np.full(n, V500 / W5), cooperative=np.ones(n, bool))


def _planar(uavs):
    """Level UAVs at ``(x mi, y mi, heading)`` and what they sense (10 mi); None if two coincide."""
    pos = np.array([[x * MILE, y * MILE, 0.0] for x, y, _ in uavs])
    if len({(round(p[0]), round(p[1])) for p in pos}) < len(uavs):
        return None
    own = _own(pos, [h for *_, h in uavs])
    return own, sense(own.pos, own.vel, np.full(len(uavs), 10 * MILE))


@settings(max_examples=200, deadline=None)
@given(planar_uavs)
def test_rca3d_i_equals_rca2d_for_planar_engagements(uavs):
    if (fleet := _planar(uavs)) is None:
        return  # coincident UAVs
    own, sensed = fleet
    a2 = RCA2D(r_des=6 * MILE).decide(own, sensed, 1.0)
    a3 = RCA3DI(r_des=6 * MILE).decide(own, sensed, 1.0)
    np.testing.assert_array_equal(a3.active, a2.active)
    np.testing.assert_array_equal(a3.partner, a2.partner)
    np.testing.assert_allclose(a3.accel, a2.accel, atol=1e-9)


def test_collision_plane_normal_step_4():
    vj = np.array([[-1.0, 0.0, 0.0]])
    dp = np.array([[10.0, 0.0, 5.0]])
    n = collision_plane_normal(vj, dp, np.array([[1.0, 0.0, 0.0]]))
    np.testing.assert_allclose(n, np.cross(vj, dp) / np.linalg.norm(np.cross(vj, dp)))


def test_degenerate_head_on_plane_is_horizontal():
    n = collision_plane_normal(np.array([[-1.0, 0, 0]]), np.array([[10.0, 0, 0]]),
                               np.array([[1.0, 0, 0]]))
    np.testing.assert_allclose(np.abs(n), [[0, 0, 1]])


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(-8, 8), st.floats(-8, 8), st.floats(-2, 2), angle,
                          st.floats(-0.5, 0.5)), min_size=2, max_size=5))
def test_3d_commands_are_normal_to_velocity_and_bounded(uavs):
    pos = np.array([[x * MILE, y * MILE, z * MILE] for x, y, z, *_ in uavs])
    own = _own(pos, [u[3] for u in uavs], [u[4] for u in uavs])
    sensed = sense(own.pos, own.vel, np.full(len(uavs), 10 * MILE))
    for law in (RCA3DO(r_des=6 * MILE), RCA3DI(r_des=6 * MILE)):
        res = law.decide(own, sensed, 1.0)
        dot = np.einsum("ij,ij->i", res.accel, own.vel)
        np.testing.assert_allclose(dot, 0.0, atol=1e-6 * V500**2)
        mag = np.linalg.norm(res.accel, axis=1)
        assert (mag <= V500 * W5 * (1 + 1e-9)).all()
        assert (mag[res.active] > 0).all()


def test_rca3d_o_pulls_a_planar_crossing_pair_to_opposite_sides():
    # right-angle crossing with equal time to the crossing point: a collision course
    own = _own([[0.0, -5 * MILE, 0.0], [-5 * MILE, 0.0, 0.0]], [math.pi / 2, 0.0])
    res = RCA3DO(r_des=6 * MILE).decide(own, sense(own.pos, own.vel, np.full(2, 10 * MILE)),
                                        1.0)
    assert res.active.all()
    assert res.accel[0, 2] * res.accel[1, 2] < 0  # one climbs, the other dives
    np.testing.assert_allclose(res.accel[:, :2], 0.0, atol=1e-9)


def _pair_world_3d(method: str, theta2_deg: float = 0.0) -> World:
    w = World(dt=1.0, model=Kinematic3D())
    h2 = math.pi - math.radians(theta2_deg)
    for uid, p, h in ((1, (0.0, 0.0, 0.0), 0.0), (2, (10 * MILE, 0.0, 0.0), h2)):
        far = np.array(p) + 60 * MILE * np.array([math.cos(h), math.sin(h), 0.0])
        w.spawn(id=uid, pos=p, heading=h, speed=V500, turn_rate_max=W5,
                sensor_range=10 * MILE, dest=far)
    w.add_behaviour(Avoidance(METHODS[method](r_des=6 * MILE, lam=0.5)))
    w.add_behaviour(Homing(planar=False))
    return w


@pytest.mark.parametrize("theta2", [0.0, 20.0, 45.0])
@pytest.mark.parametrize("method", ["rca3d_o", "rca3d_i"])
def test_planar_pairs_keep_separation_in_3d(method, theta2):
    w = _pair_world_3d(method, theta2)
    best, zmax = [math.inf], [0.0]

    def hook(world, t):
        p = world.fleet.pos[world.fleet.live()]
        best[0] = min(best[0], float(np.linalg.norm(p[0] - p[1])))
        zmax[0] = max(zmax[0], float(np.abs(p[:, 2]).max()))

    w.add_hook(hook)
    w.run(150.0)
    assert best[0] > 5 * MILE
    if method == "rca3d_o":
        assert zmax[0] > 0.5 * MILE  # left the plane
    else:
        assert zmax[0] == pytest.approx(0.0, abs=1e-6)  # stays in the plane


@settings(max_examples=100, deadline=None)
@given(angle, st.floats(-3000, 3000), st.floats(-3000, 3000))
@example(0.0, 3.0, 5.96e-08)  # nearly dead ahead: acos(v . d / |v||d|) lost half the digits
def test_3d_homing_equals_2d_homing_in_the_plane(h, x, y):
    if math.hypot(x, y) < 1.0:
        return
    pos = np.zeros((1, 3))
    vel = np.array([[20 * math.cos(h), 20 * math.sin(h), 0.0]])
    dest = np.array([[x, y, 0.0]])
    dpsi = dubins_heading_change(pos[:, :2], np.array([h]), dest[:, :2], np.array([200.0]),
                                 np.array([0.1]), 1.0)
    err = math.atan2(y, x) - h
    if abs(abs(math.remainder(err, 2 * math.pi)) - math.pi) < 1e-6:
        return  # dead behind: both pick a side, not necessarily the same
    a = dubins_accel_3d(pos, vel, dest, np.array([200.0]), np.array([0.1]), 1.0)
    left = np.array([-math.sin(h), math.cos(h), 0.0])
    assert float(a[0] @ left) / 20.0 == pytest.approx(dpsi[0], abs=1e-9)
    assert a[0, 2] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("dest", [(2000.0, 500.0, 800.0), (-500.0, 300.0, -400.0),
                                  (50.0, 150.0, 60.0)])
def test_3d_homing_reaches_destinations(dest):
    w = World(dt=0.5, model=Kinematic3D())
    w.spawn(id=1, pos=[0.0, 0.0, 0.0], heading=0.0, speed=20.0, turn_rate_max=0.1,
            dest=list(dest))
    w.add_behaviour(Homing(planar=False))
    best = [math.inf]
    w.add_hook(lambda world, t: best.__setitem__(
        0, min(best[0], float(np.linalg.norm(world.fleet.pos[0] - np.array(dest))))))
    w.run(600.0)
    assert best[0] < 20.0 * 0.5


@pytest.mark.parametrize("crossing_deg", [60.0, 90.0, 120.0])
def test_split_variant_keeps_the_split_the_printed_rule_makes_for_a_crossing_pair(
        crossing_deg):
    # on a collision course at an angle the printed rule already sends the pair
    # opposite ways (n_i . n_j < 0); the tie split must not undo that
    c = math.radians(crossing_deg)
    own = _own([[-4 * MILE, 0.0, 0.0], [-4 * MILE * math.cos(c), -4 * MILE * math.sin(c), 0.0]],
               [0.0, c])
    sensed = sense(own.pos, own.vel, np.full(2, 10 * MILE))
    printed = RCA3DO(r_des=6 * MILE).decide(own, sensed, 1.0)
    split = RCA3DOSplit(r_des=6 * MILE).decide(own, sensed, 1.0)
    assert printed.active.all() and split.active.all()
    assert np.sign(printed.accel[0, 2]) == -np.sign(printed.accel[1, 2]) != 0
    assert np.sign(split.accel[0, 2]) == -np.sign(split.accel[1, 2]) != 0


@pytest.mark.parametrize("offset_mi", [0.0, 0.5, 2.0])
def test_split_variant_sends_a_planar_pair_opposite_ways_where_the_printed_rule_does_not(
        offset_mi):
    # nearly head-on in the plane: the printed sign test ties for both (n . v_i = 0)
    own = _own([[0.0, 0.0, 0.0], [8 * MILE, offset_mi * MILE, 0.0]], [0.0, math.pi])
    sensed = sense(own.pos, own.vel, np.full(2, 10 * MILE))
    printed = RCA3DO(r_des=6 * MILE).decide(own, sensed, 1.0)
    split = RCA3DOSplit(r_des=6 * MILE).decide(own, sensed, 1.0)
    assert printed.active.all() and split.active.all()
    assert np.sign(printed.accel[0, 2]) == np.sign(printed.accel[1, 2])  # both the same way
    assert np.sign(split.accel[0, 2]) == -np.sign(split.accel[1, 2]) != 0  # one up, one down
    np.testing.assert_allclose(np.abs(split.accel), np.abs(printed.accel))  # same magnitude


def test_split_variant_is_rca3d_o_off_the_tie():
    own = _own([[0.0, 0.0, 0.0], [8 * MILE, 1 * MILE, 0.5 * MILE]], [0.0, 3.0], [0.05, -0.1])
    sensed = sense(own.pos, own.vel, np.full(2, 10 * MILE))
    a = RCA3DO(r_des=6 * MILE).decide(own, sensed, 1.0)
    b = RCA3DOSplit(r_des=6 * MILE).decide(own, sensed, 1.0)
    np.testing.assert_array_equal(a.accel, b.accel)


def _zem3(pos, vel):
    dp, dv = pos[1] - pos[0], vel[1] - vel[0]
    tgo = -float(dp @ dv) / float(dv @ dv)
    return float(np.linalg.norm(dp + dv * tgo))


def test_printed_sign_can_shrink_the_miss_and_the_miss_sign_variant_opens_it():
    # i climbs at 60 deg eastward; j, level on a 45 deg track, is 4 mi behind and
    # 1 mi above and closes on it (miss 3.84 mi in 9.4 s): the printed test
    # (n . v_i) asks for the pull that closes the miss
    g, h = math.radians(60.0), math.radians(45.0)
    vi = V500 * np.array([math.cos(g), 0.0, math.sin(g)])
    vj = V500 * np.array([math.cos(h), math.sin(h), 0.0])
    own = OwnState(pos=np.array([[0.0, 0.0, 0.0], [-4 * MILE, 0.0, 1 * MILE]]),
                   vel=np.array([vi, vj]), heading=np.array([0.0, h]), speed=np.full(2, V500),
                   r_min=np.full(2, V500 / W5), cooperative=np.ones(2, bool))
    sensed = sense(own.pos, own.vel, np.full(2, 10 * MILE))
    zem = _zem3(own.pos, own.vel)
    assert 3.8 * MILE < zem < 3.9 * MILE

    def after(law):
        res = law(r_des=6 * MILE).decide(own, sensed, 1.0)
        assert res.active[0] and res.partner[0] == 1
        return _zem3(own.pos, own.vel + np.array([res.accel[0], np.zeros(3)]) * 1.0)

    assert after(RCA3DO) < zem - 50.0
    assert after(RCA3DOMiss) > zem + 50.0


def test_miss_sign_variant_is_rca3d_o_at_the_planar_tie():
    own = _own([[0.0, 0.0, 0.0], [8 * MILE, 1 * MILE, 0.0]], [0.0, math.pi])
    sensed = sense(own.pos, own.vel, np.full(2, 10 * MILE))
    a = RCA3DO(r_des=6 * MILE).decide(own, sensed, 1.0)
    b = RCA3DOMiss(r_des=6 * MILE).decide(own, sensed, 1.0)
    assert a.active.all()
    np.testing.assert_array_equal(a.accel, b.accel)


def _opening(own, res, planar):
    """``a . m_i`` of every active row, relative to ``|a| |m_i|`` (m_i: miss vector)."""
    rows = np.flatnonzero(res.active)
    j = res.partner[rows]
    dp, w = own.pos[rows] - own.pos[j], own.vel[rows] - own.vel[j]
    if planar:
        dp, w = dp[:, :2], w[:, :2]
    tgo = -(dp * w).sum(axis=1) / (w * w).sum(axis=1)
    m = dp + w * tgo[:, None]
    a = res.accel[rows][:, : m.shape[1]]
    scale = np.linalg.norm(a, axis=1) * np.linalg.norm(m, axis=1)
    return (a * m).sum(axis=1) / np.where(scale > 0, scale, 1.0)


@settings(max_examples=200, deadline=None)
@given(planar_uavs)
def test_rca2d_always_pulls_the_way_that_opens_the_predicted_miss(uavs):
    # the property the miss-sign variants carry into 3-D: RCA-2D's LOS-rate rule
    # (Step 4 of 2.4.1) never turns toward a smaller miss, to first order
    if (fleet := _planar(uavs)) is None:
        return  # coincident UAVs
    own, sensed = fleet
    res = RCA2D(r_des=6 * MILE).decide(own, sensed, 1.0)
    assert (_opening(own, res, planar=True) >= -1e-9).all()


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(-8, 8), st.floats(-8, 8), st.floats(-2, 2), angle,
                          st.floats(-1.2, 1.2)), min_size=2, max_size=5))
def test_miss_sign_variants_never_pull_the_way_that_closes_the_predicted_miss(uavs):
    pos = np.array([[x * MILE, y * MILE, z * MILE] for x, y, z, *_ in uavs])
    own = _own(pos, [u[3] for u in uavs], [u[4] for u in uavs])
    sensed = sense(own.pos, own.vel, np.full(len(uavs), 10 * MILE))
    for law in (RCA3DOMiss, RCA3DIMiss):
        assert (_opening(own, law(r_des=6 * MILE).decide(own, sensed, 1.0), planar=False)
                >= -1e-9).all()


def test_in_plane_miss_variant_is_rca2d_in_the_plane():
    own = _own([[0.0, 0.0, 0.0], [8 * MILE, 1 * MILE, 0.0], [3 * MILE, -6 * MILE, 0.0]],
               [0.0, math.pi, 1.8])
    sensed = sense(own.pos, own.vel, np.full(3, 10 * MILE))
    a = RCA2D(r_des=6 * MILE).decide(own, sensed, 1.0)
    b = RCA3DIMiss(r_des=6 * MILE).decide(own, sensed, 1.0)
    assert a.active.any()
    np.testing.assert_allclose(b.accel, a.accel, atol=1e-9)
