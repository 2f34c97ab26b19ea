"""SGT, the satisficing-game-theory baseline (2.4.4, Steps 1-8)."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from desim.agents.avoidance import METHODS
from desim.agents.avoidance.base import OwnState
from desim.agents.avoidance.sgt import (
    CHOICES,
    SGT,
    SIGMA_S,
    STRAIGHT,
    base_selectability,
    desired_turn,
    dubins_length,
    marginal_selectability,
    priority_rank,
)
from desim.agents.behaviours.homing import dubins_heading_change
from desim.scenarios import execute as run
from desim.scenarios import load, load_document
from desim.sensing import sense
from desim.world import World
from tests.conftest import MILE, SCENARIOS, V500
from tests.pairs import min_separation, pair_world

W5 = math.radians(5.0)
RMIN = V500 / W5


def _own(pos, heading, dest, *, t=100.0, t_spawn=None, t_expected=None) -> OwnState:
    pos = np.asarray(pos, dtype=float)
    heading = np.asarray(heading, dtype=float)
    n = heading.size
    vel = V500 * np.stack([np.cos(heading), np.sin(heading), np.zeros(n)], axis=1)
    return OwnState(
        pos=pos, vel=vel, heading=heading, speed=np.full(n, V500),
        r_min=np.full(n, RMIN), cooperative=np.ones(n, bool),
        dest=np.asarray(dest, dtype=float),
        t_spawn=np.zeros(n) if t_spawn is None else np.asarray(t_spawn, dtype=float),
        t_expected=np.full(n, np.nan) if t_expected is None else np.asarray(t_expected, float),
        t=t,
    )


def test_registered():
    assert METHODS["sgt"] is SGT


# -- Step 5's mass functions and Step 4's base selectability --------------------

def test_mass_functions_sum_to_one_and_match_the_printed_values():
    np.testing.assert_allclose(SIGMA_S.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    printed = np.array([
        [0.3333, 0.2222, 0.2222, 0.1111, 0.1111],
        [0.2198, 0.3297, 0.2198, 0.1209, 0.1099],
        [0.1099, 0.2198, 0.3297, 0.2198, 0.1209],
        [0.1111, 0.1111, 0.2222, 0.3333, 0.2222],
        [0.1235, 0.1235, 0.1358, 0.2469, 0.3704],
    ])
    np.testing.assert_allclose(SIGMA_S, printed, atol=5e-5)


@pytest.mark.parametrize(("u_bar_deg", "k"), [(4.5, 0), (2.0, 1), (-0.5, 2), (-3.0, 3),
                                              (-10.0, 4)])
def test_base_rule_reproduces_each_printed_mass_function(u_bar_deg, k):
    """Step 4's ranks and weights give sigma_S1..sigma_S5 for suitable desired turns."""
    sig = base_selectability(np.array([math.radians(u_bar_deg)]), np.array([W5]))
    np.testing.assert_allclose(sig[0], SIGMA_S[k], atol=1e-12)
    assert sig[0].argmax() == k


def test_base_selectability_is_normalised_and_peaks_at_the_nearest_choice():
    u_bar = np.radians(np.linspace(-200, 200, 81))
    sig = base_selectability(u_bar, np.full(u_bar.size, W5))
    np.testing.assert_allclose(sig.sum(axis=1), 1.0)
    nearest = np.argmin(np.abs(CHOICES[None, :] * W5 - u_bar[:, None]), axis=1)
    np.testing.assert_array_equal(sig.argmax(axis=1), nearest)


@pytest.mark.parametrize("method", ["factored", "enumerate"])
def test_marginal_is_a_distribution(method):
    rng = np.random.default_rng(3)
    W = rng.random((4, 5, 5, 5))
    W /= W.sum(axis=2, keepdims=True)
    counts = rng.integers(0, 3, size=(4, 5)).astype(float)
    counts[:, 0] += 1
    rho = marginal_selectability(W, counts, method)
    np.testing.assert_allclose(rho.sum(axis=1), 1.0)
    assert (rho >= 0).all()


