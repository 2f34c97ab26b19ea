"""Search-and-prosecute missions (Ch. 4-5) end to end."""

from __future__ import annotations

import copy
import json
import tomllib

import numpy as np
import pytest

from desim.scenarios import ScenarioError, load, load_document
from desim.scenarios import execute as run
from desim.trace import decode_data
from tests.conftest import SCENARIOS

EX = SCENARIOS / "ex-4.5.1.toml"


def _doc() -> dict:
    return tomllib.loads(EX.read_text())


def _events(res, kind):
    tr = res.to_pandas()
    rows = tr[tr["kind"] == kind]
    return decode_data(rows) if len(rows) else rows


def test_example_4_5_1_completes_and_spends_exactly_the_requirements():
    res = run(load(EX))
    s = res.summary
    assert s["targets_destroyed"] == s["targets_total"] == 4
    assert s["percent_completed"] == 100.0
    assert s["mission_time"] < 1000.0
    f = res.world.fleet
    assert (f.resources[f.live()] >= 0).all()
    spent = np.zeros(3)
    for row in _events(res, "strike")["data.spent"]:
        spent += np.asarray(row)
    required = sum(np.asarray(t["requires"]) for t in _doc()["targets"])
    np.testing.assert_allclose(spent, required)
    start = sum(np.asarray(u["resources"]) for u in _doc()["uavs"])
    np.testing.assert_allclose(f.resources[f.live()].sum(axis=0), start - required)


def test_members_strike_a_stationary_target_together():
    res = run(load(EX))
    strikes = _events(res, "strike")
    # docs/MODEL.md, "Strike spread": within one tick for 92 % of coalitions over 100
    # missions, two ticks here (T2's member U4, whose widened path is off by a step, and
    # strikes 0.34 s after the plan; the others within 0.15 s of it)
    for _, group in strikes.groupby("data.coalition"):
        assert group["t"].max() - group["t"].min() <= 0.2 + 1e-9
        assert (abs(group["t"] - group["data.planned_t"]) <= 0.35).all()


def _line_doc(hop_delay=0.5, hmax=2, window=0.3, decide=0.2):
    """U1 sees T1 at once but holds none of what it needs; U2 and U3 (1 and 2 hops) do."""
    d = _doc()
    d["network"] = {"mode": "limited", "comm_range": 260.0, "hmax": hmax,
                    "hop_delay": hop_delay, "window": window, "decide": decide}
    d["uav"]["speed"] = 10.0
    d["uavs"] = [
        {"id": 1, "pos": [100.0, 500.0], "heading_deg": 90.0, "resources": [0, 0, 0]},
        {"id": 2, "pos": [350.0, 500.0], "heading_deg": 90.0, "resources": [1, 0, 0]},
        {"id": 3, "pos": [600.0, 500.0], "heading_deg": 90.0, "resources": [0, 1, 0]},
    ]
    d["targets"] = [{"id": 1, "pos": [100.0, 700.0], "requires": [1, 1, 0]}]
    return d


def test_protocol_timeline_is_exact():
    """docs/MODEL.md: go_ahead = t0 + 3 hmax hop + window + decide, proposals close at
    t0 + 2 hmax hop + window, the decision leaves `decide` later."""
    h, hop, win, dec = 2, 0.5, 0.3, 0.2
    res = run(load_document(_line_doc(hop, h, win, dec), "line.toml"))
    req = _events(res, "coalition_request").iloc[0]
    t0 = req["t"]
    assert req["data.go_ahead"] == pytest.approx(t0 + 3 * h * hop + win + dec)
    props = _events(res, "proposal")
    # U2 (1 hop) and U3 (2 hops) answer `window` after first hearing the request
    assert dict(zip(props["uav"], props["t"], strict=True)) == pytest.approx(
        {2: t0 + hop + win, 3: t0 + 2 * hop + win})
    dec_row = _events(res, "coalition_decision").iloc[0]
    assert dec_row["t"] == pytest.approx(t0 + 2 * h * hop + win + dec)  # decided, sent
    assert sorted(dec_row["data.members"]) == [2, 3]
    go = _events(res, "go_ahead")
    assert set(go["uav"]) == {2, 3}
    assert go["t"].to_numpy() == pytest.approx(req["data.go_ahead"])
    tr = res.to_pandas()
    sent = tr[(tr["kind"] == "send") & (tr["mtype"] == "decision")]
    assert sent["t"].min() == pytest.approx(t0 + 2 * h * hop + win + dec)
    assert res.summary["targets_destroyed"] == 1


