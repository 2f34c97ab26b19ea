"""The random-flights test case (2.5.1) end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from desim.scenarios import execute as run
from desim.scenarios import load
from desim.trace import COLUMNS, decode_data
from tests.conftest import SCENARIOS

TABLE = SCENARIOS / "table-2.1.toml"
SHORT = {"random_flights.count": 12, "random_flights.measure": 400.0}


def test_density_is_kept_and_metrics_are_sane():
    res = run(load(TABLE, SHORT))
    s = res.summary
    w = res.world
    assert len(w.fleet) == 12  # replaced on arrival
    assert s["finished"] > 0
    assert 50.0 < s["efficiency"] <= 100.0
    assert s["near_misses"] >= 0
    assert s["decision_time_s"] > 0 and s["wall_time_s"] >= s["decision_time_s"]
    tr = res.to_pandas()
    assert list(tr.columns) == list(COLUMNS)
    assert tr["t"].is_monotonic_increasing
    assert (tr["kind"] == "spawn").sum() == s["spawned"]
    arrivals = decode_data(tr[tr["kind"] == "arrive"])
    assert (arrivals["data.flight_time"] >= arrivals["data.ideal_time"] - 1e-9).all()


def test_no_avoidance_flies_straight_at_full_efficiency():
    """With method "none" every UAV flies its straight line: efficiency is exactly 100 %."""
    res = run(load(TABLE, {**SHORT, "avoidance.method": "none"}))
    assert res.summary["efficiency"] == pytest.approx(100.0)
    assert res.summary["conflicts"] == 0


def test_avoidance_reduces_near_misses():
    over = {"random_flights.count": 40, "random_flights.measure": 1500.0}
    base = run(load(TABLE, {**over, "avoidance.method": "none"})).summary["near_misses"]
    rca = run(load(TABLE, over)).summary["near_misses"]
    assert rca < base


def test_near_misses_count_entries_not_steps():
    res = run(load(TABLE, {**SHORT, "avoidance.method": "none"}))
    tr = res.to_pandas()
    nm = tr[tr["kind"] == "near_miss"]
    # a pair appears again only after it left the ball; without avoidance pairs on
    # straight lines meet once
    pairs = list(zip(nm["uav"], nm["other"], strict=True))
    assert len(pairs) == len(set(pairs))
    assert (nm["uav"] < nm["other"]).all()
    assert res.summary["near_misses_total"] == len(nm)


def test_same_seed_gives_byte_identical_trace(tmp_path):
    a = run(load(TABLE, SHORT), tmp_path / "a")
    b = run(load(TABLE, SHORT), tmp_path / "b")
    assert (tmp_path / "a" / "trace.parquet").read_bytes() == (
        tmp_path / "b" / "trace.parquet"
    ).read_bytes()
    assert (tmp_path / "a" / "states.parquet").read_bytes() == (
        tmp_path / "b" / "states.parquet"
    ).read_bytes()
    assert a.summary["near_misses"] == b.summary["near_misses"]


def test_other_seed_gives_another_run():
    a = run(load(TABLE, SHORT)).to_pandas()
    b = run(load(TABLE, {**SHORT, "scenario.seed": 2})).to_pandas()
    assert not a.equals(b)


def test_run_folder_contents(tmp_path):
    run(load(TABLE, SHORT), tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in ("near_misses", "efficiency", "finished", "decision_time_s", "wall_time_s",
                "seed", "version", "parameters"):
        assert key in summary
    assert summary["parameters"]["avoidance"]["r_des"] == 6.0  # as written (miles)
    states = pq.read_table(tmp_path / "states.parquet").to_pandas()
    assert set(states.columns) == {"t", "uav", "x", "y", "z", "heading", "speed", "mode"}
    # sampled every 10 s
    assert np.allclose(np.diff(np.unique(states["t"])), 10.0)
    assert set(states["mode"].astype(str)) <= {"homing", "avoiding"}
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary files left


def test_sensing_noise_is_seeded_and_zero_noise_is_exact():
    noisy = {**SHORT, "sensing.sigma_pos": 0.3}
    a = run(load(TABLE, noisy)).to_pandas()
    b = run(load(TABLE, noisy)).to_pandas()
    assert a.equals(b)
    clean = run(load(TABLE, SHORT)).to_pandas()
    zero = run(load(TABLE, {**SHORT, "sensing.sigma_pos": 0.0})).to_pandas()
    assert clean.equals(zero)
    assert not a.equals(clean)


def _hetero_doc(**uav):
    import tomllib

    doc = tomllib.loads(TABLE.read_text())
    del doc["uav"]["speed"], doc["uav"]["turn_rate_max_deg"]
    doc["uav"].update(uav)
    doc["random_flights"].update(count=15, measure=600.0)
    return doc


def test_heterogeneous_speeds_with_matching_turn_rates():
    """3.6.5: each UAV draws one of the listed speeds and keeps it, with its own limit."""
    from desim.scenarios import load_document

    speeds = [0.1, 0.14, 0.18]  # mi/s
    rates = [6.0, 5.0, 4.0]  # deg/s
    sc = load_document(_hetero_doc(speeds=speeds, turn_rates_max_deg=rates), "het.toml")
    res = run(sc)
    tr = decode_data(res.to_pandas().query("kind == 'spawn'"))
    mile = 1609.344
    drawn = sorted(set(np.round(tr["data.speed"] / mile, 6)))
    assert drawn == speeds
    f = res.world.fleet
    live = f.live()
    for v, w in zip(f.speed[live] / mile, np.degrees(f.turn_rate_max[live]), strict=True):
        assert w == pytest.approx(rates[speeds.index(round(v, 6))])
    assert res.summary["finished"] > 0
    assert res.summary["efficiency"] > 80.0


def test_speed_and_speeds_are_exclusive():
    from desim.scenarios import ScenarioError, load_document

    doc = _hetero_doc(speeds=[0.1], speed=0.1, turn_rate_max_deg=5.0)
    with pytest.raises(ScenarioError, match=r"exactly one of uav\.speed and uav\.speeds"):
        load_document(doc, "het.toml")
    doc = _hetero_doc(speeds=[0.1, 0.2], turn_rates_max_deg=[5.0])
    with pytest.raises(ScenarioError, match=r"uav\.turn_rates_max_deg"):
        load_document(doc, "het.toml")


MI = 1609.344


def _entry_gaps(over):
    """Run with ``over`` and record, at every entry, its distance to the nearest flying UAV."""
    sc = load(TABLE, {"trace.sample_every": 0.0, **over})
    gaps: list[float] = []
    from desim.world import World

    spawn = World.spawn

    def recording(self, **values):
        f = self.fleet
        live = f.live()
        if live.size:
            others = f.positions_at(self.now, live)
            gaps.append(float(np.sqrt(((others - values["pos"]) ** 2).sum(axis=1)).min()))
        return spawn(self, **values)

    World.spawn = recording
    try:
        res = run(sc)
    finally:
        World.spawn = spawn
    return res, np.array(gaps)


def test_spawn_clearance_keeps_entries_away_from_the_traffic():
    dense = {"random_flights.count": 60, "random_flights.measure": 900.0}
    res0, gaps0 = _entry_gaps(dense)
    assert (gaps0 < 6.0 * MI).any()  # independent entries do land next to other UAVs
    assert res0.summary["crowded_entries"] == 0
    res, gaps = _entry_gaps({**dense, "random_flights.spawn_clearance": 12.0})
    crowded = res.summary["crowded_entries"]
    assert np.count_nonzero(gaps < 12.0 * MI) == crowded
    assert crowded < 3
    # entries clear of every UAV's sensor range: no near miss is one of a pair that met there
    assert res.summary["near_misses_at_entry"] == 0
    assert res0.summary["near_misses_at_entry"] <= res0.summary["near_misses"]


def test_near_misses_at_entry_are_the_pairs_that_met_there():
    """Recount from the trace and the states: pairs whose younger UAV entered within 10 mi."""
    res = run(load(TABLE, {"random_flights.count": 60, "random_flights.measure": 1500.0,
                           "trace.sample_every": 1.0}))
    s = res.summary
    tr = res.to_pandas()
    spawns = decode_data(tr[tr["kind"] == "spawn"]).set_index("uav")
    states = res.states.set_index(["uav", "t"])
    nm = tr[(tr["kind"] == "near_miss") & (tr["t"] >= s["t_density_s"])]
    met = 0
    for a, b in zip(nm["uav"], nm["other"], strict=True):
        young, old = (a, b) if spawns.at[a, "t"] >= spawns.at[b, "t"] else (b, a)
        t = spawns.at[young, "t"]
        entry = spawns.loc[young, ["data.x", "data.y", "data.z"]].to_numpy(float)
        other = states.loc[(old, t), ["x", "y", "z"]].to_numpy(float)
        met += np.linalg.norm(entry - other) <= 10.0 * MI
    assert s["near_misses_at_entry"] == met
    assert 0 < met <= s["near_misses"]


def test_spawn_clearance_must_not_be_negative(tmp_path):
    from desim.errors import ScenarioError

    with pytest.raises(ScenarioError, match="spawn_clearance"):
        load(TABLE, {"random_flights.spawn_clearance": -1.0})


def test_horizontal_arrival_ignores_the_altitude():
    """A UAV 8 m straight above its destination is at it judged horizontally, not in space."""
    from desim.fleet import Fleet

    f = Fleet()
    f.spawn(0.0, id=1, pos=[100.0, 50.0, 8.0], vel=[12.0, 0.0, 0.0], dest=[100.0, 50.0, 0.0])
    f.spawn(0.0, id=2, pos=[0.0, 6.0, 0.0], vel=[12.0, 0.0, 0.0], dest=[0.0, 0.0, 0.0])
    assert f.at_destination(5.0).size == 0
    assert f.ids[f.at_destination(5.0, horizontal=True)].tolist() == [1]
    assert f.ids[f.at_destination(10.0)].tolist() == [1, 2]


@pytest.mark.parametrize("rule", ["sphere", "horizontal"])
def test_straight_climbing_flights_keep_full_efficiency_under_either_arrival_rule(rule):
    """Modified random flights (destinations 20 mi up) without avoidance fly straight lines;
    the ideal time is the time the arrival rule records on that line, so every flight scores
    exactly 100 % (judged horizontally the line arrives after d (1 - r / d_h))."""
    over = {"random_flights.count": 10, "random_flights.measure": 3000.0,
            "avoidance.method": "none", "random_flights.arrival_radius": 3.0,
            "random_flights.arrival": rule}
    s = run(load(SCENARIOS / "table-2.8-case1.toml", over)).summary
    assert s["finished"] > 5
    assert s["arrival"] == rule
    assert s["efficiency"] == pytest.approx(100.0, abs=1e-9)


def test_arrival_rule_is_checked():
    from desim.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"random_flights\.arrival"):
        load(TABLE, {"random_flights.arrival": "cylinder"})


def test_the_sign_audit_of_the_bench_runs():
    """``bench/random_flights.py sign`` swaps a law in the registry for an audited
    one and back (docs/RESULTS.md, "Why the printed sign fails")."""
    bench = Path(__file__).resolve().parents[1] / "bench" / "random_flights.py"
    out = subprocess.run([sys.executable, str(bench), "sign", "--seeds", "1", "--count", "12",
                          "--laws", "rca2d"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    row = [ln for ln in out.stdout.splitlines() if ln.startswith("| rca2d |")]
    assert len(row) == 1
    steps, against = row[0].split("|")[2:4]
    assert int(steps) > 0 and float(against) == 0.0  # RCA-2D never pulls against the miss
