"""The streams kind: perpendicular flow (2.5.2, 3.6.3) and array flow (3.6.4)."""

from __future__ import annotations

import copy
import math
import tomllib

import numpy as np
import pandas as pd
import pytest

from desim.agents.streams import Stream, ideal_flight_time
from desim.scenarios import ScenarioError, load, load_document
from desim.scenarios import execute as run
from desim.trace import decode_data
from tests.conftest import SCENARIOS

PERPENDICULAR = SCENARIOS / "perpendicular-flow.toml"
ARRAY = {c: SCENARIOS / f"array-flow-{c}.toml" for c in ("none", "one", "all")}


def _doc(path=ARRAY["one"]) -> dict:
    return tomllib.loads(path.read_text())


def _spawns(res) -> pd.DataFrame:
    tr = res.to_pandas()
    return decode_data(tr[tr["kind"] == "spawn"]).set_index("uav")


@pytest.fixture(scope="module")
def perpendicular():
    return run(load(PERPENDICULAR))


@pytest.mark.parametrize("method", ["rca3d_o", "rca3d_o_miss"])
def test_perpendicular_flow_rca3d_o_puts_one_stream_above_the_other(perpendicular, method):
    s = (perpendicular if method == "rca3d_o"
         else run(load(PERPENDICULAR, {"avoidance.method": method}))).summary
    r_des = load(PERPENDICULAR).si["avoidance"]["r_des"]
    assert s["near_misses"] == 0 and s["collisions"] == 0
    assert s["min_separation_m"] > load(PERPENDICULAR).si["metrics"]["near_miss"]
    up, down = s["stream0_climb_peak_m"], s["stream1_climb_peak_m"]
    assert up * down < 0
    assert abs(up - down) >= r_des / 2
    assert s["finished"] == s["spawned"] == 20


def test_perpendicular_flow_ends_with_the_streams_apart_then_home_to_their_altitude(
    perpendicular,
):
    # stopped while the crossed rows are still flying: stream 0 above, stream 1 below
    mid = run(load(PERPENDICULAR, {"scenario.duration": 700.0, "trace.sample_every": 0}))
    assert mid.summary["stream0_altitude_final_m"] > 0 > mid.summary["stream1_altitude_final_m"]
    # run to the end: homing brings every UAV back to its destination's altitude
    step = load(PERPENDICULAR).si["uav"]["speed"] * 1.0
    for k in (0, 1):
        assert abs(perpendicular.summary[f"stream{k}_altitude_final_m"]) <= step


def test_flying_wing_perpendicular_flow_puts_one_stream_above_the_other():
    # Fig. 3.15: the 6-DoF flying wing under the spatial autopilot
    sc = load(SCENARIOS / "fig-3.15.toml", {"trace.sample_every": 0})
    s = run(sc).summary
    assert s["near_misses"] == 0 and s["collisions"] == 0
    up, down = s["stream0_climb_peak_m"], s["stream1_climb_peak_m"]
    assert up * down < 0 and abs(up - down) >= sc.si["avoidance"]["r_des"] / 2
    assert s["finished"] == s["spawned"] == 20
    assert s["efficiency"] > 95.0


def test_stream_arrival_radius_sets_the_ideal_time_and_the_removal():
    doc = _doc(PERPENDICULAR)
    for st in doc["streams"]:
        st["arrival_radius"] = 2.0
    res = run(load_document(doc, "p.toml", overrides={"avoidance.method": "none",
                                                       "trace.sample_every": 0}))
    tr = res.to_pandas()
    arrive = decode_data(tr[tr["kind"] == "arrive"])
    spawn = _spawns(res)
    flown = arrive["t"].to_numpy() - spawn.loc[arrive["uav"], "t"].to_numpy()
    speed = 0.1388889
    # 100 mi each; removed at the first tick within 2 mi: 98 mi of flight
    assert flown == pytest.approx(np.ceil(98.0 / speed), abs=1.0)
    assert res.summary["efficiency"] == pytest.approx(100.0)


