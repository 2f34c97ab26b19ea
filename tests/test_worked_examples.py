"""The worked examples of 5.5.1 and 5.5.2, as far as they do not depend on the search.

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
