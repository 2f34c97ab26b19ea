"""The 6-DoF flying wing of Ch. 3: airframe, trim, equations of motion, autopilots, model."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.flight import fly
from desim.agents.vehicles import MODELS
from desim.agents.vehicles.airframe import Airframe, G, trim
from desim.agents.vehicles.autopilot import Gains
from desim.agents.vehicles.flying_wing import (
    N_REF,
    N_STATE,
    PLANAR,
    SPATIAL,
    FlyingWing,
    derivatives,
    level_state,
    rk4_step,
)
from desim.fleet import Fleet
from desim.scenarios import ScenarioError, load
from desim.scenarios import execute as run
from desim.scenarios.common import vehicle_model

d = math.radians
A = Airframe().params()
K = Gains().params()


def _ref(speed=12.0, altitude=0.0, c1=0.0, c2=0.0):
    t = trim(speed)
    return np.array([speed, altitude, t.alpha, t.elevator, t.throttle, c1, c2])


def _deriv(x, ref, mode, airframe=A, fn=derivatives):
    out, applied = np.zeros(N_STATE), np.zeros(3)
    fn(x, ref, mode, airframe, K, out, applied)
    return out, applied


# -- trim (3.2) ---------------------------------------------------------------------
@pytest.mark.parametrize(
    ("speed", "alpha", "elevator", "throttle"),
    [(10, 11.43, 8.69, 0.66), (12, 6.49, 4.93, 0.74), (15, 2.39, 1.82, 0.87),
     (18, 0.14, 0.10, 1.01)],
)
def test_trim_matches_table_3_8(speed, alpha, elevator, throttle):
    t = trim(float(speed))
    assert math.degrees(t.alpha) == pytest.approx(alpha, abs=0.011)
    assert math.degrees(t.elevator) == pytest.approx(elevator, abs=0.011)
    assert t.throttle == pytest.approx(throttle, abs=0.006)


def test_trim_at_12_mps_matches_the_text():
    # 3.2: alpha 0.1133 rad, elevator 0.0861 rad, throttle 0.7423
    t = trim(12.0)
    assert t.alpha == pytest.approx(0.1133, abs=5e-5)
    assert t.elevator == pytest.approx(0.0861, abs=5e-5)
    assert t.throttle == pytest.approx(0.7423, abs=1.5e-4)


def test_trim_refuses_a_speed_the_wing_cannot_carry():
    with pytest.raises(ValueError, match="no level-flight trim"):
        trim(3.0)


@pytest.mark.parametrize("mode", [PLANAR, SPATIAL])
@pytest.mark.parametrize("speed", [10.0, 12.0, 15.0, 18.0])
def test_trimmed_flight_is_an_equilibrium(mode, speed):
    # the kernel's equations (3.1-3.9) and the trim (3.12-3.13) are written apart
    t = trim(speed)
    x = level_state(speed, np.array([5.0, -3.0, 100.0]), 0.7, t)
    out, applied = _deriv(x, _ref(speed, 100.0), mode)
    vel = out[9:12]
    assert np.hypot(vel[0], vel[1]) == pytest.approx(speed, rel=1e-12)
    assert math.atan2(vel[1], vel[0]) == pytest.approx(-0.7, abs=1e-12)  # NED course
    rest = np.delete(out, [9, 10])
    assert np.abs(rest).max() < 1e-10
    assert applied == pytest.approx([t.elevator, 0.0, t.throttle], abs=1e-12)


# -- equations of motion (3.1) -------------------------------------------------------
def _state(draw_or_rng):
    rng = draw_or_rng
    x = np.zeros(N_STATE)
    x[0] = rng.uniform(8, 18)
    x[1:3] = rng.uniform(-2, 2, 2)
    x[3:6] = rng.uniform(-1, 1, 3)
    x[6:9] = rng.uniform(-1, 1, 3)
    x[9:12] = rng.uniform(-100, 100, 3)
    x[12:15] = rng.uniform(-0.3, 0.3, 3) + np.array([0.0, 0.0, 1.0])
    x[15:24] = rng.uniform(-1, 1, 9)
    return x


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([PLANAR, SPATIAL]))
def test_compiled_derivatives_equal_their_source(seed, mode):
    rng = np.random.default_rng(seed)
    x = _state(rng)
    ref = _ref(12.0, 0.0, rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2))
    a, aa = _deriv(x.copy(), ref, mode)
    b, bb = _deriv(x.copy(), ref, mode, fn=getattr(derivatives, "py_func", derivatives))
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(aa, bb, rtol=1e-12, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_without_air_the_body_falls_and_the_velocity_is_its_rotation(seed):
    # rho = 0: no aerodynamic force, moment or thrust; Eq. 3.1 is gravity plus the
    # transport terms, Eq. 3.9 the body-to-inertial rotation of (u, v, w)
    rng = np.random.default_rng(seed)
    x = _state(rng)
    vacuum = dataclasses.replace(Airframe(), rho=0.0).params()
    out, _ = _deriv(x, _ref(), PLANAR, airframe=vacuum)
    u, v, w, p, q, r, phi, th, psi = x[:9]
    g = G
    assert out[0] == pytest.approx(r * v - q * w - g * math.sin(th), abs=1e-12)
    assert out[1] == pytest.approx(p * w - r * u + g * math.cos(th) * math.sin(phi), abs=1e-12)
    assert out[2] == pytest.approx(q * u - p * v + g * math.cos(th) * math.cos(phi), abs=1e-12)
    # body to north-east-down by the 3-2-1 Euler rotation; altitude is minus down
    cz, sz = math.cos(psi), math.sin(psi)
    cy, sy = math.cos(th), math.sin(th)
    cx, sx = math.cos(phi), math.sin(phi)
    rot = (np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
           @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
           @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]))
    ned = rot @ np.array([u, v, w])
    np.testing.assert_allclose(out[9:12], [ned[0], ned[1], -ned[2]], atol=1e-12)


def test_torque_free_rotation_keeps_energy_and_angular_momentum():
    # Without air the moment equations are Euler's for the inertia of Table 3.1:
    # both invariants hold only with the Stevens & Lewis coefficients (Eq. 3.4
    # as printed puts Gamma_4 and M where Gamma_6 and N belong).
    af = Airframe()
    J = np.array([[af.Jx, 0, -af.Jxz], [0, af.Jy, 0], [-af.Jxz, 0, af.Jz]])
    vacuum = dataclasses.replace(af, rho=0.0).params()
    x = np.zeros(N_STATE)
    x[0] = 12.0
    x[3:6] = (2.0, -1.5, 1.0)
    ref = _ref()
    k = [np.empty(N_STATE) for _ in range(5)]
    applied = np.empty(3)

    def invariants(x):
        w = x[3:6]
        return 0.5 * w @ J @ w, np.linalg.norm(J @ w)  # |H| is frame-free

    e0, h0 = invariants(x)
    for _ in range(2000):
        rk4_step(x, ref, PLANAR, vacuum, K, 1e-3, *k, applied)
    e1, h1 = invariants(x)
    assert e1 == pytest.approx(e0, rel=1e-8)
    assert h1 == pytest.approx(h0, rel=1e-8)
    assert not np.allclose(x[3:6], (2.0, -1.5, 1.0))  # it did tumble


# -- autopilots (3.3, 3.5) -----------------------------------------------------------
def _steady_turn_rate(bank_deg):
    r = fly("planar", lambda t: (d(bank_deg), 0.0), 20.0)
    return math.degrees(r["turn_rate"][-1]), r


@pytest.mark.parametrize("bank", [5.0, 10.0, 15.0])
def test_steady_turn_rate_per_bank_is_that_of_eq_3_14(bank):
    rate, r = _steady_turn_rate(bank)
    assert rate / bank == pytest.approx(0.75, abs=0.02)  # Fig. 3.6(a): slope 0.75
    assert abs(r["h"][-1]) < 0.1 and abs(r["V"][-1] - 12.0) < 0.01


def test_turn_rate_settles_within_about_two_seconds():
    # Fig. 3.6(b): 10 deg bank, settling time around 2 s
    r = fly("planar", lambda t: (d(10.0), 0.0), 8.0)
    rate = np.degrees(r["turn_rate"])
    final = rate[-1]
    outside = np.flatnonzero(np.abs(rate - final) > 0.05 * abs(final))
    assert r["t"][outside[-1]] < 2.5


def test_3211_bank_command_is_followed_at_constant_altitude_and_speed():
    # Fig. 3.5: the 3-2-1-1 bank command of +-15 deg
    def cmd(t):
        s = 1 if t < 3 else -1 if t < 5 else 1 if t < 6 else -1 if t < 7 else 0
        return d(15.0) * s, 0.0

    r = fly("planar", cmd, 12.0)
    phi = np.degrees(r["phi"])
    t = r["t"]
    assert phi[(t > 1.5) & (t < 3.0)] == pytest.approx(15.0, abs=1.0)
    assert phi[(t > 4.0) & (t < 5.0)] == pytest.approx(-15.0, abs=1.0)
    assert abs(phi[t > 10.0]).max() < 0.5
    assert np.abs(r["h"]).max() < 1.0
    assert np.abs(r["V"] - 12.0).max() < 0.2
    assert np.abs(r["aileron"]).max() <= d(40.0) + 1e-12


def test_spatial_autopilot_follows_pitch_and_turn_rate_demands():
    # Figs. 3.13-3.14: demanded rates integrate into the flight-path angle and course
    climb = fly("spatial", lambda t: (d(5.0) if t < 4.0 else 0.0, 0.0), 10.0)
    assert math.degrees(climb["gamma"][-1]) == pytest.approx(20.0, abs=1.5)
    assert abs(math.degrees(climb["chi"][-1])) < 0.5
    assert climb["h"][-1] > 20.0
    turn = fly("spatial", lambda t: (0.0, d(10.0) if t < 5.0 else 0.0), 12.0)
    assert math.degrees(turn["chi"][-1]) == pytest.approx(50.0, abs=2.0)
    assert abs(turn["h"][-1]) < 2.0
    assert np.abs(turn["V"] - 12.0).max() < 0.3


def test_altitude_gains_per_degree_settle_and_per_radian_limit_cycle():
    # why autopilot.Gains reads kp_h, ki_h of 3.3.1 as degrees per metre: per radian
    # the loop limit-cycles, and the turn rate at a held bank swings (against the
    # smooth transient of Fig. 3.6(b))
    def bank(t):
        return d(10.0), 0.0

    calm = fly("planar", bank, 20.0)
    late = calm["t"] > 10.0
    assert np.ptp(calm["h"][late]) < 0.05
    assert np.ptp(np.degrees(calm["turn_rate"][late])) < 0.2
    per_radian = dataclasses.replace(Gains(), kp_h=5.0, ki_h=0.5)
    cycling = fly("planar", bank, 20.0, gains=per_radian)
    assert np.ptp(cycling["h"][late]) > 1.0
    assert np.ptp(np.degrees(cycling["turn_rate"][late])) > 10.0
    assert np.abs(cycling["elevator"]).max() == pytest.approx(d(40.0))


# -- as a fleet vehicle model ----------------------------------------------------------
def _fleet(model, **spawn):
    f = Fleet()
    model.attach(f)
    s = f.spawn(0.0, **spawn)
    return f, np.array([s])


@pytest.mark.parametrize("name", ["flying_wing2d", "flying_wing3d"])
def test_uncommanded_uav_flies_straight_and_level(name):
    model = MODELS[name]()
    f, slots = _fleet(model, pos=(10.0, 20.0, 50.0), heading=d(30.0), speed=12.0,
                      turn_rate_max=d(10.0))
    for _ in range(100):
        model.step(f, slots, np.zeros((1, 3)), 0.5)
    s = slots[0]
    expect = np.array([10.0, 20.0, 50.0]) + 600.0 * np.array([math.cos(d(30)), math.sin(d(30)), 0])
    np.testing.assert_allclose(f.pos[s], expect, atol=1e-6)
    np.testing.assert_allclose(f.vel[s], 12.0 * (expect - (10, 20, 50)) / 600.0, atol=1e-9)
    assert f.heading[s] == pytest.approx(d(30.0), abs=1e-12)
    assert f.fw_state.shape == (f.capacity, N_STATE) and f.fw_ref.shape[1] == N_REF


@pytest.mark.parametrize("speed", [10.0, 15.0, 18.0])
def test_planar_autopilot_turns_at_the_commanded_rate_at_other_speeds(speed):
    # Eq. 3.14 was found at 12 m/s; scaled as 12 / V it holds at the speeds of Table 3.8
    model = MODELS["flying_wing2d"]()
    f, slots = _fleet(model, pos=(0.0, 0.0, 0.0), heading=0.0, speed=speed,
                      turn_rate_max=d(10.0))
    want = d(6.0)
    seen = []
    for _ in range(200):
        left = np.array([[-math.sin(f.heading[0]), math.cos(f.heading[0]), 0.0]]) * speed * want
        model.step(f, slots, left, 0.1)
        seen.append(f.heading[0])
    rate = (np.unwrap(seen)[-1] - np.unwrap(seen)[99]) / 10.0
    assert rate == pytest.approx(want, rel=0.05)


@pytest.mark.parametrize("name", ["flying_wing2d", "flying_wing3d"])
def test_a_lateral_command_turns_the_uav_at_its_limit(name):
    model = MODELS[name]()
    w = d(10.0)
    f, slots = _fleet(model, pos=(0.0, 0.0, 0.0), heading=0.0, speed=12.0, turn_rate_max=w)
    # a left (counter-clockwise) acceleration far above the limit, held for 6 s
    seen = []
    for _ in range(60):
        left = np.array([[-math.sin(f.heading[0]), math.cos(f.heading[0]), 0.0]]) * 50.0
        model.step(f, slots, left, 0.1)
        seen.append(math.degrees(f.heading[0]))
    # after the roll-in, the limit of 10 deg/s
    assert (seen[-1] - seen[19]) / 4.0 == pytest.approx(10.0, abs=0.6)
    assert 0.0 < seen[9] < 12.0
    assert abs(f.pos[0, 2]) < 2.0
    assert np.linalg.norm(f.vel[0]) == pytest.approx(12.0, abs=0.1)


def test_spatial_model_climbs_under_an_upward_command():
    model = MODELS["flying_wing3d"]()
    f, slots = _fleet(model, pos=(0.0, 0.0, 0.0), heading=0.0, speed=12.0, turn_rate_max=d(10))
    for _ in range(20):
        model.step(f, slots, np.array([[0.0, 0.0, 1.0]]), 0.1)  # 1 m/s^2 up for 2 s
    gamma = math.atan2(f.vel[0, 2], math.hypot(*f.vel[0, :2]))
    assert math.degrees(gamma) == pytest.approx(math.degrees(2.0 / 12.0), abs=2.5)
    assert f.pos[0, 2] > 0.5 and abs(f.pos[0, 1]) < 0.5


def test_flying_wing_rejects_unknown_autopilot():
    with pytest.raises(ValueError, match="autopilot"):
        FlyingWing("sideways")


# -- in scenarios -------------------------------------------------------------------
FILES = Path(__file__).resolve().parent.parent / "scenarios" / "files"
SHORT = {"random_flights.count": 8, "random_flights.measure": 20.0,
         "random_flights.spawn_interval": 1.0, "trace.sample_every": 1.0}


@pytest.mark.parametrize(("file", "model"), [("table-3.5.toml", "flying_wing2d"),
                                             ("table-3.6.toml", "flying_wing3d")])
def test_flying_wing_runs_are_byte_identical_for_a_seed(tmp_path, file, model):
    sc = load(FILES / file, SHORT)
    assert vehicle_model(sc.given, False) == model
    a = run(sc, tmp_path / "a")
    assert a.summary["vehicle_model"] == model
    run(load(FILES / file, SHORT), tmp_path / "b")
    assert a.summary["conflicts"] > 0 and a.summary["finished"] > 0
    for name in ("trace.parquet", "states.parquet"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_a_planar_flying_wing_with_a_3d_geometry_is_refused():
    with pytest.raises(ScenarioError, match=r"uav\.model.*flying_wing3d.*random_flights\.h"):
        load(FILES / "table-3.7-case1.toml", {"uav.model": "flying_wing2d"})
    with pytest.raises(ScenarioError, match=r"uav\.model.*for a 3-D law"):
        load(FILES / "table-3.6.toml", {"uav.model": "flying_wing2d"})


def test_state_samples_add_attitude_and_surfaces_without_changing_the_run():
    over = {**SHORT, "trace.sample_every": 0.0}
    quiet = run(load(FILES / "table-3.5.toml", over))
    sampled = run(load(FILES / "table-3.5.toml", {**over, "trace.sample_every": 0.3}))
    assert quiet.to_pandas().equals(sampled.to_pandas())
    st = sampled.states
    extra = ["airspeed", "bank", "pitch", "alpha", "elevator", "aileron", "throttle"]
    assert st.columns.tolist()[-len(extra):] == extra
    assert st["airspeed"].between(11.0, 13.0).all()
    assert st["bank"].abs().max() > d(5.0)  # someone turned
    assert st["aileron"].abs().max() <= d(40.0) + 1e-12
    assert st["throttle"].between(0.5, 2.0).all()
    # the point-mass models add nothing
    kin = run(load(FILES / "table-3.5.toml", {**over, "trace.sample_every": 1.0,
                                              "uav.model": "auto"}))
    assert kin.states_table.column_names[-1] == "mode"
