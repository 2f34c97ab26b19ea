"""The worked examples of 4.5.1, 4.5.3, 5.5.1 and 5.5.2: the order of events the text
narrates, as far as it does not depend on the search.

Figs. 4.7, 4.25, 5.7 and 5.10 give the starting positions only as pictures, and the random
search turns the UAVs from t = 0, so the files place them by eye (see their comments)
for their seeds to give the text's order: who detects which target, who hears the
request and how (in one hop or through a relay), who answers, which coalition forms.
Checked here: that order, the go-ahead deadlines of 5.2 (``tau_G = t0 + 3 hmax hop +
window + decide``), and that every strike spends what the target still required.
"""

from __future__ import annotations

import json
import tomllib

import pytest

import desim
from tests.conftest import SCENARIOS

EX_551 = SCENARIOS / "ex-5.5.1.toml"
HOP = 0.1  # s, both examples


def _rows(run: desim.Run, kind: str):
    rows = run.trace[run.trace["kind"] == kind].copy()
    rows["d"] = [json.loads(d) for d in rows["data"]]
    return rows


def _spent(run: desim.Run) -> dict[int, list[float]]:
    """What the strikes spent on each target, summed over its strikes."""
    out: dict[int, list[float]] = {}
    for _, r in _rows(run, "strike").iterrows():
        got = out.setdefault(int(r["target"]), [0.0] * len(r["d"]["spent"]))
        out[int(r["target"])] = [a + b for a, b in zip(got, r["d"]["spent"], strict=True)]
    return out


def _go_ahead_is_the_protocol_deadline(run: desim.Run, hmax: int) -> None:
    window, decide = 0.2, 0.3  # s, both examples: 5.5.1 and 5.5.2
    for _, r in _rows(run, "coalition_request").iterrows():
        assert r["d"]["go_ahead"] == pytest.approx(r["t"] + 3 * hmax * HOP + window + decide,
                                                   abs=1e-6)


def test_example_5_5_2_happens_in_the_thesis_order():
    run = desim.load(SCENARIOS / "ex-5.5.2.toml", {"trace.sample_every": 0.0}).run()
    assert run.summary["targets_destroyed"] == 2
    assert run.summary["incomplete_strikes"] == 0
    _go_ahead_is_the_protocol_deadline(run, hmax=3)  # "1.4 seconds after the detection"
    decided = _rows(run, "coalition_decision")
    formed = decided[[bool(d.get("members")) for d in decided["d"]]]
    # T1 is found by U1, which leads the coalition {U3, U4} without being in it ...
    first = formed.iloc[0]
    assert (first["uav"], first["target"]) == (1, 1)
    assert sorted(first["d"]["members"]) == [3, 4]
    # ... and tracks T1 for them, flooding its position (target_update) meanwhile
    strikes = _rows(run, "strike")
    t1_done = strikes.loc[strikes["target"] == 1, "t"].max()
    updates = run.trace[(run.trace["kind"] == "send") & (run.trace["mtype"] == "target_update")
                        & (run.trace["origin"] == 1)]
    assert ((updates["t"] > first["t"]) & (updates["t"] < t1_done)).any()
    # U1 then finds T2, but the resources left within reach cannot destroy it
    t2 = _rows(run, "coalition_request")
    t2 = t2[t2["target"] == 2]
    early = t2[t2["t"] < t1_done]
    assert len(early) and (early["uav"] == 1).all()
    for _, r in decided[decided["target"] == 2].iterrows():
        if r["t"] < t1_done:
            assert r["d"]["members"] == []
    # later U2 finds T2 and {U1, U2} destroy it, U2 the leader
    last = formed.iloc[-1]
    assert (last["uav"], last["target"]) == (2, 2)
    assert sorted(last["d"]["members"]) == [1, 2]
    assert list(formed["target"]) == [1, 2]
    assert set(strikes.loc[strikes["target"] == 2, "uav"]) == {1, 2}
    # the two targets' requirements are spent exactly (RT1 and RT2 of 5.5.2)
    assert _spent(run) == {1: [2.0, 3.0, 2.0], 2: [3.0, 0.0, 1.0]}



