"""Flooding (Section 5.2.1-5.2.2): hop timing, TTL, relay logs, invariant sub-network."""

import json

import networkx as nx
import numpy as np
import pytest
import simpy
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from desim.fleet import Fleet
from desim.network.messages import Decision, Proposal, Request
from desim.network.radio import Radio
from desim.network.timing import on_grid
from desim.trace import Trace


def make(positions, *, vel=(0.0, 0.0, 0.0), vels=None, comm_range=1.0, hop_delay=0.1,
         hmax=3, mode="limited", loss=0.0, failures=(), seed=0):
    """Fleet of UAVs 1..n at ``positions`` (2D or 3D), each with velocity ``vel``."""
    env, fleet, trace = simpy.Environment(), Fleet(), Trace()
    for i, p in enumerate(positions):
        p = [float(x) for x in p] + [0.0] * (3 - len(p))
        v = vel if vels is None else vels[i]
        fleet.spawn(0.0, id=i + 1, pos=p, vel=list(v))
    radio = Radio(env, fleet, mode=mode, comm_range=comm_range, hop_delay=hop_delay, hmax=hmax,
                  loss=loss, failures=failures, seed=seed, trace=trace)
    return env, fleet, radio, trace


def flood_at(env, radio, origin, t0, go_after=10.0, message=None):
    """Broadcast a request from ``origin`` at ``t0``; returns a list that gets the msg id."""
    out = []

    def proc():
        yield env.timeout(t0)
        m = message or Request(origin=origin, target=1, go_ahead=env.now + go_after)
        out.append(radio.broadcast(origin, m))

    env.process(proc())
    return out


def reference_graph(positions, r, vel=(0.0, 0.0, 0.0)):
    """Unit-disk graph by brute force over all pairs."""
    pos = np.array([[float(x) for x in p] + [0.0] * (3 - len(p)) for p in positions])
    g = nx.Graph()
    g.add_nodes_from(range(1, len(pos) + 1))
    for i in range(len(pos)):
        for j in range(i + 1, len(pos)):
            if np.sum((pos[i] - pos[j]) ** 2) <= r * r:
                g.add_edge(i + 1, j + 1)
    return g


def first_recv(trace, msg=None):
    df = trace.to_pandas()
    rec = df[df.kind == "recv"]
    if msg is not None:
        rec = rec[rec.msg == msg]
    return rec.groupby("uav").t.min().to_dict()


def check_bfs_timing(positions, origin, t0, hop_delay, hmax, r=1.0, vel=(0.0, 0.0, 0.0)):
    env, _fleet, radio, trace = make(positions, vel=vel, comm_range=r, hop_delay=hop_delay,
                                     hmax=hmax)
    flood_at(env, radio, origin, t0, go_after=(hmax + 2) * hop_delay + 1.0)
    env.run()
    hops = nx.single_source_shortest_path_length(reference_graph(positions, r), origin)
    got = first_recv(trace)
    for uav in range(1, len(positions) + 1):
        h = hops.get(uav)
        if uav == origin:
            continue
        if h is not None and h <= hmax:
            assert got.get(uav) == on_grid(t0 + h * hop_delay), (uav, h)  # the 1 ns grid
        else:
            assert uav not in got, (uav, h)
    df = trace.to_pandas()
    relays = df[df.kind == "relay"]
    assert not relays.duplicated(["uav", "msg"]).any()
    sends = df[df.kind == "send"]
    assert not sends.duplicated(["uav", "msg"]).any()
    # exactly the nodes closer than hmax relay
    expect = sorted(u for u, h in hops.items() if 0 < h < hmax)
    assert sorted(relays.uav.tolist()) == expect
    assert len(radio.log) == 0
    return trace


# -- static topologies -------------------------------------------------------------
@pytest.mark.parametrize("hmax", [1, 2, 3, 5, 9])
@pytest.mark.parametrize("hop_delay", [0.0, 0.1, 0.35])
def test_chain(hmax, hop_delay):
    check_bfs_timing([(i, 0) for i in range(8)], origin=1, t0=0.3, hop_delay=hop_delay,
                     hmax=hmax)