def test_too_few_hops_means_no_coalition_until_the_geometry_changes():
    res = run(load_document(_line_doc(hmax=1), "line.toml", overrides={
        "scenario.duration": 30.0}))
    props = _events(res, "proposal")
    assert set(props["uav"]) <= {2}  # U3 is two hops away: never hears the request
    assert res.summary["coalition_attempts"] >= 2  # retried every 5 s while seen


def test_constant_velocity_target_is_struck_together():
    d = _doc()
    d["targets"] = [{"id": 1, "pos": [500.0, 500.0], "motion": "constant", "speed": 2.0,
                     "heading_deg": 30.0, "requires": [4, 4, 4]}]
    d["uavs"][0]["pos"] = [450.0, 250.0]
    d["uavs"][0]["heading_deg"] = 90.0
    res = run(load_document(d, "cv.toml"))
    strikes = _events(res, "strike")
    assert res.summary["targets_destroyed"] == 1
    assert len(strikes) >= 2
    assert strikes["t"].max() - strikes["t"].min() <= 0.1 + 1e-9


@pytest.mark.parametrize("algorithm", ["ptcfa", "ocfa"])
def test_random_instance_runs_and_is_deterministic(tmp_path, algorithm):
    d = _doc()
    del d["uavs"], d["targets"]
    d["random"] = {"uavs": 6, "targets": 4}
    d["scenario"]["duration"] = 300.0
    d["coalition"]["algorithm"] = algorithm
    a = run(load_document(copy.deepcopy(d), "r.toml"), tmp_path / "a")
    run(load_document(copy.deepcopy(d), "r.toml"), tmp_path / "b")
    assert (tmp_path / "a" / "trace.parquet").read_bytes() == \
        (tmp_path / "b" / "trace.parquet").read_bytes()
    assert a.summary["targets_total"] == 4
    f = a.world.fleet
    assert (f.resources[f.live()] >= -1e-12).all()
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    for key in ("mission_time", "targets_destroyed", "percent_completed", "coalitions_formed",
                "coalition_attempts", "mean_coalition_compute_s", "messages_sent",
                "messages_relayed", "dropped_ttl"):
        assert key in summary


@pytest.mark.parametrize(("edit", "key"), [
    (lambda d: d["uavs"][1].update(id=1), r"uavs\[1\]\.id"),
    (lambda d: d["targets"][0].update(pos=[2000.0, 0.0]), r"targets\[0\]\.pos"),
    (lambda d: d["network"].update(mode="limited"), r"network\.comm_range"),
    (lambda d: d["uav"].update(turn_rate_max_deg=10.0), r"uav\.r_min"),
    (lambda d: d["coalition"].update(algorithm="greedy"), r"coalition\.algorithm"),
    (lambda d: d.update(targets=[]), r"targets"),
])
def test_bad_input(edit, key):
    d = _doc()
    edit(d)
    with pytest.raises(ScenarioError, match=key):
        load_document(d, "bad.toml")


def test_manoeuvring_target_is_tracked_and_struck_in_turn():
    """5.4.3: the leader floods target updates; members strike one after another."""
    d = _doc()
    d["targets"] = [{"id": 1, "pos": [500.0, 500.0], "motion": "manoeuvring", "speed": 3.0,
                     "heading_deg": 30.0, "requires": [4, 4, 4]}]
    d["uavs"][0]["pos"] = [450.0, 250.0]
    d["uavs"][0]["heading_deg"] = 90.0
    res = run(load_document(d, "man.toml"))
    tr = res.to_pandas()
    assert res.summary["targets_destroyed"] == 1
    updates = tr[(tr["kind"] == "send") & (tr["mtype"] == "target_update")]
    assert len(updates) > 10
    gaps = np.diff(updates["t"].to_numpy())
    # every update_every s while the leader or a striking member sees the target
    assert np.allclose(gaps, np.round(gaps)) and (gaps >= 1.0 - 1e-9).all()
    assert np.isclose(gaps, 1.0).mean() > 0.8
    strikes = _events(res, "strike")
    assert len(strikes) >= 2
    spent = np.sum(np.stack(strikes["data.spent"].to_numpy()), axis=0)
    np.testing.assert_allclose(spent, [4, 4, 4])