def test_factored_marginal_equals_the_enumeration_of_step_5():
    rng = np.random.default_rng(7)
    W = (rng.random((6, 5, 5, 5)) > 0.4).astype(float) + 1e-3
    W /= W.sum(axis=2, keepdims=True)
    counts = rng.integers(0, 4, size=(6, 5)).astype(float)
    counts[:, 2] += 1
    np.testing.assert_allclose(marginal_selectability(W, counts, "factored"),
                               marginal_selectability(W, counts, "enumerate"), atol=1e-12)


# -- Step 2: the priority list --------------------------------------------------

def test_priority_near_destination_then_delay_then_flight_time():
    dist = np.array([20, 4, 20, 20, 3, 30]) * MILE
    delay = np.array([0.0, 0.0, 30.0, 5.0, 1.0, 5.0])
    flight = np.array([900.0, 10.0, 100.0, 200.0, 50.0, 300.0])
    rank = priority_rank(dist, delay, flight, 5 * MILE)
    # near group (rows 4: delay 1, row 1: delay 0), then delay 30, then delay 5 with
    # the longer flight first (row 5 before row 3), then delay 0
    np.testing.assert_array_equal(np.argsort(rank), [4, 1, 2, 5, 3, 0])


def test_equal_delays_within_resolution_fall_back_to_flight_time():
    far = np.full(2, 50 * MILE)
    rank = priority_rank(far, np.array([1e-12, -1e-12]), np.array([10.0, 20.0]), 5 * MILE)
    assert rank[1] < rank[0]
    rank = priority_rank(far, np.array([0.3, 0.0]), np.array([10.0, 20.0]), 5 * MILE, 1.0)
    assert rank[1] < rank[0]
    rank = priority_rank(far, np.array([0.3, 0.0]), np.array([10.0, 20.0]), 5 * MILE, 0.1)
    assert rank[0] < rank[1]


def test_priority_from_own_state_uses_dubins_delay():
    # two UAVs far from their destinations; row 0 is off course (delayed), row 1 on course
    own = _own([[0.0, 0, 0], [0, 50 * MILE, 0]], [math.pi / 2, 0.0],
               [[60 * MILE, 0, 0], [60 * MILE, 50 * MILE, 0]],
               t=0.0, t_expected=[60 * MILE / V500] * 2)
    dec = SGT().satisfice(own, sense(own.pos, own.vel, np.full(2, 10 * MILE)), 1.0)
    assert dec.rank[0] < dec.rank[1]


# -- Dubins path length (the delay estimate) ------------------------------------

def _homing_path_length(p, psi, dest, dt=0.02):
    p = np.array(p[:2], float)
    dest = np.asarray(dest[:2], float)
    travelled = 0.0
    for _ in range(200000):
        if np.hypot(*(dest - p)) <= V500 * dt:
            return travelled + float(np.hypot(*(dest - p)))
        dpsi = dubins_heading_change(p[None], np.array([psi]), dest[None], np.array([RMIN]),
                                     np.array([W5]), dt, gain=20.0)[0]
        psi += dpsi
        p += V500 * dt * np.array([math.cos(psi), math.sin(psi)])
        travelled += V500 * dt
    raise AssertionError("did not arrive")


@pytest.mark.parametrize(("dest", "psi"), [
    ((10 * MILE, 0.0), 0.0),                 # straight ahead
    ((3 * MILE, 4 * MILE), 0.0),             # CS to the left
    ((-2 * MILE, -5 * MILE), 0.3),           # CS to the right, behind
    ((0.3 * RMIN, 0.8 * RMIN), 0.0),         # inside C+ on the left: CC, flown cleanly
])
def test_dubins_length_matches_flown_homing(dest, psi):
    d = np.array([[dest[0], dest[1], 0.0]])
    length = dubins_length(np.zeros((1, 3)), np.array([psi]), d, np.array([RMIN]))[0]
    flown = _homing_path_length((0.0, 0.0), psi, dest)
    assert length == pytest.approx(flown, rel=2e-3, abs=20.0)