def test_collision_radius_defaults_to_300_ft(perpendicular):
    assert perpendicular.summary["collision_radius_m"] == pytest.approx(91.44)
    assert load(PERPENDICULAR).given["metrics"]["collision"] is None


def test_non_cooperating_uavs_fly_straight_to_their_destinations():
    res = run(load(ARRAY["one"]))
    spawns = _spawns(res)
    states = res.states
    length = load(ARRAY["one"]).si["streams"][1]["length"]
    passive = spawns.index[spawns["data.stream"] == 1]
    active = spawns.index[spawns["data.stream"] == 0]
    assert len(passive) == 15

    def offsets(uav):
        sp = spawns.loc[uav]
        p0 = np.array([sp["data.x"], sp["data.y"], sp["data.z"]])
        u = np.array([math.cos(sp["data.heading"]), math.sin(sp["data.heading"]), 0.0])
        track = states[states["uav"] == uav]
        rel = track[["x", "y", "z"]].to_numpy() - p0
        along = rel @ u
        return np.linalg.norm(rel - along[:, None] * u, axis=1), along, track

    for uav in passive:
        off, along, track = offsets(uav)
        assert len(track) > 10
        assert off.max() <= 1e-6 * length
        assert along.min() >= -1e-6 * length and along.max() <= length * (1 + 1e-6)
        assert (track["mode"].astype(str) == "homing").all()
    # the cooperating array did deviate, so the check above is not empty
    assert max(offsets(uav)[0].max() for uav in active) > 10.0
    assert res.summary["collisions"] == 0


@pytest.mark.parametrize(("case", "collide"), [("none", True), ("one", False), ("all", False)])
def test_array_flow_collides_only_without_cooperation(case, collide):
    s = run(load(ARRAY[case], {"trace.sample_every": 0})).summary
    if collide:
        assert s["collisions"] == 45  # 5 lanes x 3 rows x 3 rows, met head-on
        assert s["min_separation_m"] < 3.0
        assert s["efficiency"] == pytest.approx(100.0)
    else:
        assert s["collisions"] == 0 and s["near_misses"] == 0
        assert s["min_separation_m"] > 10.0
    assert s["finished"] == s["spawned"] == 30


def test_spawns_carry_stream_row_and_lane():
    res = run(load(ARRAY["none"], {"trace.sample_every": 0, "scenario.duration": 12.0}))
    sp = _spawns(res)
    assert len(sp) == 30
    assert sorted(set(zip(sp["data.stream"], sp["data.row"], sp["data.lane"],
                          strict=True))) == [(k, r, j) for k in (0, 1)
                                             for r in range(3) for j in range(5)]
    first = sp[(sp["data.stream"] == 0) & (sp["data.row"] == 0)]
    assert np.allclose(first["data.y"], [-200.0, -100.0, 0.0, 100.0, 200.0])
    assert np.allclose(sp.groupby("data.row")["t"].first(), [0.0, 5.0, 10.0])


def test_entry_line_lanes_are_centred_rightmost_first():
    st = Stream(origin=np.array([1.0, 2.0, 3.0]), heading=math.pi / 2, length=10.0, count=2,
                speed=1.0, turn_rate_max=0.1, sensor_range=5.0, abreast=3, spacing=4.0,
                interval=2.0, start=1.0)
    # heading north: the left normal is -x, so lane 0 is east of the origin
    assert np.allclose(st.entry_points(), [[5.0, 2.0, 3.0], [1.0, 2.0, 3.0], [-3.0, 2.0, 3.0]])
    assert np.allclose(st.row_times(), [1.0, 3.0])


def test_ideal_flight_time_follows_the_tick_grid():
    assert ideal_flight_time(100.0, 10.0, 10.0, 1.0, 0.0) == pytest.approx(9.0)
    assert ideal_flight_time(100.0, 10.0, 10.0, 1.0, 0.5) == pytest.approx(9.5)
    assert ideal_flight_time(95.0, 10.0, 10.0, 1.0, 0.0) == pytest.approx(9.0)