def test_targets_stay_in_the_region():
    from desim.agents.targets import CONSTANT, MANOEUVRING, Region, Targets

    rng = np.random.default_rng(0)
    n = 50
    tg = Targets(range(n), rng.uniform(0, 100, (n, 2)), [MANOEUVRING, CONSTANT] * (n // 2),
                 rng.uniform(1, 5, n), rng.uniform(-3, 3, n), np.ones((n, 1)),
                 Region(0, 0, 100, 100), rng=rng)
    for _ in range(3000):
        tg.step(0.1)
        assert (tg.pos > -1.0).all() and (tg.pos < 101.0).all()


def test_token_rule_breaks_the_deadlock_of_fig_4_1():
    """4.2: U1 and U2 detect T1 and T2 at once; U3 and U4 answer the higher token (U2), so at
    least one coalition forms (by ETA alone neither could)."""
    d = _doc()
    d["uav"]["sensor_range"] = 150.0
    d["uavs"] = [
        {"id": 1, "pos": [200.0, 500.0], "heading_deg": 0.0, "resources": [1, 2, 1]},
        {"id": 2, "pos": [800.0, 500.0], "heading_deg": 180.0, "resources": [2, 1, 0]},
        {"id": 3, "pos": [400.0, 500.0], "heading_deg": 90.0, "resources": [1, 1, 2]},
        {"id": 4, "pos": [600.0, 500.0], "heading_deg": 90.0, "resources": [1, 1, 1]},
    ]
    d["targets"] = [{"id": 1, "pos": [200.0, 600.0], "requires": [2, 3, 4]},
                    {"id": 2, "pos": [800.0, 600.0], "requires": [3, 1, 2]}]
    d["scenario"]["duration"] = 20.0
    res = run(load_document(d, "deadlock.toml"))
    props = _events(res, "proposal")
    first = props[(props["t"] == props["t"].min()) & props["uav"].isin([3, 4])]
    # U3 and U4 hear both requests at once and answer the higher token; the leaders
    # themselves may answer each other (4.2)
    assert set(first["uav"]) == {3, 4}
    assert set(first["other"]) == {2}
    decisions = _events(res, "coalition_decision")
    formed = decisions[decisions["data.members"].map(len) > 0]
    assert 2 in set(formed["target"])


def test_busy_member_sends_a_directed_search_and_searchers_steer_to_it():
    """5.5.2: a member on its way that sees another target floods a directed_search."""
    res = run(load(SCENARIOS / "search-prosecute-10x10.toml", {"scenario.duration": 300.0}))
    ds = _events(res, "directed_search")
    assert len(ds)
    tr = res.to_pandas()
    sent = tr[(tr["kind"] == "send") & (tr["mtype"] == "directed_search")]
    assert set(ds["msg"]) <= set(sent["msg"])
    # each (UAV, target) pair points the searchers at most once
    assert not ds.duplicated(["uav", "target"]).any()


def test_moving_target_near_the_boundary_is_watched_before_a_request():
    """5.5.3: a target about to reach the boundary (where it turns at random) is watched
    until its course keeps it inside; one moving along inside is not held up."""
    d = _doc()
    d["region"]["margin"] = 150.0
    d["uavs"] = [{"id": 1, "pos": [500.0, 250.0], "heading_deg": 0.0, "resources": [0, 0, 0]},
                 {"id": 2, "pos": [500.0, 800.0], "heading_deg": 0.0, "resources": [5, 5, 5]}]
    # 120 m from the southern boundary, heading south at 5 m/s: it bounces after 24 s
    d["targets"] = [{"id": 1, "pos": [500.0, 120.0], "motion": "constant", "speed": 5.0,
                     "heading_deg": -90.0, "requires": [1, 1, 1]}]
    d["scenario"]["duration"] = 60.0
    res = run(load_document(copy.deepcopy(d), "edge.toml"))
    assert _events(res, "detect").iloc[0]["t"] == pytest.approx(0.0)
    req = _events(res, "coalition_request").iloc[0]
    assert 24.0 - 1e-9 <= req["t"] < 26.0
    d["targets"][0]["heading_deg"] = 0.0  # along the boundary: 500 m to the eastern edge
    res = run(load_document(d, "edge.toml"))
    assert _events(res, "coalition_request").iloc[0]["t"] == pytest.approx(0.0)


def test_pso_plans_the_whole_known_mission_and_it_is_flown_on_time():
    """4.4: with every target known, PSO assigns all coalitions and their order at t = 0;
    each coalition strikes together at its planned time."""
    res = run(load(EX, {"coalition.algorithm": "pso", "coalition.pso_iterations": 200}))
    s = res.summary
    assert s["targets_destroyed"] == 4
    assert s["coalition_attempts"] == 0  # no request was needed
    dec = _events(res, "coalition_decision")
    assert (dec["t"] == 0.0).all() and dec["data.global"].all()
    strikes = _events(res, "strike")
    for _, g in strikes.groupby("target"):
        assert g["t"].max() - g["t"].min() <= 0.1 + 1e-9
        assert (abs(g["t"] - g["data.planned_t"]) <= 0.2).all()
    ptcfa = run(load(EX)).summary["mission_time"]
    assert s["mission_time"] <= ptcfa  # the global plan is no slower here


_COPY_ROWS = ("send", "recv", "relay", "drop")


@pytest.mark.parametrize(("name", "over"), [
    ("ex-5.5.1.toml", {"scenario.seed": 2}),
    ("search-prosecute-10x10.toml", {"scenario.seed": 1, "network.loss": 0.2,
                                     "scenario.duration": 200.0}),
])
def test_network_trace_off_keeps_the_mission_and_its_message_counts(name, over):
    on = run(load(SCENARIOS / name, over))
    off = run(load(SCENARIOS / name, {**over, "trace.network": False}))
    t_on, t_off = on.to_pandas(), off.to_pandas()
    assert t_on["kind"].isin(_COPY_ROWS).any()
    assert not t_off["kind"].isin(_COPY_ROWS).any()
    # the same mission: every other row, and every metric but the timings
    kept = t_on[~t_on["kind"].isin(_COPY_ROWS)].reset_index(drop=True)
    assert kept.equals(t_off.reset_index(drop=True))
    timing = {"wall_time_s", "timers_s", "decision_time_s", "decision_time_per_uav_s",
              "mean_coalition_compute_s", "parameters", "overrides"}
    assert {k: v for k, v in on.summary.items() if k not in timing} == \
        {k: v for k, v in off.summary.items() if k not in timing}
    # and the message counts are the counts of the copy rows
    sends = t_on[t_on["kind"] == "send"]
    assert on.summary["messages_sent"] == int((sends["uav"] == sends["origin"]).sum())
    assert on.summary["messages_relayed"] == int((t_on["kind"] == "relay").sum())
    reasons = [json.loads(d)["reason"] for d in t_on.loc[t_on["kind"] == "drop", "data"]]
    for reason in ("duplicate", "ttl", "not_invariant", "out_of_range", "lost", "failed"):
        assert on.summary[f"dropped_{reason}"] == reasons.count(reason)
    assert on.summary["dropped_lost"] > 0 or "loss" not in str(over)


GLOBAL = SCENARIOS / "search-prosecute-global.toml"


def _short_of_resources(over: dict) -> bool:
    inst = run(load(GLOBAL, {**over, "scenario.duration": 0.1})).summary["instance"]
    have = np.sum([u["resources"] for u in inst["uavs"]], axis=0)
    need = np.sum([t["requires"] for t in inst["targets"]], axis=0)
    return bool((have < need).any())


def test_the_top_up_changes_only_the_resources():
    """``random.top_up = false`` (4.5.2 as printed) draws the same instance, less the top-up."""
    over = {"random.uavs": 5, "random.targets": 10, "scenario.seed": 1, "scenario.duration": 0.1}
    on = run(load(GLOBAL, over)).summary["instance"]
    off = run(load(GLOBAL, {**over, "random.top_up": False})).summary["instance"]
    assert [u["pos"] for u in on["uavs"]] == [u["pos"] for u in off["uavs"]]
    assert on["targets"] == off["targets"]
    added = np.array([u["resources"] for u in on["uavs"]]) - \
        np.array([u["resources"] for u in off["uavs"]])
    assert (added >= 0).all() and added.sum() > 0
    need = np.sum([t["requires"] for t in on["targets"]], axis=0)
    assert (np.sum([u["resources"] for u in on["uavs"]], axis=0) >= need).all()


def test_pso_without_a_feasible_assignment_abandons_the_mission():
    """4.5.2: when the fleet cannot cover the targets PSO has no solution, and the mission
    counts as 0 % completed at the full duration."""
    seed = next(s for s in range(1, 30) if _short_of_resources(
        {"random.uavs": 5, "random.targets": 10, "random.top_up": False, "scenario.seed": s}))
    over = {"random.uavs": 5, "random.targets": 10, "random.top_up": False,
            "scenario.seed": seed, "coalition.algorithm": "pso",
            "coalition.pso_iterations": 50, "scenario.duration": 50.0}
    s = run(load(GLOBAL, over)).summary
    assert s["percent_completed"] == 0 and s["strikes"] == 0
    assert s["mission_time"] == 50.0 and s["coalition_attempts"] == 0
    # the two-stage algorithms search on and destroy what the resources allow
    two = run(load(GLOBAL, {**over, "coalition.algorithm": "ptcfa",
                            "scenario.duration": 1000.0})).summary
    assert 0 < two["percent_completed"] < 100
