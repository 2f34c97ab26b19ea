"""RCA-2D (Algorithm 2.3) on pairwise encounters (2.2.3, Fig. 2.2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from desim.agents.avoidance.base import OwnState
from desim.agents.avoidance.rca2d import RCA2D, turn_radius
from desim.agents.behaviours.avoidance import Avoidance
from desim.agents.behaviours.homing import Homing
from desim.agents.vehicles import Kinematic2D
from desim.sensing import sense
from desim.world import World
from tests.conftest import MILE, V500
from tests.pairs import min_separation, pair_world

W5 = math.radians(5.0)


def _pair_world(theta1_deg: float, theta2_deg: float, method: str = "rca2d") -> World:
    return pair_world(theta1_deg, theta2_deg, method, r_des=6 * MILE, lam=0.5)


_min_separation = min_separation


@pytest.mark.parametrize(("t1", "t2"), [(0, 0), (0, 45), (15, 45), (45, 45), (-45, 30)])
def test_pairwise_encounters_keep_5_miles(t1, t2):
    """Fig. 2.2 / 2.4: with R of Eq. (2.8) the separation stays above 5 mi (head-on ~6.5-7)."""
    sep = _min_separation(_pair_world(t1, t2), 120.0)
    assert sep > 5 * MILE


def test_head_on_separation_settles_near_r_des():
    """Algorithm 2.3 stops avoiding once the predicted miss exceeds Rdes (6 mi), so a
    head-on pair passes at about Rdes. (Fig. 2.2's 6.5-7 mi is the pure-turn experiment of
    2.2.3, which keeps turning; see docs/RESULTS.md.)"""
    sep = _min_separation(_pair_world(0, 0), 120.0) / MILE
    assert 5.5 < sep < 6.5


def test_without_avoidance_head_on_collides():
    sep = _min_separation(_pair_world(0, 0, method="none"), 120.0)
    assert sep < 0.1 * MILE


def test_head_on_pair_both_turn_right():
    """docs/MODEL.md: Step 4's rule (clockwise when the LOS rate >= 0) turns both right."""
    r = 8 * MILE
    own = OwnState(
        pos=np.array([[0.0, 0, 0], [r, 0, 0]]),
        vel=np.array([[V500, 0, 0], [-V500, 0, 0]]),
        heading=np.array([0.0, math.pi]),
        speed=np.array([V500, V500]),
        r_min=np.array([V500 / W5] * 2),
        cooperative=np.array([True, True]),
    )
    sensed = sense(own.pos, own.vel, np.array([10 * MILE] * 2))
    res = RCA2D(r_des=6 * MILE, lam=0.5).decide(own, sensed, 1.0)
    assert res.active.all()
    # lateral acceleration along the left normal is negative: a right (clockwise) turn
    left = np.stack([-np.sin(own.heading), np.cos(own.heading)], axis=1)
    a_lat = np.einsum("ij,ij->i", res.accel[:, :2], left)
    assert (a_lat < 0).all()
    # at ZEM = 0 the turn is the tightest: |a| = V^2 / Rmin
    np.testing.assert_allclose(np.abs(a_lat), V500 * W5)
    np.testing.assert_array_equal(res.partner, [1, 0])


def test_turn_radius_eq_2_8():
    assert turn_radius(2.0, 0.0, 6.0, 0.5) == pytest.approx(2.0)
    assert turn_radius(2.0, 6.0, 6.0, 0.5) == pytest.approx(2.0 * math.exp(0.5))


def test_diverging_and_distant_neighbours_are_not_threats():
    own = OwnState(
        pos=np.array([[0.0, 0, 0], [MILE, 0, 0], [0, 9 * MILE, 0]]),
        vel=np.array([[-V500, 0, 0], [V500, 0, 0], [V500, 0, 0]]),
        heading=np.array([math.pi, 0.0, 0.0]),
        speed=np.full(3, V500),
        r_min=np.full(3, V500 / W5),
        cooperative=np.ones(3, bool),
    )
    sensed = sense(own.pos, own.vel, np.full(3, 10 * MILE))
    res = RCA2D(r_des=6 * MILE).decide(own, sensed, 1.0)
    assert not res.active.any()


