"""Search and prosecute with collision avoidance among the UAVs (thesis 6.3)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from desim.agents.mission.state import COMMITTED, SEARCH, STRIKE
from desim.scenarios import ScenarioError, load
from desim.scenarios import execute as run
from desim.trace import decode_data
from tests.conftest import SCENARIOS

AVOID = SCENARIOS / "search-prosecute-avoid.toml"


@pytest.fixture(scope="module")
def runs():
    return {m: run(load(AVOID, {"avoidance.method": m})) for m in ("none", "rca2d")}


def test_the_mission_completes_with_avoidance_above_prosecution(runs):
    with_ca, without = runs["rca2d"].summary, runs["none"].summary
    assert with_ca["percent_completed"] == 100.0
    assert with_ca["conflicts"] > 0 and without["conflicts"] == 0
    assert with_ca["near_misses"] < without["near_misses"]
    # the same instance: the avoidance only changes the paths
    assert with_ca["targets_total"] == without["targets_total"]


def test_coalition_members_do_not_avoid_one_another(runs):
    res = runs["rca2d"]
    tr = res.to_pandas()
    decisions = tr[tr["kind"] == "coalition_decision"]
    conflicts = tr[tr["kind"] == "conflict"]
    for _, d in decisions.iterrows():
        data = json.loads(d["data"])
        members = set(data["members"])
        if len(members) < 2:
            continue
        # from the decision until the strike, no member starts avoiding another member
        # (the first to strike leaves the coalition; its partners, one tick from their
        # own strike, may then see it as traffic)
        window = conflicts[(conflicts["t"] >= d["t"])
                           & (conflicts["t"] < data["strike_t"] - 0.2)]
        pair = window["uav"].isin(members) & window["other"].isin(members)
        assert not pair.any()


def test_strike_groups_follow_the_phase():
    from desim.scenarios.search_prosecute import _strike_groups

    sc = load(AVOID)
    built = sc.kind.build(sc)
    w = built.world
    f = w.fleet
    s = f.live()
    f.phase[s[:3]] = [COMMITTED, STRIKE, SEARCH]
    f.task[s[:3]] = [7, 7, 7]
    _strike_groups(w, 0.0)
    assert f.group[s[:3]].tolist() == [7, 7, -1]
    assert np.all(f.group[s[3:]] == -1)


def test_avoidance_needs_r_des():
    with pytest.raises(ScenarioError, match=r"avoidance\.r_des"):
        load(SCENARIOS / "search-prosecute-10x10.toml", {"avoidance.method": "rca2d"})


def test_busy_uavs_stand_on():
    res = run(load(AVOID, {"avoidance.stand_on": "busy"}))
    tr = res.to_pandas()
    conflicts = tr[tr["kind"] == "conflict"]
    assert len(conflicts) > 0  # the searchers still avoid
    # a UAV that answered a request (hold) or joined a coalition keeps its course until
    # its go-ahead: none of its conflicts start between its proposal (or, for a leader,
    # its joining) for that coalition's request and its go-ahead
    rows = decode_data(tr[tr["kind"].isin(["proposal", "join", "go_ahead"])])
    for _, g in rows[rows["kind"] == "go_ahead"].iterrows():
        mine = rows[(rows["uav"] == g["uav"]) & (rows["data.request"] == g["data.request"])
                    & (rows["data.coalition"].isna() | (rows["kind"] == "join"))]
        start = mine[mine["kind"].isin(["proposal", "join"])]["t"].min()
        held = conflicts[(conflicts["uav"] == g["uav"]) & (conflicts["t"] > start + 0.2)
                         & (conflicts["t"] < g["t"])]
        assert held.empty
    assert res.summary["percent_completed"] == 100.0


def test_striking_uavs_stand_on():
    res = run(load(AVOID, {"avoidance.stand_on": "striking"}))
    tr = res.to_pandas()
    conflicts = tr[tr["kind"] == "conflict"]
    go = tr[tr["kind"] == "go_ahead"]
    strikes = tr[tr["kind"].isin(["strike", "abort"])]
    assert len(conflicts) > 0
    for _, g in go.iterrows():  # from its go-ahead to its strike (or abort) a UAV never avoids
        end = strikes[(strikes["uav"] == g["uav"]) & (strikes["t"] >= g["t"])]["t"].min()
        mine = conflicts[(conflicts["uav"] == g["uav"]) & (conflicts["t"] > g["t"] + 0.2)
                         & (conflicts["t"] < end)]
        assert mine.empty
