"""The contending MAC: ALOHA throughput, collisions, capture, carrier sense, reproducibility."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest
import simpy

from desim.fleet import Fleet
from desim.network.mac import Aloha, Csma, frame_bytes, message_bytes
from desim.network.messages import Request
from desim.network.pathloss import LogDistance
from desim.network.radio import Radio
from desim.trace import Trace

BITRATE = 1e6  # bit/s
REQUEST_BYTES = 111  # a request with default fields (desim.network.mac)
AIRTIME = 8 * REQUEST_BYTES / BITRATE  # s


def _fleet(positions):
    env, fleet = simpy.Environment(), Fleet()
    for i, p in enumerate(positions):
        fleet.spawn(0.0, id=i + 1, pos=[*p, 0.0][:3])
    return env, fleet


def _request(uav, t):
    return Request(origin=uav, target=0, go_ahead=t + 1e3)


def test_frame_size_follows_the_fields():
    r = Request(origin=1, target=0, go_ahead=1.0)
    assert message_bytes(r) == 4 + 24 + 24 + 0 + 4 + 8
    assert frame_bytes(type("C", (), {"flood": type("F", (), {"message": r})})()) == 111
    r2 = Request(origin=1, target=0, go_ahead=1.0, required=(1.0, 2.0))
    assert message_bytes(r2) == message_bytes(r) + 16


def _offered(seed, g, n_frames, slotted):
    """One receiver (UAV 1), 24 transmitters 0.99 R from it; Poisson frames of offered
    load ``g`` per airtime. Returns (successes, counted frames) over the frames whose
    vulnerable period lies inside the run."""
    n_tx, r = 24, 1000.0
    ang = 2 * np.pi * np.arange(n_tx) / n_tx
    pos = [(0.0, 0.0)] + [(0.99 * r * math.cos(a), 0.99 * r * math.sin(a)) for a in ang]
    env, fleet = _fleet(pos)
    radio = Radio(env, fleet, comm_range=r, hmax=1, bitrate=BITRATE,
                  access=Aloha(slotted=slotted, slot=AIRTIME), mac_seed=seed)
    rng = np.random.default_rng(seed)
    length = n_frames * AIRTIME / g
    times = np.cumsum(rng.exponential(AIRTIME / g, size=int(n_frames * 1.2)))
    times = times[times < length]
    counted: set[int] = set()
    got: set[int] = set()

    def send(k, t):
        yield env.timeout(t)
        uav = 2 + k % n_tx  # round robin: a transmitter's next frame is 24 frames later
        msg = radio.broadcast(uav, _request(uav, t))
        if 2 * AIRTIME <= t <= length - 2 * AIRTIME:
            counted.add(msg)

    for k, t in enumerate(times.tolist()):
        env.process(send(k, t))
    radio.subscribe(1, lambda d: got.add(d.msg))
    env.run()
    assert radio.mac_stats()["backoffs"] == 0  # ALOHA never backs off
    return len(got & counted), len(counted)


@pytest.mark.parametrize("slotted", [False, True], ids=["pure", "slotted"])
@pytest.mark.parametrize("g", [0.1, 0.5, 1.0, 2.0])
def test_aloha_throughput_matches_the_closed_form(g, slotted):
    """Pure ALOHA: S = G exp(-2G); slotted: S = G exp(-G) (Abramson 1970; Roberts 1975).

    A frame succeeds when no other frame overlaps it (pure: starts within one airtime
    either side; slotted: lands in the same slot). With Poisson arrivals that has
    probability exp(-2G), resp. exp(-G), so S = G P(success). Tolerance: 4 binomial
    standard errors of the success fraction (collisions pair frames, so the true
    spread is somewhat wider; the seed is fixed).
    """
    ok, n = _offered(seed=int(g * 10) + slotted, g=g, n_frames=1500, slotted=slotted)
    p = math.exp(-(1 if slotted else 2) * g)
    se = math.sqrt(p * (1 - p) / n)
    assert abs(ok / n - p) <= 4 * se, (ok / n, p, se, n)
    s_measured, s_theory = g * ok / n, g * p
    assert abs(s_measured - s_theory) <= 4 * g * se


def test_pure_and_slotted_differ_at_the_same_load():
    """The test above can fail: at G = 1 pure ALOHA delivers far less than slotted."""
    pure, n1 = _offered(seed=3, g=1.0, n_frames=800, slotted=False)
    slot, n2 = _offered(seed=3, g=1.0, n_frames=800, slotted=True)
    assert pure / n1 < 0.2 < 0.3 < slot / n2


def _run(positions, sends, *, access, link=None, trace=True, mac_seed=0, hmax=1, **radio):
    env, fleet = _fleet(positions)
    tr = Trace() if trace else None
    radio = Radio(env, fleet, comm_range=150.0, hmax=hmax, bitrate=BITRATE, access=access,
                  link=link, mac_seed=mac_seed, trace=tr, **radio)

    def send(uav, t):
        yield env.timeout(t)
        radio.broadcast(uav, _request(uav, t))

    for uav, t in sends:
        env.process(send(uav, t))
    env.run()
    return radio, tr


def _rows(tr, kind):
    df = tr.to_arrow().to_pandas()
    return df[df.kind == kind]


def test_hidden_terminals_collide_at_the_middle_node():
    """A and C cannot hear each other; both send at once; B, between them, loses both."""
    radio, tr = _run([(0, 0), (100, 0), (200, 0)], [(1, 0.0), (3, 0.0)], access=Aloha())
    col = _rows(tr, "collision")
    assert sorted(zip(col.uav, col.other, strict=True)) == [(2, 1), (2, 3)]
    assert radio.mac_stats()["collisions"] == 2
    assert radio.stats()["received"] == 0


def test_separate_frames_do_not_collide():
    radio, tr = _run([(0, 0), (100, 0), (200, 0)], [(1, 0.0), (3, 2 * AIRTIME)],
                     access=Aloha())
    assert radio.mac_stats()["collisions"] == 0
    rec = _rows(tr, "recv")
    assert sorted(zip(rec.uav, rec.other, strict=True)) == [(2, 1), (2, 3)]


def test_a_node_transmitting_cannot_receive():
    radio, tr = _run([(0, 0), (100, 0)], [(1, 0.0), (2, AIRTIME / 2)], access=Aloha())
    drops = _rows(tr, "drop")
    assert sorted(drops.uav) == [1, 2]
    assert all('"transmitting"' in d for d in drops.data)
    assert radio.drops()["transmitting"] == 2


def test_carrier_sense_defers_a_node_that_hears_the_channel_busy():
    """B senses A's frame and backs off: no collision, both delivered, a busy sense traced."""
    csma = Csma(cw=1, cw_max=4, slot=AIRTIME / 4)  # cw = 1: the first attempt is at once
    radio, tr = _run([(0, 0), (100, 0), (50, 50)], [(1, 0.0), (2, AIRTIME / 2)], access=csma)
    st = radio.mac_stats()
    assert st["collisions"] == 0 and st["busy"] >= 1 and st["frames"] == 2
    tx = _rows(tr, "transmit")
    assert tx.t.iloc[1] >= tx.t.iloc[0] + AIRTIME  # B went on the air after A's frame
    assert radio.stats()["received"] == 4