def test_least_tgo_threat_is_chosen():
    # UAV 0 heading +x; two head-on threats, the nearer one must be picked
    pos = np.array([[0.0, 0, 0], [4 * MILE, 0, 0], [8 * MILE, 0.5 * MILE, 0]])
    vel = np.array([[V500, 0, 0], [-V500, 0, 0], [-V500, 0, 0]])
    own = OwnState(pos=pos, vel=vel, heading=np.array([0.0, math.pi, math.pi]),
                   speed=np.full(3, V500), r_min=np.full(3, V500 / W5),
                   cooperative=np.ones(3, bool))
    res = RCA2D(r_des=6 * MILE).decide(own, sense(pos, vel, np.full(3, 10 * MILE)), 1.0)
    assert res.partner[0] == 1


def test_non_cooperative_uav_never_deviates():
    w = _pair_world(0, 0)
    w.fleet.cooperative[w.fleet.slot(2)] = False
    start = w.fleet.pos[w.fleet.slot(2)].copy()
    w.run(100.0)
    s = w.fleet.slot(2)
    # still on the x axis, moved straight by V t
    assert w.fleet.pos[s, 1] == pytest.approx(0.0, abs=1e-6)
    assert w.fleet.pos[s, 0] == pytest.approx(start[0] - V500 * 100.0, rel=1e-9)


@pytest.mark.parametrize(("v2_mph", "w2_deg"), [(300.0, 8.0), (700.0, 3.5)])
def test_heterogeneous_pair_keeps_5_miles(v2_mph, w2_deg):
    """Per-UAV speed and turn limit (2.2.5): a slow and a fast UAV head-on still separate."""
    w = World(dt=1.0, model=Kinematic2D())
    v2 = v2_mph * MILE / 3600.0
    specs = ((1, (0.0, 0.0, 0.0), 0.0, V500, W5),
             (2, (10 * MILE, 0.0, 0.0), math.pi, v2, math.radians(w2_deg)))
    for uid, p, h, v, rate in specs:
        far = np.array(p) + 60 * MILE * np.array([math.cos(h), math.sin(h), 0.0])
        w.spawn(id=uid, pos=p, heading=h, speed=v, turn_rate_max=rate,
                sensor_range=10 * MILE, dest=far)
    w.add_behaviour(Avoidance(RCA2D(r_des=6 * MILE, lam=0.5)))
    w.add_behaviour(Homing())
    assert _min_separation(w, 150.0) > 5 * MILE


def test_head_on_westbound_heading_of_minus_pi_still_turns_right():
    """A heading stored as -pi has sin = -1.2e-16: the LOS rate must still count as zero."""
    r = 8 * MILE
    for h2 in (math.pi, -math.pi):
        own = OwnState(
            pos=np.array([[0.0, 0, 0], [r, 0, 0]]),
            vel=np.array([[V500, 0, 0], [V500 * math.cos(h2), V500 * math.sin(h2), 0]]),
            heading=np.array([0.0, h2]), speed=np.array([V500, V500]),
            r_min=np.array([V500 / W5] * 2), cooperative=np.array([True, True]),
        )
        res = RCA2D(r_des=6 * MILE).decide(own, sense(own.pos, own.vel, np.full(2, 10 * MILE)),
                                           1.0)
        left = np.stack([-np.sin(own.heading), np.cos(own.heading)], axis=1)
        assert (np.einsum("ij,ij->i", res.accel[:, :2], left) < 0).all()


def test_turn_radius_is_infinite_without_a_warning_where_the_gain_overflows():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = turn_radius(np.array([100.0, 100.0]), np.array([0.0, 50.0]), 6.0, 1e308)
    assert r[0] == 100.0 and np.isinf(r[1])