@pytest.fixture(scope="module")
def ex551() -> desim.Run:
    return desim.load(EX_551, {"trace.sample_every": 0.0}).run()


def _decision(run: desim.Run, request: int):
    decided = _rows(run, "coalition_decision")
    return decided[[d.get("request") == request for d in decided["d"]]].iloc[0]


def _heard(run: desim.Run, msg: int) -> dict[int, list[tuple[float, int]]]:
    """Receiver -> [(time, sender)] of every copy of message ``msg`` it heard (its
    origin, which hears the relays back, aside)."""
    tr = run.trace
    recv = tr[(tr["kind"] == "recv") & (tr["msg"] == msg) & (tr["uav"] != tr["origin"])]
    out: dict[int, list[tuple[float, int]]] = {}
    for _, r in recv.iterrows():
        out.setdefault(int(r["uav"]), []).append((float(r["t"]), int(r["other"])))
    return out


def _proposed(run: desim.Run, request: int) -> dict[int, float]:
    """Proposer -> ETA (s) of the proposals answering ``request``."""
    props = _rows(run, "proposal")
    return {int(r["uav"]): r["d"]["eta"] for _, r in props.iterrows()
            if r["d"]["request"] == request}


def _go_ahead_after(run: desim.Run, target: int, t0: float) -> dict[int, float]:
    """Member -> time of its go-ahead on ``target``, from ``t0``."""
    go = _rows(run, "go_ahead")
    return {int(r["uav"]): r["t"] - t0 for _, r in go[go["target"] == target].iterrows()}


def test_example_5_5_1_u3_finds_t1_and_ocfa_keeps_u3_and_u2(ex551):
    first = _rows(ex551, "detect").iloc[0]
    # "At time t = 4 s, U3 detects T1 and since it does not have enough resources, it
    # broadcasts the proposal"
    assert (first["uav"], first["target"]) == (3, 1)
    assert first["t"] == pytest.approx(4.0, abs=1e-9)
    req = _rows(ex551, "coalition_request").iloc[0]
    assert (req["uav"], req["target"], req["t"]) == (3, 1, first["t"])
    request = req["d"]["request"]
    # it "reaches the UAVs U2, U4 and U1 within hop seconds": in one hop, from U3
    heard = _heard(ex551, int(req["msg"]))
    assert set(heard) == {1, 2, 4}
    for copies in heard.values():
        assert min(copies) == (pytest.approx(req["t"] + HOP, abs=1e-9), 3)
    # replies from U1, U2 and U4, their ETAs in the text's order (49.82, 30.22, 22.58 s)
    eta = _proposed(ex551, request)
    assert set(eta) == {1, 2, 4}
    assert eta[4] < eta[2] < eta[1]
    # OCFA: stage 1 recruits up to U2 (the coalition time is U2's ETA, as the text's
    # 30.22 s is), stage 2 keeps {U3, U2}
    dec = _decision(ex551, request)
    assert dec["uav"] == 3
    assert sorted(dec["d"]["members"]) == [2, 3]
    assert dec["d"]["coalition_time"] == pytest.approx(eta[2], abs=1e-9)
    leave = _rows(ex551, "leave")
    left = leave[[d.get("request") == request for d in leave["d"]]]
    assert sorted(left["uav"]) == [1, 4]
    assert {d["reason"] for d in left["d"]} == {"not_chosen"}
    # both start at the go-ahead, 4 + 3*2*0.1 + 0.2 + 0.3 = 5.1 s, and strike T1
    go = _go_ahead_after(ex551, 1, first["t"])
    assert go == {2: pytest.approx(1.1, abs=1e-9), 3: pytest.approx(1.1, abs=1e-9)}
    strikes = _rows(ex551, "strike")
    on_t1 = strikes[strikes["target"] == 1]
    # U3, the earlier recruit, spends all it holds; U2 the rest of RT1 = (3, 2, 2)
    spent = {int(r["uav"]): r["d"]["spent"] for _, r in on_t1.iterrows()}
    assert spent == {3: [2.0, 2.0, 0.0], 2: [1.0, 0.0, 2.0]}


