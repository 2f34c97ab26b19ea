"""Edge cases of the contending MAC: a sender that fails or leaves with frames on the air or
queued, its fleet slot taken by another UAV, and slotted ALOHA slots taken back to back."""

from __future__ import annotations

import json

import numpy as np
import pytest
import simpy
from hypothesis import given, settings
from hypothesis import strategies as st

from desim.fleet import Fleet
from desim.network.mac import Aloha, Csma
from desim.network.messages import Request
from desim.network.radio import Radio
from desim.trace import Trace

BITRATE = 1e6  # bit/s
AIRTIME = 8 * 111 / BITRATE  # s, a request's frame (tests/test_network_mac.py)


def _radio(positions, access, *, failures=(), comm_range=150.0, hmax=1):
    env, fleet, tr = simpy.Environment(), Fleet(), Trace()
    for i, p in enumerate(positions):
        fleet.spawn(0.0, id=i + 1, pos=[*p, 0.0])
    radio = Radio(env, fleet, comm_range=comm_range, hmax=hmax, bitrate=BITRATE,
                  access=access, mac_seed=7, trace=tr, failures=failures)
    return env, fleet, radio, tr


def _send_at(env, radio, uav, t, n=1):
    """``n`` broadcasts by ``uav`` at time ``t`` (s); their message ids go into the list."""
    msgs: list[int] = []

    def go():
        yield env.timeout(t)
        for _ in range(n):
            msgs.append(radio.broadcast(uav, Request(origin=uav, target=0, go_ahead=t + 1e3)))

    env.process(go())
    return msgs


def _df(tr):
    df = tr.to_arrow().to_pandas()
    df["reason"] = [json.loads(d).get("reason") if d.startswith("{") else None
                    for d in df.data]
    return df


ACCESS = {"aloha": Aloha(), "csma": Csma(cw=1, slot=AIRTIME / 4)}  # cw 1: on the air at once


# --- a sender that fails with its frame on the air ----------------------------------------

@pytest.mark.parametrize("mac", ["aloha", "csma"])
def test_a_sender_failing_mid_frame_delivers_nothing_and_stops_interfering(mac):
    """A (0 m) sends at 0 and fails at half its airtime. Its frame is cut: B (100 m) gets no
    copy, a single ``drop`` (reason ``failed``) at the failure instant stands for it, and
    C's frame (200 m, from 3/4 of A's airtime on) reaches B clean: A's radio is silent."""
    t_fail = AIRTIME / 2
    env, _fleet, radio, tr = _radio([(0, 0), (100, 0), (200, 0)], ACCESS[mac],
                                    failures=[(1, t_fail)])
    _send_at(env, radio, 1, 0.0)
    _send_at(env, radio, 3, 0.75 * AIRTIME)
    env.run()
    df = _df(tr)
    recv = df[df.kind == "recv"]
    assert sorted(zip(recv.uav, recv.other, strict=True)) == [(2, 3)]
    assert not (df.kind == "collision").any()
    a = df[(df.uav == 1) & (df.kind == "drop")]
    assert a.reason.tolist() == ["failed"] and a.t.tolist() == [pytest.approx(t_fail)]
    st = radio.mac_stats()
    assert st["frames"] == 2 and st["collisions"] == 0
    assert radio.stats()["received"] == 1
    assert radio.drops()["failed"] == 1


@pytest.mark.parametrize("mac", ["aloha", "csma"])
def test_frames_queued_behind_a_failing_frame_are_dropped_at_the_failure(mac):
    """A queues three frames and fails during the first: the other two never go on the air,
    no backoff is drawn for them, and all three are dropped at the failure instant."""
    t_fail = AIRTIME / 3
    env, _fleet, radio, tr = _radio([(0, 0), (100, 0)], ACCESS[mac], failures=[(1, t_fail)])
    msgs = _send_at(env, radio, 1, 0.0, n=3)
    env.run()
    df = _df(tr)
    a = df[df.uav == 1]
    after = a[a.t > 0.0]
    assert after.kind.tolist() == ["failure", "drop", "drop", "drop"]
    assert after.t.tolist() == [pytest.approx(t_fail)] * 4
    assert sorted(after[after.kind == "drop"].msg) == sorted(msgs)
    assert (a.kind == "transmit").sum() == 1
    assert not (df.kind == "recv").any()
    assert radio.mac_stats()["frames"] == 1
    assert radio.drops()["failed"] == 3


