"""Dynamic graph (change log of links) and the invariance monitor."""

import json

import numpy as np
import pytest
import simpy

from desim.fleet import Fleet
from desim.network.dyngraph import ChangeLog, DynamicGraph
from desim.network.messages import Request
from desim.network.radio import Radio
from desim.trace import Trace


def brute_edges(fleet, r, t):
    live = fleet.live()
    if "failed" in fleet.columns:
        live = live[~fleet.failed[live]]
    ids, pos = fleet.ids[live], fleet.positions_at(t, live)
    out = set()
    for a in range(len(ids)):
        for b in range(a + 1, len(ids)):
            if np.sum((pos[a] - pos[b]) ** 2) <= r * r:
                out.add((min(ids[a], ids[b]), max(ids[a], ids[b])))
    return out


def walk_fleet(n, side, speed, seed):
    rng = np.random.default_rng(seed)
    fleet = Fleet()
    for i in range(n):
        h = rng.uniform(0, 2 * np.pi)
        fleet.spawn(0.0, id=i + 1, pos=[*rng.uniform(0, side, 2), 0.0], heading=h, speed=speed)
    return fleet, rng


def walk_step(fleet, rng, dt, side):
    """Advance one tick: integrate, bounce off the walls, turn a little."""
    live = fleet.live()
    p = fleet.pos[live] + fleet.vel[live] * dt
    v = fleet.vel[live].copy()
    for k in (0, 1):
        low, high = p[:, k] < 0, p[:, k] > side
        p[low, k] = -p[low, k]
        p[high, k] = 2 * side - p[high, k]
        v[low | high, k] *= -1
    turn = rng.normal(0, 0.3, len(live))
    c, s = np.cos(turn), np.sin(turn)
    v[:, 0], v[:, 1] = c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]
    fleet.pos[live], fleet.vel[live] = p, v
    fleet.t_tick += dt


def edge_set(g):
    return {(min(a, b), max(a, b)) for a, b in g.edges}


def test_change_log_replays_every_tick():
    fleet, rng = walk_fleet(30, 1000.0, 20.0, seed=1)
    g = DynamicGraph(fleet, comm_range=250.0)
    truth, n_changes, prev = [], 0, set()
    for _ in range(60):
        t = fleet.t_tick
        up, down = g.update(t)
        now = brute_edges(fleet, 250.0, t)
        assert len(up) == len(now - prev) and len(down) == len(prev - now)
        n_changes += len(now ^ prev)
        truth.append((t, now))
        prev = now
        walk_step(fleet, rng, 1.0, 1000.0)
    assert g.n_changes == n_changes
    assert g.n_ticks == 60
    assert edge_set(g.graph_at(-1.0)) == set()
    for t, edges in truth:
        assert edge_set(g.graph_at(t)) == edges
        assert edge_set(g.graph_at(t + 0.5)) == edges  # piecewise constant between ticks
        assert sorted(g.graph_at(t).nodes) == list(range(1, 31))
    t, edges = truth[17]
    a, b = sorted(edges)[0]
    assert g.link_up(a, b, t) and g.link_up(b, a, t)
    assert not g.link_up(a, b, -1.0)
    df = g.changes()
    assert list(df.columns) == ["t", "u", "v", "up"]
    assert len(df) == n_changes and (df.u < df.v).all()


def test_memory_follows_changes_not_ticks():
    fleet = Fleet()
    for i in range(40):
        fleet.spawn(0.0, id=i + 1, pos=[30.0 * i, 0.0, 0.0])
    g = DynamicGraph(fleet, comm_range=65.0)
    g.update(0.0)
    first, size = g.n_changes, g.nbytes
    assert first == 39 + 38
    for k in range(1, 500):
        g.update(float(k))
    assert g.n_changes == first
    assert g.nbytes == size
    assert g.graph_at(250.0).number_of_edges() == 77


def test_change_log_grows_by_doubling():
    log = ChangeLog(capacity=2)
    for k in range(100):
        log.append(float(k), np.array([k, k + 1000]), k % 2 == 0)
    assert len(log) == 200
    assert log.nbytes_used == 200 * 17
    assert log.nbytes <= 2 * 256 * 17
    assert log.state_at(3.0).tolist() == [0, 2, 1000, 1002]


def test_failed_uav_leaves_the_graph_at_the_next_tick():
    env, fleet = simpy.Environment(), Fleet()
    for i in range(4):
        fleet.spawn(0.0, id=i + 1, pos=[float(i), 0.0, 0.0])
    radio = Radio(env, fleet, comm_range=1.0, failures=[(2, 0.5)])
    radio.on_tick(0.0)
    env.run(until=1.0)
    fleet.t_tick = 1.0
    radio.on_tick(1.0)
    assert edge_set(radio.graph.graph_at(0.0)) == {(1, 2), (2, 3), (3, 4)}
    assert edge_set(radio.graph.graph_at(1.0)) == {(3, 4)}
    assert radio.graph.nodes_at(1.0).tolist() == [1, 3, 4]


def test_global_mode_graph_is_complete():
    env, fleet = simpy.Environment(), Fleet()
    for i in range(6):
        fleet.spawn(0.0, id=10 + i, pos=[1e4 * i, 0.0, 0.0])
    radio = Radio(env, fleet, mode="global", failures=[(12, 0.5)])
    assert radio.on_tick(0.0) == []
    assert radio.graph.graph_at(0.0).number_of_edges() == 15
    assert radio.graph.link_up(10, 15, 0.0)
    env.run(until=1.0)
    _up, down = radio.graph.update(1.0)
    assert len(down) == 5
    assert radio.graph.graph_at(1.0).number_of_edges() == 10
    assert radio.graph.n_changes == 0