def test_example_5_5_1_u4_finds_t2_after_its_turn_and_strikes_with_u2(ex551):
    dt = 0.1
    doc = tomllib.loads(EX_551.read_text())
    t2 = next(t for t in doc["targets"] if t["id"] == 2)
    width = doc["region"]["size"][0]
    assert t2["heading_deg"] == 0.0  # "initially set out with a heading of 0 degrees"
    t_turn = (width - t2["pos"][0]) / t2["speed"]  # when it reaches the east boundary
    t1_done = _rows(ex551, "target_destroyed").iloc[0]
    assert t1_done["target"] == 1
    detect = _rows(ex551, "detect")
    assert list(zip(detect["uav"], detect["target"], strict=True)) == [(3, 1), (4, 2)]
    seen = detect.iloc[1]
    # T2 "has reached the boundary and taken [a] turn back" before U4 sees it: it is on
    # its way back west, where the turn at the boundary puts it
    assert seen["t"] > max(t_turn, t1_done["t"])
    back = 2 * width - t2["pos"][0] - t2["speed"] * seen["t"]
    assert abs(seen["d"]["x"] - back) <= 2 * t2["speed"] * dt
    assert seen["d"]["y"] == t2["pos"][1]
    req = _rows(ex551, "coalition_request")
    req = req[req["target"] == 2]
    assert len(req) == 1 and req.iloc[0]["uav"] == 4
    req = req.iloc[0]
    request = req["d"]["request"]
    # "U4 sends a coalition formation request to its immediate neighbors U1 and U2. Then,
    # U1 re-broadcasts the message to U3"
    heard = _heard(ex551, int(req["msg"]))
    for uav in (1, 2):
        assert min(heard[uav]) == (pytest.approx(req["t"] + HOP, abs=1e-9), 4)
    assert min(heard[3]) == (pytest.approx(req["t"] + 2 * HOP, abs=1e-9), 1)
    assert 4 not in {sender for _, sender in heard[3]}
    # "U3 does not send a proposal due to lack of resources", all spent on T1
    ignored = _rows(ex551, "request_ignored")
    ignored = ignored[[d["request"] == request for d in ignored["d"]]]
    assert list(ignored["uav"]) == [3]
    assert ignored.iloc[0]["d"]["reason"] == "no_resources"
    u3 = next(u for u in doc["uavs"] if u["id"] == 3)
    strikes = _rows(ex551, "strike")
    by_u3 = strikes[strikes["uav"] == 3]
    assert len(by_u3) == 1
    assert by_u3.iloc[0]["d"]["spent"] == [float(x) for x in u3["resources"]]
    # U4 "receives the responses from U1 and U2" and forms {U2, U4}
    eta = _proposed(ex551, request)
    assert set(eta) == {1, 2}
    assert eta[2] < eta[1]
    dec = _decision(ex551, request)
    assert dec["uav"] == 4
    assert sorted(dec["d"]["members"]) == [2, 4]
    go = _go_ahead_after(ex551, 2, seen["t"])
    assert go == {2: pytest.approx(1.1, abs=1e-9), 4: pytest.approx(1.1, abs=1e-9)}
    on_t2 = strikes[strikes["target"] == 2]
    assert sorted(on_t2["uav"]) == [2, 4]
    # U4 first, then U2: RT2 = (2, 1, 2) from what U2 kept after T1, (1, 1, 1)
    spent = {int(r["uav"]): r["d"]["spent"] for _, r in on_t2.iterrows()}
    assert spent == {4: [1.0, 1.0, 1.0], 2: [1.0, 0.0, 1.0]}


