"""Scenario kind ``broadcast``: flooding studies from a file (thesis 5.2)."""

from __future__ import annotations

import copy
import tomllib
import warnings
from unittest import mock

import numpy as np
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


# -- link models and channel access (network.link, network.mac) --------------------

CSMA = SCENARIOS / "flood-csma.toml"


def _csma_doc() -> dict:
    return tomllib.loads(CSMA.read_text())


@pytest.mark.parametrize(("edit", "key", "says"), [
    (lambda d: d["network"].update(tx_power_dbm=20.0), "network.tx_power_dbm", "unit_disk"),
    (lambda d: d["network"].update(shadowing_db=4.0), "network.shadowing_db", "unit_disk"),
    (lambda d: d["network"].update(link="two_ray"), "network.link", "log_distance"),
    (lambda d: d["network"].update(mac="tdma"), "network.mac", "csma"),
    (lambda d: d["network"].update(cw=8), "network.cw", "ideal"),
    (lambda d: d["network"].update(capture_db=6.0, mac="aloha"), "network.capture_db",
     "no power model"),
    (lambda d: d["network"].update(mac="aloha", slot=1e-3), "network.slot", "slotted"),
    (lambda d: d["network"].update(relay_p=0.5), "network.relay_p", "probabilistic"),
    (lambda d: d["network"].update(relay="counter"), "network.relay", "csma"),
    (lambda d: d["network"].update(relay="probabilistic", relay_p=1.5), "network.relay_p",
     "at most 1"),
    (lambda d: d["network"].update(mac="csma", cs_threshold_dbm=-90.0),
     "network.cs_threshold_dbm", "no power model"),
    (lambda d: d["network"].update(mac="aloha", cs_threshold_dbm=-90.0),
     "network.cs_threshold_dbm", "csma"),
])
def test_model_keys_the_models_do_not_take_are_refused(edit, key, says):
    d = _doc()
    edit(d)
    with pytest.raises(ScenarioError, match=key) as ei:
        load_document(d, "bad.toml")
    assert says in str(ei.value) and str(ei.value).startswith("bad.toml: ")


@pytest.mark.parametrize(("edit", "key"), [
    (lambda d: d["network"].update(comm_range=300.0), "network.comm_range"),
    (lambda d: d["network"].update(tx_power_dbm=-80.0), "network.tx_power_dbm"),
    (lambda d: d["network"].update(slotted=True), "network.slotted"),
    (lambda d: d["network"].update(cw=64, cw_max=32), "network.cw_max"),
    (lambda d: d["network"].update(path_loss_exponent=0.0), "network.path_loss_exponent"),
    (lambda d: d["network"].update(mode="global"), "network.mode"),
])
def test_bad_log_distance_and_csma_keys(edit, key):
    d = _csma_doc()
    edit(d)
    with pytest.raises(ScenarioError, match=key):
        load_document(d, "bad.toml")


@pytest.mark.parametrize(("key", "value"), [
    ("tx_power_dbm", -300.0), ("ref_loss_db", 400.0), ("noise_dbm", 200.0),
    ("snr_threshold_db", 500.0),
])
def test_a_budget_with_no_link_names_the_key_that_broke_it(key, value):
    """Whichever term of the budget makes every link impossible is the key named, as
    a ``--set`` of it would expect, while the file's other terms stay as written."""
    d = _csma_doc()
    d["network"][key] = value
    with pytest.raises(ScenarioError, match="no link at any distance") as ei:
        load_document(d, "bad.toml")
    assert str(ei.value).startswith(f"bad.toml: network.{key} = ")


@pytest.mark.parametrize(("edit", "key"), [
    ({"path_loss_exponent": 0.01}, "path_loss_exponent"),
    ({"path_loss_exponent": 0.3, "tx_power_dbm": 1000.0}, "tx_power_dbm"),
    ({"path_loss_exponent": 0.3, "noise_dbm": -1000.0}, "noise_dbm"),
])
def test_a_budget_whose_range_overflows_names_the_key_that_did_it(edit, key):
    """A range past the largest float (a margin in the hundreds of dB over a small
    exponent) is refused naming the first given key whose default gives a range."""
    d = _csma_doc()
    d["network"].update(edit)
    with pytest.raises(ScenarioError, match="a link budget with a finite range") as ei:
        load_document(d, "bad.toml")
    assert str(ei.value).startswith(f"bad.toml: network.{key} = ")


