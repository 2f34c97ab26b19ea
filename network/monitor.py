"""Invariance monitor: did each flood's sub-network stay up until its go-ahead time?

Section 5.2.2 forms coalitions over a sub-network predicted to be invariant
until the go-ahead time ``tau_G``: a UAV accepts a message only from a UAV it
expects to stay within range of. The prediction extrapolates straight-line
motion; a UAV that turns, or fails, can break it.

The monitor keeps, per flood, its relay tree: an edge ``sender - receiver``
for every copy accepted (``sender``, ``receiver``, ``t_used``), by link
(:meth:`InvarianceMonitor.tree` gives it as a :class:`networkx.Graph`). At
each fleet tick the dynamic graph (:class:`~desim.network.dyngraph.DynamicGraph`)
applies the link changes to its current link set and hands over the links
that went down; every tree edge among them that the current graph no longer holds, used
before and broken by the go-ahead time, is traced as ``invariance_violation``
(``uav`` = receiver, ``other`` = the UAV it heard the message from), once per
flood and link. The links a tick reports down are looked up in the trees of
the floods still running, so watching an accepted copy costs one entry in its
tree and nothing else, and a flood's end nothing; a moving fleet with hundreds
of floods in flight pays for it at its ticks instead (docs/RESULTS.md, "Network
layer"). No copy crosses a link that is down (the channel drops it, reason
``out_of_range``), so the message is lost on that link from then on.

Trees are forgotten at the go-ahead time, so memory is bounded by the floods
still in progress.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import simpy

from desim.network.links import split_key
from desim.network.timing import LATE, call_at

if TYPE_CHECKING:  # pragma: no cover
    import networkx as nx

#: A relay tree: link ``(u, v)``, ``u < v`` -> ``(sender, receiver, t_used, use)``, with
#: ``use`` the monitor's count of copies watched before this one (the order of use).
Tree = dict[tuple[int, int], tuple[int, int, float, int]]


class Violation:
    """A link of a flood's sub-network that went down before the go-ahead time."""

    __slots__ = ("go_ahead", "msg", "mtype", "origin", "receiver", "sender", "t", "t_used")

    def __init__(self, t: float, flood: Any, sender: int, receiver: int, t_used: float) -> None:
        self.t = t
        self.msg = flood.msg
        self.origin = flood.origin
        self.mtype = flood.mtype
        self.sender = sender
        self.receiver = receiver
        self.t_used = t_used
        self.go_ahead = flood.go_ahead


class InvarianceMonitor:
    """Watches the relay trees of running floods until their go-ahead times.

    Parameters
    ----------
    env : simpy.Environment
    graph : desim.network.dyngraph.DynamicGraph, optional
        Whose current graph (``graph.linked``) confirms that a link is down;
        without it, the links reported down are taken as they are.
    trace : desim.trace.Trace, optional
    """

    def __init__(self, env: simpy.Environment, graph: Any = None, trace: Any = None) -> None:
        self.env = env
        self.graph = graph
        self.trace = trace
        #: msg -> (flood, relay tree, the tree's links already reported down)
        self.trees: dict[int, tuple[Any, Tree, set[tuple[int, int]]]] = {}
        self._uses = 0  # copies watched so far
        #: Every violation seen, in order.
        self.violations: list[Violation] = []

    def open(self, flood: Any) -> None:
        """Start watching ``flood`` (needs ``msg``, ``origin``, ``mtype``, ``go_ahead``)."""
        msg = flood.msg
        self.trees[msg] = (flood, {}, set())
        call_at(self.env, flood.go_ahead, lambda _ev: self._close(msg), priority=LATE)

    def watch(self, flood: Any, sender: int, receiver: int, t: float) -> None:
        """Record that ``receiver`` accepted ``flood`` from ``sender`` at ``t`` (s)."""
        self.watch_many([flood], [sender], [receiver], t)

    def watch_many(self, floods: list[Any], senders: list[int], receivers: list[int],
                   t: float) -> None:
        """:meth:`watch` for each ``(floods[k], senders[k], receivers[k])`` in turn."""
        trees = self.trees
        use = self._uses
        last, tree = None, None
        for flood, sender, receiver in zip(floods, senders, receivers, strict=True):
            if flood is not last:  # a batch holds a flood's copies in a row, mostly
                last = flood
                entry = trees.get(flood.msg)
                tree = None if entry is None else entry[1]
            if tree is None:
                continue
            link = (sender, receiver) if sender < receiver else (receiver, sender)
            tree[link] = (sender, receiver, t, use)
            use += 1
        self._uses = use

    def tree(self, msg: int) -> nx.Graph | None:
        """The relay tree of a running flood (None once its go-ahead time has passed).

        Returns
        -------
        networkx.Graph or None
            One edge per link used, with attributes ``sender``, ``receiver``
            and ``t_used``, in the order of first use.
        """
        entry = self.trees.get(msg)
        if entry is None:
            return None
        import networkx as nx

        g = nx.Graph()
        for s, r, t, _use in entry[1].values():
            g.add_edge(s, r, sender=s, receiver=r, t_used=t)
        return g

    def _close(self, msg: int) -> None:
        self.trees.pop(msg, None)

    def check(self, t: float, down: np.ndarray) -> list[Violation]:
        """Report the tree edges among the links ``down`` (keys of
        :func:`desim.network.links.link_key`, down since the last tick) that the
        current graph no longer holds.

        Returns
        -------
        list of Violation
            New violations, ordered by link, then by use.
        """
        found: list[Violation] = []
        if not self.trees or len(down) == 0:
            return found
        us, vs = split_key(np.sort(np.asarray(down, dtype=np.int64)))
        graph = self.graph
        links = dict.fromkeys(zip(us.tolist(), vs.tolist(), strict=True))  # by key, once
        uses: dict[tuple[int, int], list[Any]] = {}  # link -> (use, flood, edge) of its trees
        for flood, tree, reported in self.trees.values():
            if not tree:  # a flood nobody accepted yet
                continue
            for link in tree.keys() & links.keys():  # the smaller of the two is walked
                if link not in reported:
                    reported.add(link)  # once per flood and link, down for good or not
                    edge = tree[link]
                    uses.setdefault(link, []).append((edge[3], flood, edge))
        for link in links:
            of_link = uses.get(link)
            if of_link is None or (graph is not None and graph.linked(*link)):
                continue
            of_link.sort(key=lambda x: x[0])
            for _use, flood, (sender, receiver, t_used, _) in of_link:
                if t_used <= t <= flood.go_ahead:
                    found.append(Violation(t, flood, sender, receiver, t_used))
        tr = self.trace
        if tr is not None:
            for x in found:
                tr.event(t, "invariance_violation", uav=x.receiver, other=x.sender, msg=x.msg,
                         origin=x.origin, mtype=x.mtype,
                         data={"t_used": x.t_used, "go_ahead": x.go_ahead})
        self.violations.extend(found)
        return found

    @property
    def n_watched(self) -> int:
        """Number of (flood, link) pairs being watched."""
        return sum(len(tree) - len(reported) for _f, tree, reported in self.trees.values())


__all__ = ["InvarianceMonitor", "Violation"]
