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
   at once with ``hops_left - 1`` if ``hops_left > 0``, else drops it (``ttl``);
   under the probabilistic scheme (``relay_p < 1``) a copy that would be
   re-broadcast is so only with probability ``relay_p``, else it is dropped
   (``suppressed``) after being accepted.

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
from desim.trace import BLOCK_ROWS, encode, one_or_each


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

# What became of a received copy: relayed, or dropped as stale, duplicate, not
# invariant, or accepted with no hop left. Per code: its trace kind, its data
# text and the drop counter it adds to.
_RELAY, _STALE, _DUP, _NOT_INV, _TTL_END, _SUPPRESSED = range(6)
_ACCEPT = _RELAY  # accepted, relayed unless no hop is left (then _TTL_END)
_N_CODES = 6
_KIND = ("relay", "drop", "drop", "drop", "drop", "drop")
_DATA = ("{}", _LATE, _DUPLICATE, _NOT_INVARIANT, _TTL,
         encode({"reason": "suppressed", "scheme": "probabilistic"}))
_KINDS, _DATAS = np.array(_KIND, dtype=object), np.array(_DATA, dtype=object)
_REASON_OF = {_STALE: "ttl", _DUP: "duplicate", _NOT_INV: "not_invariant", _TTL_END: "ttl",
              _SUPPRESSED: "suppressed"}