@pytest.mark.parametrize("hmax", [1, 3, 4, 8])
def test_grid_hops_are_manhattan(hmax):
    pts = [(x, y) for x in range(6) for y in range(5)]
    check_bfs_timing(pts, origin=8, t0=1.7, hop_delay=0.1, hmax=hmax)


@pytest.mark.parametrize("origin", [1, 2])
def test_star(origin):
    pts = [(0, 0)] + [(np.cos(a), np.sin(a)) for a in np.linspace(0, 2 * np.pi, 9)[:-1]]
    check_bfs_timing(pts, origin=origin, t0=0.0, hop_delay=0.25, hmax=2, r=1.0 + 1e-9)


def test_three_dimensional_chain_moving_together():
    pts = [(i * 0.6, i * 0.6, i * 0.5) for i in range(6)]
    check_bfs_timing(pts, origin=1, t0=2.0, hop_delay=0.2, hmax=4, vel=(12.0, -3.0, 1.0))


@settings(max_examples=80, deadline=None)
@given(
    pts=st.lists(st.tuples(st.floats(0, 4), st.floats(0, 4)), min_size=2, max_size=30),
    hmax=st.integers(1, 6),
    hop_delay=st.sampled_from([0.0, 0.1, 0.25, 1.0]),
    t0=st.sampled_from([0.0, 0.3, 1.7]),
    vel=st.tuples(st.floats(-20, 20), st.floats(-20, 20)),
    origin_ix=st.integers(0, 29),
)
def test_random_unit_disk_formations_match_bfs(pts, hmax, hop_delay, t0, vel, origin_ix):
    pos = np.array(pts)
    d = np.sqrt(np.sum((pos[:, None] - pos[None]) ** 2, axis=-1))
    assume(not np.any(np.abs(d - 1.0) < 1e-6))  # no pair on the range boundary
    origin = origin_ix % len(pts) + 1
    check_bfs_timing(pts, origin, t0, hop_delay, hmax, vel=(*vel, 0.0))


# -- relay decisions ----------------------------------------------------------------
def reasons(trace, kind="drop"):
    df = trace.to_pandas()
    df = df[df.kind == kind]
    return [(int(u), json.loads(d)["reason"]) for u, d in zip(df.uav, df.data, strict=True)]


def test_origin_copy_has_hmax_minus_one_and_relays_decrement():
    env, _f, radio, trace = make([(0, 0), (1, 0), (2, 0)], hmax=4)
    flood_at(env, radio, 1, 0.0)
    env.run()
    df = trace.to_pandas()
    sends = df[df.kind == "send"].set_index("uav").hops_left.to_dict()
    assert sends == {1: 3, 2: 2, 3: 1}
    recv = df[df.kind == "recv"]
    assert recv[(recv.uav == 2) & (recv.other == 1)].hops_left.tolist() == [3]
    assert recv[(recv.uav == 3)].hops_left.tolist() == [2]


def test_duplicates_and_ttl_are_dropped_with_reasons():
    # triangle: 2 and 3 both hear 1, then hear each other and 1 hears its own message back
    env, _f, radio, trace = make([(0, 0), (0.8, 0), (0.4, 0.6)], hmax=2)
    flood_at(env, radio, 1, 0.0)
    env.run()
    got = reasons(trace)
    assert sorted(got) == [(1, "duplicate"), (1, "duplicate"), (2, "duplicate"), (3, "duplicate")]
    env, _f, radio, trace = make([(0, 0), (0.8, 0), (1.6, 0)], hmax=1)
    flood_at(env, radio, 1, 0.0)
    env.run()
    assert reasons(trace) == [(2, "ttl")]
    assert "relay" not in trace.to_pandas().kind.tolist()


def make_breaking_chain(hop_delay=0.1):
    # 1 and 2 hover; 3 and 4 fly +y together: 3 will leave 2's range at t ~ 0.44 s
    pts = [(0, 0), (0.9, 0), (1.8, 0), (2.7, 0)]
    vels = [(0, 0, 0), (0, 0, 0), (0, 1.0, 0), (0, 1.0, 0)]
    return make(pts, vels=vels, hop_delay=hop_delay, hmax=5)


