"""The radio's protocol-facing calls: deliveries, inboxes, predictions, neighbours."""

import numpy as np
import pytest
import simpy

from desim.fleet import Fleet
from desim.network import Delivery, Proposal, Radio, Request


def line(n=4, **kw):
    env, fleet = simpy.Environment(), Fleet()
    for i in range(n):
        fleet.spawn(0.0, id=i + 1, pos=[float(i), 0.0, 0.0])
    return env, fleet, Radio(env, fleet, comm_range=1.0, **kw)


def test_delivery_carries_sender_hops_and_payload():
    env, _fleet, radio = line(hop_delay=0.5, hmax=3)
    got = []
    radio.subscribe(3, got.append)
    req = Request(origin=1, target=2, go_ahead=9.0)
    msg = radio.broadcast(1, req)
    env.run()
    assert got == [Delivery(t=1.0, uav=3, sender=2, msg=msg, hops_left=1, message=req)]
    assert got[0].mtype == "request"


def test_inbox_suits_a_waiting_process():
    env, _fleet, radio = line(hop_delay=0.25, hmax=3)
    log = []

    def member(uav):
        d = yield radio.inbox(uav).get()
        log.append((env.now, d.uav, d.msg))
        # answer at once under the invariance prediction
        if radio.predicts_in_range(uav, d.sender, d.message.go_ahead):
            radio.broadcast(uav, Proposal(origin=uav, go_ahead=d.message.go_ahead, leader=1,
                                          target=2, eta=1.0))

    def leader():
        seen = []
        while len(seen) < 3:
            d = yield radio.inbox(1).get()
            seen.append((env.now, d.message.member))
        log.append(("leader", seen))

    for u in (2, 3, 4):
        env.process(member(u))
    env.process(leader())
    radio.broadcast(1, Request(origin=1, target=2, go_ahead=5.0))
    env.run()
    assert log[:3] == [(0.25, 2, 1), (0.5, 3, 1), (0.75, 4, 1)]
    # proposals from 2, 3, 4 (msgs 2, 3, 4) reach 1 after 1, 2, 3 hops
    assert log[3] == ("leader", [(0.5, 2), (1.0, 3), (1.5, 4)])


def test_prediction_queries_use_extrapolated_positions():
    env, fleet = simpy.Environment(), Fleet()
    fleet.spawn(0.0, id=1, pos=[0.0, 0.0, 0.0])
    fleet.spawn(0.0, id=2, pos=[50.0, 0.0, 0.0], vel=[10.0, 0.0, 0.0])
    fleet.spawn(0.0, id=3, pos=[-50.0, 0.0, 0.0], vel=[10.0, 0.0, 0.0])
    radio = Radio(env, fleet, comm_range=100.0)
    assert radio.in_range(1, 2) and radio.in_range(1, 3)
    assert radio.predicts_in_range(1, 2, until=5.0)
    assert not radio.predicts_in_range(1, 2, until=5.1)
    assert radio.predicts_in_range(1, 3, until=15.0)  # passes by, back at 100 m at t = 15
    assert not radio.predicts_in_range(1, 3, until=15.5)
    assert radio.predicts_in_range_many(1, [2, 3], until=10.0).tolist() == [False, True]
    assert radio.neighbours(1).tolist() == [2, 3]
    assert radio.neighbours(1, t=6.0).tolist() == [3]
    assert not radio.in_range(1, 2, t=6.0)
    g = Radio(simpy.Environment(), fleet, mode="global")
    assert g.predicts_in_range(1, 2, until=1e6)
    assert g.neighbours(2).tolist() == [1, 3]


def test_neighbours_stay_exact_long_after_the_last_tick():
    rng = np.random.default_rng(2)
    env, fleet = simpy.Environment(), Fleet()
    for i in range(200):
        fleet.spawn(0.0, id=i + 1, pos=[*rng.uniform(0, 2000, 2), 0.0],
                    heading=rng.uniform(0, 6.3), speed=25.0)
    radio = Radio(env, fleet, comm_range=150.0)
    for t in (0.0, 0.3, 2.0, 7.5, 40.0, 300.0, 1e4):
        pos = fleet.positions_at(t)
        for u in (1, 50, 199):
            s = fleet.slot(u)
            d2 = np.sum((pos[fleet.live()] - pos[s]) ** 2, axis=1)
            want = fleet.ids[fleet.live()][(d2 <= 150.0**2) & (fleet.live() != s)]
            assert radio.neighbours(u, t).tolist() == want.tolist()
    # spawning between ticks is seen at once
    fleet.spawn(0.0, id=999, pos=fleet.positions_at(0.0, fleet.slot(1)) + np.array([1.0, 0.0, 0.0]))
    assert 999 in radio.neighbours(1, 0.0).tolist()


def test_constructor_validates():
    env, fleet = simpy.Environment(), Fleet()
    with pytest.raises(ValueError, match="mode"):
        Radio(env, fleet, mode="mesh")
    with pytest.raises(ValueError, match="comm_range"):
        Radio(env, fleet, comm_range=0.0)
    with pytest.raises(ValueError, match="hmax"):
        Radio(env, fleet, comm_range=1.0, hmax=0)
    with pytest.raises(ValueError, match="hop_delay"):
        Radio(env, fleet, comm_range=1.0, hop_delay=-1.0)


def test_neighbours_follow_state_changed_between_ticks():
    env, fleet = simpy.Environment(), Fleet()
    for i in range(5):
        fleet.spawn(0.0, id=i + 1, pos=[100.0 * i, 0.0, 0.0])
    radio = Radio(env, fleet, comm_range=150.0)
    assert radio.neighbours(3).tolist() == [2, 4]
    fleet.vel[fleet.slot(4)] = [0.0, 500.0, 0.0]  # a new command, same tick
    assert radio.neighbours(3, t=1.0).tolist() == [2]
    fleet.pos[fleet.slot(5)] = [200.0, 10.0, 0.0]  # moved in place
    assert radio.neighbours(3, t=0.0).tolist() == [2, 4, 5]
    fleet.remove(fleet.slot(2))
    assert radio.neighbours(3, t=0.0).tolist() == [4, 5]
    assert radio.channel.index.builds >= 3