@pytest.mark.parametrize(("key", "value", "says"), [
    ("tx_power_dbm", 1e9, "a level of magnitude at most 1000 dB"),
    ("noise_dbm", -1001.0, "a level of magnitude at most 1000 dB"),
    ("capture_db", 5000.0, "a level of magnitude at most 1000 dB"),
    ("cs_threshold_dbm", -1e308, "a level of magnitude at most 1000 dB"),
    ("shadowing_db", 101.0, "at most 100"),
])
def test_levels_beyond_any_radio_are_refused(key, value, says):
    """Powers in mW overflow past some 3000 dBm (and SINRs become nan): levels are
    bounded at 1000 dB, the shadowing's deviation at 100 dB; 1000 itself runs."""
    d = _csma_doc()
    d["network"][key] = value
    with pytest.raises(ScenarioError, match=says) as ei:
        load_document(d, "bad.toml")
    assert str(ei.value).startswith(f"bad.toml: network.{key} = ")
    d["network"].update(tx_power_dbm=1000.0, noise_dbm=-1000.0)
    d["network"].pop(key if key not in ("tx_power_dbm", "noise_dbm") else "capture_db", None)
    d["scenario"]["duration"] = 0.5
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow in the powers, no nan in a SINR
        summary = run(load_document(d, "loud.toml")).summary
    assert summary["mac_frames"] > 0