def test_link_breaking_before_go_ahead_is_not_used():
    env, _f, radio, trace = make_breaking_chain()
    got = []
    radio.subscribe(None, lambda d: got.append(d.uav))
    flood_at(env, radio, 1, 0.0, go_after=2.0)
    env.run()
    assert (3, "not_invariant") in reasons(trace)
    assert 4 not in first_recv(trace)
    assert 3 in first_recv(trace)  # heard, but not accepted
    assert got == [2]
    assert radio.monitor.violations == []


def test_link_lasting_until_go_ahead_is_used():
    env, _f, radio, trace = make_breaking_chain()
    got = []
    radio.subscribe(None, lambda d: got.append((d.uav, d.t)))
    flood_at(env, radio, 1, 0.0, go_after=3 * 0.1)  # 3 still in range of 2 until then
    env.run()
    assert (3, "not_invariant") not in reasons(trace)
    # 4 is reached at exactly the go-ahead time: accepted (a decision may arrive at tau_G)
    assert got == [(2, 0.1), (3, 0.2), (4, on_grid(3 * 0.1))]


def test_copy_arriving_exactly_at_go_ahead_is_accepted_later_ones_are_stale():
    pts = [(i, 0) for i in range(5)]
    env, _f, radio, trace = make(pts, hop_delay=1.0, hmax=9)
    got = []
    radio.subscribe(None, lambda d: got.append((d.uav, d.t)))
    flood_at(env, radio, 1, 0.0, go_after=2.0)
    env.run()
    assert got == [(2, 1.0), (3, 2.0)]
    df = trace.to_pandas()
    late = df[(df.kind == "drop") & (df.uav == 4)]
    assert json.loads(late.data.iloc[0]) == {"after_go_ahead": True, "reason": "ttl"}
    assert 5 not in first_recv(trace)


def test_relay_logs_are_empty_after_the_last_go_ahead():
    pts = [(x, y) for x in range(5) for y in range(5)]
    env, _f, radio, _trace = make(pts, hop_delay=0.1, hmax=4)
    for k, (origin, t0, after) in enumerate([(1, 0.0, 3.0), (13, 0.5, 1.0), (25, 1.0, 5.0)]):
        flood_at(env, radio, origin, t0 + 0.01 * k, go_after=after)
    env.run(until=1.2)
    assert radio.log.messages == [1, 2, 3]
    assert radio.log.entries(13) == [1, 2]  # message 3 is 4 hops away, due at 1.42 s
    env.run(until=1.5)
    assert radio.log.entries(13) == [1, 2, 3]
    env.run(until=1.6)  # message 2's go-ahead (1.52 s) has passed
    assert radio.log.messages == [1, 3]
    env.run()
    assert env.now == pytest.approx(6.02)
    assert len(radio.log) == 0
    assert radio.log.messages == []
    assert radio.monitor.n_watched == 0


def test_each_node_accepts_each_message_once_via_inbox():
    pts = [(x, y) for x in range(4) for y in range(4)]
    env, _f, radio, _trace = make(pts, hop_delay=0.1, hmax=6)
    seen = {u: [] for u in range(1, 17)}

    def member(u):
        while True:
            d = yield radio.inbox(u).get()
            seen[u].append((d.t, d.msg, d.sender, d.mtype))

    for u in seen:
        env.process(member(u))
    flood_at(env, radio, 1, 0.0)
    flood_at(env, radio, 16, 0.05, message=Proposal(origin=16, go_ahead=5.0, leader=1, target=1,
                                                     eta=12.0))
    env.run(until=20)
    for u, items in seen.items():
        msgs = [m for _t, m, _s, _k in items]
        assert len(msgs) == len(set(msgs))
        assert set(msgs) == {1, 2} - ({1} if u == 1 else set()) - ({2} if u == 16 else set())
    assert seen[2][0][3] == "request"


