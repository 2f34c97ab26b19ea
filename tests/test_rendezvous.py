"""ETA-consensus rendezvous (thesis 6.1-6.2): path length, protocols, the group in flight."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.agents.geometry.dubins import turn_straight_length
from desim.agents.rendezvous import MovingPoint, consensus_update
from desim.scenarios import ScenarioError, load
from desim.scenarios import execute as run
from desim.trace import decode_data
from tests.conftest import SCENARIOS

R = 100.0


def _fly(p, psi, target, sense, ds=0.05):
    """Brute force: turn at radius R in ``sense`` until the target is ahead, then straight."""
    x, y, h, flown = float(p[0]), float(p[1]), float(psi), 0.0
    for _ in range(int(2.2 * math.pi * R / ds)):
        bearing = math.atan2(target[1] - y, target[0] - x)
        if abs((bearing - h + math.pi) % (2 * math.pi) - math.pi) <= 1.01 * ds / R:
            break
        h += sense * ds / R
        x, y = x + ds * math.cos(h), y + ds * math.sin(h)
        flown += ds
    return flown + math.hypot(target[0] - x, target[1] - y)


@settings(max_examples=40, deadline=None)
@given(x=st.floats(-800, 800), y=st.floats(-800, 800), psi=st.floats(-math.pi, math.pi))
def test_turn_straight_length_is_the_flown_path(x, y, psi):
    """Eqs. 6.7-6.12 against flying the turn (on the target's side; the other side
    when the target is inside that circle) and then the straight leg."""
    target = np.array([0.0, 0.0])
    if math.hypot(x, y) < 1.0:
        return
    length, turn = turn_straight_length(np.array([[x, y]]), np.array([psi]), target, R)
    flown = _fly((x, y), psi, target, turn[0] if turn[0] else 1)
    assert length[0] == pytest.approx(flown, abs=0.2)
    assert length[0] >= math.hypot(x, y) - 1e-9  # never shorter than the straight line


def test_turn_straight_length_cases():
    pos = np.array([[0.0, 0.0]] * 4)
    heading = np.zeros(4)
    targets = np.array([[500.0, 0.0], [0.0, 500.0], [0.0, -500.0], [0.0, 50.0]])
    length, turn = turn_straight_length(pos, heading, targets, R)
    assert length[0] == pytest.approx(500.0) and turn[0] == 0  # dead ahead
    assert turn[1] == 1 and turn[2] == -1  # left: counter-clockwise; right: clockwise
    assert length[1] == pytest.approx(length[2])  # mirror images
    # Eq. 6.11: centre (0, R), theta1 = pi/2, theta2 = acos(R / d), theta3 = pi/2 - psi
    d = 500.0 - R
    arc = (math.pi / 2 - 0.0) + math.pi / 2 - math.acos(R / d)
    assert length[1] == pytest.approx(R * arc + math.sqrt(d * d - R * R))
    assert turn[3] == -1  # inside the left circle: the way round on the right


def test_consensus_protocols():
    eta = np.array([10.0, 20.0, 30.0, 60.0])
    np.testing.assert_allclose(consensus_update(eta, None, "average"), eta - 30.0)
    np.testing.assert_allclose(consensus_update(eta, None, "midrange"), eta - 35.0)
    pairs = np.array([[0, 1], [1, 2]])  # 3 alone
    np.testing.assert_allclose(consensus_update(eta, pairs, "average"),
                               [10 - 15, 20 - 20, 30 - 25, 0.0])
    np.testing.assert_allclose(consensus_update(eta, pairs, "midrange"),
                               [10 - 15, 20 - 20, 30 - 25, 0.0])
    everyone = np.array([[i, j] for i in range(4) for j in range(i + 1, 4)])
    for protocol in ("average", "midrange"):
        np.testing.assert_allclose(consensus_update(eta, everyone, protocol),
                                   consensus_update(eta, None, protocol))
    with pytest.raises(ValueError, match="protocol"):
        consensus_update(eta, None, "median")


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 12))
def test_consensus_with_links_is_the_neighbourhood_formula(seed, n):
    rng = np.random.default_rng(seed)
    eta = rng.uniform(5, 80, n)
    links = [(i, j) for i in range(n) for j in range(i + 1, n) if rng.random() < 0.3]
    pairs = np.array(links, dtype=np.int64).reshape(-1, 2)
    for protocol in ("average", "midrange"):
        got = consensus_update(eta, pairs, protocol)
        for i in range(n):
            mine = [eta[i]] + [eta[b] for a, b in links if a == i] + \
                [eta[a] for a, b in links if b == i]
            ref = np.mean(mine) if protocol == "average" else 0.5 * (min(mine) + max(mine))
            assert got[i] == pytest.approx(eta[i] - ref)


def test_moving_point_is_the_integrated_motion():
    p = MovingPoint(np.array([10.0, -5.0]), speed=3.0, heading=0.4, turn_rate=0.05)
    x, h, dt = np.array([10.0, -5.0]), 0.4, 1e-3
    for _ in range(int(30 / dt)):
        x = x + 3.0 * dt * np.array([math.cos(h + 0.5 * 0.05 * dt), math.sin(h + 0.5 * 0.05 * dt)])
        h += 0.05 * dt
    np.testing.assert_allclose(p.at(30.0), x, atol=1e-6)
    assert np.array_equal(MovingPoint(np.array([1.0, 2.0])).at(50.0), [1.0, 2.0])


def _eta_rows(res):
    tr = res.to_pandas()
    return decode_data(tr[tr["kind"] == "eta"])


def test_two_uavs_meet_though_their_etas_differ():
    res = run(load(SCENARIOS / "fig-6.2.toml"))
    s = res.summary
    assert s["arrived"] == 2
    assert s["eta_spread_start_s"] > 5.0
    assert s["arrival_spread_s"] < 0.5  # a few ticks
    rows = _eta_rows(res)
    assert rows["data.speed"].between(10.0, 20.0).all()
    late = rows[rows["t"] == 0.0].sort_values("data.eta")["uav"].iloc[-1]
    mine = rows[rows["uav"] == late]
    assert mine["data.speed"].iloc[-1] > 15.0  # the late one sped up


def test_an_early_uav_held_at_the_lower_bound_wanders():
    res = run(load(SCENARIOS / "fig-6.3.toml"))
    s = res.summary
    assert s["arrived"] == 2 and s["wanderers"] >= 1
    rows = _eta_rows(res)
    w = rows[rows["data.wander"] == 1]
    assert (w["data.speed"] == 10.0).all()  # only at v_min (Rule 2)
    # over its wandering its ETA grows (it turns away from the point), and after it
    # falls at one second per second (the group agrees)
    u = w["uav"].iloc[0]
    mine = rows[rows["uav"] == u].set_index("t")["data.eta"]
    t0, t1 = w[w["uav"] == u]["t"].iloc[[0, -1]]
    assert mine.loc[t1] > mine[mine.index < t0].iloc[-1] + 5.0
    late = mine[mine.index > t1 + 10.0]
    assert np.diff(late.to_numpy()) == pytest.approx(-0.5, abs=0.01)
    assert s["arrival_spread_s"] < 1.0


def test_same_seed_same_trace(tmp_path):
    a = run(load(SCENARIOS / "fig-6.4.toml"), tmp_path / "a")
    run(load(SCENARIOS / "fig-6.4.toml"), tmp_path / "b")
    assert (tmp_path / "a" / "trace.parquet").read_bytes() == \
        (tmp_path / "b" / "trace.parquet").read_bytes()
    assert a.summary["arrived"] == 10


def test_members_avoid_traffic_not_one_another():
    res = run(load(SCENARIOS / "fig-6.10.toml"))
    tr = res.to_pandas()
    members = set(range(1, res.summary["members"] + 1))
    conflicts = tr[tr["kind"] == "conflict"]
    assert len(conflicts) > 0
    assert set(conflicts["uav"]) <= members  # the traffic never avoids
    assert not (conflicts["other"].isin(members)).any()  # members never avoid members
    near = tr[tr["kind"] == "near_miss"]
    assert (near["uav"].isin(members) != near["other"].isin(members)).all()
    assert res.summary["arrived"] == res.summary["members"]


def test_traffic_flies_straight_edge_to_edge():
    res = run(load(SCENARIOS / "table-6.1.toml", {"scenario.duration": 30.0}))
    st_ = res.states
    traffic = st_[st_["uav"] > 4]
    for _, track in traffic.groupby("uav"):
        if len(track) > 2:
            assert np.ptp(np.unwrap(track["heading"].to_numpy())) < 1e-9
    assert traffic["x"].abs().max() <= 1000.0 + 1e-6
    assert traffic["y"].abs().max() <= 1000.0 + 1e-6


@pytest.mark.parametrize(("over", "key"), [
    ({"rendezvous.v_min": 25.0}, "rendezvous.v_min"),
    ({"rendezvous.random_members": 0}, "members"),
    ({"rendezvous.protocol": "median"}, "rendezvous.protocol"),
    ({"rendezvous.box": 500.0}, "rendezvous.box"),
])
def test_bad_rendezvous_keys(over, key):
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        load(SCENARIOS / "fig-6.4.toml", over)


def test_forced_side_and_tolerance():
    pos, psi = np.array([[0.0, 0.0]]), np.array([0.0])
    inside_left = np.array([0.0, 195.0])  # 5 m inside the left circle (centre (0, 100))
    length, _ = turn_straight_length(pos, psi, inside_left, R, side=np.array([1]))
    assert np.isinf(length[0])
    length, turn = turn_straight_length(pos, psi, inside_left, R, side=np.array([1]),
                                        tolerance=10.0)
    assert turn[0] == 1 and length[0] == pytest.approx(R * math.pi, rel=0.05)
    right, _ = turn_straight_length(pos, psi, inside_left, R, side=np.array([-1]))
    assert right[0] > 1.5 * math.pi * R  # round the far side


ONE = """
[scenario]
kind = "rendezvous"
dt = 0.1
duration = 120.0
[rendezvous]
point = [0.0, 0.0]
v_min = 10.0
v_max = 20.0
r_min = 100.0
radius = 10.0
path = "{path}"
[[members]]
pos = [200.0, 0.0]
heading_deg = 90.0
speed = 13.0
"""


def test_algorithm_2_2_circles_a_point_abeam_at_twice_the_radius(tmp_path):
    """The point on the near circle's boundary: Algorithm 2.2 flips its choice every
    step and circles the point at 2 r_min; the committed shortest path meets it
    after the half circle its ETA promised."""
    out = {}
    for path in ("algorithm_2_2", "shortest"):
        f = tmp_path / f"{path}.toml"
        f.write_text(ONE.format(path=path))
        res = run(load(f))
        out[path] = res.summary
        d = np.hypot(res.states["x"], res.states["y"])
        if path == "algorithm_2_2":
            assert d.min() > 100.0  # never closes in
    assert out["algorithm_2_2"]["arrived"] == 0
    assert out["shortest"]["arrived"] == 1
    assert out["shortest"]["first_arrival_s"] == pytest.approx(
        out["shortest"]["eta_start_mean_s"], abs=1.5)


def test_traffic_and_avoidance_runs_are_deterministic(tmp_path):
    over = {"scenario.duration": 40.0, "traffic.count": 40}
    a = run(load(SCENARIOS / "table-6.1.toml", over), tmp_path / "a")
    run(load(SCENARIOS / "table-6.1.toml", over), tmp_path / "b")
    assert a.summary["conflicts"] > 0
    for name in ("trace.parquet", "states.parquet"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    other = run(load(SCENARIOS / "table-6.1.toml", {**over, "scenario.seed": 2}))
    assert other.to_pandas()["data"].tolist() != a.to_pandas()["data"].tolist()


@pytest.mark.parametrize("key", ["network.mac", "network.link", "network.relay"])
def test_rendezvous_has_no_radio_to_configure(key):
    """The consensus reads its neighbours' ETAs directly (no messages): the radio models of
    [network] do not apply to it and are refused (docs/NETWORK.md, kinds without a radio)."""
    value = {"network.mac": "csma", "network.link": "log_distance", "network.relay": "counter"}
    with pytest.raises(ScenarioError, match=rf"{key} = .*expected a key of this scenario kind"):
        load(SCENARIOS / "fig-6.10.toml", {key: value[key]})