def test_straight_flights_between_ticks_have_full_efficiency():
    d = _doc(ARRAY["none"])
    d["trace"]["sample_every"] = 0
    for st in d["streams"]:
        st["start"], st["interval"] = 0.33, 4.77
    d["streams"][1]["speed"] = 9.5
    d["streams"][1]["origin"] = [500.0, 1000.0]  # out of the way: no collisions
    s = run(load_document(d, "off-grid.toml")).summary
    assert s["finished"] == 30
    assert s["efficiency"] == pytest.approx(100.0)


def test_stream_speed_overrides_uav_speed():
    d = _doc(ARRAY["none"])
    d["trace"]["sample_every"] = 0
    d["scenario"]["duration"] = 1.0
    d["streams"][1]["speed"] = 9.5
    sp = _spawns(run(load_document(d, "speeds.toml")))
    assert set(sp.groupby("data.stream")["data.speed"].unique().map(tuple)) == {(12.0,), (9.5,)}


def _error(doc: dict) -> str:
    with pytest.raises(ScenarioError) as ei:
        load_document(doc, "bad.toml")
    return str(ei.value)


@pytest.mark.parametrize(
    ("change", "key"),
    [
        (lambda d: d["streams"][1].update(spacing=0.0), "streams[1].spacing"),
        (lambda d: d["streams"][0].update(interval=0.0), "streams[0].interval"),
        (lambda d: d["streams"][1].update(headng_deg=0.0), "streams[1].headng_deg"),
        (lambda d: d["streams"][0].update(origin=[0.0, 0.0, 0.0, 0.0]), "streams[0].origin"),
        (lambda d: d["streams"][1].update(cooperative="no"), "streams[1].cooperative"),
        (lambda d: d["streams"][0].update(abreast=0), "streams[0].abreast"),
        (lambda d: d["streams"][1].update(length=-1.0), "streams[1].length"),
        (lambda d: d["streams"][0].pop("count"), "streams[0].count"),
        (lambda d: d.update(streams=[]), "streams"),
        (lambda d: d.pop("streams"), "streams"),
        (lambda d: d["scenario"].pop("duration"), "scenario.duration"),
        (lambda d: d["metrics"].update(collision=0.0), "metrics.collision"),
        (lambda d: d["avoidance"].pop("r_des"), "avoidance.r_des"),
    ],
)
def test_bad_streams_input_names_the_key(change, key):
    d = copy.deepcopy(_doc())
    change(d)
    msg = _error(d)
    assert msg.startswith(f"bad.toml: {key}")


def test_planar_model_refuses_streams_at_several_altitudes_and_3d_laws():
    d = _doc()
    d["uav"]["model"] = "kinematic2d"
    d["streams"][1]["origin"] = [500.0, 0.0, 50.0]
    msg = _error(d)
    assert 'uav.model = "kinematic2d"' in msg and "streams[1].origin" in msg
    d = _doc(PERPENDICULAR)
    d["uav"]["model"] = "kinematic2d"
    assert "3-D law" in _error(d)


def test_auto_model_follows_law_and_altitudes():
    from desim.scenarios.streams import _model

    assert _model(load(ARRAY["one"], {"uav.model": "auto"})) == "kinematic2d"
    assert _model(load(PERPENDICULAR)) == "kinematic3d"
    d = _doc()
    d["uav"]["model"] = "auto"
    d["streams"][0]["origin"] = [-500.0, 0.0, 30.0]
    assert _model(load_document(d, "x.toml")) == "kinematic3d"
    # the flying wing picks its autopilot the same way
    assert _model(load(ARRAY["one"])) == "flying_wing2d"
    d["uav"]["model"] = "flying_wing"
    assert _model(load_document(d, "x.toml")) == "flying_wing3d"