_DROP_CODES = (_STALE, _DUP, _NOT_INV, _TTL_END, _SUPPRESSED)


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
    relay_p : float
        Probability that an accepted copy with hops left is re-broadcast (the
        probabilistic scheme of Ni, Tseng, Chen and Sheu, MobiCom 1999, Section
        3.1); 1 is plain flooding. A copy not chosen is ``drop``, ``suppressed``.
    seed : None, int or numpy.random.Generator
        The draws of ``relay_p`` (used only when it is below 1).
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
        relay_p: float = 1.0,
        seed: Any = None,
    ) -> None:
        hmax = int(hmax)
        hop_delay = float(hop_delay)
        if hmax < 1:
            raise ValueError(f"hmax must be >= 1, got {hmax}")
        if not (math.isfinite(hop_delay) and hop_delay >= 0):
            raise ValueError(f"hop_delay must be finite and >= 0 s, got {hop_delay}")
        relay_p = float(relay_p)
        if not 0.0 < relay_p <= 1.0:
            raise ValueError(f"relay probability must be in (0, 1], got {relay_p}")
        self.relay_p = relay_p
        self.rng = None
        if relay_p < 1.0:
            from desim.network.faults import as_generator

            self.rng = as_generator(seed)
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
        """Decide, for every copy of one delivery batch, drop or accept (module notes).

        The rules are applied copy by copy in delivery order; they are evaluated
        here for the whole batch at once. A copy is *open* when its message is
        not stale and its receiver had not handled the message before the batch.
        Among the open copies of one (message, receiver), in order, the first
        whose link is predicted invariant until the go-ahead time is accepted;
        those before it are ``not_invariant`` and those after it ``duplicate``
        (the receiver has handled the message by then). Only the accepted
        copies -- one per receiver and message -- take a step each in Python.
        """
        if len(rec.copies) == 1:
            self._on_receive_one(rec)
        else:
            self._on_receive_many(rec)

    def _on_receive_many(self, rec: Reception) -> None:
        """:meth:`_on_receive` of any batch, with array code over its copies."""
        t = float(rec.t)
        copies = rec.copies
        floods = [c.flood for c in copies]
        tx = rec.tx
        n = len(tx)
        go_ahead_tx = np.array([fl.go_ahead for fl in floods])
        invariant = self.channel.stays_in_range(rec.sender_slots, rec.slots, t, go_ahead_tx[tx])
        log = self.log
        handled_tx = [log.handlers(fl.msg) for fl in floods]
        txl = tx.tolist()
        uids = rec.ids.tolist()
        # per copy: stale, or handled by its receiver before this batch
        stale_tx = np.array([h is None for h in handled_tx]) | (t > go_ahead_tx)
        stale = stale_tx[tx]
        before = np.array([h is not None and u in h
                           for u, h in zip(uids, [handled_tx[k] for k in txl], strict=True)],
                          dtype=bool)
        code = np.full(n, _DUP, dtype=np.int8)
        code[stale] = _STALE
        open_ = np.flatnonzero(~stale & ~before)
        if len(open_):
            msg_tx = np.array([fl.msg for fl in floods], dtype=np.int64)
            m, u = msg_tx[tx[open_]], rec.ids[open_]
            order = np.lexsort((open_, u, m))  # by message, receiver, then delivery order
            o, inv = open_[order], invariant[open_[order]]
            start = np.ones(len(o), dtype=bool)
            start[1:] = (m[order][1:] != m[order][:-1]) | (u[order][1:] != u[order][:-1])
            seen = np.cumsum(inv)  # invariant copies so far, counted within each group
            first = np.flatnonzero(start)
            seen -= np.repeat(seen[first] - inv[first], np.diff(np.append(first, len(o))))
            code[o[inv & (seen == 1)]] = _ACCEPT
            code[o[~inv & (seen == 0)]] = _NOT_INV
        hl_tx = [int(c.hops_left) for c in copies]
        accepted = np.flatnonzero(code == _ACCEPT)
        if len(accepted):
            relaying = np.array(hl_tx, dtype=np.int64)[tx[accepted]] > 0
            code[accepted[~relaying]] = _TTL_END
            if self.rng is not None and relaying.any():
                chosen = np.flatnonzero(relaying)
                drawn = self.rng.random(len(chosen)) < self.relay_p
                code[accepted[chosen[~drawn]]] = _SUPPRESSED
        suppressed = (set(np.flatnonzero(code == _SUPPRESSED).tolist())
                      if self.rng is not None else None)
        relays, relay_copies, arrivals, handed = self._accept(
            rec, t, floods, copies, hl_tx, accepted.tolist(), tx[accepted].tolist(), handled_tx,
            uids, suppressed)
        drops = self.drops
        present = np.bincount(code, minlength=_N_CODES)
        firsts = sorted((int(np.argmax(code == c)), c) for c in _DROP_CODES if present[c])
        for _i, c in firsts:  # counters in the order their first copy met them
            drops[_REASON_OF[c]] += int(present[c])
        if self.trace is not None:
            msg = np.array([int(fl.msg) for fl in floods], dtype=np.int64)
            origin = np.array([int(fl.origin) for fl in floods], dtype=np.int64)
            mtype = one_or_each([fl.mtype for fl in floods], txl)
            sender = np.array([int(c.sender) for c in copies], dtype=np.int64)
            relayed = (code == _RELAY).astype(np.int64)
            hl = np.array(hl_tx, dtype=np.int64)[tx] - relayed
            one = int(code[0]) if (code == code[0]).all() else -1
            self.trace.block(n, t, _KIND[one] if one >= 0 else _KINDS[code].tolist(), rec.ids,
                             sender[tx], -1, msg[tx], origin[tx], mtype, hl,
                             _DATA[one] if one >= 0 else _DATAS[code].tolist())
        self._send_on(len(accepted), relays, relay_copies, arrivals, handed)

    def _on_receive_one(self, rec: Reception) -> None:
        """:meth:`_on_receive` of a batch of one transmission (the contending channel's
        frames, a few receivers each): the same rules, decisions, counters and rows.

        Its receivers are distinct, so every open copy is its (message, receiver)
        group's only one: accepted when its link is predicted invariant, else
        ``not_invariant``. Written with Python scalars, as the batch is small.
        """
        t = float(rec.t)
        copy = rec.copies[0]
        flood = copy.flood
        uids = rec.ids.tolist()
        n = len(uids)
        handled = self.log.handlers(flood.msg)
        if handled is None or t > flood.go_ahead:
            codes = [_STALE] * n
        else:
            invariant = self.channel.stays_in_range(int(rec.sender_slots[0]), rec.slots, t,
                                                    flood.go_ahead).tolist()
            codes = [_DUP if u in handled else _ACCEPT if inv else _NOT_INV
                     for u, inv in zip(uids, invariant, strict=True)]
        hl = int(copy.hops_left)
        accepted = [i for i, c in enumerate(codes) if c == _ACCEPT]
        suppressed = None if self.rng is None else set()
        if accepted and hl <= 0:
            for i in accepted:
                codes[i] = _TTL_END
        elif accepted and self.rng is not None:
            drawn = (self.rng.random(len(accepted)) < self.relay_p).tolist()
            suppressed = {i for i, d in zip(accepted, drawn, strict=True) if not d}
            for i in suppressed:
                codes[i] = _SUPPRESSED
        relays, relay_copies, arrivals, handed = self._accept(
            rec, t, [flood], [copy], [hl], accepted, [0] * len(accepted), [handled], uids,
            suppressed)
        drops = self.drops
        for c in dict.fromkeys(codes):  # counters in the order their first copy met them
            if c != _RELAY:
                drops[_REASON_OF[c]] += codes.count(c)
        if self.trace is not None and n < BLOCK_ROWS:  # the rows block() would make of it
            sender, msg, origin, mtype = (int(copy.sender), int(flood.msg), int(flood.origin),
                                          flood.mtype)
            self.trace.extend([(t, _KIND[c], u, sender, -1, msg, origin, mtype,
                                hl - 1 if c == _RELAY else hl, _DATA[c])
                               for u, c in zip(uids, codes, strict=True)])
        elif self.trace is not None:
            one = codes[0] if codes.count(codes[0]) == n else -1
            self.trace.block(n, t, _KIND[one] if one >= 0 else [_KIND[c] for c in codes],
                             rec.ids, int(copy.sender), -1, int(flood.msg), int(flood.origin),
                             flood.mtype,
                             [hl - 1 if c == _RELAY else hl for c in codes] if _RELAY in codes
                             else hl,
                             _DATA[one] if one >= 0 else [_DATA[c] for c in codes])
        self._send_on(len(accepted), relays, relay_copies, arrivals, handed)

    def _send_on(self, n_accepted: int, relays: list[int], relay_copies: list[Copy],
                 arrivals: list[float], handed: list[Delivery]) -> None:
        """Count a batch's acceptances, send its relays and hand its deliveries over."""
        self.n_accepted += n_accepted
        self.n_relays += len(relays)
        if relays:
            self.channel.transmit_many(relays, relay_copies, arrivals)
        for d in handed:
            self._hand_over(d)

    def _accept(
        self, rec: Reception, t: float, floods: list[Flood], copies: list[Copy],
        hl_tx: list[int], accepted: list[int], tx: list[int], handled_tx: list[Any],
        uids: list[int], suppressed: set[int] | None = None,
    ) -> tuple[list[int], list[Copy], list[float], list[Delivery]]:
        """Log and watch the accepted copies (indices of the batch, in delivery order;
        ``tx``: the transmission of each).

        Returns the relays to send (slots, copies, arrival times, s) and the
        deliveries to hand over. Copies (indices of the batch) in ``suppressed``
        are accepted but not re-broadcast.
        """
        watching = self.monitor is not None
        w_floods: list[Flood] = []
        w_senders: list[int] = []
        w_receivers: list[int] = []
        listening = bool(self._stores or self._callbacks or self._any)
        hop_delay = self.hop_delay
        relays: list[int] = []
        relay_copies: list[Copy] = []
        arrivals: list[float] = []
        handed: list[Delivery] = []
        due: dict[tuple[int, int], float] = {}  # (msg, hop) -> arrival time of a relay
        slots = rec.slots
        for i, k in zip(accepted, tx, strict=True):
            uid = uids[i]
            copy, flood = copies[k], floods[k]
            sender, hl = int(copy.sender), hl_tx[k]
            handled_tx[k].add(uid)
            if watching:
                w_floods.append(flood)
                w_senders.append(sender)
                w_receivers.append(uid)
            if hl > 0 and (suppressed is None or i not in suppressed):
                hop = copy.hop + 1
                ta = due.get((flood.msg, hop))
                if ta is None:
                    ta = due[flood.msg, hop] = arrival(t, flood.t0 + hop * hop_delay)
                relays.append(int(slots[i]))
                relay_copies.append(Copy(flood, uid, hop))
                arrivals.append(ta)
            if listening:
                handed.append(Delivery(t, uid, sender, int(flood.msg), hl, flood.message))
        if watching:
            self.monitor.watch_many(w_floods, w_senders, w_receivers, t)
        return relays, relay_copies, arrivals, handed

    def _hand_over(self, d: Delivery) -> None:
        store = self._stores.get(d.uav)
        if store is not None:
            store.put(d)
        for cb in self._callbacks.get(d.uav, ()):
            cb(d)
        for cb in self._any:
            cb(d)


__all__ = ["Copy", "Flood", "Flooding"]
