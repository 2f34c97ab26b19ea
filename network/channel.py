"""The broadcast channel: who hears a transmission, and when (Section 5.2.1).

A transmission at time ``t`` reaches every UAV linked to the transmitter at
``t`` (unit disk of radius ``comm_range`` on positions extrapolated from the
last fleet tick; every other UAV in global mode). Its copies arrive at a time
the caller fixes (``t0 + h * hop_delay`` for flooding) and are received only
if, at arrival,

1. the receiver is still flying and has not failed (else ``drop``, reason
   ``failed``; a UAV that left the fleet counts as ``out_of_range``),
2. the link still exists (else ``out_of_range``, with ``data.distance``),
3. the loss draw keeps it (else ``lost``).

All transmissions due at the same instant are delivered by one SimPy event,
in the order they were made, each to its receivers in ascending fleet-slot
order, so runs are reproducible; the checks are vectorised over the whole
batch. Neighbours come from a :class:`~desim.network.neighbours.NeighbourIndex`
(KD-tree Verlet list), never from all-pairs loops.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import simpy

from desim.network.adjacency import StaticLinks
from desim.network.faults import Faults
from desim.network.links import link_key, stays_in_range, within
from desim.network.neighbours import NeighbourIndex
from desim.network.offsets import stays
from desim.network.timing import exact_delay
from desim.trace import BLOCK_ROWS, encode, one_or_each
from desim.vectors import sq_norms

MODES = ("limited", "global")

_OK, _FAILED, _OUT, _LOST = 0, 1, 2, 3
_REASON = {_FAILED: "failed", _OUT: "out_of_range", _LOST: "lost"}
_REASON_JSON = {code: encode({"reason": why}) for code, why in _REASON.items()}


class Wave:
    """Broadcasts made at one instant whose copies arrive together: one hop of a flood.

    Attributes
    ----------
    copies : list
        Per transmission, the copy on the air.
    sender_slots : ndarray of int64
        Per transmission, the transmitter's fleet slot.
    senders : list of int
        Per transmission, the transmitter's id.
    counts : ndarray of int64
        Per transmission, how many receivers it has (at least one).
    slots, ids : ndarray of int64
        The receivers' slots and ids, grouped by transmission, ascending slot
        order within a group.
    t_sent : float, s
    """

    __slots__ = ("copies", "counts", "ids", "sender_slots", "senders", "slots", "t_sent")

    def __init__(self, copies: list[Any], sender_slots: np.ndarray, senders: list[int],
                 counts: np.ndarray, slots: np.ndarray, ids: np.ndarray, t_sent: float) -> None:
        self.copies = copies
        self.sender_slots = sender_slots
        self.senders = senders
        self.counts = counts
        self.slots = slots
        self.ids = ids
        self.t_sent = t_sent


class Reception:
    """The copies of one delivery batch that reached their receivers.

    Attributes
    ----------
    t : float, s
    copies : list
        Per transmission of the batch (in the order they were made), its copy.
    senders : list of int
        Per transmission, the transmitter's id.
    tx : ndarray of int64
        Per delivered copy, index into ``copies`` (non-decreasing).
    slots, ids : ndarray of int64
        Receivers.
    sender_slots : ndarray of int64
        Per delivered copy, the transmitter's slot.
    """

    __slots__ = ("copies", "ids", "sender_slots", "senders", "slots", "t", "tx")

    def __init__(self, t: float, copies: list[Any], senders: list[int], tx: np.ndarray,
                 slots: np.ndarray, ids: np.ndarray, sender_slots: np.ndarray) -> None:
        self.t = t
        self.copies = copies
        self.senders = senders
        self.tx = tx
        self.slots = slots
        self.ids = ids
        self.sender_slots = sender_slots


class Channel:
    """Range-limited (or global) broadcast medium over a fleet.

    Parameters
    ----------
    env : simpy.Environment
    fleet : desim.fleet.Fleet
    comm_range : float, m
        Link range ``R_comm`` (ignored in global mode).
    mode : {"limited", "global"}
    faults : desim.network.faults.Faults
    trace : desim.trace.Trace, optional
    on_receive : callable, optional
        ``on_receive(reception)`` with a :class:`Reception`, once per delivery
        batch that reached anyone; set by :class:`~desim.network.flooding.Flooding`.
    link : desim.network.pathloss.UnitDisk or LogDistance, optional
        Link model (default: unit disk of ``comm_range``). With another model,
        ``comm_range`` is ignored: the model's :attr:`range` is the range of the
        invariance prediction, its :attr:`reach` that of the neighbour queries,
        and a copy is received when the model decodes it.
    static : bool
        The fleet does not move: the links of ``comm_range`` are computed once
        (:mod:`desim.network.adjacency`) for the one-sender queries, with the
        same answers.
    """

    def __init__(
        self,
        env: simpy.Environment,
        fleet: Any,
        *,
        comm_range: float,
        mode: str = "limited",
        faults: Faults,
        trace: Any = None,
        on_receive: Callable[[Reception], None] | None = None,
        link: Any = None,
        static: bool = False,
    ) -> None:
        if link is not None and mode == "limited":
            comm_range = link.range
        if mode not in MODES:
            raise ValueError(f"network mode must be one of {MODES}, got {mode!r}")
        comm_range = float(comm_range)
        if mode == "limited" and not comm_range > 0:
            raise ValueError(f"comm_range must be > 0 m, got {comm_range}")
        self.env = env
        self.fleet = fleet
        self.comm_range = comm_range
        self.mode = mode
        self.limited = mode == "limited"
        self.faults = faults
        self.trace = trace
        self.on_receive = on_receive
        #: Link model, or None for the unit disk of ``comm_range``.
        self.link = link if link is not None and link.name != "unit_disk" else None
        reach = self.link.reach if self.link is not None else comm_range
        self.index = NeighbourIndex(fleet, reach) if self.limited else None
        #: The links of a fleet at rest, computed once (``static``), else None.
        self.static = StaticLinks(fleet, comm_range) if static and self.limited else None
        self._due: dict[float, list[Wave]] = {}
        #: Counters: transmissions, transmissions by a message's origin, copies
        #: delivered, copies dropped, and drops by reason (kept with or without a trace).
        self.n_sent = 0
        self.n_origin_sent = 0
        self.n_received = 0
        self.n_dropped = 0
        self.drops: Counter[str] = Counter()

    # -- geometry ----------------------------------------------------------
    def neighbours_many(self, slots: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Linked slots of each of ``slots`` at time ``t`` (s).

        Returns
        -------
        nbrs, bounds : ndarray of int64
            The neighbours of ``slots[k]`` are ``nbrs[bounds[k]:bounds[k + 1]]``,
            ascending, without ``slots[k]``.
        """
        slots = np.asarray(slots, dtype=np.int64)
        if self.limited:
            return self.index.query(slots, t)
        live = self.fleet.live()
        parts = [live[live != s] if self.fleet.alive[s] else live[:0] for s in slots.tolist()]
        counts = [len(p) for p in parts]
        nbrs = np.concatenate(parts) if parts else np.empty(0, dtype=np.int64)
        return nbrs, np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)

    def neighbours(self, slot: int, t: float) -> np.ndarray:
        """Slots linked to ``slot`` at time ``t`` (s), ascending, without ``slot``."""
        nbrs, _bounds = self.neighbours_many(np.array([slot]), t)
        return nbrs

    def in_range(self, slot: int, slots: np.ndarray, t: float) -> np.ndarray:
        """Whether each of ``slots`` is linked to ``slot`` at time ``t`` (bool array)."""
        if not self.limited:
            return np.ones(len(slots), dtype=bool)
        d = self.fleet.positions_at(t, slots) - self.fleet.positions_at(t, slot)
        return within(sq_norms(d), self.comm_range)

    def stays_in_range(
        self, a: np.ndarray | int, b: np.ndarray, t: float, until: np.ndarray | float
    ) -> np.ndarray:
        """Predict by straight-line motion whether links ``a``--``b`` stay up over ``[t, until]``.

        The invariant sub-network test of Section 5.2.2; exact for constant
        velocities because the squared distance is convex in time
        (:func:`desim.network.links.stays_in_range`). Always true in global mode.

        Parameters
        ----------
        a : int or ndarray of int
            Slot(s) of one end (broadcast against ``b``).
        b : ndarray of int
            Slots of the other ends.
        t : float, s
            Now.
        until : float or ndarray, s
            End(s) of the interval (the go-ahead time).

        Returns
        -------
        ndarray of bool
        """
        st = self.static
        if (st is not None and isinstance(a, int) and isinstance(until, float)
                and isinstance(b, np.ndarray) and st.current()):
            return st.linked(a, b)  # at rest: the offsets stay what they are, so the link
        b = np.asarray(b, dtype=np.int64)
        if not self.limited:
            return np.ones(len(b), dtype=bool)
        f = self.fleet
        one = isinstance(until, float)  # one look-ahead for all
        duration = (max(until - t, 0.0) if one
                    else np.maximum(np.asarray(until, dtype=np.float64) - t, 0.0))
        if one and isinstance(a, int):  # one sender: one compiled call, the same values
            return stays(f, t, a, b, duration, self.comm_range)
        dp = (f.offsets_at(t, a, b) if isinstance(a, int)  # one sender: one lookup
              else f.positions_at(t, b) - f.positions_at(t, a))
        dv = f.vel[b] - f.vel[a]
        return stays_in_range(dp, dv, self.comm_range, duration)

    # -- transmission ------------------------------------------------------
    def transmit(self, slot: int, copy: Any, t_arrival: float) -> None:
        """Broadcast ``copy`` from ``slot`` now; its copies arrive at ``t_arrival`` (s).

        See :meth:`transmit_many`.
        """
        self.transmit_many([slot], [copy], [t_arrival])

    def transmit_many(
        self, slots: Sequence[int], copies: Sequence[Any], t_arrivals: Sequence[float]
    ) -> None:
        """Broadcast ``copies[k]`` from ``slots[k]`` now, arriving at ``t_arrivals[k]`` (s).

        Each copy needs the attributes ``msg``, ``origin``, ``mtype`` and
        ``hops_left`` (for the trace). A failed transmitter sends nothing
        (``drop``, reason ``failed``); the others are traced as ``send``.
        """
        t = self.env.now
        at = np.asarray(slots, dtype=np.int64)
        keep, uids = self._log_sends(at, copies, t)
        if not keep:
            return
        self.n_sent += len(keep)
        senders = at if len(keep) == len(at) else at[keep]
        self._launch(keep, senders, uids, copies, t_arrivals, t)

    def _log_sends(self, at: np.ndarray, copies: Sequence[Any], t: float
                   ) -> tuple[list[int], list[int]]:
        """Trace ``send`` (or ``drop``, ``failed``) per transmission; the indices that go out."""
        f, tr = self.fleet, self.trace
        uids = f.ids[at].tolist()
        if not uids:
            return [], uids
        if len(uids) >= BLOCK_ROWS and not f.failed[at].any():  # all sent: one block of rows
            origin = [int(c.origin) for c in copies]
            self.n_origin_sent += sum(u == o for u, o in zip(uids, origin, strict=True))
            if tr is not None:
                tr.block(len(uids), float(t), "send", uids, -1, -1, [int(c.msg) for c in copies],
                         origin, one_or_each([c.mtype for c in copies]),
                         [int(c.hops_left) for c in copies], "{}")
            return list(range(len(uids))), uids
        failed = f.failed[at].tolist()  # a few, or some failed: a row each
        keep = []
        rows: list[tuple[Any, ...]] = []  # trace rows, appended in one go
        add = rows.append
        tf = float(t)
        for k, (uid, c) in enumerate(zip(uids, copies, strict=True)):
            if failed[k]:
                self.n_dropped += 1
                self.drops["failed"] += 1
                add((tf, "drop", uid, -1, -1, int(c.msg), int(c.origin), c.mtype,
                     int(c.hops_left), _REASON_JSON[_FAILED]))
                continue
            keep.append(k)
            if uid == c.origin:
                self.n_origin_sent += 1
            add((tf, "send", uid, -1, -1, int(c.msg), int(c.origin), c.mtype, int(c.hops_left),
                 "{}"))
        if tr is not None:
            tr.extend(rows)
        return keep, uids

    def _launch(self, keep: list[int], senders: np.ndarray, uids: list[int],
                copies: Sequence[Any], t_arrivals: Sequence[float], t: float) -> None:
        """Queue the copies of the transmissions ``keep`` for their arrival times."""
        f = self.fleet
        nbrs, bounds = self.neighbours_many(senders, t)
        counts = np.diff(bounds)
        heard = counts > 0
        if not heard.all():  # a transmitter nobody hears sends nothing on
            keep = [k for k, h in zip(keep, heard.tolist(), strict=True) if h]
            senders, counts = senders[heard], counts[heard]
            if not keep:
                return
        nbr_ids = f.ids[nbrs]
        arrive = [t_arrivals[k] for k in keep]
        ta = arrive[0]
        if arrive.count(ta) == len(arrive):  # one arrival time (the usual hop wave)
            self._wave(ta, [copies[k] for k in keep], senders, [uids[k] for k in keep],
                       counts, nbrs, nbr_ids, t)
            return
        # several arrival times: one wave each, in the order of their first transmission
        order: dict[float, list[int]] = {}
        for j, a in enumerate(arrive):
            order.setdefault(a, []).append(j)
        owner = np.repeat(np.arange(len(keep)), counts)
        group = np.empty(len(keep), dtype=np.int64)
        for g, js in enumerate(order.values()):
            group[js] = g
        of_copy = group[owner]
        for g, (a, js) in enumerate(order.items()):
            mine = of_copy == g
            self._wave(a, [copies[keep[j]] for j in js], senders[js],
                       [uids[keep[j]] for j in js], counts[js], nbrs[mine], nbr_ids[mine], t)

    def _wave(self, ta: float, copies: list[Any], senders: np.ndarray, sender_ids: list[int],
              counts: np.ndarray, nbrs: np.ndarray, nbr_ids: np.ndarray, t: float) -> None:
        """Queue a wave of transmissions arriving at ``ta`` (one SimPy event per instant)."""
        batch = self._due.get(ta)
        if batch is None:
            batch = self._due[ta] = []
            self.env.timeout(exact_delay(t, ta), ta).callbacks.append(self._deliver)
        batch.append(Wave(copies, senders, sender_ids, counts, nbrs, nbr_ids, t))

    def _deliver(self, event: simpy.Event) -> None:
        waves = self._due.pop(event.value)
        t = self.env.now
        f = self.fleet
        if len(waves) == 1:
            w = waves[0]
            copies, senders, counts = w.copies, w.senders, w.counts
            slots, ids, s_slot = w.slots, w.ids, w.sender_slots
        else:
            copies = [c for w in waves for c in w.copies]
            senders = [s for w in waves for s in w.senders]
            counts = np.concatenate([w.counts for w in waves])
            slots = np.concatenate([w.slots for w in waves])
            ids = np.concatenate([w.ids for w in waves])
            s_slot = np.concatenate([w.sender_slots for w in waves])
        ntx = len(copies)
        tx_of = np.repeat(np.arange(ntx), counts)
        s_id = np.array(senders, dtype=np.int64)
        s_ok = f.alive[s_slot] & (f.ids[s_slot] == s_id)
        sender_slots = s_slot[tx_of]
        present = f.alive[slots] & (f.ids[slots] == ids) & s_ok[tx_of]
        failed = present & f.failed[slots]
        status = np.full(len(slots), _OUT, dtype=np.int8)
        status[failed] = _FAILED
        cand = present & ~failed
        d2 = None
        if self.limited:
            d = f.positions_at(t, slots) - f.positions_at(t, sender_slots)
            d2 = sq_norms(d)
            if self.link is None:
                cand &= within(d2, self.comm_range)
            else:
                cand &= self.link.decodable(d2, link_key(ids, f.ids[sender_slots]))
        status[cand] = _OK
        if self.faults.loss > 0.0:
            idx = np.flatnonzero(cand)
            status[idx[self.faults.lost(len(idx))]] = _LOST
        ok = status == _OK
        n_ok = int(np.count_nonzero(ok))
        self.n_received += n_ok
        self.n_dropped += len(slots) - n_ok
        if n_ok < len(slots):
            codes, n_code = np.unique(status[~ok], return_counts=True)
            for code, count in zip(codes.tolist(), n_code.tolist(), strict=True):
                self.drops[_REASON[code]] += count
        if self.trace is not None:
            self._trace_arrivals(t, copies, senders, tx_of, ids, status, present, d2, n_ok)
        if n_ok and self.on_receive is not None:
            every = n_ok == len(slots)
            self.on_receive(Reception(t, copies, senders, tx_of if every else tx_of[ok],
                                      slots if every else slots[ok],
                                      ids if every else ids[ok],
                                      sender_slots if every else sender_slots[ok]))

    def _trace_arrivals(self, t: float, copies: list[Any], senders: list[int], tx_of: np.ndarray,
                        ids: np.ndarray, status: np.ndarray, present: np.ndarray,
                        d2: np.ndarray | None, n_ok: int) -> None:
        n = len(ids)
        hl = np.array([int(c.hops_left) for c in copies], dtype=np.int64)
        msg = np.array([int(c.msg) for c in copies], dtype=np.int64)
        origin = np.array([int(c.origin) for c in copies], dtype=np.int64)
        mtype = one_or_each([c.mtype for c in copies], tx_of.tolist())
        if n_ok == n:  # no copy dropped: recv rows only
            kinds: Any = "recv"
            datas: Any = "{}"
        else:
            codes = status.tolist()
            kinds = ["recv" if c == _OK else "drop" for c in codes]
            datas = ["{}" if c == _OK else _REASON_JSON[c] for c in codes]
            if d2 is not None:  # out of range while flying: with the distance
                for i in np.flatnonzero((status == _OUT) & present).tolist():
                    datas[i] = encode({"reason": _REASON[_OUT],
                                       "distance": float(np.sqrt(d2[i]))})
        self.trace.block(n, float(t), kinds, ids, np.array(senders, dtype=np.int64)[tx_of], -1,
                         msg[tx_of], origin[tx_of], mtype, hl[tx_of], datas)

__all__ = ["MODES", "Channel", "Reception", "Wave"]