def test_a_sender_failing_while_it_backs_off_sends_nothing():
    """CSMA with a window of 64 slots: A (seeded) draws a backoff of several slots and fails
    before it ends; its frames are dropped then, and B, sensing later, finds the air idle."""
    csma = Csma(cw=64, slot=AIRTIME)
    env, _fleet, radio, tr = _radio([(0, 0), (100, 0)], csma)
    _send_at(env, radio, 1, 0.0, n=2)
    env.run(until=1e-9)  # the backoff is drawn at t = 0
    k = json.loads(_df(tr).query("kind == 'backoff'").data.iloc[0])["slots"]
    assert k >= 2, "seed 7 draws a long first backoff"
    t_fail = (k - 0.5) * AIRTIME
    radio.schedule_failure(1, t_fail)
    env.run()
    df = _df(tr)
    a = df[df.uav == 1]
    assert a.kind.tolist() == ["send", "backoff", "send", "failure", "drop", "drop"]
    assert a.t.iloc[-2:].tolist() == [pytest.approx(t_fail)] * 2
    assert radio.mac_stats()["frames"] == 0 and radio.mac_stats()["backoffs"] == 1
    assert radio.drops()["failed"] == 2


def test_a_failed_senders_cut_frame_does_not_make_the_channel_busy():
    """A sends at 0 and fails at a quarter of its airtime; B senses at half of it (cw 1, one
    slot after its send) and transmits at once: no busy sense, B's copy reaches A's ... C."""
    csma = Csma(cw=1, slot=AIRTIME / 4)
    env, _fleet, radio, tr = _radio([(0, 0), (100, 0), (50, 50)], csma,
                                    failures=[(1, AIRTIME / 4)])
    _send_at(env, radio, 1, 0.0)
    _send_at(env, radio, 2, AIRTIME / 2)
    env.run()
    df = _df(tr)
    assert radio.mac_stats()["busy"] == 0
    tx = df[df.kind == "transmit"]
    assert tx.uav.tolist() == [1, 2]
    assert tx.t.iloc[1] == pytest.approx(AIRTIME / 2)
    recv = df[df.kind == "recv"]
    assert sorted(zip(recv.uav, recv.other, strict=True)) == [(3, 2)]  # A has failed


# --- a fleet slot taken by another UAV while frames queue ---------------------------------

@pytest.mark.parametrize("mac", ["slotted", "csma"])
def test_a_slot_taken_over_while_the_old_uavs_frame_waits(mac):
    """A (slot 0) queues a frame that waits (for the next ALOHA slot, or a backoff), leaves
    the fleet, and D spawns into slot 0 and sends before A's frame would start. A's frame is
    dropped; D's frame goes on the air at its own time and reaches B."""
    access = (Aloha(slotted=True, slot=10 * AIRTIME) if mac == "slotted"
              else Csma(cw=64, slot=AIRTIME))
    env, fleet, radio, tr = _radio([(0, 0), (100, 0)], access)
    _send_at(env, radio, 1, 0.1 * AIRTIME)

    def swap():
        yield env.timeout(0.2 * AIRTIME)
        fleet.remove(fleet.slot(1))
        assert fleet.spawn(env.now, id=4, pos=[10.0, 0.0, 0.0]) == 0  # the lowest free slot
        radio.broadcast(4, Request(origin=4, target=0, go_ahead=1e3))

    env.process(swap())
    env.run()
    df = _df(tr)
    tx = df[df.kind == "transmit"]
    assert tx.uav.tolist() == [4]
    recv = df[df.kind == "recv"]
    assert list(zip(recv.uav, recv.other, strict=True)) == [(2, 4)]
    a = df[(df.uav == 1) & (df.kind == "drop")]
    assert len(a) == 1
    assert not ((df.uav == 4) & (df.kind == "drop")).any()
    assert radio.stats()["received"] == 1 and radio.mac_stats()["frames"] == 1


# --- slotted ALOHA: slots taken back to back while frames queue ---------------------------

def test_slotted_aloha_sends_a_queue_in_consecutive_slots():
    """Three frames queued mid-slot, slot = airtime: on the air at the next three boundaries,
    each the instant its predecessor ends; with a slot of 1.5 airtimes, each waits for the
    boundary after its predecessor's end."""
    for slot, starts in ((AIRTIME, [1, 2, 3]), (1.5 * AIRTIME, [1, 2, 3])):
        env, _fleet, radio, tr = _radio([(0, 0), (100, 0)], Aloha(slotted=True, slot=slot))
        _send_at(env, radio, 1, 0.3 * slot, n=3)
        env.run()
        df = _df(tr)
        tx = df[df.kind == "transmit"]
        assert tx.t.tolist() == pytest.approx([k * slot for k in starts], abs=1e-12)
        ends = [json.loads(d)["end"] for d in tx.data]
        assert ends == pytest.approx([k * slot + AIRTIME for k in starts], abs=1e-12)
        assert (df.kind == "recv").sum() == 3 and radio.mac_stats()["collisions"] == 0


def test_slotted_aloha_frames_longer_than_a_slot_take_the_next_free_boundary():
    slot = 0.4 * AIRTIME  # a frame spans 2.5 slots: the next starts at the 3rd boundary after
    env, _fleet, radio, tr = _radio([(0, 0), (100, 0)], Aloha(slotted=True, slot=slot))
    _send_at(env, radio, 1, 0.1 * slot, n=2)
    env.run()
    tx = _df(tr).query("kind == 'transmit'")
    assert tx.t.tolist() == pytest.approx([slot, 4 * slot], abs=1e-12)