def test_aloha_does_not_sense():
    radio, _tr = _run([(0, 0), (100, 0), (50, 50)], [(1, 0.0), (2, AIRTIME / 2)],
                      access=Aloha())
    assert radio.mac_stats()["collisions"] == 2  # UAV 3 loses both


def _log_link(**kw):
    p = {"tx_power_dbm": 20.0, "exponent": 3.0, "ref_loss_db": 40.0, "ref_distance": 1.0,
             "noise_dbm": -95.0, "shadowing_db": 0.0, "snr_threshold_db": 10.0}
    p.update(kw)
    return LogDistance(**p)


def test_a_strong_frame_captures_over_a_weak_audible_one():
    link = _log_link()  # median range 10 ** (65 / 30) = 146.8 m
    # UAV 2 is 10 m from UAV 1 and 140 m from UAV 3: 1 captures, 3 collides
    radio, tr = _run([(0, 0), (10, 0), (150, 0)], [(1, 0.0), (3, 0.0)],
                     access=Aloha(), link=link)
    cap, col = _rows(tr, "capture"), _rows(tr, "collision")
    assert list(zip(cap.uav, cap.other, strict=True)) == [(2, 1)]
    assert (2, 3) in set(zip(col.uav, col.other, strict=True))
    assert radio.mac_stats()["captures"] == 1


def _busy_senses(positions, sends, **radio):
    csma = Csma(cw=1, cw_max=4, slot=AIRTIME / 4)  # cw = 1: each first sense at once
    radio_, tr = _run(positions, sends, access=csma, link=_log_link(), **radio)
    return radio_.mac_stats()["busy"], tr