def test_update_rejects_going_back_in_time():
    fleet = Fleet()
    g = DynamicGraph(fleet, comm_range=1.0)
    g.update(2.0)
    with pytest.raises(ValueError, match="before"):
        g.update(1.0)


# -- monitor -------------------------------------------------------------------------
def chain_world(turn_at=None, turn_vel=(5.0, 0.0, 0.0), go_after=5.0, failures=()):
    """Chain 1-2-3 hovering; UAV 3 may start flying away at ``turn_at``; ticks every 0.1 s."""
    env, fleet, trace = simpy.Environment(), Fleet(), Trace()
    for i in range(3):
        fleet.spawn(0.0, id=i + 1, pos=[0.9 * i, 0.0, 0.0], vel=[0.0, 0.0, 0.0])
    radio = Radio(env, fleet, comm_range=1.0, hop_delay=0.1, hmax=3, trace=trace,
                  failures=failures)

    def world():
        radio.on_tick(0.0)
        k = 0
        while True:
            yield env.timeout(0.1)
            k += 1
            t = round(0.1 * k, 10)
            fleet.pos += fleet.vel * (t - fleet.t_tick)
            fleet.t_tick = t
            if turn_at is not None and abs(t - turn_at) < 1e-9:
                fleet.vel[fleet.slot(3)] = turn_vel
            radio.on_tick(t)

    def leader():
        yield env.timeout(0.05)
        radio.broadcast(1, Request(origin=1, target=1, go_ahead=env.now + go_after))

    env.process(world())
    env.process(leader())
    return env, fleet, radio, trace


def test_link_breaking_after_acceptance_is_a_violation():
    env, _f, radio, trace = chain_world(turn_at=1.0)
    env.run(until=8.0)
    df = trace.to_pandas()
    v = df[df.kind == "invariance_violation"]
    assert len(v) == 1
    row = v.iloc[0]
    assert (row.uav, row.other, row.msg, row.origin, row.mtype) == (3, 2, 1, 1, "request")
    assert row.t == pytest.approx(1.1)  # 3 leaves 2's range at ~1.02 s, seen at the 1.1 s tick
    data = json.loads(row.data)
    assert data["t_used"] == pytest.approx(0.25)
    assert data["go_ahead"] == pytest.approx(5.05)
    assert radio.stats()["violations"] == 1
    assert radio.monitor.n_watched == 0


def test_link_breaking_after_go_ahead_is_fine():
    env, _f, radio, trace = chain_world(turn_at=1.0, go_after=0.5)
    env.run(until=8.0)
    assert "invariance_violation" not in trace.to_pandas().kind.tolist()
    assert radio.monitor.violations == []


def test_failure_of_an_accepting_uav_is_a_violation():
    env, _f, _radio, trace = chain_world(failures=[(3, 2.0)])
    env.run(until=8.0)
    v = trace.to_pandas().query("kind == 'invariance_violation'")
    assert v[["uav", "other"]].values.tolist() == [[3, 2]]
    assert v.t.iloc[0] == pytest.approx(2.0)


def test_copy_in_flight_over_a_breaking_link_is_lost():
    # 3 is already flying away fast: in range at send time, out of range on arrival
    env, fleet, trace = simpy.Environment(), Fleet(), Trace()
    fleet.spawn(0.0, id=1, pos=[0.0, 0.0, 0.0])
    fleet.spawn(0.0, id=2, pos=[0.95, 0.0, 0.0], vel=[1.0, 0.0, 0.0])
    radio = Radio(env, fleet, comm_range=1.0, hop_delay=0.1, hmax=3, trace=trace)
    radio.broadcast(1, Request(origin=1, target=1, go_ahead=1.0))
    env.run()
    df = trace.to_pandas()
    assert df.kind.tolist() == ["send", "drop"]
    data = json.loads(df.data.iloc[1])
    assert data["reason"] == "out_of_range"
    assert data["distance"] == pytest.approx(1.05)


def test_a_static_fleet_keeps_its_links_without_a_new_search():
    """Beyond the dense size, a tick whose positions and ids are the last one's, bit
    for bit, reuses its links; a UAV that moves, or one that leaves, searches again."""
    from unittest import mock

    from desim.network import dyngraph

    fleet, _rng = walk_fleet(120, 600.0, 0.0, seed=4)
    g = DynamicGraph(fleet, comm_range=90.0)
    calls = mock.Mock(side_effect=dyngraph.fleet_link_keys)
    with mock.patch.object(dyngraph, "fleet_link_keys", calls):
        for t in range(4):
            fleet.t_tick = float(t)
            g.update(float(t))
            assert edge_set(g.now) == brute_edges(fleet, 90.0, float(t))
        assert calls.call_count == 1
        moved = fleet.live()[7]
        fleet.pos[moved, 0] += 1e-9  # the least move counts
        g.update(4.0)
        assert calls.call_count == 2
        fleet.pos[moved, 0] += 200.0
        fleet.t_tick = 5.0
        g.update(5.0)
        assert edge_set(g.now) == brute_edges(fleet, 90.0, 5.0)
        fleet.remove(fleet.live()[3])
        g.update(6.0)
        assert calls.call_count == 4
        assert edge_set(g.now) == brute_edges(fleet, 90.0, 6.0)
