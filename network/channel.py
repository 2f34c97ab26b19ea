"""The broadcast channel: who hears a transmission, and when (Section 5.2.1).

A transmission at time ``t`` reaches every UAV linked to the transmitter at
``t`` (unit disk of radius ``comm_range`` on positions extrapolated from the
last fleet tick; every other UAV in global mode). Each copy arrives at a time
the caller fixes (``t + hop_delay`` for flooding) as one SimPy event per
transmission, and is received only if, at arrival,

1. the receiver is still flying and has not failed (else ``drop``, reason
   ``failed``; a UAV that left the fleet counts as ``out_of_range``),
2. the link still exists (else ``out_of_range``),
3. the loss draw keeps it (else ``lost``).

Receivers are handled in ascending fleet-slot order, so runs are
reproducible. Neighbours are found with a KD-tree built on the positions of
the last tick and queried with a radius widened by the largest relative
displacement since then, then filtered with the exact link predicate; the
tree is rebuilt only when the fleet state changes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import simpy
from scipy.spatial import cKDTree

from network.faults import Faults
from network.links import stays_in_range, within
from network.timing import exact_delay

MODES = ("limited", "global")

_OK, _FAILED, _OUT, _LOST = 0, 1, 2, 3
_REASON = {_FAILED: "failed", _OUT: "out_of_range", _LOST: "lost"}


class Transmission:
    """One broadcast on the air: the copy, its transmitter and its receivers."""

    __slots__ = ("copy", "ids", "sender", "sender_slot", "slots", "t_sent")

    def __init__(
        self, copy: Any, sender_slot: int, sender: int, slots: np.ndarray, ids: np.ndarray,
        t_sent: float,
    ) -> None:
        self.copy = copy
        self.sender_slot = sender_slot
        self.sender = sender
        self.slots = slots
        self.ids = ids
        self.t_sent = t_sent


class _Index:
    """KD-tree over the live UAVs for one fleet state."""

    __slots__ = ("alive", "live", "pos", "ref", "t_ref", "t_tick", "tree", "vel", "vrel")

    def matches(self, fleet: Any) -> bool:
        return (
            self.t_tick == fleet.t_tick
            and self.alive.shape == fleet.alive.shape
            and np.array_equal(self.alive, fleet.alive)
            and np.array_equal(self.pos, fleet.pos)
            and np.array_equal(self.vel, fleet.vel)
        )


class Channel:
    """Range-limited (or global) broadcast medium over a fleet.

    Parameters
    ----------
    env : simpy.Environment
    fleet : agents.fleet.Fleet
    comm_range : float, m
        Link range ``R_comm`` (ignored in global mode).
    mode : {"limited", "global"}
    faults : network.faults.Faults
    trace : desim.trace.Trace, optional
    on_receive : callable, optional
        ``on_receive(t, copy, sender_slot, slots, ids)`` with the slots and ids
        of the UAVs that received ``copy`` (ascending slots), once per
        transmission; set by :class:`~network.flooding.Flooding`.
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
        on_receive: Callable[..., None] | None = None,
    ) -> None:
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
        self._index: _Index | None = None
        #: Counters: transmissions, copies delivered, copies dropped.
        self.n_sent = 0
        self.n_received = 0
        self.n_dropped = 0

    # -- geometry ----------------------------------------------------------
    def _tree(self, t: float) -> _Index:
        f = self.fleet
        ix = self._index
        if ix is None or not ix.matches(f):
            ix = _Index()
            ix.t_tick = f.t_tick
            ix.alive = f.alive.copy()
            ix.pos = f.pos.copy()
            ix.vel = f.vel.copy()
            ix.live = f.live()
            speed = np.linalg.norm(f.vel[ix.live], axis=1) if len(ix.live) else np.zeros(1)
            ix.vrel = 2.0 * float(speed.max(initial=0.0))
            ix.t_ref = None
            self._index = ix
        if ix.t_ref is None or ix.vrel * abs(t - ix.t_ref) > self.comm_range:
            ix.t_ref = t
            ix.ref = self.fleet.positions_at(t, ix.live)
            ix.tree = cKDTree(ix.ref) if len(ix.live) else None
        return ix

    def neighbours(self, slot: int, t: float) -> np.ndarray:
        """Slots linked to ``slot`` at time ``t`` (ascending, without ``slot``).

        Parameters
        ----------
        slot : int
        t : float, s

        Returns
        -------
        ndarray of int64
        """
        f = self.fleet
        if not self.limited:
            live = f.live()
            return live[live != slot]
        ix = self._tree(t)
        i = int(np.searchsorted(ix.live, slot))
        if i >= len(ix.live) or ix.live[i] != slot:
            return np.empty(0, dtype=np.int64)
        r = (self.comm_range + ix.vrel * abs(t - ix.t_ref)) * (1 + 1e-9) + 1e-9
        cand = ix.live[ix.tree.query_ball_point(ix.ref[i], r, return_sorted=True)]
        cand = cand[cand != slot]
        d = f.positions_at(t, cand) - f.positions_at(t, slot)
        return cand[within(np.einsum("ij,ij->i", d, d), self.comm_range)]

    def in_range(self, slot: int, slots: np.ndarray, t: float) -> np.ndarray:
        """Whether each of ``slots`` is linked to ``slot`` at time ``t`` (bool array)."""
        if not self.limited:
            return np.ones(len(slots), dtype=bool)
        d = self.fleet.positions_at(t, slots) - self.fleet.positions_at(t, slot)
        return within(np.einsum("ij,ij->i", d, d), self.comm_range)

    def stays_in_range(self, slot: int, slots: np.ndarray, t: float, until: float) -> np.ndarray:
        """Predict by straight-line motion the links ``slot``--``slots`` up over ``[t, until]``.

        The invariant sub-network test of Section 5.2.2; exact for constant
        velocities because the squared distance is convex in time
        (:func:`network.links.stays_in_range`). Always true in global mode.

        Parameters
        ----------
        slot : int
        slots : ndarray of int
        t : float, s
            Now.
        until : float, s
            End of the interval (the go-ahead time).

        Returns
        -------
        ndarray of bool
        """
        if not self.limited:
            return np.ones(len(slots), dtype=bool)
        f = self.fleet
        dp = f.positions_at(t, slots) - f.positions_at(t, slot)
        dv = f.vel[slots] - f.vel[slot]
        return stays_in_range(dp, dv, self.comm_range, until - t)

    # -- transmission ------------------------------------------------------
    def transmit(self, slot: int, copy: Any, t_arrival: float) -> int:
        """Broadcast ``copy`` from ``slot`` now; it arrives at ``t_arrival`` (s).

        ``copy`` needs the attributes ``msg``, ``origin``, ``mtype`` and
        ``hops_left`` (for the trace). A failed transmitter sends nothing
        (``drop``, reason ``failed``).

        Returns
        -------
        int
            Number of UAVs in range at transmission time.
        """
        env, f, tr = self.env, self.fleet, self.trace
        t = env.now
        sender = int(f.ids[slot])
        if f.failed[slot]:
            self.n_dropped += 1
            if tr is not None:
                tr.event(t, "drop", uav=sender, msg=copy.msg, origin=copy.origin,
                         mtype=copy.mtype, hops_left=copy.hops_left, data={"reason": "failed"})
            return 0
        slots = self.neighbours(slot, t)
        self.n_sent += 1
        if tr is not None:
            tr.event(t, "send", uav=sender, msg=copy.msg, origin=copy.origin, mtype=copy.mtype,
                     hops_left=copy.hops_left)
        if len(slots):
            tx = Transmission(copy, slot, sender, slots, f.ids[slots], t)
            env.timeout(exact_delay(t, t_arrival), tx).callbacks.append(self._deliver)
        return len(slots)

    def _deliver(self, event: simpy.Event) -> None:
        tx: Transmission = event.value
        t = self.env.now
        f = self.fleet
        slots, s = tx.slots, tx.sender_slot
        present = f.alive[slots] & (f.ids[slots] == tx.ids)
        if not (f.alive[s] and f.ids[s] == tx.sender):
            present[:] = False
        failed = present & f.failed[slots]
        status = np.full(len(slots), _OUT, dtype=np.int8)
        status[failed] = _FAILED
        cand = present & ~failed
        d2 = None
        if self.limited:
            d = f.positions_at(t, slots) - f.positions_at(t, s)
            d2 = np.einsum("ij,ij->i", d, d)
            cand &= within(d2, self.comm_range)
        status[cand] = _OK
        if self.faults.loss > 0.0:
            idx = np.flatnonzero(cand)
            status[idx[self.faults.lost(len(idx))]] = _LOST
        ok = status == _OK
        n_ok = int(np.count_nonzero(ok))
        self.n_received += n_ok
        self.n_dropped += len(slots) - n_ok
        tr = self.trace
        if tr is not None:
            c = tx.copy
            ev, sid, hl = tr.event, tx.sender, c.hops_left
            msg, origin, mtype = c.msg, c.origin, c.mtype
            for k, (uid, code) in enumerate(zip(tx.ids.tolist(), status.tolist(), strict=True)):
                if code == _OK:
                    ev(t, "recv", uav=uid, other=sid, msg=msg, origin=origin, mtype=mtype,
                       hops_left=hl)
                else:
                    data: dict[str, Any] = {"reason": _REASON[code]}
                    if code == _OUT and d2 is not None and present[k]:
                        data["distance"] = float(np.sqrt(d2[k]))
                    ev(t, "drop", uav=uid, other=sid, msg=msg, origin=origin, mtype=mtype,
                       hops_left=hl, data=data)
        if n_ok and self.on_receive is not None:
            self.on_receive(t, tx.copy, s, slots[ok], tx.ids[ok])


__all__ = ["MODES", "Channel", "Transmission"]
