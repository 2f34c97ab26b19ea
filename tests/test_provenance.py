"""Provenance: every message and every coalition decision explained by the trace.

- ``deliveries`` of a flood over static UAVs agree with a breadth-first search
  of the unit-disk graph (networkx): hop = BFS distance, t = t0 + hop * hop_delay,
  hop <= hmax, and each sender is the origin or a relaying receiver one hop nearer;
- every protocol row names its request (and, once formed, its coalition);
- under loss, the strikes marked incomplete are what the summary counts, and
  with ``coalition.confirm`` there are none;
- the random instance is in the run folder; bad questions are one clear error.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import desim
from desim import analysis
from desim.analysis import TraceError
from desim.network.timing import on_grid
from tests.conftest import SCENARIOS

TEN = SCENARIOS / "search-prosecute-10x10.toml"


def _static_flood(points, origin, hmax, hop_delay, mode="limited", comm=100.0):
    doc = {"scenario": {"kind": "broadcast", "duration": 30.0, "dt": 0.5},
           "network": {"mode": mode, "hmax": hmax, "hop_delay": hop_delay},
           "uavs": [{"id": k + 1, "pos": list(p), "speed": 0.0} for k, p in enumerate(points)],
           "broadcasts": [{"t": 1.0, "uav": origin, "go_ahead_after": 20.0}]}
    if mode == "limited":
        doc["network"]["comm_range"] = comm
    return desim.load(doc).run()


def _unit_disk(points, r):
    g = nx.Graph()
    g.add_nodes_from(range(1, len(points) + 1))
    for i, p in enumerate(points):
        for j in range(i + 1, len(points)):
            if math.dist(p, points[j]) <= r:
                g.add_edge(i + 1, j + 1)
    return g


def _check_against_bfs(points, origin, hmax, hop_delay):
    run = _static_flood(points, origin, hmax, hop_delay)
    msg = int(run.trace.loc[run.trace.kind == "send", "msg"].iloc[0])
    dl = analysis.deliveries(run.trace, msg)
    dist = nx.single_source_shortest_path_length(_unit_disk(points, 100.0), origin)
    reach = {u for u, h in dist.items() if 0 < h <= hmax}
    assert set(dl["uav"]) == reach
    by_uav = dl.set_index("uav")
    for r in dl.itertuples():
        assert r.hop == dist[r.uav] <= hmax
        assert r.t == on_grid(1.0 + r.hop * hop_delay)
        if r.sender != origin:  # a receiver that relayed, one hop nearer
            assert by_uav.at[r.sender, "relayed"]
            assert by_uav.at[r.sender, "hop"] == r.hop - 1
        assert r.accepted  # static links: every receiver takes its first copy
        assert r.relayed == (r.hop < hmax)
    return dl


@settings(max_examples=25, deadline=None)
@given(pts=st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=2, max_size=12,
                    unique=True),
       hmax=st.integers(1, 5), hop_delay=st.sampled_from([0.0, 0.1, 0.35]),
       origin=st.integers(0, 11))
def test_deliveries_of_a_static_flood_are_a_bfs(pts, hmax, hop_delay, origin):
    points = [(80.0 * x, 80.0 * y) for x, y in pts]  # neighbours on the grid, 80 m < 100 m
    _check_against_bfs(points, origin % len(points) + 1, hmax, hop_delay)


def test_a_chain_in_detail():
    dl = _check_against_bfs([(0, 0), (90, 0), (180, 0), (270, 0), (360, 0)], 1, 3, 0.1)
    assert dl[["uav", "hop", "sender", "relayed"]].values.tolist() == [
        [2, 1, 1, True], [3, 2, 2, True], [4, 3, 3, False]]
    assert dl.loc[dl.uav == 2, "drop_reasons"].item() == "duplicate:1"  # U3's relay came back


def test_deliveries_under_a_global_radio_are_one_hop():
    run = _static_flood([(0, 0), (5000, 0), (0, 9000)], 1, 3, 0.2, mode="global")
    dl = analysis.deliveries(run.trace, 1)
    assert dl[["uav", "hop", "sender", "relayed"]].values.tolist() == [
        [2, 1, 1, False], [3, 1, 1, False]]
    assert (dl["t"] == on_grid(1.2)).all()


def test_every_message_type_of_a_mission_has_its_deliveries():
    run = desim.load(TEN, {"scenario.duration": 60.0}).run()
    tr = run.trace
    hop = 0.1
    for mtype in ("request", "proposal", "decision", "directed_search"):
        msg = int(tr.loc[(tr.kind == "send") & (tr.mtype == mtype), "msg"].iloc[0])
        dl = analysis.deliveries(tr, msg)
        t0 = tr.loc[(tr.kind == "send") & (tr.msg == msg) & (tr.uav == tr.origin), "t"].iloc[0]
        assert len(dl) and (dl["hop"] <= 3).all()
        assert np.allclose(dl["t"], t0 + dl["hop"] * hop, atol=1e-9)
        relayers = set(dl.loc[dl.relayed, "uav"]) | {int(tr.loc[tr.msg == msg, "origin"].iloc[0])}
        assert set(dl["sender"]) <= relayers


# -- threaded ids -----------------------------------------------------------------

@pytest.fixture(scope="module")
def mission():
    return desim.load(TEN, {"scenario.duration": 200.0, "network.loss": 0.2}).run()


def test_every_protocol_row_names_its_request(mission):
    tr = mission.trace
    requests = set(tr.loc[tr.kind == "coalition_request", "msg"])
    kinds = ("proposal", "coalition_decision", "join", "go_ahead", "strike", "abort",
             "target_destroyed", "leave", "decline", "request_ignored", "give_up")
    rows = tr[tr.kind.isin(kinds)]
    assert {"go_ahead", "strike", "proposal", "coalition_decision"} <= set(rows.kind)
    for kind, d in zip(rows.kind, rows.data, strict=True):
        d = json.loads(d)
        assert "request" in d, kind
        assert d["request"] == -1 or d["request"] in requests, (kind, d)
    formed = tr[tr.kind.isin(("join", "go_ahead", "strike"))]
    assert all(json.loads(d)["coalition"] >= 1 for d in formed.data)
    dec = tr[(tr.kind == "coalition_decision") & (tr.data.str.contains('"request":[0-9]'))]
    assert (dec["mtype"] == "decision").all() and (dec["msg"] > 0).all()  # its own flood


def test_coalitions_gain_the_provenance_columns(mission):
    co = analysis.coalitions(mission.trace)
    formed = co[co["members"].map(len) > 0]
    assert len(formed) == mission.summary["coalitions_formed"]
    for r in formed.itertuples():
        assert set(r.struck_by) <= set(r.members)
        if r.incomplete:  # a member never joined, so it never went ahead
            assert r.members_without_go_ahead
        if r.deadline_met:
            assert not r.members_without_go_ahead or r.outcome == "aborted"
    s2 = formed[formed.request > 0]
    assert (s2["decision"] > 0).all()
    missed = s2[~s2["deadline_met"].astype(bool)]
    assert len(missed)  # with 20 % loss some member misses a decision...
    assert missed["members_without_go_ahead"].map(len).gt(0).all()  # ...and never goes


def test_the_silent_choices_are_rows(mission):
    tr = mission.trace
    why = {}
    for kind in ("request_ignored", "leave", "give_up"):
        why[kind] = {json.loads(d)["reason"] for d in tr.loc[tr.kind == kind, "data"]}
    assert {"busy", "no_resources", "lower_token"} & why["request_ignored"]
    assert {"not_chosen", "no_decision"} <= why["leave"]
    assert why["give_up"] <= {"target_destroyed", "taken", "out_of_sensor_range"}


def test_detect_rows_and_the_instance(mission):
    tr = mission.trace
    d = json.loads(tr.loc[tr.kind == "detect", "data"].iloc[0])
    assert {"x", "y", "requires"} <= set(d)
    inst = mission.summary["instance"]
    assert len(inst["uavs"]) == 10 and len(inst["targets"]) == 10
    assert inst["radio"] == {"mode": "limited", "comm_range": 300.0, "hmax": 3,
                             "hop_delay": 0.1, "loss": 0.2}
    t = inst["targets"][0]
    assert {"id", "pos", "motion", "speed", "heading", "requires"} <= set(t)
    assert all(len(u["resources"]) == 3 for u in inst["uavs"])


# -- incomplete coalitions under loss ---------------------------------------------

def _strike_rows(run):
    st_ = run.trace[run.trace.kind == "strike"]
    return [json.loads(d) for d in st_.data]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_incomplete_strikes_are_what_the_trace_shows(seed):
    run = desim.load(TEN, {"network.loss": 0.5, "scenario.seed": seed,
                           "trace.sample_every": 0.0}).run()
    marked = sum(d["incomplete"] for d in _strike_rows(run))
    assert run.summary["incomplete_strikes"] == marked
    co = analysis.coalitions(run.trace)
    assert co["incomplete"].sum() <= marked


def test_some_coalition_strikes_incomplete_at_half_loss():
    total = 0
    for seed in (1, 2, 3):
        total += desim.load(TEN, {"network.loss": 0.5, "scenario.seed": seed,
                                  "trace.sample_every": 0.0}).run().summary["incomplete_strikes"]
    assert total > 0


def _confirmed_run(seed, confirm, loss=0.5):
    return desim.load(TEN, {"network.loss": loss, "scenario.seed": seed,
                            "coalition.confirm": confirm, "trace.sample_every": 0.0}).run()


@pytest.mark.parametrize("seed", range(1, 7))
def test_with_confirmation_no_coalition_strikes_incomplete(seed):
    run = _confirmed_run(seed, True)
    tr = run.trace
    assert {"ack", "coalition_confirm"} <= set(tr.kind)
    assert run.summary["incomplete_strikes"] == 0
    assert not any(d["incomplete"] for d in _strike_rows(run))


def test_the_presence_check_withholds_strikes():
    """Under loss some member misses the confirmation; the others see it absent at
    the target and withhold their strikes (``abort``, reason ``incomplete``)."""
    withheld = 0
    for seed in range(1, 7):
        tr = _confirmed_run(seed, True).trace
        ab = tr[tr.kind == "abort"]
        withheld += sum(json.loads(d)["reason"] == "incomplete" for d in ab["data"])
    assert withheld > 0


def test_confirmation_timing():
    """go-ahead = t0 + 5 hmax hop_delay + window + decide with confirmation."""
    run = desim.load(TEN, {"coalition.confirm": True, "scenario.duration": 30.0}).run()
    tr = run.trace
    r = tr[tr.kind == "coalition_request"].iloc[0]
    assert json.loads(r.data)["go_ahead"] == pytest.approx(r.t + 5 * 3 * 0.1 + 0.2 + 0.3)
    conf = tr[tr.kind.isin(("coalition_confirm", "coalition_cancel"))]
    for row in conf.itertuples():
        req = json.loads(row.data)["request"]
        t0 = tr.loc[(tr.kind == "coalition_request") & (tr.msg == req), "t"].item()
        assert row.t == pytest.approx(t0 + 4 * 3 * 0.1 + 0.2 + 0.3)  # the acks are due


def test_without_loss_every_member_joins_and_none_is_incomplete():
    """The farthest member hears a decision due exactly at its go-ahead time (the 1 ns
    grid of desim.network.timing): no coalition strikes incomplete without loss."""
    for seed in (1, 14):
        run = desim.load(TEN, {"scenario.seed": seed, "trace.sample_every": 0.0}).run()
        co = analysis.coalitions(run.trace)
        formed = co[co["members"].map(len) > 0]
        assert formed["deadline_met"].all()
        assert run.summary["incomplete_strikes"] == 0



@pytest.mark.parametrize("confirm", [False, True])
def test_no_hop_delay(confirm):
    """With ``hop_delay = 0`` the decision (or the confirmation) goes out at the
    go-ahead itself: it is still sent, heard before the members' holds end, and
    every formed coalition strikes complete."""
    for seed in (1, 3):
        run = desim.load(TEN, {"scenario.seed": seed, "network.hop_delay": 0.0,
                               "coalition.confirm": confirm,
                               "trace.sample_every": 0.0}).run()
        tr = run.trace
        assert run.summary["percent_completed"] == 100.0
        assert run.summary["incomplete_strikes"] == 0
        co = analysis.coalitions(tr)
        assert co[co["members"].map(len) > 0]["deadline_met"].all()
        leaves = [json.loads(d)["reason"] for d in tr.loc[tr.kind == "leave", "data"]]
        assert "no_confirmation" not in leaves

# -- bad questions ---------------------------------------------------------------

def test_an_unknown_message_and_an_old_trace_are_clear_errors(mission, tmp_path):
    with pytest.raises(TraceError, match="msg = 999999: expected a message id of this run"):
        analysis.deliveries(mission.trace, 999999)
    old = mission.trace.copy()
    old["data"] = [json.dumps({k: v for k, v in json.loads(d).items()
                               if k not in ("request", "coalition")}) for d in old["data"]]
    with pytest.raises(TraceError, match="no request ids"):
        analysis.coalitions(old)
    folder = mission.write(tmp_path / "run")
    cmd = [sys.executable, "-m", "desim", "trace", str(folder), "--msg"]
    bad = subprocess.run([*cmd, "999999"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
    good = subprocess.run([*cmd, "1"], capture_output=True, text=True)
    assert good.returncode == 0 and good.stdout.startswith("msg 1: request from U")
