"""The invariance check on the networkx graph reports exactly what the key-based
monitor it replaced reports (tests/reference_monitor.py), on every scenario file."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest

import desim.network.radio as radio_module
from desim.network.monitor import InvarianceMonitor
from desim.scenarios import load
from tests.golden import scenario_files, short
from tests.reference_monitor import InvarianceMonitor as KeyMonitor


class _Both:
    """Feeds the networkx monitor and the reference one the same events."""

    made: ClassVar[list[_Both]] = []

    def __init__(self, env, graph=None, trace=None) -> None:
        self.new = InvarianceMonitor(env, graph=graph, trace=trace)
        self.old = KeyMonitor(env)
        _Both.made.append(self)

    def open(self, flood):
        self.new.open(flood)
        self.old.open(flood)

    def watch(self, flood, sender, receiver, t):
        self.new.watch(flood, sender, receiver, t)
        self.old.watch(flood, sender, receiver, t)

    def watch_many(self, floods, senders, receivers, t):
        self.new.watch_many(floods, senders, receivers, t)
        for flood, sender, receiver in zip(floods, senders, receivers, strict=True):
            self.old.watch(flood, sender, receiver, t)

    def check(self, t, down):
        a = self.new.check(t, down)
        b = self.old.check(t, down)
        assert _rows(a) == _rows(b)
        return a

    @property
    def violations(self):
        return self.new.violations


def _rows(vs):
    return [(v.t, v.msg, v.origin, v.mtype, v.sender, v.receiver, v.t_used, v.go_ahead)
            for v in vs]


def _runs():
    files = [p for p in scenario_files() if load(p).kind.name in ("broadcast", "search_prosecute")]
    cases = [(p, {}) for p in files]
    # longer and lossier limited missions, where links of running floods do break
    ten = next(p for p in files if p.name == "search-prosecute-10x10.toml")
    cases += [(ten, {"scenario.duration": 300.0, "scenario.seed": s}) for s in (7, 9, 10)]
    cases += [(ten, {"scenario.duration": 300.0, "network.loss": 0.3, "scenario.seed": 9})]
    return cases


@pytest.mark.parametrize(("path", "over"), _runs(), ids=lambda x: getattr(x, "name", str(x)))
def test_the_graph_check_reports_what_the_key_monitor_reports(path, over, monkeypatch):
    monkeypatch.setattr(radio_module, "InvarianceMonitor", _Both)
    _Both.made.clear()
    run = short(path, **over).run()
    assert _Both.made, "the scenario made no radio"
    both = _Both.made[0]
    assert _rows(both.new.violations) == _rows(both.old.violations)
    kinds = run.trace["kind"]
    assert (kinds == "invariance_violation").sum() == len(both.new.violations)


def test_some_of_those_runs_do_break_links():
    """The comparison is not vacuous: the longer missions have violations."""
    total = 0
    for path, over in _runs()[-4:]:
        total += (short(path, **over).run().trace["kind"] == "invariance_violation").sum()
    assert total > 0


def test_tree_holds_the_accepted_links_until_the_go_ahead_time():
    import simpy

    from desim.fleet import Fleet
    from desim.network.messages import Request
    from desim.network.radio import Radio

    env, fleet = simpy.Environment(), Fleet()
    for i in range(4):  # a chain 1 - 2 - 3 - 4
        fleet.spawn(0.0, id=i + 1, pos=[100.0 * i, 0, 0])
    radio = Radio(env, fleet, comm_range=150.0, hop_delay=0.1, hmax=3)
    msg = radio.broadcast(1, Request(origin=1, target=7, go_ahead=1.0))
    env.run(until=0.5)
    tree = radio.monitor.tree(msg)
    assert [(e["sender"], e["receiver"]) for _u, _v, e in tree.edges(data=True)] == \
        [(1, 2), (2, 3), (3, 4)]
    assert [e["t_used"] for _u, _v, e in tree.edges(data=True)] == pytest.approx([0.1, 0.2, 0.3])
    assert radio.monitor.n_watched == 3
    env.run(until=2.0)
    assert radio.monitor.tree(msg) is None and radio.monitor.n_watched == 0


def test_floods_sharing_a_broken_link_are_reported_in_the_order_they_used_it():
    import simpy

    from desim.network.flooding import Flood
    from desim.network.links import link_key
    from desim.network.messages import Request

    env = simpy.Environment()
    mon = InvarianceMonitor(env)
    a, b, c = (Flood(m, Request(origin=1, target=0, go_ahead=9.0), 0.0, 5) for m in (1, 2, 3))
    for fl in (a, b, c):
        mon.open(fl)
    mon.watch_many([c, c], [1, 4], [2, 5], 0.5)  # flood 3 uses 1-2 first, then 2
    mon.watch_many([b, a], [2, 2], [1, 3], 0.5)  # at the same instant, after it
    mon.watch(a, 1, 2, 0.7)
    assert mon.n_watched == 5
    down = np.array([link_key(np.array([2]), np.array([1]))[0],
                     link_key(np.array([4]), np.array([5]))[0]])
    found = mon.check(1.0, down)
    assert [(v.msg, v.sender, v.receiver, v.t_used) for v in found] == \
        [(3, 1, 2, 0.5), (2, 2, 1, 0.5), (1, 1, 2, 0.7), (3, 4, 5, 0.5)]
    assert mon.n_watched == 1  # flood 1's link 2-3
    assert mon.check(2.0, down) == []  # once per flood and link