def test_global_mode_reaches_everyone_in_one_hop():
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 1e5, size=(40, 2))  # far beyond any range
    for hop_delay in (0.0, 0.2):
        env, _f, radio, trace = make(pts, mode="global", hop_delay=hop_delay, hmax=5)
        flood_at(env, radio, 7, 1.0)
        env.run()
        got = first_recv(trace)
        assert sorted(got) == [u for u in range(1, 41) if u != 7]
        assert set(got.values()) == {1.0 + hop_delay}
        df = trace.to_pandas()
        assert (df.kind == "send").sum() == 1
        assert (df.kind == "relay").sum() == 0
        assert df[df.kind == "recv"].hops_left.unique().tolist() == [0]


def test_zero_hop_delay_is_instant_but_ordered():
    env, _f, radio, trace = make([(i, 0) for i in range(5)], hop_delay=0.0, hmax=4)
    flood_at(env, radio, 1, 2.0)
    env.run()
    df = trace.to_pandas()
    assert set(df.t) == {2.0}
    recv = df[df.kind == "recv"]
    assert recv.drop_duplicates("uav").uav.tolist() == [2, 1, 3, 4, 5]


def test_broadcast_rejects_bad_messages():
    env, _f, radio, _trace = make([(0, 0), (0.5, 0)])
    with pytest.raises(ValueError, match="cannot broadcast"):
        radio.broadcast(1, Decision(origin=2, go_ahead=1.0, target=1))
    env.run(until=1.0)
    with pytest.raises(ValueError, match="go_ahead"):
        radio.broadcast(1, Decision(origin=1, go_ahead=0.5, target=1))
    with pytest.raises(ValueError, match="go_ahead"):
        radio.broadcast(1, Decision(origin=1, go_ahead=float("inf"), target=1))
    with pytest.raises(KeyError):
        radio.broadcast(9, Decision(origin=9, go_ahead=2.0, target=1))


def test_message_hmax_overrides_the_default():
    env, _f, radio, trace = make([(i, 0) for i in range(6)], hmax=1)
    m = Request(origin=1, target=3, go_ahead=5.0, hmax=4)
    radio.broadcast(1, m)
    env.run()
    assert sorted(first_recv(trace)) == [1, 2, 3, 4, 5]


def run_random_mission(seed, loss):
    rng = np.random.default_rng(11)
    pts = rng.uniform(0, 6, size=(60, 2))
    vels = [(*rng.normal(0, 0.3, 2), 0.0) for _ in range(60)]
    env, fleet, radio, trace = make(pts, vels=vels, hop_delay=0.1, hmax=4, loss=loss, seed=seed,
                                    failures=[(5, 0.7), (9, 0.0)])

    def tick():
        while True:
            yield env.timeout(0.25)
            fleet.pos += fleet.vel * (env.now - fleet.t_tick)
            fleet.t_tick = env.now
            radio.on_tick(env.now)

    env.process(tick())
    for k in range(12):
        flood_at(env, radio, int(rng.integers(1, 61)), 0.13 * k, go_after=1.5)
    env.run(until=4.0)
    return trace


def test_same_seed_gives_an_identical_trace(tmp_path):
    a, b = run_random_mission(5, 0.3), run_random_mission(5, 0.3)
    a.write(tmp_path / "a.parquet")
    b.write(tmp_path / "b.parquet")
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()
    df = a.to_pandas()
    drops = {json.loads(d)["reason"] for d in df[df.kind == "drop"].data}
    assert {"duplicate", "lost", "not_invariant", "failed", "out_of_range"} <= drops
    c = run_random_mission(6, 0.3)
    assert not a.to_pandas().equals(c.to_pandas())


def test_explicit_zero_hmax_is_rejected():
    _env, _f, radio, _trace = make([(0, 0), (0.5, 0)])
    with pytest.raises(ValueError, match="hmax"):
        radio.broadcast(1, Request(origin=1, target=1, go_ahead=1.0), hmax=0)
    with pytest.raises(ValueError, match="hmax"):
        radio.broadcast(1, Request(origin=1, target=1, go_ahead=1.0, hmax=0))
