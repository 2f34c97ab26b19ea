"""Rebroadcast schemes of the storm paper: probabilistic and counter-based relays."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import simpy

from desim.fleet import Fleet
from desim.network.mac import Csma
from desim.network.messages import Request
from desim.network.radio import Radio
from desim.trace import Trace


def _cluster(n, seed=0, side=100.0):
    env, fleet = simpy.Environment(), Fleet()
    pos = np.random.default_rng(seed).uniform(0, side, size=(n, 2))
    for i, p in enumerate(pos):
        fleet.spawn(0.0, id=i + 1, pos=[p[0], p[1], 0.0])
    return env, fleet


def _flood(n, *, trace=True, **kw):
    env, fleet = _cluster(n)
    tr = Trace() if trace else None
    radio = Radio(env, fleet, comm_range=500.0, hop_delay=0.01, hmax=3, trace=tr, **kw)
    radio.broadcast(1, Request(origin=1, target=0, go_ahead=10.0))
    env.run()
    return radio, (tr.to_arrow().to_pandas() if trace else None)


def test_probabilistic_relays_a_binomial_share():
    """Ni et al. 1999, 3.1: each host that receives the message rebroadcasts it with
    probability p. All 299 hear the origin; the relays among them are Binomial(299, p)."""
    p, n = 0.3, 300
    radio, df = _flood(n, relay_p=p, relay_seed=np.random.default_rng(4))
    relays = radio.stats()["relays"]
    se = math.sqrt((n - 1) * p * (1 - p))
    assert abs(relays - (n - 1) * p) <= 4 * se
    assert radio.drops()["suppressed"] == (n - 1) - relays
    sup = df[(df.kind == "drop") & df.data.str.contains("suppressed")]
    assert len(sup) == (n - 1) - relays and set(sup.hops_left) == {2}


def test_probability_one_is_plain_flooding_byte_for_byte():
    _r, a = _flood(40)
    _r, b = _flood(40, relay_p=1.0, relay_seed=1)
    assert a.equals(b)


def test_probability_out_of_range_is_refused():
    with pytest.raises(ValueError, match="relay probability"):
        _flood(3, relay_p=0.0)


def test_counter_needs_a_contending_mac():
    with pytest.raises(ValueError, match="contending MAC"):
        _flood(3, relay_counter=3)


def test_counter_cancels_exactly_the_relays_that_heard_c_copies_before_sending():
    """Ni et al. 1999, 3.2: a host cancels its rebroadcast when it has heard the message
    C times by the end of its random assessment delay (here: its backoff)."""
    c = 2
    radio, df = _flood(60, access=Csma(cw=64, slot=20e-6), mac_seed=3, relay_counter=c)
    sup = df[(df.kind == "drop") & df.data.str.contains("suppressed")]
    assert len(sup) == radio.mac_stats()["suppressed"] > 0
    recv = df[df.kind == "recv"]
    for row in sup.itertuples():
        heard = int(((recv.uav == row.uav) & (recv.msg == row.msg) & (recv.t <= row.t)).sum())
        assert heard == json.loads(row.data)["heard"] >= c
    # every relay that went on the air had heard fewer than c copies by then
    tx = df[(df.kind == "transmit") & (df.uav != 1)]
    for row in tx.itertuples():
        heard = int(((recv.uav == row.uav) & (recv.msg == row.msg) & (recv.t <= row.t)).sum())
        assert heard < c


def test_counter_suppresses_nothing_on_a_chain():
    env, fleet = simpy.Environment(), Fleet()
    for i in range(5):
        fleet.spawn(0.0, id=i + 1, pos=[100.0 * i, 0, 0])
    radio = Radio(env, fleet, comm_range=150.0, hmax=5, access=Csma(cw=8, slot=20e-6),
                  mac_seed=0, relay_counter=3)
    radio.broadcast(1, Request(origin=1, target=0, go_ahead=10.0))
    env.run()
    assert radio.mac_stats()["suppressed"] == 0 and radio.stats()["relays"] == 4
