"""Faults: loss per delivered copy and UAV failures (a failed UAV is silent)."""

import json

import numpy as np
import pytest
import simpy

from desim.fleet import Fleet
from desim.network.faults import Faults, as_generator, parse_failures
from desim.network.messages import Request
from desim.network.radio import Radio
from desim.trace import Trace


def grid_radio(loss=0.0, failures=(), seed=0, n=5):
    env, fleet, trace = simpy.Environment(), Fleet(), Trace()
    for x in range(n):
        for y in range(n):
            fleet.spawn(0.0, id=x * n + y + 1, pos=[float(x), float(y), 0.0])
    radio = Radio(env, fleet, comm_range=1.0, hop_delay=0.1, hmax=2 * n, loss=loss,
                  failures=failures, seed=seed, trace=trace)
    return env, fleet, radio, trace


def go(env, radio, origin=1, t0=0.5):
    def proc():
        yield env.timeout(t0)
        radio.broadcast(origin, Request(origin=origin, target=1, go_ahead=env.now + 10))

    env.process(proc())
    env.run()


def kinds(trace):
    return trace.to_pandas().kind.value_counts().to_dict()


def test_loss_zero_delivers_every_copy():
    env, _f, radio, trace = grid_radio(loss=0.0)
    go(env, radio)
    df = trace.to_pandas()
    assert sorted(df[df.kind == "recv"].uav.unique()) == list(range(1, 26))
    assert not any(json.loads(d)["reason"] == "lost" for d in df[df.kind == "drop"].data)
    s = radio.stats()
    assert s["accepted"] == 24
    # each of the 25 nodes transmits once; every copy in range is received
    assert s["transmissions"] == 25
    assert s["received"] == 2 * 40  # 40 grid links, each heard both ways


def test_loss_one_delivers_nothing():
    env, _f, radio, trace = grid_radio(loss=1.0)
    got = []
    radio.subscribe(None, got.append)
    go(env, radio)
    df = trace.to_pandas()
    assert "recv" not in df.kind.tolist()
    drops = df[df.kind == "drop"]
    assert sorted(drops.uav) == [2, 6]  # the origin's two neighbours
    assert {json.loads(d)["reason"] for d in drops.data} == {"lost"}
    assert got == []


def test_partial_loss_is_seeded_and_about_right():
    def frac(seed):
        env, _f, radio, _tr = grid_radio(loss=0.25, seed=seed, n=12)
        go(env, radio)
        s = radio.stats()
        lost = s["dropped"] / (s["dropped"] + s["received"])
        return lost, s

    a, sa = frac(1)
    _, sb = frac(1)
    assert sa == sb
    assert 0.15 < a < 0.35
    assert frac(2)[1] != sa


def test_generator_seed_is_used_as_is():
    g = np.random.default_rng(4)
    assert as_generator(g) is g
    env, fleet = simpy.Environment(), Fleet()
    f = Faults(env, fleet, loss=0.5, seed=g)
    assert f.rng is g
    with pytest.raises(ValueError, match="probability"):
        Faults(env, fleet, loss=1.5)


def test_failed_relay_is_silent_and_cuts_the_chain():
    env, fleet, trace = simpy.Environment(), Fleet(), Trace()
    for i in range(5):
        fleet.spawn(0.0, id=i + 1, pos=[float(i), 0.0, 0.0])
    radio = Radio(env, fleet, comm_range=1.0, hop_delay=0.1, hmax=9, trace=trace,
                  failures=[{"uav": 3, "t": 0.2}])
    go(env, radio, origin=1, t0=0.0)
    df = trace.to_pandas()
    assert df[df.kind == "failure"].uav.tolist() == [3]
    three = df[df.uav == 3]
    assert set(three.kind) == {"drop", "failure"}
    drops = three[three.kind == "drop"]
    assert {json.loads(d)["reason"] for d in drops.data} == {"failed"}
    assert sorted(df[df.kind == "recv"].uav.unique()) == [1, 2]
    assert not (df[df.kind == "send"].uav == 3).any()
    assert radio.is_failed(3)
    assert bool(fleet.failed[fleet.slot(3)])


def test_failure_takes_effect_before_copies_arriving_at_that_instant():
    env, fleet, trace = simpy.Environment(), Fleet(), Trace()
    for i in range(3):
        fleet.spawn(0.0, id=i + 1, pos=[float(i), 0.0, 0.0])
    radio = Radio(env, fleet, comm_range=1.0, hop_delay=0.1, hmax=9, trace=trace)
    go(env, radio, origin=1, t0=0.0)  # nothing fails: 2 hears at 0.1
    assert trace.to_pandas().kind.tolist()[:2] == ["send", "recv"]
    env2, fleet2, trace2 = simpy.Environment(), Fleet(), Trace()
    for i in range(3):
        fleet2.spawn(0.0, id=i + 1, pos=[float(i), 0.0, 0.0])
    radio2 = Radio(env2, fleet2, comm_range=1.0, hop_delay=0.1, hmax=9, trace=trace2,
                   failures=[(2, 0.1)])
    go(env2, radio2, origin=1, t0=0.0)
    df = trace2.to_pandas()
    assert df.kind.tolist() == ["send", "failure", "drop"]


def test_failed_origin_sends_nothing():
    env, _f, radio, trace = grid_radio(failures=[(1, 0.0)])
    go(env, radio, origin=1)
    df = trace.to_pandas()
    assert df.kind.tolist() == ["failure", "drop"]
    assert json.loads(df.data.iloc[1]) == {"reason": "failed"}
    assert radio.stats()["transmissions"] == 0


def test_failure_of_a_uav_not_flying_is_recorded():
    env, _f, radio, trace = grid_radio(failures=[(99, 1.0)])
    env.run()
    row = trace.to_pandas().iloc[0]
    assert (row.kind, row.uav, json.loads(row.data)) == ("failure", 99, {"flying": False})
    assert radio.is_failed(99)


def test_parse_failures_sorts_and_validates():
    assert parse_failures([(3, 2.0), {"uav": 1, "t": 2.0}, (7, 0.5)]) == [
        (0.5, 7), (2.0, 1), (2.0, 3)
    ]
    with pytest.raises(ValueError, match="finite"):
        parse_failures([(1, float("nan"))])