def test_two_queues_in_the_same_slots_collide_slot_after_slot():
    """Slotted ALOHA has no backoff: A and C (hidden from each other) each queue two frames in
    the same slot; both pairs collide at B, in slots 1 and 2. Four collision rows, the
    counters agree, nothing is received."""
    env, _fleet, radio, tr = _radio([(0, 0), (100, 0), (200, 0)],
                                    Aloha(slotted=True, slot=AIRTIME))
    _send_at(env, radio, 1, 0.2 * AIRTIME, n=2)
    _send_at(env, radio, 3, 0.6 * AIRTIME, n=2)
    env.run()
    df = _df(tr)
    tx = df[df.kind == "transmit"]
    assert sorted(zip(tx.t.round(12), tx.uav, strict=True)) == [
        (round(AIRTIME, 12), 1), (round(AIRTIME, 12), 3),
        (round(2 * AIRTIME, 12), 1), (round(2 * AIRTIME, 12), 3)]
    col = df[df.kind == "collision"]
    assert sorted(zip(col.uav, col.other, strict=True)) == [(2, 1), (2, 1), (2, 3), (2, 3)]
    assert json.loads(col.data.iloc[0]) == {"overlaps": 1}  # back to back is no overlap
    st = radio.mac_stats()
    assert st["collisions"] == 4 and st["frames"] == 4 and radio.stats()["received"] == 0
    assert np.isclose(st["airtime_s"], 4 * AIRTIME)


# --- CSMA with a window of one slot on a busy channel --------------------------------------

def test_a_one_slot_window_on_a_busy_channel_waits_a_slot_per_sense():
    """cw = cw_max = 1 draws 0 slots only: on a busy channel it used to sense the same
    instant for ever (simulated time stood still). It waits one slot per busy sense: B,
    queued at half of A's airtime with slots of a quarter, senses busy at 1/2 and 3/4 and
    goes on the air at A's end."""
    csma = Csma(cw=1, cw_max=1, slot=AIRTIME / 4)
    env, _fleet, radio, tr = _radio([(0, 0), (100, 0), (50, 50)], csma)
    _send_at(env, radio, 1, 0.0)
    _send_at(env, radio, 2, AIRTIME / 2)
    steps = 0
    while env.peek() < float("inf"):
        env.step()
        steps += 1
        assert steps < 1000, "the busy sense does not let time pass"
    df = _df(tr)
    b = df[(df.uav == 2) & (df.kind == "backoff")]
    assert [json.loads(d) for d in b.data] == [
        {"slots": 0, "cw": 1, "busy": False}, {"slots": 1, "cw": 1, "busy": True},
        {"slots": 1, "cw": 1, "busy": True}]
    assert b.t.tolist() == pytest.approx([AIRTIME / 2, AIRTIME / 2, 0.75 * AIRTIME])
    tx = df[df.kind == "transmit"]
    assert tx.uav.tolist() == [1, 2] and tx.t.iloc[1] == pytest.approx(AIRTIME)
    st = radio.mac_stats()
    assert st["busy"] == 2 and st["collisions"] == 0 and radio.stats()["received"] == 4


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**63), windows=st.lists(
    st.one_of(st.sampled_from([1, 2, 3, 32, 1024, 2**31, 2**32 - 1, 2**32]),
              st.integers(1, 2**32)), min_size=1, max_size=400))
def test_the_backoff_draw_is_numpys_integers_from_the_same_stream(seed, windows):
    """The channel draws ``integers(cw)`` from 32-bit outputs taken in blocks (Lemire's
    method, as NumPy does): the same values, window after window, as the scalar calls,
    across blocks and with windows near 2^32 (where rejection is frequent)."""
    from desim.network.contention import ContentionChannel

    env, fleet = simpy.Environment(), Fleet()
    fleet.spawn(0.0, id=1, pos=[0.0, 0.0, 0.0])
    ch = ContentionChannel(env, fleet, comm_range=10.0, faults=Radio(env, fleet).faults,
                           access=Csma(cw=1, cw_max=2**32, slot=1e-5), bitrate=1e6,
                           seed=np.random.default_rng(seed))
    assert ch._bits_ok
    ref = np.random.default_rng(seed)
    assert [ch._draw(cw) for cw in windows] == [ref.integers(cw).item() for cw in windows]


def test_a_window_beyond_2_32_slots_draws_with_integers():
    from desim.network.contention import ContentionChannel

    env, fleet = simpy.Environment(), Fleet()
    ch = ContentionChannel(env, fleet, comm_range=10.0, faults=Radio(env, fleet).faults,
                           access=Csma(cw=4, cw_max=2**33, slot=1e-5), bitrate=1e6, seed=1)
    assert not ch._bits_ok
