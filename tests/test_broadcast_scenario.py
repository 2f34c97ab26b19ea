"""Scenario kind ``broadcast``: flooding studies from a file (thesis 5.2)."""

from __future__ import annotations

import copy
import tomllib

import pytest

from desim.scenarios import ScenarioError, load, load_document
from desim.scenarios import execute as run
from tests.conftest import SCENARIOS

FLOOD = SCENARIOS / "flood.toml"


def _doc() -> dict:
    return tomllib.loads(FLOOD.read_text())


def test_chain_first_receptions_are_exactly_h_hop_delays():
    res = run(load(FLOOD))
    tr = res.to_pandas()
    recv = tr[(tr["kind"] == "recv") & (tr["uav"] != tr["origin"])]
    first = recv.groupby("uav")["t"].min().to_dict()
    # U1 floods at 1.0 s; U(k+1) is k hops away; hmax = 3, hop delay 0.1 s
    assert first == {2: 1.0 + 0.1, 3: 1.0 + 2 * 0.1, 4: 1.0 + 3 * 0.1}
    assert 5 not in first
    assert res.summary["mean_reach"] == 3
    assert res.summary["relays"] == 2


def test_global_mode_reaches_everyone_in_one_hop():
    d = _doc()
    d["network"] = {"mode": "global", "hop_delay": 0.5, "hmax": 1}
    tr = run(load_document(d, "g.toml")).to_pandas()
    recv = tr[(tr["kind"] == "recv") & (tr["uav"] != tr["origin"])]
    assert sorted(recv["uav"]) == [2, 3, 4, 5]
    assert set(recv["t"]) == {1.5}


def test_total_loss_delivers_nothing_and_failures_silence():
    d = _doc()
    d["network"]["loss"] = 1.0
    assert run(load_document(d, "l.toml")).summary["accepted"] == 0
    d = _doc()
    d["failures"] = [{"uav": 2, "t": 0.5}]
    s = run(load_document(d, "f.toml")).summary
    assert s["accepted"] == 0  # the only relay toward the rest failed before the flood


def test_same_seed_same_trace_with_loss(tmp_path):
    d = _doc()
    d["network"]["loss"] = 0.5
    d["broadcasts"] = [dict(d["broadcasts"][0], t=float(k)) for k in range(1, 10)]
    a = run(load_document(copy.deepcopy(d), "l.toml"), tmp_path / "a")
    b = run(load_document(copy.deepcopy(d), "l.toml"), tmp_path / "b")
    assert (tmp_path / "a" / "trace.parquet").read_bytes() == \
        (tmp_path / "b" / "trace.parquet").read_bytes()
    assert 0 < a.summary["dropped_lost"] == b.summary["dropped_lost"]


@pytest.mark.parametrize(("edit", "key"), [
    (lambda d: d["broadcasts"][0].update(uav=9), "broadcasts[0].uav"),
    (lambda d: d["uavs"][1].update(id=1), "uavs[1].id"),
    (lambda d: d["network"].pop("comm_range"), "network.comm_range"),
    (lambda d: d["network"].update(loss=1.5), "network.loss"),
    (lambda d: d["uavs"][0].update(pos=[1.0]), "uavs[0].pos"),
    (lambda d: d["broadcasts"][0].update(mtype="gossip"), "broadcasts[0].mtype"),
    (lambda d: d["broadcasts"][0].update(t=99.0), "broadcasts[0].t"),
])
def test_bad_input(edit, key):
    d = _doc()
    edit(d)
    with pytest.raises(ScenarioError, match=key.replace("[", r"\[").replace("]", r"\]")):
        load_document(d, "bad.toml")


def test_grid_floods_cover_the_grid_and_repeat_exactly(tmp_path):
    """scenarios/files/flood-grid.toml (the network benchmark's grid): 900 UAVs with 4
    neighbours each, hmax 60 > the 58-hop diameter, so every flood reaches everyone;
    two runs write the same trace byte for byte."""
    path = SCENARIOS / "flood-grid.toml"
    a = run(load(path), tmp_path / "a")
    run(load(path), tmp_path / "b")
    assert (tmp_path / "a" / "trace.parquet").read_bytes() == \
        (tmp_path / "b" / "trace.parquet").read_bytes()
    s = a.summary
    links = 2 * 30 * 29  # grid links, each heard both ways per flood
    assert s["messages"] == 40 and s["mean_reach"] == 899
    assert s["transmissions"] == 40 * 900 and s["received"] == 40 * 2 * links
    assert s["accepted"] == s["relays"] == 40 * 899
    assert s["dropped_duplicate"] == s["received"] - s["accepted"] == s["dropped_total"]
    # the first flood starts at a corner: the opposite corner is 58 hops of 0.05 s away
    assert s["max_latency_s"] == pytest.approx(58 * 0.05)
    assert a.to_pandas()["kind"].value_counts()["recv"] == s["received"]