def test_energy_carrier_sense_hears_beyond_the_median_range():
    """UAV 2, 300 m from UAV 1 (R50 = 146.8 m; received at -94.3 dBm), defers to its
    frame only when the carrier is sensed by energy below that power."""
    sends = [(1, 0.0), (2, AIRTIME / 2)]
    assert _busy_senses([(0, 0), (300, 0)], sends)[0] == 0  # the median range: idle
    busy, tr = _busy_senses([(0, 0), (300, 0)], sends, cs_threshold_dbm=-96.0)
    tx = _rows(tr, "transmit")
    assert busy >= 1 and tx[tx.uav == 2].t.iloc[0] >= AIRTIME  # on the air after UAV 1's
    assert _busy_senses([(0, 0), (300, 0)], sends, cs_threshold_dbm=-93.0)[0] == 0
    # within the median range but weaker than a high threshold: not heard
    assert _busy_senses([(0, 0), (100, 0)], sends, cs_threshold_dbm=-70.0)[0] == 0
    assert _busy_senses([(0, 0), (100, 0)], sends)[0] >= 1


def test_energy_carrier_sense_adds_the_frames_on_the_air():
    """Two frames each 2 dB below the threshold at UAV 3 (300 m away on either side),
    together 1 dB above it: UAV 3 senses the channel busy; one alone, idle."""
    alone = -20.0 - 30.0 * math.log10(300.0)  # dBm at 300 m
    threshold = alone + 2.0
    both = [(1, 0.0), (2, 0.0), (3, AIRTIME / 2)]
    busy, tr = _busy_senses([(300, 0), (-300, 0), (0, 0)], both, cs_threshold_dbm=threshold)
    tx = _rows(tr, "transmit")
    assert busy >= 1 and tx[tx.uav == 3].t.iloc[0] >= AIRTIME
    one = [(1, 0.0), (3, AIRTIME / 2)]
    assert _busy_senses([(300, 0), (-300, 0), (0, 0)], one, cs_threshold_dbm=threshold)[0] == 0


def test_an_energy_threshold_needs_a_power_model():
    env, fleet = _fleet([(0, 0), (100, 0)])
    with pytest.raises(ValueError, match="power-based link model"):
        Radio(env, fleet, comm_range=150.0, access=Csma(cw=4, slot=20e-6),
              cs_threshold_dbm=-90.0)


def test_without_a_power_model_overlap_always_collides():
    radio, tr = _run([(0, 0), (10, 0), (150, 0)], [(1, 0.0), (3, 0.0)], access=Aloha())
    assert radio.mac_stats()["captures"] == 0
    assert (2, 1) in set(zip(_rows(tr, "collision").uav, _rows(tr, "collision").other,
                             strict=True))


def _digest(seed):
    rng = np.random.default_rng(5)
    pos = [tuple(p) for p in rng.uniform(0, 500, size=(40, 2))]
    _radio, tr = _run(pos, [(1, 0.0), (7, 0.001), (20, 0.002)],
                      access=Csma(cw=8, cw_max=64, slot=20e-6), mac_seed=seed, hmax=6,
                      link=_log_link(shadowing_db=4.0, ref_distance=1.0, seed=seed))
    return hashlib.sha256(tr.to_arrow().to_pandas().to_csv().encode()).hexdigest()


def test_same_seed_same_trace_other_seed_other_trace():
    assert _digest(1) == _digest(1)
    assert _digest(1) != _digest(2)


def test_copies_of_a_flood_are_delivered_after_the_frames_airtime():
    _radio, tr = _run([(0, 0), (100, 0), (200, 0)], [(1, 0.0)], access=Aloha(), hmax=2)
    rec = _rows(tr, "recv")
    first = rec[rec.uav == 2].t.iloc[0]
    assert first == pytest.approx(AIRTIME, abs=1e-9)
    assert rec[rec.uav == 3].t.iloc[0] == pytest.approx(2 * AIRTIME, abs=1e-9)


def test_backoff_and_transmit_rows_carry_what_encode_writes():
    """Their data text is written out by hand; it is encode's text of the same fields."""
    import json

    from desim.trace import encode

    _radio, tr = _run([(0, 0), (100, 0), (200, 0), (50, 80)], [(1, 0.0), (3, 0.0), (4, 1e-4)],
                      access=Csma(cw=4, slot=20e-6, cw_max=32), hmax=3)
    df = tr.to_arrow().to_pandas()
    rows = df[df.kind.isin(["backoff", "transmit"])]
    assert set(rows.kind) == {"backoff", "transmit"}
    assert {True, False} <= {json.loads(d).get("busy") for d in rows.data}
    for text in rows.data:
        assert text == encode(json.loads(text))
