"""Trace analysis: coalition rows, message counts, relay depth, report, timeline, GIF."""

from __future__ import annotations

import json
import struct

import pandas as pd
import pytest

from desim import analysis
from desim.cli import main
from desim.plots.timeline import animate_run, plot_timeline
from desim.scenarios import execute as run
from desim.scenarios import load
from desim.trace import Trace
from tests.conftest import SCENARIOS


def _run_folder(factory, name: str, over: dict | None = None):
    """The run folder of the shipped file ``name`` (with ``over``), made once per module."""
    out = factory.mktemp(name.removesuffix(".toml")) / "r"
    run(load(SCENARIOS / name, over), out)
    return out


@pytest.fixture(scope="module")
def ex451(tmp_path_factory):
    return _run_folder(tmp_path_factory, "ex-4.5.1.toml")


@pytest.fixture(scope="module")
def limited(tmp_path_factory):
    return _run_folder(tmp_path_factory, "search-prosecute-10x10.toml",
                       {"scenario.duration": 30.0})


@pytest.fixture(scope="module")
def flood(tmp_path_factory):
    return _run_folder(tmp_path_factory, "flood.toml")


def test_ex451_has_four_coalitions_that_destroy_every_target(ex451):
    r = analysis.load(ex451)
    co = analysis.coalitions(r.trace)
    assert list(co.columns) == list(analysis.COALITION_COLUMNS)
    formed = co[co["members"].map(len) > 0]
    assert len(formed) == 4 == r.summary["coalitions_formed"]
    assert len(co) == r.summary["coalition_attempts"] + int(co["alone"].sum())
    assert formed["succeeded"].all()
    assert sorted(formed["target"]) == [1, 2, 3, 4]
    assert formed["strikes"].sum() == r.summary["strikes"] == 7
    assert (formed["destroyed_t"] >= formed["go_ahead_t"]).all()
    s1 = formed[formed["alone"]]
    # 4.5.1: U1 on T1 and U2 on T3 hold what their targets need and strike alone (S1)
    assert s1[["leader", "target", "members", "hops", "msg"]].values.tolist() == [
        [1, 1, (1,), 0, -1], [2, 3, (2,), 0, -1]]
    s2 = formed[~formed["alone"]]
    assert (s2["hops"] == 1).all()  # a global radio: one hop
    for r in s2.itertuples():  # every member but the leader answered the request
        assert r.proposals >= len(set(r.members) - {r.leader})
    assert set(co.loc[co["members"].map(len) == 0, "outcome"]) == {"infeasible"}


def test_hops_used_under_a_limited_radio(limited):
    tr = analysis.load(limited).trace
    co = analysis.coalitions(tr)
    helped = [bool(set(m) - {lead}) for m, lead in zip(co["members"], co["leader"], strict=True)]
    s2 = co[~co["alone"] & pd.Series(helped, index=co.index)]  # someone besides the leader
    assert len(s2)
    assert s2["hops"].between(1, 3).all()  # hmax 3
    assert (s2["hops"] >= 2).any()
    acc = analysis.accepted_depth(tr)
    for r in s2.itertuples():
        got = acc[(acc["msg"] == r.msg) & acc["uav"].isin(set(r.members) - {r.leader})]
        assert r.hops == got["depth"].max()
    depth = analysis.relay_depth(tr)
    assert set(depth["depth"]) <= {1, 2, 3}


def test_flood_chain_depths_and_counts(flood):
    tr = analysis.load(flood).trace
    assert analysis.message_hmax(tr).to_dict() == {1: 3}
    depth = analysis.relay_depth(tr)
    assert depth[["mtype", "depth", "copies"]].values.tolist() == [
        ["request", 1, 1], ["request", 2, 1], ["request", 3, 1]]
    msgs = analysis.messages(tr)
    assert msgs.loc["request", "messages"] == 1
    assert msgs.loc["request", "relayed"] == 2  # U2 and U3; U4 has no hops left
    assert msgs.loc["request", "drop_ttl"] == 1
    assert msgs.loc["all", "sent"] == msgs.loc["request", "sent"] == 3
    acc = analysis.accepted_depth(tr)
    assert acc.sort_values("uav")[["uav", "depth"]].values.tolist() == [[2, 1], [3, 2], [4, 3]]


@pytest.fixture(scope="module")
def csma(tmp_path_factory):
    return _run_folder(tmp_path_factory, "flood-csma.toml")


def test_the_channel_table_agrees_with_the_radios_counters(csma):
    """The rows, counted by the analysis, and the radio's own counters (summary.json)
    are two records of one run: they must agree to the copy."""
    r = analysis.load(csma)
    ch = analysis.channel(r.trace)
    s = r.summary
    every = ch.loc["all"]
    assert every["frames"] == s["mac_frames"] and every["backoffs"] == s["mac_backoffs"]
    assert every["busy"] == s["mac_busy"] and every["collisions"] == s["mac_collisions"]
    assert every["captures"] == s["mac_captures"] > 0
    assert every["transmitting"] == s["dropped_transmitting"]
    assert every["suppressed"] == s["mac_suppressed"]
    assert every["airtime_s"] == pytest.approx(s["mac_airtime_s"], abs=1e-4)
    assert every["copies"] == analysis.messages(r.trace).loc["all", "received"]
    # no copy arrives sooner than a frame's airtime (111 bytes at 1 Mbit/s), and
    # the pooled delays are ordered as statistics are
    hd = analysis.hop_delays(r.trace)
    assert hd["delay"].min() >= 8 * 111 / 1e6 - 1e-9
    assert every["delay_median"] <= every["delay_p90"] <= every["delay_max"]
    assert every["delay_max"] == hd["delay"].max()
    # the radio's own record of the delays (the summary's) is the same to the bit
    assert (every["delay_mean"], every["delay_p90"], every["delay_max"]) == (
        s["mac_hop_delay_mean_s"], s["mac_hop_delay_p90_s"], s["mac_hop_delay_max_s"])


