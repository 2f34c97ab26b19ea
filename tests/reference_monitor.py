"""The invariance monitor as it was before the networkx graph, kept to test the new one.

tests/test_network_monitor.py runs it beside :mod:`desim.network.monitor` on every
scenario file and checks that both report the same violations. It keys links by
:func:`desim.network.links.link_key` and is fed the link keys that went down.

Invariance monitor: did each flood's sub-network stay up until its go-ahead time?

Section 5.2.2 forms coalitions over a sub-network predicted to be invariant
until the go-ahead time ``tau_G``: a UAV accepts a message only from a UAV it
expects to stay within range of. The prediction extrapolates straight-line
motion; a UAV that turns, or fails, can break it. The monitor records, per
flood, every link a copy was accepted over (the flood's sub-network) and, at
each fleet tick, compares them with the links the dynamic graph saw go down:
a watched link that goes down between its use and the go-ahead time is traced
as ``invariance_violation`` (``uav`` = receiver, ``other`` = the UAV it heard
the message from), once per flood and link. No copy crosses a link that is
down (the channel drops it, reason ``out_of_range``), so the message is lost
on that link from then on.

Watches are forgotten at the go-ahead time, so memory is bounded by the
floods still in progress.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import simpy

from desim.network.timing import LATE, call_at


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
    """Watches the links of running floods until their go-ahead times.

    Parameters
    ----------
    env : simpy.Environment
    trace : desim.trace.Trace, optional
    """

    def __init__(self, env: simpy.Environment, trace: Any = None) -> None:
        self.env = env
        self.trace = trace
        # link key -> [(flood, sender, receiver, t_used)]
        self._links: dict[int, list[tuple[Any, int, int, float]]] = {}
        # msg -> link keys it uses
        self._by_msg: dict[int, list[int]] = {}
        #: Every violation seen, in order.
        self.violations: list[Violation] = []

    def open(self, flood: Any) -> None:
        """Start watching ``flood`` (needs ``msg``, ``origin``, ``mtype``, ``go_ahead``)."""
        msg = flood.msg
        self._by_msg[msg] = []
        call_at(self.env, flood.go_ahead, lambda _ev: self._close(msg), priority=LATE)

    def watch(self, flood: Any, sender: int, receiver: int, t: float) -> None:
        """Record that ``receiver`` accepted ``flood`` from ``sender`` at ``t`` (s)."""
        keys = self._by_msg.get(flood.msg)
        if keys is None:
            return
        key = (sender << 32) | receiver if sender < receiver else (receiver << 32) | sender
        self._links.setdefault(key, []).append((flood, sender, receiver, t))
        keys.append(key)

    def _close(self, msg: int) -> None:
        for key in self._by_msg.pop(msg, ()):
            entries = self._links.get(key)
            if entries is None:
                continue
            entries = [e for e in entries if e[0].msg != msg]
            if entries:
                self._links[key] = entries
            else:
                del self._links[key]

    def check(self, t: float, down: np.ndarray) -> list[Violation]:
        """Report the watched links among ``down`` (link keys that went down at ``t``).

        Parameters
        ----------
        t : float, s
            Tick time.
        down : ndarray of int64
            Keys (:func:`desim.network.links.link_key`) of links down since the last tick.

        Returns
        -------
        list of Violation
            New violations, ordered by link key, then by use.
        """
        found: list[Violation] = []
        if not self._links:
            return found
        for key in np.sort(np.asarray(down, dtype=np.int64)).tolist():
            entries = self._links.pop(key, None)
            if entries is None:
                continue
            for flood, sender, receiver, t_used in entries:
                if t_used <= t <= flood.go_ahead:
                    found.append(Violation(t, flood, sender, receiver, t_used))
        tr = self.trace
        if tr is not None:
            for v in found:
                tr.event(t, "invariance_violation", uav=v.receiver, other=v.sender, msg=v.msg,
                         origin=v.origin, mtype=v.mtype,
                         data={"t_used": v.t_used, "go_ahead": v.go_ahead})
        self.violations.extend(found)
        return found

    @property
    def n_watched(self) -> int:
        """Number of (flood, link) pairs being watched."""
        return sum(len(e) for e in self._links.values())


__all__ = ["InvarianceMonitor", "Violation"]