def test_a_bit_rate_no_frame_fits_is_refused_and_one_no_frame_ends_in_warns():
    d = _csma_doc()
    d["network"]["bitrate"] = 1e-300  # 47 bytes take 3.8e302 s: no time a run holds
    with pytest.raises(ScenarioError, match=r"network\.bitrate = 1e-300: .*smallest frame"):
        load_document(copy.deepcopy(d), "bad.toml")
    # 3.76 s for the smallest frame (3,760 slots of 1 ms), the run lasts 2 s
    d["network"].update(bitrate=100.0, slot=1e-3)
    with pytest.warns(UserWarning, match=r"network\.bitrate = 100: .*3\.76 s.*no copy"):
        sc = load_document(copy.deepcopy(d), "slow.toml")
    assert run(sc).summary["mac_frames"] > 0
    d["network"].update(bitrate=1e5, slot=20e-6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_document(d, "fine.toml")


@pytest.mark.parametrize(("slot", "says"), [
    (1e-300, r"a slot of at least 1e-09 s \(frame times are whole nanoseconds\)"),
    (3e-8, r"a slot of at least 3\.76e-08 s, 1/10000 of the smallest frame's airtime"),
])
def test_slots_a_frame_would_last_too_many_of_are_refused(slot, says):
    """Under CSMA a waiting node senses about once a slot while a frame is on the air:
    a slot far below the airtime (47 bytes at 1 Mbit/s, 376 us) turns a run into
    sensing, and one below the nanosecond grid is not a time a run holds."""
    d = _csma_doc()
    d["network"]["slot"] = slot
    with pytest.raises(ScenarioError, match=says) as ei:
        load_document(d, "bad.toml")
    assert str(ei.value).startswith("bad.toml: network.slot = ")
    d["network"]["slot"] = 4e-8  # 9,400 slots: accepted
    load_document(copy.deepcopy(d), "fine.toml")
    del d["network"]["slot"]  # the default slot (20 us): the bit rate is what broke it
    d["network"]["bitrate"] = 10.0
    with pytest.raises(ScenarioError, match=r"network\.bitrate = 10\.0: .*at least 1880 bit/s"):
        load_document(d, "slow.toml")


def test_a_budget_that_reaches_no_neighbour_is_an_error_when_static_a_warning_when_moving():
    d = _csma_doc()
    d["network"].update(snr_threshold_db=60.0, shadowing_db=0.0)  # reach 3.2 m < 80 m
    with pytest.raises(ScenarioError, match=r"network\.snr_threshold_db.*nearest spacing"):
        load_document(d, "bad.toml")
    for u in d["uavs"]:
        u["speed"] = 10.0
    with pytest.warns(UserWarning, match="no UAV can hear another"):
        load_document(d, "moving.toml")


def test_an_energy_threshold_no_frame_reaches_is_a_warning_and_one_it_does_changes_the_run():
    d = _csma_doc()  # 20 dBm, 40 dB at 1 m, shadowing 4 dB clipped at 3 sigma: -8 dBm at most
    d["network"]["cs_threshold_dbm"] = -7.0
    with pytest.warns(UserWarning, match=r"cs_threshold_dbm = -7: .*-8 dBm.*never sensed busy"):
        load_document(copy.deepcopy(d), "deaf.toml")
    d["network"]["cs_threshold_dbm"] = -9.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_document(copy.deepcopy(d), "loud.toml")
    median = run(load(CSMA)).summary
    d["network"]["cs_threshold_dbm"] = -110.0  # hears every frame on the air
    low = run(load_document(copy.deepcopy(d), "low.toml")).summary
    # hearing every frame on the air, the nodes defer where the median range let them
    # collide (28 -> 240 busy senses, 136 -> 0 collisions here), and the floods reach further
    assert low["mac_busy"] > median["mac_busy"]
    assert low["mac_collisions"] < median["mac_collisions"]
    assert low["mean_reach"] > median["mean_reach"]


def test_bad_model_key_exits_2_with_one_line(tmp_path, capsys):
    from desim.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text(FLOOD.read_text().replace('loss = 0.0', 'loss = 0.0\nnoise_dbm = -90.0'))
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "network.noise_dbm = -90" in err[0]


def test_csma_file_contends_and_repeats_exactly(tmp_path):
    a = run(load(CSMA), tmp_path / "a")
    run(load(CSMA), tmp_path / "b")
    assert (tmp_path / "a" / "trace.parquet").read_bytes() == \
        (tmp_path / "b" / "trace.parquet").read_bytes()
    s = a.summary
    tr = a.to_pandas()
    kinds = tr["kind"].value_counts()
    assert s["mac_frames"] == kinds["transmit"] == s["transmissions"]
    assert s["mac_backoffs"] == kinds["backoff"] and s["mac_collisions"] == kinds["collision"]
    assert s["mac_captures"] == kinds.get("capture", 0)
    assert s["mac_collisions"] > 0 and s["mac_busy"] > 0  # two floods at once do contend
    # the hop delay is what the events give: no copy arrives before one airtime
    recv = tr[tr["kind"] == "recv"]
    assert (recv["t"] >= 0.5 + 8 * 111 / 1e6 - 1e-9).all()
    other = copy.deepcopy(_csma_doc())
    other["scenario"]["seed"] = 2
    b = run(load_document(other, "s2.toml")).to_pandas()
    backoffs = tr[tr["kind"] == "backoff"]["data"].tolist()
    assert b[b["kind"] == "backoff"]["data"].tolist() != backoffs  # other seed, other draws


def test_relay_schemes_from_the_file():
    d = _csma_doc()
    d["network"].update(relay="counter", relay_counter=2)
    s = run(load_document(d, "c.toml")).summary
    assert s["dropped_suppressed"] == s["mac_suppressed"] > 0
    assert s["mac_frames"] == s["transmissions"] - s["mac_suppressed"]
    d = _doc()
    d["network"].update(relay="probabilistic", relay_p=1.0)
    s = run(load_document(d, "p.toml")).summary
    assert s["dropped_suppressed"] == 0 and s["relays"] == 2  # p = 1: the chain as before


def _moving_doc(mac: str, **network) -> dict:
    """30 UAVs crossing a 600 m square: floods with stale, duplicate, not-invariant,
    lost and failed copies, under the given channel access."""
    rng = np.random.default_rng(7)
    uavs = [{"id": k + 1, "pos": rng.uniform(0.0, 600.0, 2).tolist(),
             "heading_deg": float(rng.uniform(0.0, 360.0)), "speed": float(rng.uniform(5, 40))}
            for k in range(30)]
    net = {"mode": "limited", "comm_range": 150.0, "hmax": 3, "hop_delay": 0.05,
           "loss": 0.1, "mac": mac, **network}
    if mac == "csma":
        net.update(bitrate=2e5, slot=2e-4, cw=8, cw_max=64)
    return {"scenario": {"kind": "broadcast", "name": "moving", "seed": 3, "dt": 0.5,
                         "duration": 12.0},
            "network": net, "trace": {"sample_every": 1.0}, "uavs": uavs,
            "broadcasts": [{"t": 1.0 + 0.7 * k, "uav": 1 + (7 * k) % 30,
                            "go_ahead_after": 0.12 if k == 3 else 4.0} for k in range(8)],
            "failures": [{"uav": 5, "t": 2.0}, {"uav": 12, "t": 3.3}]}


@pytest.mark.parametrize(("mac", "network"), [
    ("ideal", {}), ("ideal", {"relay": "probabilistic", "relay_p": 0.6}),
    ("csma", {}), ("csma", {"relay": "probabilistic", "relay_p": 0.6}),
    ("csma", {"relay": "counter", "relay_counter": 2}),
])
def test_a_batch_of_one_copy_meets_the_rules_of_any_batch(tmp_path, mac, network):
    """The flooding rules written for a batch of one transmission (every frame under
    CSMA) give the trace and counters of the rules for any batch."""
    from desim.network.flooding import Flooding

    doc = _moving_doc(mac, **network)
    one = run(load_document(copy.deepcopy(doc), "m.toml"), tmp_path / "one")
    with mock.patch.object(Flooding, "_on_receive_one", Flooding._on_receive_many):
        many = run(load_document(copy.deepcopy(doc), "m.toml"), tmp_path / "many")
    assert (tmp_path / "one" / "trace.parquet").read_bytes() == \
        (tmp_path / "many" / "trace.parquet").read_bytes()
    timing = ("timers_s", "wall_time_s")
    assert {k: v for k, v in one.summary.items() if k not in timing} == \
        {k: v for k, v in many.summary.items() if k not in timing}
    s = one.summary
    assert s["dropped_duplicate"] > 0 and s["dropped_lost"] > 0 and s["dropped_ttl"] > 0
    assert s["dropped_not_invariant"] > 0