def test_hop_delays_under_the_ideal_radio_are_the_hop_delay(flood):
    tr = analysis.load(flood).trace
    hd = analysis.hop_delays(tr)
    # the chain U1-U2-U3-U4: each relay's copy also reaches the UAV it came from
    assert len(hd) == analysis.messages(tr).loc["all", "received"] == 5
    assert hd["delay"].tolist() == pytest.approx([0.1] * 5)  # flood.toml: 0.1 s per hop
    assert hd["sender"].tolist() == [1, 2, 2, 3, 3] and hd["uav"].tolist() == [2, 1, 3, 2, 4]
    assert analysis.channel(tr).empty


def test_channel_rows_by_hand():
    """Two frames of two types: the counts, the airtime (end - start) and the delays."""
    tr = Trace()
    tr.event(1.0, "send", uav=1, msg=1, origin=1, mtype="request")
    tr.event(1.0, "backoff", uav=1, msg=1, origin=1, mtype="request",
             data={"busy": False, "cw": 8, "slots": 3})
    tr.event(1.25, "backoff", uav=1, msg=1, origin=1, mtype="request",
             data={"busy": True, "cw": 16, "slots": 2})
    tr.event(1.5, "transmit", uav=1, msg=1, origin=1, mtype="request",
             data={"bytes": 100, "end": 1.75})
    tr.event(1.75, "recv", uav=2, other=1, msg=1, origin=1, mtype="request")
    tr.event(1.75, "collision", uav=3, other=1, msg=1, origin=1, mtype="request",
             data={"overlaps": 1})
    tr.event(2.0, "send", uav=2, msg=2, origin=2, mtype="decision")
    tr.event(2.0, "transmit", uav=2, msg=2, origin=2, mtype="decision",
             data={"bytes": 50, "end": 2.5})
    tr.event(2.5, "drop", uav=1, other=2, msg=2, origin=2, mtype="decision",
             data={"reason": "transmitting"})
    tr.event(2.5, "recv", uav=3, other=2, msg=2, origin=2, mtype="decision")
    ch = analysis.channel(tr.to_pandas())
    assert ch.index.tolist() == ["decision", "request", "all"]
    assert ch["frames"].tolist() == [1, 1, 2]
    assert ch["airtime_s"].tolist() == [0.5, 0.25, 0.75]
    assert ch["backoffs"].tolist() == [0, 2, 2] and ch["busy"].tolist() == [0, 1, 1]
    assert ch["collisions"].tolist() == [0, 1, 1] and ch["transmitting"].tolist() == [1, 0, 1]
    assert ch["copies"].tolist() == [1, 1, 2]
    assert ch["delay_mean"].tolist() == [0.5, 0.75, 0.625]
    assert ch.loc["all", "delay_max"] == 0.75


def test_violations_are_rows():
    tr = Trace()
    tr.event(2.0, "invariance_violation", uav=3, other=2, msg=7, origin=1, mtype="request",
             data={"t_used": 1.1, "go_ahead": 4.0})
    v = analysis.violations(tr.to_pandas())
    assert v.to_dict("records") == [{"t": 2.0, "receiver": 3, "sender": 2, "msg": 7,
                                     "origin": 1, "mtype": "request", "t_used": 1.1,
                                     "go_ahead": 4.0}]
    assert analysis.violations(Trace().to_pandas()).empty


def test_trace_cli_report(ex451, capsys):
    assert main(["trace", str(ex451)]) == 0
    out = capsys.readouterr().out
    assert "4/4 targets destroyed" in out
    assert "4 formed (2 alone), 4 destroyed their target" in out
    assert "drop_ttl" in out
    assert "invariance violations: 0" in out
    assert "channel (" not in out  # the ideal radio: no channel section


def test_trace_cli_report_of_a_contended_run(csma, capsys):
    assert main(["trace", str(csma)]) == 0
    out = capsys.readouterr().out
    section = out[out.index("channel ("):out.index("first reception depth")]
    assert "collisions" in section and "delay_p90" in section
    s = analysis.load(csma).summary
    assert f"{s['mac_frames']}" in section.splitlines()[-2]


def test_trace_cli_of_a_non_run_folder_exits_2(tmp_path, capsys):
    assert main(["trace", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "run folder" in err[0]
    assert main(["plot-run", str(tmp_path), "--timeline"]) == 2


def _png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def test_timeline_png(ex451, tmp_path):
    n = len(analysis.coalitions(analysis.load(ex451).trace))
    out = plot_timeline(ex451, tmp_path / "t.png", dpi=100)
    assert _png_size(out) == (1000, int(100 * max(3.0, 0.25 * n + 1.5)))
    assert main(["plot-run", str(ex451), "--timeline"]) == 0
    assert _png_size(ex451 / "timeline.png")[0] == 1000
    assert not list(ex451.glob(".*.tmp"))


def test_animation_gif(flood, tmp_path):
    out = animate_run(flood, tmp_path / "a.gif", frames=5, dpi=40, size=4.0)
    head = out.read_bytes()[:10]
    assert head[:6] == b"GIF89a"
    assert struct.unpack("<HH", head[6:10]) == (160, 160)
    assert main(["plot-run", str(flood), "--animate", "--out", str(tmp_path / "b.gif")]) == 0
    assert (tmp_path / "b.gif").read_bytes()[:6] == b"GIF89a"


def test_plot_run_without_flags_still_draws_trajectories(flood):
    assert main(["plot-run", str(flood)]) == 0
    assert (flood / "trajectories.png").is_file()
    assert json.loads((flood / "summary.json").read_text())