def test_example_5_5_1_happens_in_the_thesis_order(ex551):
    keep = ex551.trace[ex551.trace["kind"].isin(["detect", "coalition_decision",
                                                  "target_destroyed"])]
    assert list(zip(keep["kind"], keep["target"], strict=True)) == [
        ("detect", 1), ("coalition_decision", 1), ("target_destroyed", 1),
        ("detect", 2), ("coalition_decision", 2), ("target_destroyed", 2)]
    assert list(keep.loc[keep["kind"] == "coalition_decision", "uav"]) == [3, 4]
    assert ex551.summary["coalitions_formed"] == 2
    assert ex551.summary["incomplete_strikes"] == 0


def test_example_5_5_1_meets_its_deadlines_and_requirements(ex551):
    run = ex551
    assert run.summary["targets_destroyed"] == 2
    _go_ahead_is_the_protocol_deadline(run, hmax=2)  # 4 + 3*2*0.1 + 0.2 + 0.3 = 5.1 s
    go = _rows(run, "go_ahead")
    decided = _rows(run, "coalition_decision")
    for _, r in go.iterrows():
        d = decided[[dd.get("request") == r["d"]["request"] for dd in decided["d"]]]
        assert len(d) == 1 and r["t"] == pytest.approx(d.iloc[0]["d"]["go_ahead"], abs=1e-6)
    assert _spent(run) == {1: [3.0, 2.0, 2.0], 2: [2.0, 1.0, 2.0]}  # RT1 and RT2 of 5.5.1


# -- Chapter 4: the examples of 4.5.1 (Table 4.3) and 4.5.3 ---------------------------------

def _formed(run: desim.Run) -> dict[int, tuple[int, list[int], float]]:
    """Target -> (leader, sorted members, decision time s) of the coalitions formed."""
    out = {}
    for _, r in _rows(run, "coalition_decision").iterrows():
        if r["d"].get("members"):
            out[int(r["target"])] = (int(r["uav"]), sorted(r["d"]["members"]), float(r["t"]))
    return out


def _destroyed(run: desim.Run) -> dict[int, float]:
    rows = run.trace[run.trace["kind"] == "target_destroyed"]
    return dict(zip(rows["target"].astype(int), rows["t"], strict=True))


def _first_detection(run: desim.Run) -> dict[int, tuple[int, float]]:
    out: dict[int, tuple[int, float]] = {}
    for _, r in _rows(run, "detect").iterrows():
        out.setdefault(int(r["target"]), (int(r["uav"]), float(r["t"])))
    return out


@pytest.mark.parametrize("algorithm", ["ptcfa", "ocfa"])
def test_example_4_5_1_two_stage_coalitions_and_order(algorithm):
    """4.5.1 with PTCFA and with OCFA (Figs. 4.8-4.15).

    The first three detections are the thesis' (U1 sees T1 at 0.6 s, U3 sees T4 at 1 s,
    U2 sees T3 at 1.4 s): the file places those targets dead ahead, so they do not depend
    on the search. U1 and U2 hold what T1 and T3 need and strike alone (S1). For T4 both
    algorithms give {U3, U4}, OCFA's coalition of Fig. 4.11: Algorithm 4.1 recruits U3, U2
    and U4 in ETA order and Algorithm 4.2 drops U2, whose resources {U3, U4} do without.
    T2 is left to the search; it needs U3 or U4 again, so it falls last, to the coalition
    {U1, U3, U4} of Fig. 4.15.
    """
    run = desim.load(SCENARIOS / "ex-4.5.1.toml", {"trace.sample_every": 0.0,
                                                   "coalition.algorithm": algorithm}).run()
    assert run.summary["targets_destroyed"] == 4
    seen = _first_detection(run)
    for target, (uav, t) in {1: (1, 0.6), 4: (3, 1.0), 3: (2, 1.4)}.items():
        assert seen[target][0] == uav
        assert seen[target][1] == pytest.approx(t, abs=1e-6)
    formed = _formed(run)
    assert {k: v[:2] for k, v in formed.items()} == {
        1: (1, [1]), 4: (3, [3, 4]), 3: (2, [2]), 2: (formed[2][0], [1, 3, 4])}
    alone = _rows(run, "coalition_decision")
    assert sorted(alone.loc[[bool(d.get("alone")) for d in alone["d"]], "target"]) == [1, 3]
    # U2 answered T4's request with a smaller ETA than U4: stage 1 took it, stage 2 dropped it
    props = _rows(run, "proposal")
    eta = {int(r["uav"]): r["d"]["eta"] for _, r in props[props["target"] == 4].iterrows()}
    assert eta[2] < eta[4]
    gone = _destroyed(run)
    assert sorted(gone, key=gone.get) == [1, 3, 4, 2]
    assert formed[2][2] >= gone[4]  # T2's coalition waits for the T4 strike to free U3, U4
    assert _spent(run) == {1: [1.0, 1.0, 2.0], 2: [3.0, 2.0, 4.0], 3: [2.0, 1.0, 2.0],
                           4: [3.0, 4.0, 1.0]}  # RT1-RT4 of 4.5.1


