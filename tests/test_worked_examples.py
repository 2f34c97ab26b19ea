"""The worked examples of 4.5.1, 4.5.3, 5.5.1 and 5.5.2, as far as they do not depend on
the search.

Fig. 5.7 and Fig. 5.10 give the starting positions only as pictures, and the random search
turns the UAVs from t = 0, so the times of detection differ from the thesis'. What does
not depend on them is checked here: who takes part, the go-ahead deadlines of 5.2
(``tau_G = t0 + 3 hmax hop + window + decide``), the order of events the text narrates,
and that every strike spends what the target still required.
"""

from __future__ import annotations

import json

import pytest

import desim
from tests.conftest import SCENARIOS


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
    hop, window, decide = 0.1, 0.2, 0.3  # both examples: 5.5.1 and 5.5.2
    for _, r in _rows(run, "coalition_request").iterrows():
        assert r["d"]["go_ahead"] == pytest.approx(r["t"] + 3 * hmax * hop + window + decide,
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


def test_example_5_5_1_meets_its_deadlines_and_requirements():
    run = desim.load(SCENARIOS / "ex-5.5.1.toml", {"trace.sample_every": 0.0}).run()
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