def _cc_by_search(dest: np.ndarray, psi: float) -> float:
    """CC length by scanning the turn away for the first point whose turn circle on the
    destination's side passes through the destination, then following that circle."""
    left = math.cos(psi) * dest[1] - math.sin(psi) * dest[0] > 0
    D = 1.0 if left else -1.0
    phi = np.linspace(0.0, 2 * math.pi, 400001)
    h = psi - D * phi  # heading along C- (turning away, direction -D)
    c_minus = np.array([D * RMIN * math.sin(psi), -D * RMIN * math.cos(psi)])
    px = c_minus[0] - D * RMIN * np.sin(h)
    py = c_minus[1] + D * RMIN * np.cos(h)
    cx, cy = px - D * RMIN * np.sin(h), py + D * RMIN * np.cos(h)
    k = int(np.argmax(np.hypot(cx - dest[0], cy - dest[1]) >= RMIN))
    a0 = math.atan2(py[k] - cy[k], px[k] - cx[k])
    a1 = math.atan2(dest[1] - cy[k], dest[0] - cx[k])
    return RMIN * (phi[k] + (D * (a1 - a0)) % (2 * math.pi))


@pytest.mark.parametrize("seed", range(6))
def test_dubins_length_inside_the_turn_circle_matches_a_search(seed):
    """Homing itself can ride the circle's edge and loop; the length is that of the
    Dubins path of Algorithm 2.2."""
    rng = np.random.default_rng(seed)
    while True:
        dest = rng.uniform(-2, 2, 2) * RMIN
        psi = float(rng.uniform(-1, 1))
        length = dubins_length(np.zeros((1, 3)), np.array([psi]),
                               np.array([[*dest, 0.0]]), np.array([RMIN]))[0]
        if desired_turn(np.zeros((1, 3)), np.array([psi]), np.array([[*dest, 0.0]]),
                        np.array([RMIN]))[0] ** 2 > math.pi**2:
            break
    assert length == pytest.approx(_cc_by_search(dest, psi), rel=1e-4)


def test_desired_turn_points_at_destination_or_the_long_way_round():
    pos = np.zeros((3, 3))
    dest = np.array([[0, 10 * MILE, 0], [10 * MILE, 0, 0], [0.3 * RMIN, 0.8 * RMIN, 0]])
    u = desired_turn(pos, np.zeros(3), dest, np.full(3, RMIN))
    assert u[0] == pytest.approx(math.pi / 2)
    assert u[1] == pytest.approx(0.0)
    assert u[2] < -math.pi  # inside the left turn circle: homing turns right


# -- Steps 3-7 on small encounters ----------------------------------------------

def test_straight_ahead_without_neighbours():
    """No neighbour in range: the choice is 'fly straight' for a UAV heading at its
    destination, and SGT leaves it to homing (inactive), which flies straight too."""
    own = _own([[0.0, 0, 0], [0, 50 * MILE, 0]], [0.0, 0.0],
               [[80 * MILE, 0, 0], [80 * MILE, 50 * MILE, 0]])
    sensed = sense(own.pos, own.vel, np.full(2, 10 * MILE))
    assert len(sensed) == 0
    law = SGT()
    dec = law.satisfice(own, sensed, 1.0)
    np.testing.assert_array_equal(dec.choice, [STRAIGHT, STRAIGHT])
    np.testing.assert_allclose(dec.rejectability, 0.0)
    res = law.decide(own, sensed, 1.0)
    assert not res.active.any()
    np.testing.assert_allclose(res.accel, 0.0)


def test_neighbour_in_range_gives_control_to_sgt():
    """Parallel, 8 mi apart: the higher-priority UAV flies straight; the other may make
    room for the first one's possible turns (Step 5) but never turns towards it."""
    own = _own([[0.0, 0, 0], [0, 8 * MILE, 0]], [0.0, 0.0],
               [[80 * MILE, 0, 0], [80 * MILE, 8 * MILE, 0]])
    sensed = sense(own.pos, own.vel, np.full(2, 10 * MILE))
    law = SGT()
    dec = law.satisfice(own, sensed, 1.0)
    assert dec.rank[0] == 0
    assert dec.choice[0] == STRAIGHT
    assert CHOICES[dec.choice[1]] >= 0.0
    res = law.decide(own, sensed, 1.0)
    assert res.active.all()
    np.testing.assert_allclose(res.accel[0], 0.0, atol=1e-12)
    np.testing.assert_array_equal(res.partner, [1, 0])


