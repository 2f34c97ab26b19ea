"""Scenario files: every file smoke-runs, bad input is refused with a clear message."""

from __future__ import annotations

import copy
import tomllib

import pytest

import desim.scenarios
from desim.scenarios import ScenarioError, load, load_document
from desim.scenarios import execute as run
from tests.conftest import MILE, SCENARIOS
from tests.golden import digests, recorded, scenario_files, short

TABLE = SCENARIOS / "table-2.1.toml"


def _doc() -> dict:
    return tomllib.loads(TABLE.read_text())


_short = short
_scenario_files = scenario_files


@pytest.mark.parametrize("path", _scenario_files(), ids=lambda p: p.name)
def test_every_scenario_file_smoke_runs(path, tmp_path):
    res = run(_short(path), tmp_path / "run")
    for name in ("trace.parquet", "states.parquet", "summary.json"):
        assert (tmp_path / "run" / name).stat().st_size > 0
    assert res.summary["seed"] == load(path).seed
    # byte for byte the run recorded before the last refactor (tests/golden)
    assert digests(res) == recorded()[path.name]


def test_table_file_converts_to_si():
    sc = load(TABLE)
    assert sc.kind.name == "random_flights"
    assert sc.si["random_flights"]["r_outer"] == pytest.approx(120 * MILE)
    assert sc.si["uav"]["speed"] == pytest.approx(0.1388889 * MILE)
    assert sc.si["uav"]["turn_rate_max"] == pytest.approx(5 * 3.141592653589793 / 180)
    assert sc.si["metrics"]["near_miss"] == pytest.approx(5 * MILE)
    assert sc.name == "table-2.1" and sc.seed == 1


def _error(doc: dict, **over) -> str:
    with pytest.raises(ScenarioError) as ei:
        load_document(doc, "bad.toml", overrides=over or None)
    msg = str(ei.value)
    assert msg.startswith("bad.toml")
    return msg


def test_unknown_key():
    d = _doc()
    d["avoidance"]["rdes"] = 6.0
    msg = _error(d)
    assert "avoidance.rdes" in msg and "r_des" in msg


def test_unknown_section():
    d = _doc()
    d["avoidence"] = {"method": "rca2d"}
    assert "avoidence" in _error(d)


def test_wrong_type():
    d = _doc()
    d["random_flights"]["count"] = "twenty"
    msg = _error(d)
    assert 'random_flights.count = "twenty"' in msg and "integer" in msg


def test_bool_is_not_a_number():
    d = _doc()
    d["uav"]["speed"] = True
    assert "uav.speed" in _error(d)


@pytest.mark.parametrize(("section", "key"), [("uav", "speed"), ("random_flights", "r_outer"),
                                              ("scenario", "dt"), ("metrics", "near_miss"),
                                              ("random_flights", "measure"),
                                              ("uav", "sensor_range")])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_non_positive_lengths_and_times(section, key, value):
    d = _doc()
    d[section][key] = value
    msg = _error(d)
    assert f"{section}.{key} = {value!r}" in msg and "positive" in msg


def test_inner_circle_must_be_inside():
    d = _doc()
    d["random_flights"]["r_inner"] = 130.0
    msg = _error(d)
    assert "random_flights.r_inner = 130.0" in msg and "r_outer" in msg


def test_unknown_method():
    d = _doc()
    d["avoidance"]["method"] = "rca9"
    msg = _error(d)
    assert 'avoidance.method = "rca9"' in msg and '"rca2d"' in msg


def test_unknown_kind_and_unit():
    d = _doc()
    d["scenario"]["kind"] = "dogfight"
    assert "scenario.kind" in _error(d)
    d = _doc()
    d["units"]["length"] = "furlong"
    assert "units.length" in _error(d)


def test_missing_required_key():
    d = _doc()
    del d["uav"]["speed"]
    assert "uav.speed: missing" in _error(d)


def test_overrides_are_validated_like_file_values():
    d = _doc()
    sc = load_document(copy.deepcopy(d), "ok.toml", overrides={"random_flights.count": 7})
    assert sc.given["random_flights"]["count"] == 7
    with pytest.raises(ScenarioError, match=r"random_flights\.count = -3"):
        load_document(copy.deepcopy(d), "ok.toml", overrides={"random_flights.count": -3})
    with pytest.raises(ScenarioError, match=r"--set: uav\.sped"):
        load_document(copy.deepcopy(d), "ok.toml", overrides={"uav.sped": 1.0})


def test_parse_overrides_form():
    assert desim.scenarios.parse_overrides(["a.b=1", "c.d=x"]) == {"a.b": 1, "c.d": "x"}
    with pytest.raises(ScenarioError, match=r"section\.key=value"):
        desim.scenarios.parse_overrides(["nodot=1"])


def test_toml_syntax_error_names_the_file(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[scenario\nkind = 1\n")
    with pytest.raises(ScenarioError, match=r"broken\.toml: expected valid TOML"):
        load(p)


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="readable file"):
        load(tmp_path / "nope.toml")


def test_planar_model_refuses_3d_geometry_and_laws():
    d = _doc()
    d["uav"]["model"] = "kinematic2d"
    d["random_flights"]["h"] = 20.0
    assert 'uav.model = "kinematic2d"' in _error(d)
    d = _doc()
    d["uav"]["model"] = "kinematic2d"
    d["avoidance"]["method"] = "rca3d_o"
    assert "3-D law" in _error(d)


def test_auto_model_follows_law_and_geometry():
    from desim.scenarios.random_flights import _model

    assert _model(load(TABLE)) == "kinematic2d"
    assert _model(load(TABLE, {"avoidance.method": "rca3d_i"})) == "kinematic3d"
    assert _model(load(TABLE, {"random_flights.altitude_band": 5.0})) == "kinematic3d"


def test_positive_integer_message_says_positive():
    d = _doc()
    d["random_flights"]["count"] = -3
    assert "a positive integer" in _error(d)


def test_another_seed_keeps_the_overrides():
    sc = load(TABLE, {"random_flights.count": 7, "random_flights.measure": 60.0})
    again = sc.with_seed(5)
    assert again.seed == 5
    assert again.overrides == {**sc.overrides, "scenario.seed": 5}
    assert again.si["random_flights"]["count"] == 7
    assert again.si["random_flights"]["measure"] == 60.0
    assert sc.with_seed(5).si == load(TABLE, {**sc.overrides, "scenario.seed": 5}).si


def test_a_scenario_keeps_its_document_as_given():
    """Neither the overrides nor changes to the values a scenario hands out reach the
    document it was loaded from, nor its copies with other seeds."""
    flood = SCENARIOS / "flood-grid.toml"
    sc = load(flood, {"network.hmax": 7})
    sc.given["uavs"][0]["pos"].append(99.0)  # a builder that changes what it was given
    sc.given["network"]["hop_delay"] = 1.0
    again = sc.with_seed(3)
    assert again.given["uavs"][0]["pos"] == [0.0, 0.0]
    assert again.si["network"]["hmax"] == 7 and again.given["network"]["hop_delay"] == 0.05
    doc = {"scenario": {"kind": "broadcast", "duration": 1.0}, "network": {"mode": "global"},
           "uavs": [{"id": 1, "pos": [0, 0]}]}
    sc = load(doc, {"network.mode": "limited", "network.comm_range": 10.0})
    sc.given["uavs"][0]["pos"].append(5)
    assert doc == {"scenario": {"kind": "broadcast", "duration": 1.0},
                   "network": {"mode": "global"}, "uavs": [{"id": 1, "pos": [0, 0]}]}
    assert sc.with_seed(2).given["uavs"][0]["pos"] == [0, 0]