def test_example_4_5_1_ptcfa_and_ocfa_fly_the_same_mission():
    """With our PTCFA no coalition of this example has a member OCFA would drop, so the two
    rows of Table 4.3 that the thesis separates (263.0 s and 213.8 s) coincide here; with
    Algorithm 4.2 as printed they separate (the next test)."""
    kw = {"trace.sample_every": 0.0}
    a = desim.load(SCENARIOS / "ex-4.5.1.toml", {**kw, "coalition.algorithm": "ptcfa"}).run()
    b = desim.load(SCENARIOS / "ex-4.5.1.toml", {**kw, "coalition.algorithm": "ocfa"}).run()
    assert _formed(a) == _formed(b)
    assert a.summary["mission_time"] == b.summary["mission_time"]


def test_example_4_5_1_pso_plan_of_fig_4_16():
    """4.5.1, PSO (Fig. 4.16): U1 is sent to T1 and then, in the next sequence, to T4 with
    U4, which goes to T4 only; the mission ends with that strike. Every target is known at
    t = 0 and the search plays no part, so the times follow from the positions: T4 falls
    at 114.6 s (thesis 114.3 s), well before the two-stage missions' last strike. 600
    iterations, within which the thesis finds its optimum; the file's 5000 and seeds 1-3
    give the same plan."""
    run = desim.load(SCENARIOS / "ex-4.5.1.toml", {"trace.sample_every": 0.0,
                                                   "coalition.algorithm": "pso",
                                                   "coalition.pso_iterations": 600}).run()
    plan = {int(r["target"]): (sorted(r["d"]["members"]), r["d"]["sequence"])
            for _, r in _rows(run, "coalition_decision").iterrows()}
    assert plan[1] == ([1], 1)
    assert plan[4] == ([1, 4], 2)
    assert all(4 not in m for t, (m, _) in plan.items() if t != 4)
    gone = _destroyed(run)
    assert max(gone, key=gone.get) == 4
    assert run.summary["mission_time"] == pytest.approx(114.6, abs=0.1)
    assert _spent(run) == {1: [1.0, 1.0, 2.0], 2: [3.0, 2.0, 4.0], 3: [2.0, 1.0, 2.0],
                           4: [3.0, 4.0, 1.0]}