def test_head_on_lower_priority_turns_at_full_rate_higher_keeps_course():
    r = 8 * MILE
    own = _own([[0.0, 0, 0], [r, 0, 0]], [0.0, math.pi],
               [[80 * MILE, 0, 0], [-80 * MILE, 0, 0]], t_spawn=[0.0, 10.0])
    sensed = sense(own.pos, own.vel, np.full(2, 10 * MILE))
    law = SGT()
    dec = law.satisfice(own, sensed, 1.0)
    assert dec.rank[0] == 0  # flew longer, same (unknown) delay
    assert dec.choice[0] == STRAIGHT
    assert abs(CHOICES[dec.choice[1]]) == 1.0
    np.testing.assert_allclose(dec.selectability.sum(axis=1), 1.0)
    np.testing.assert_allclose(dec.rejectability[1].sum(), 1.0)
    res = law.decide(own, sensed, 1.0)
    left = np.stack([-np.sin(own.heading), np.cos(own.heading)], axis=1)
    a_lat = np.einsum("ij,ij->i", res.accel[:, :2], left)
    assert a_lat[0] == pytest.approx(0.0, abs=1e-12)
    assert abs(a_lat[1]) == pytest.approx(V500 * W5)


def _pair_world(theta1_deg: float, theta2_deg: float, method: str = "sgt") -> World:
    return pair_world(theta1_deg, theta2_deg, method, r_nm=5 * MILE)


_min_separation = min_separation


@pytest.mark.parametrize(("t1", "t2"), [(0, 0), (0, 45), (15, 45), (-45, 30)])
def test_pairwise_encounters_stay_clear_of_collision(t1, t2):
    """A pair under SGT keeps well clear of Rc (300 ft) and about at Rnm (5 mi)."""
    sep = _min_separation(_pair_world(t1, t2), 150.0)
    assert sep > 300 * 0.3048
    assert sep > 4.5 * MILE


def test_without_avoidance_the_same_pair_collides():
    assert _min_separation(_pair_world(0, 0, "none"), 150.0) < 0.1 * MILE


# -- whole runs -----------------------------------------------------------------

SHORT = {"random_flights.count": 12, "random_flights.measure": 300.0,
         "avoidance.method": "sgt", "trace.sample_every": 0.0}


def test_random_flights_smoke_run_and_determinism():
    a = run(load(SCENARIOS / "table-2.1.toml", SHORT))
    s = a.summary
    assert s["finished"] > 0
    assert 50.0 < s["efficiency"] <= 100.0
    assert s["decision_time_s"] > 0
    b = run(load(SCENARIOS / "table-2.1.toml", SHORT))
    assert a.to_pandas().equals(b.to_pandas())
    assert b.summary["near_misses"] == s["near_misses"]


def test_scenario_r_nm_defaults_to_the_near_miss_radius():
    sc = load(SCENARIOS / "table-2.1.toml", SHORT)
    law = sc.kind.build(sc).world.behaviours[0].law
    assert isinstance(law, SGT)
    assert law.r_nm == pytest.approx(5 * MILE)
    sc = load(SCENARIOS / "table-2.1.toml", {**SHORT, "avoidance.r_nm": 4.0})
    assert sc.kind.build(sc).world.behaviours[0].law.r_nm == pytest.approx(4 * MILE)


def test_sgt_needs_no_desired_separation():
    doc = tomllib.loads((SCENARIOS / "table-2.1.toml").read_text())
    doc["avoidance"] = {"method": "sgt"}
    assert load_document(doc, "ok.toml").si["avoidance"]["r_des"] is None
