"""Flooding with hop delay, TTL, relay logs and the invariant sub-network rule.

Section 5.2.1 and 5.2.2. A UAV broadcasts a message at ``t0``; each copy
reaches the transmitter's neighbours ``hop_delay`` s later, so the copy that
has made ``h`` hops arrives at exactly ``t0 + h * hop_delay`` (on the 1 ns grid of
:func:`desim.network.timing.on_grid`, as is the go-ahead time it is compared with). A copy carries
``hops_left``, the hops it may still make after this transmission: the
origin's copy has ``hmax - 1`` (the thesis' counter ``H`` starts at
``H_max`` and a copy heard with ``H = 0`` is not re-broadcast; here the
counter on the air is already decremented, so nodes up to ``hmax`` hops away
hear the message and none farther).

A UAV that receives a copy from ``sender`` at time ``t`` decides, in this
order (trace ``drop`` with the reason, else ``relay``):

1. ``t > go_ahead``: the message is stale, not handled (reason ``ttl``,
   ``data.after_go_ahead``);
2. it handled the message before, or is its origin (``duplicate``);
3. it does not predict staying within range of ``sender`` until the go-ahead
   time (``not_invariant``; Section 5.2.2) -- it may still accept a later copy
   from another UAV;
4. otherwise it *accepts* the message: logs it, hands it to its protocol code
   (:meth:`Flooding.inbox`, :meth:`Flooding.subscribe`) and re-broadcasts it
   at once with ``hops_left - 1`` if ``hops_left > 0``, else drops it (``ttl``).

So every UAV accepts, and relays, each message at most once. The links over
which messages were accepted form the flood's invariant sub-network, which an
:class:`~desim.network.monitor.InvarianceMonitor` watches until the go-ahead time.
In global mode every UAV hears the origin directly: a flood has one hop.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np
import simpy

from desim.network.channel import Channel, Reception
from desim.network.messages import Delivery, Message
from desim.network.relaylog import RelayLog
from desim.network.timing import arrival, deadline
from desim.trace import encode


class Flood:
    """One message being flooded: id, payload and the constants of its copies."""

    __slots__ = ("go_ahead", "hmax", "message", "msg", "mtype", "origin", "t0")

    def __init__(self, msg: int, message: Message, t0: float, hmax: int) -> None:
        self.msg = msg
        self.message = message
        self.origin = int(message.origin)
        self.mtype = message.mtype
        self.t0 = t0
        self.hmax = hmax
        self.go_ahead = deadline(float(message.go_ahead))  # on the time grid


_LATE = encode({"reason": "ttl", "after_go_ahead": True})
_DUPLICATE = encode({"reason": "duplicate"})
_NOT_INVARIANT = encode({"reason": "not_invariant"})
_TTL = encode({"reason": "ttl"})


class Copy:
    """One transmitted copy of a flood: who sends it and how many hops it has made."""

    __slots__ = ("flood", "hop", "hops_left", "msg", "mtype", "origin", "sender")

    def __init__(self, flood: Flood, sender: int, hop: int) -> None:
        self.flood = flood
        self.msg = flood.msg
        self.origin = flood.origin
        self.mtype = flood.mtype
        self.sender = sender
        #: Hops made when this copy arrives (1 for the origin's).
        self.hop = hop
        self.hops_left = flood.hmax - hop


class Flooding:
    """Flooding protocol over a :class:`~desim.network.channel.Channel`.

    Parameters
    ----------
    env : simpy.Environment
    channel : desim.network.channel.Channel
        Its ``on_receive`` is set to this object's handler.
    hmax : int
        Default hop limit ``H_max`` (a message's own ``hmax`` wins).
    hop_delay : float, s
        ``Delta_hop``, delay of each hop (may be 0).
    log : desim.network.relaylog.RelayLog, optional
    monitor : desim.network.monitor.InvarianceMonitor, optional
        Told about each flood and each link a message was accepted over.
    trace : desim.trace.Trace, optional
    """

    def __init__(
        self,
        env: simpy.Environment,
        channel: Channel,
        *,
        hmax: int,
        hop_delay: float,
        log: RelayLog | None = None,
        monitor: Any = None,
        trace: Any = None,
    ) -> None:
        hmax = int(hmax)
        hop_delay = float(hop_delay)
        if hmax < 1:
            raise ValueError(f"hmax must be >= 1, got {hmax}")
        if not (math.isfinite(hop_delay) and hop_delay >= 0):
            raise ValueError(f"hop_delay must be finite and >= 0 s, got {hop_delay}")
        self.env = env
        self.channel = channel
        self.fleet = channel.fleet
        self.hmax = hmax
        self.hop_delay = hop_delay
        self.log = RelayLog(env) if log is None else log
        self.monitor = monitor
        self.trace = trace
        channel.on_receive = self._on_receive
        self._next_msg = 1
        self._stores: dict[int, simpy.Store] = {}
        self._callbacks: dict[int, list[Callable[[Delivery], None]]] = {}
        self._any: list[Callable[[Delivery], None]] = []
        #: Counters: messages broadcast, copies accepted, relays, and copies dropped
        #: here by reason (``ttl``, ``duplicate``, ``not_invariant``), trace or not.
        self.n_messages = 0
        self.n_accepted = 0
        self.n_relays = 0
        self.drops: Counter[str] = Counter()

    # -- protocol-facing ---------------------------------------------------
    def inbox(self, uav: int) -> simpy.Store:
        """The SimPy store that collects UAV ``uav``'s accepted messages.

        Created on first call; from then on each accepted message is put as a
        :class:`~desim.network.messages.Delivery`, so a protocol process waits with
        ``delivery = yield flooding.inbox(uav).get()``. The store is unbounded:
        whoever asks for it should drain it.
        """
        uav = int(uav)
        store = self._stores.get(uav)
        if store is None:
            store = self._stores[uav] = simpy.Store(self.env)
        return store

    def subscribe(self, uav: int | None, callback: Callable[[Delivery], None]) -> None:
        """Call ``callback(delivery)`` for each message UAV ``uav`` accepts.

        Called synchronously at the reception time, after the relay decision.
        ``uav=None`` subscribes to the accepted messages of every UAV.
        """
        if uav is None:
            self._any.append(callback)
        else:
            self._callbacks.setdefault(int(uav), []).append(callback)

    def broadcast(self, uav: int, message: Message, *, hmax: int | None = None) -> int:
        """Flood ``message`` from UAV ``uav`` now.

        Parameters
        ----------
        uav : int
            Transmitting UAV id; must be ``message.origin``.
        message : desim.network.messages.Message
            ``message.go_ahead`` (s) must be finite and not in the past.
        hmax : int, optional
            Hop limit; default ``message.hmax``, else the network's. In global
            mode a flood always has one hop.

        Returns
        -------
        int
            The message id ``msg`` (unique, increasing from 1).
        """
        t = self.env.now
        uav = int(uav)
        if uav != message.origin:
            raise ValueError(f"UAV {uav} cannot broadcast a message of UAV {message.origin}")
        slot = self.fleet.slot(uav)
        go_ahead = float(message.go_ahead)
        if not math.isfinite(go_ahead) or deadline(go_ahead) < t:
            raise ValueError(f"go_ahead must be finite and >= now ({t} s), got {go_ahead}")
        h = int(hmax if hmax is not None else message.hmax if message.hmax is not None
                else self.hmax)
        if h < 1:
            raise ValueError(f"hmax must be >= 1, got {h}")
        if not self.channel.limited:
            h = 1
        msg = self._next_msg
        self._next_msg += 1
        self.n_messages += 1
        flood = Flood(msg, message, t, h)
        self.log.open(msg, flood.go_ahead).add(uav)
        if self.monitor is not None:
            self.monitor.open(flood)
        self.channel.transmit(slot, Copy(flood, uav, 1), arrival(t, t + 1 * self.hop_delay))
        return msg

    # -- relay decisions -----------------------------------------------------
    def _on_receive(self, rec: Reception) -> None:
        t = rec.t
        txs = rec.transmissions
        go_ahead = np.array([tx.copy.flood.go_ahead for tx in txs])[rec.tx]
        invariant = self.channel.stays_in_range(rec.sender_slots, rec.slots, t, go_ahead).tolist()
        tr, monitor, log = self.trace, self.monitor, self.log
        relays: list[int] = []
        relay_copies: list[Copy] = []
        arrivals: list[float] = []
        handed: list[Delivery] = []
        listening = bool(self._stores or self._callbacks or self._any)
        n_acc = 0
        last = -1
        drops = self.drops
        rows: list[tuple[Any, ...]] = []  # trace rows, appended in one go
        add = rows.append
        watch = monitor.watch if monitor is not None else None
        hop_delay = self.hop_delay
        t = float(t)
        for i, (k, slot, uid) in enumerate(
            zip(rec.tx.tolist(), rec.slots.tolist(), rec.ids.tolist(), strict=True)
        ):
            if k != last:  # the copies of one transmission share all but the receiver
                last = k
                copy = txs[k].copy
                flood = copy.flood
                msg, origin, mtype = int(flood.msg), int(flood.origin), flood.mtype
                hl, sender = int(copy.hops_left), int(copy.sender)
                handled = log.handlers(msg)
                expired = handled is None or t > flood.go_ahead
                hop = copy.hop + 1  # of a relay of this copy
                t_relay = arrival(t, flood.t0 + hop * hop_delay) if hl > 0 else t
            if expired:
                add((t, "drop", uid, sender, -1, msg, origin, mtype, hl, _LATE))
                drops["ttl"] += 1
                continue
            if uid in handled:
                add((t, "drop", uid, sender, -1, msg, origin, mtype, hl, _DUPLICATE))
                drops["duplicate"] += 1
                continue
            if not invariant[i]:
                add((t, "drop", uid, sender, -1, msg, origin, mtype, hl, _NOT_INVARIANT))
                drops["not_invariant"] += 1
                continue
            handled.add(uid)
            if watch is not None:
                watch(flood, sender, uid, t)
            if hl > 0:
                add((t, "relay", uid, sender, -1, msg, origin, mtype, hl - 1, "{}"))
                relays.append(slot)
                relay_copies.append(Copy(flood, uid, hop))
                arrivals.append(t_relay)
            else:
                add((t, "drop", uid, sender, -1, msg, origin, mtype, hl, _TTL))
                drops["ttl"] += 1
            n_acc += 1
            if listening:
                handed.append(Delivery(t, uid, sender, msg, hl, flood.message))
        if tr is not None:
            tr.extend(rows)
        self.n_accepted += n_acc
        self.n_relays += len(relays)
        if relays:
            self.channel.transmit_many(relays, relay_copies, arrivals)
        for d in handed:
            self._hand_over(d)

    def _hand_over(self, d: Delivery) -> None:
        store = self._stores.get(d.uav)
        if store is not None:
            store.put(d)
        for cb in self._callbacks.get(d.uav, ()):
            cb(d)
        for cb in self._any:
            cb(d)


__all__ = ["Copy", "Flood", "Flooding"]