def test_example_4_5_3_heterogeneous_speeds():
    """4.5.3 (Figs. 4.25-4.28), PTCFA with UAVs of 8-18 m/s.

    U3 sees T1 at 0.4 s and sends U4 and U5 (15 and 18 m/s), whose ETAs are below its own
    roundabout loop; they strike at 27.4 s. U2 sees T3 at 23.1 s; only U1, U2 and U3 are
    free and all three are needed (T3 needs three units of the third type, each holds
    one), and they strike at 98.6 s. U3 then finds T2 and U1, U3 and U5 strike it; U4 is
    recruited by Algorithm 4.1 (its ETA is below U1's) and dropped by Algorithm 4.2, where
    the thesis keeps it ({U1, U3, U4, U5}, Fig. 4.28). The strike times follow from the
    positions and the seed's search headings; one tick (0.1 s) of tolerance covers the
    tick on which a strike is registered. T2's detection (thesis 123 s) and strike (thesis
    198.2 s) depend on the search and are checked for order only.
    """
    run = desim.load(SCENARIOS / "ex-4.5.3.toml", {"trace.sample_every": 0.0}).run()
    assert run.summary["targets_destroyed"] == 3
    seen = _first_detection(run)
    assert seen[1][0] == 3 and seen[1][1] == pytest.approx(0.4, abs=1e-6)
    assert seen[3][0] == 2 and seen[3][1] == pytest.approx(23.1, abs=1e-6)
    assert seen[2][0] == 3
    formed = _formed(run)
    assert {k: v[:2] for k, v in formed.items()} == {
        1: (3, [4, 5]), 3: (2, [1, 2, 3]), 2: (3, [1, 3, 5])}
    gone = _destroyed(run)
    assert sorted(gone, key=gone.get) == [1, 3, 2]
    assert gone[1] == pytest.approx(27.4, abs=0.1)
    assert gone[3] == pytest.approx(98.6, abs=0.1)
    strikes = _rows(run, "strike")
    for target, members in {1: {4, 5}, 3: {1, 2, 3}, 2: {1, 3, 5}}.items():
        mine = strikes[strikes["target"] == target]
        assert set(mine["uav"]) == members
        assert mine["t"].max() - mine["t"].min() <= 0.1 + 1e-9  # the simultaneous strike
    props = _rows(run, "proposal")
    eta = {int(r["uav"]): r["d"]["eta"] for _, r in props[props["target"] == 2].iterrows()}
    assert eta[4] < eta[1]
    assert _spent(run) == {1: [1.0, 3.0, 1.0], 2: [3.0, 3.0, 1.0], 3: [3.0, 1.0, 3.0]}


def test_example_4_5_1_with_algorithm_4_2_as_printed_gives_the_thesis_ptcfa_coalitions():
    """4.5.1 with ``ptcfa-printed`` (docs/COALITION.md): the thesis' PTCFA coalitions.

    T4 goes to {U2, U3, U4} (Fig. 4.10); U2 and U4 spend one unit of the second type each
    and keep the rest, so T3 later falls to {U3, U4} (Fig. 4.12) and T2 to {U1, U2} (Fig.
    4.14). With U2 sent to T4 nobody is free to strike T3 early, and the mission takes
    longer than with the text's pruning, as PTCFA's row of Table 4.3 does against OCFA's.
    """
    kw = {"trace.sample_every": 0.0}
    run = desim.load(SCENARIOS / "ex-4.5.1.toml", {**kw, "coalition.algorithm": "ptcfa-printed"}
                     ).run()
    assert run.summary["targets_destroyed"] == 4
    formed = _formed(run)
    assert {k: v[1] for k, v in formed.items()} == {1: [1], 4: [2, 3, 4], 3: [3, 4], 2: [1, 2]}
    assert formed[4][0] == 3 and formed[1][0] == 1
    gone = _destroyed(run)
    assert gone[1] < gone[4] < min(gone[2], gone[3])
    strikes = _rows(run, "strike")
    t4 = strikes[strikes["target"] == 4]
    assert {int(r["uav"]): r["d"]["spent"] for _, r in t4.iterrows()} == {
        3: [3.0, 2.0, 1.0], 2: [0.0, 1.0, 0.0], 4: [0.0, 1.0, 0.0]}
    assert _spent(run) == {1: [1.0, 1.0, 2.0], 2: [3.0, 2.0, 4.0], 3: [2.0, 1.0, 2.0],
                           4: [3.0, 4.0, 1.0]}
    text = desim.load(SCENARIOS / "ex-4.5.1.toml", {**kw, "coalition.algorithm": "ocfa"}).run()
    assert run.summary["mission_time"] > text.summary["mission_time"]
