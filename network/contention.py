"""A shared channel: frames with airtime, channel access, collisions and capture.

With ``network.mac = "csma"`` or ``"aloha"`` the radio replaces the fixed hop
delay of :class:`~desim.network.channel.Channel` by this channel. A
transmission (``send``) is queued as a *frame* at its sender; the access
strategy (:mod:`desim.network.mac`) decides when it goes on the air
(``transmit`` row); it occupies the channel for its airtime
``8 * frame_bytes / bitrate`` s; at its end every UAV within the link model's
reach is considered a receiver, in ascending fleet-slot order, and
receives the copy unless, in this order,

1. it is not flying or has failed (``drop``, ``failed``);
2. the link model does not decode it alone (``drop``, ``out_of_range``, with
   ``data.distance``);
3. it was itself transmitting during any part of the frame (``drop``,
   ``transmitting``: the radio is half duplex);
4. another frame overlapped it in time (``collision`` row, below);
5. the loss draw drops it (``drop``, ``lost``).

Overlap, rule 4: with the unit disk, a copy collides when an overlapping
frame's sender is within range of the receiver (both frames are lost there,
each at its own end). With log distance, with ``S`` the copy's power and ``I``
the summed power of every overlapping frame at the receiver (the same frozen
shadowing), ``SINR = S / (N0 + I)``: if any overlapping frame is audible on its
own there (its SNR clears ``snr_threshold_db``) the copy survives only if
``SINR >= capture_db`` (``capture`` row, then ``recv``); otherwise it survives
if ``SINR >= snr_threshold_db``. A copy that does not survive is a ``collision``.

A sender that fails (:mod:`desim.network.faults`) falls silent at that
instant: its frame on the air is cut (it leaves the air then, so it overlaps no
later frame and no carrier sense hears it; no copy of it is received; airtime
counts up to the cut), and it and every frame in its queue, backing off or
waiting for a slot, get one ``drop`` row each (reason ``failed``) at the
failure instant. A sender that leaves the fleet keeps its frame on the air
(received as ``out_of_range``); its queued frames are dropped (``failed``)
when their access would go on, or at once when another UAV takes its fleet
slot and sends, so that UAV's frames never wait behind, or go with, the
leaver's. Each access event is bound to its frame, and an event whose frame
is no longer at the head of its sender's queue does nothing.

Positions are those at the frame's end (UAVs move millimetres during an
airtime of milliseconds). The hop delay is whatever these events give:
backoff, queueing behind the node's earlier frames, airtime. The protocol's
``hop_delay`` still sets its deadlines (go-ahead times); a copy arriving after
its go-ahead time is stale (:mod:`desim.network.flooding`).

Every draw (backoff slots) comes from the generator given, the radio's MAC
stream derived from the run seed; events are taken in SimPy's order, so the
same seed gives a byte-identical trace. Frame times are whole nanoseconds.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
import simpy
from simpy.events import NORMAL, Event

from desim.network.channel import _REASON_JSON, Channel, Reception
from desim.network.faults import Faults, SeedLike, as_generator
from desim.network.links import link_key
from desim.network.mac import Aloha, Csma, frame_bytes
from desim.network.offsets import hits, receivers, sq_dists
from desim.network.pathloss import dbm_to_mw, mw_to_db
from desim.network.timing import exact_delay
from desim.trace import encode

_NS = 1_000_000_000
_OK, _FAILED, _OUT, _LOST, _HALF, _COLLIDED = 0, 1, 2, 3, 4, 5
_REASONS = {_FAILED: "failed", _OUT: "out_of_range", _LOST: "lost", _HALF: "transmitting"}
_HALF_JSON = encode({"reason": "transmitting"})
#: Per reception code (0-5): the kind of its row and, but for a collision, its text.
_CODE_KIND = ("recv", "drop", "drop", "drop", "drop", "collision")
_CODE_TEXT = ("{}", _REASON_JSON[_FAILED], _REASON_JSON[_OUT], _REASON_JSON[_LOST], _HALF_JSON)
#: 32-bit outputs of the MAC stream drawn at once for the backoffs (ContentionChannel._draw),
#: and the largest window they serve (NumPy draws below 2^32 from 32-bit outputs).
_BITS_BLOCK = 256
_BITS_CW_MAX = 1 << 32


def _ns(t: float) -> int:
    return round(t * _NS)


@functools.cache
def _overlaps_json(n: int) -> str:
    """A unit-disk collision row's data: ``encode({"overlaps": n})``, made once per ``n``."""
    return encode({"overlaps": n})


class Frame:
    """One copy on its way through the MAC: queued, then on the air ``[start, end)`` ns."""

    __slots__ = ("copy", "end", "heard", "nbytes", "overlaps", "queued", "slot", "start", "tail",
                 "uid")

    def __init__(self, copy: Any, slot: int, uid: int, nbytes: int, queued: float) -> None:
        self.copy = copy
        self.slot = slot
        self.uid = uid
        self.nbytes = nbytes
        #: When its sender queued it (the ``send`` row's time), s.
        self.queued = queued
        #: The copy's last columns of a trace row: ``msg, origin, mtype, hops_left``.
        self.tail = (int(copy.msg), int(copy.origin), copy.mtype, int(copy.hops_left))
        self.start = -1
        self.end = -1
        #: Copies of this message its sender decoded before the frame went on the air.
        self.heard = 1
        #: Frames on the air during part of this one.
        self.overlaps: list[Frame] = []


class _Access(Event):
    """One step of a frame's access (``step(frame)``: carrier sense, going on the air,
    the end of its airtime), due ``delay`` s from now. Scheduled as a
    :class:`simpy.Timeout` of that delay is (ordinary priority, at once), so events
    are taken in the same order; it runs only if its frame still heads its
    sender's queue then (module notes)."""

    def __init__(self, channel: ContentionChannel, delay: float, step: Any, fr: Frame) -> None:
        self.env = env = channel.env
        self.callbacks = [channel._fire]
        self._value = fr
        self._ok = True
        self.step = step
        env.schedule(self, NORMAL, delay)


class ContentionChannel(Channel):
    """Broadcast channel with airtime, channel access and collisions (module notes).

    Parameters
    ----------
    env, fleet, comm_range, mode, faults, trace, link, static
        As for :class:`~desim.network.channel.Channel`; with ``static``, a frame's
        receivers over the unit disk and carrier sense by range come from the links
        computed once, without a compiled call.
    access : desim.network.mac.Csma or desim.network.mac.Aloha
    bitrate : float, bit/s
    capture_db : float, dB
        SINR at which a copy survives an audible overlapping frame (log distance only).
    seed : None, int or numpy.random.Generator
        The MAC's random stream (backoff draws).
    cs_threshold_dbm : float, dBm, optional
        Carrier sense by energy (CSMA with a power-based link model): the channel
        is busy when the summed power of the frames on the air, each over its
        link's frozen shadowing, reaches it at the sensing node. ``None``: busy
        when a frame's sender is within the link's range (``R50``).
    counter : int, optional
        The counter-based scheme (Ni, Tseng, Chen and Sheu, MobiCom 1999, Section
        3.2): a relay's frame is cancelled when, by the time its backoff ends and it
        would go on the air, its sender has decoded ``counter`` copies of the
        message (the one it accepted included): ``drop``, ``suppressed``. The
        backoff is the random assessment delay. ``None``: every relay is sent.
    """

    def __init__(self, env: simpy.Environment, fleet: Any, *, comm_range: float,
                 mode: str = "limited", faults: Faults, access: Csma | Aloha,
                 bitrate: float, capture_db: float = 10.0, seed: SeedLike = None,
                 trace: Any = None, link: Any = None, counter: int | None = None,
                 cs_threshold_dbm: float | None = None, static: bool = False) -> None:
        super().__init__(env, fleet, comm_range=comm_range, mode=mode, faults=faults,
                         trace=trace, link=link, static=static)
        if not (np.isfinite(bitrate) and bitrate > 0):
            raise ValueError(f"bitrate must be > 0 bit/s, got {bitrate}")
        self.access = access
        self._csma = isinstance(access, Csma)
        if counter is not None and int(counter) < 2:
            raise ValueError(f"counter threshold must be >= 2 copies, got {counter}")
        self.counter = None if counter is None else int(counter)
        if cs_threshold_dbm is not None and (self.link is None or not self.limited):
            raise ValueError("a carrier-sense threshold needs a power-based link model")
        self._cs_mw = None if cs_threshold_dbm is None else float(dbm_to_mw(cs_threshold_dbm))
        self._pending: dict[tuple[int, int], Frame] = {}  # (slot, msg) -> relay not on air
        self._nbytes: dict[int, int] = {}  # msg -> frame size, bytes
        self._airtime_ns: dict[int, int] = {}  # frame size -> airtime, ns
        #: Relay frames the counter-based scheme cancelled.
        self.n_suppressed = 0
        self.bitrate = float(bitrate)
        self.capture_db = float(capture_db)
        self.rng = as_generator(seed)
        #: The stream's next 32-bit outputs, drawn ahead in blocks (:meth:`_draw`);
        #: only while no window exceeds 2^32 slots, where NumPy draws 32 bits.
        self._bits: list[int] = []
        self._bits_at = 0
        self._bits_ok = isinstance(access, Csma) and access.cw_max <= _BITS_CW_MAX
        self._slot_ns = max(1, _ns(access.slot))
        self._queues: dict[int, deque[Frame]] = {}
        self._cw: dict[int, int] = {}
        self._on_air: list[Frame] = []
        #: Per sender slot, its latest frame put on the air, unless cut (carrier sense
        #: over a fleet at rest looks up the sensing node's neighbours here).
        self._air: dict[int, Frame] = {}
        #: Zeros for the receptions' transmission indices (a frame is one transmission).
        self._zeros = np.zeros(64, dtype=np.int64)
        self._zeros.setflags(write=False)
        self._one = np.empty(1, dtype=np.int64)  # a frame's sender, for the compiled calls
        #: Counters: frames put on the air, backoffs drawn, carrier sensed busy,
        #: copies lost to collisions, copies that captured, airtime, s.
        self.n_frames = 0
        self.n_backoffs = 0
        self.n_busy = 0
        self.n_collisions = 0
        self.n_captures = 0
        self.airtime = 0.0
        #: Per frame with a copy received: its hop delay (from queued to its end, s) and
        #: the copies received (:meth:`hop_delays`).
        self._delays: list[float] = []
        self._delay_copies: list[int] = []
        faults.on_failure(self._on_failure)

    # -- queueing --------------------------------------------------------------
    def transmit_many(
        self, slots: Sequence[int], copies: Sequence[Any], t_arrivals: Sequence[float]
    ) -> None:
        """Queue ``copies[k]`` at ``slots[k]`` (``t_arrivals`` is not used: the MAC decides)."""
        t = self.env.now
        at = np.asarray(slots, dtype=np.int64)
        keep, uids = self._log_sends(at, copies, t)
        self.n_sent += len(keep)
        at_slots = at.tolist()
        for k in keep:
            slot = at_slots[k]
            q = self._queues.get(slot)
            if q is not None and q[0].uid != uids[k]:  # the slot's earlier UAV has left
                self._purge(slot, q[0].uid)
                q = self._queues.get(slot)
            if q is None:
                q = self._queues[slot] = deque()
            c = copies[k]
            nbytes = self._nbytes.get(c.msg)
            if nbytes is None:  # every copy of a message has its size
                nbytes = self._nbytes[c.msg] = frame_bytes(c)
            fr = Frame(c, slot, uids[k], nbytes, t)
            q.append(fr)
            if self.counter is not None and fr.uid != fr.copy.origin:
                self._pending[slot, int(fr.copy.msg)] = fr
            if len(q) == 1:
                self._begin(slot)

    def _now_ns(self) -> int:
        return _ns(self.env.now)

    def _at(self, t_ns: int, step: Any, fr: Frame) -> None:
        """Call ``step(fr)`` at ``t_ns`` if ``fr`` still heads its sender's queue then."""
        now = self.env.now
        _Access(self, exact_delay(now, max(t_ns / _NS, now)), step, fr)

    def _fire(self, ev: _Access) -> None:
        fr = ev._value
        q = self._queues.get(fr.slot)
        if q is not None and q[0] is fr:
            ev.step(fr)

    def _row(self, kind: str, fr: Frame, data: str) -> None:
        if self.trace is not None:
            self.trace.extend([(float(self.env.now), kind, fr.uid, -1, -1, *fr.tail, data)])

    def _begin(self, slot: int) -> None:
        """Start the access procedure for the frame at the head of ``slot``'s queue."""
        if not self._sender_ok(slot):
            return
        acc = self.access
        fr = self._queues[slot][0]
        if self._csma:
            self._cw[slot] = acc.cw
            self._backoff(slot, busy=False)
        elif acc.slotted:
            now = self._now_ns()
            self._at(-(-now // self._slot_ns) * self._slot_ns, self._start, fr)
        else:
            self._start(fr)

    def _backoff(self, slot: int, *, busy: bool) -> None:
        cw = self._cw[slot]
        k = self._draw(cw) if self._bits_ok else self.rng.integers(cw).item()
        if busy and cw == 1:  # 0 slots would sense the same busy instant again, for ever
            k = 1
        self.n_backoffs += 1
        fr = self._queues[slot][0]
        if self.trace is not None:  # encode's text, written out (two ints and a bool)
            self._row("backoff", fr,
                      f'{{"busy":{"true" if busy else "false"},"cw":{cw},"slots":{k}}}')
        self._at(self._now_ns() + k * self._slot_ns, self._sense, fr)

    def _draw(self, cw: int) -> int:
        """``self.rng.integers(cw)``: the same integer of ``[0, cw)`` from the same
        stream, for ``cw <= 2^32``.

        NumPy draws it by Lemire's method on the generator's 32-bit outputs
        (``m = x * cw``; when the low 32 bits of ``m`` fall under ``2^32 mod cw``, a
        new ``x``; the draw is ``m >> 32``; ``cw = 1`` takes no output). Here the
        outputs come from blocks of ``integers(0, 2^32, size=n, dtype=uint64)``,
        which are the same 32-bit outputs in the same order, and the arithmetic is
        Python's, at a fraction of a scalar ``integers`` call's cost. The generator
        is then ahead of the draws by the rest of a block (nothing else draws from
        it). Tested against ``integers`` over windows up to ``2^32``.
        """
        if cw == 1:
            return 0
        m = self._next_bits() * cw
        low = m & 0xFFFFFFFF
        if low < cw:
            threshold = (0x100000000 - cw) % cw
            while low < threshold:
                m = self._next_bits() * cw
                low = m & 0xFFFFFFFF
        return m >> 32

    def _next_bits(self) -> int:
        at = self._bits_at
        if at == len(self._bits):
            self._bits = self.rng.integers(0, 1 << 32, size=_BITS_BLOCK, dtype=np.uint64).tolist()
            at = 0
        self._bits_at = at + 1
        return self._bits[at]

    def _sense(self, fr: Frame) -> None:
        slot = fr.slot
        if not self._sender_ok(slot):
            return
        now = self._now_ns()
        st = self.static
        if self._cs_mw is None and st is not None and st.current():  # a fleet at rest:
            busy = False  # a neighbour's latest frame on the air now (one at a time each)
            air = self._air
            for q in st.neighbour_list(slot):
                g = air.get(q)
                if g is not None and g.start < now < g.end:
                    busy = True
                    break
        elif self._cs_mw is None:  # the senders on the air, heard within range
            air = [g.slot for g in self._on_air if g.start < now < g.end and g.slot != slot]
            busy = bool(air) and (not self.limited or self._in_range(slot, air))
        else:
            frames = [g for g in self._on_air if g.start < now < g.end and g.slot != slot]
            busy = bool(frames) and self._heard(fr, frames)
        if busy:
            self.n_busy += 1
            self._cw[slot] = self.access.widen(self._cw[slot])
            self._backoff(slot, busy=True)
            return
        self._start(fr, checked=True)

    def _in_range(self, slot: int, senders: list[int]) -> bool:
        """Whether one of ``senders`` (slots) is within range of ``slot`` now (one
        compiled call; a fleet at rest looks its neighbours up in :meth:`_sense`)."""
        one = self._one
        one[0] = slot
        return bool(hits(self.fleet, self.env.now, one, np.array(senders, dtype=np.int64),
                         self.comm_range)[0])

    def _heard(self, fr: Frame, air: list[Frame]) -> bool:
        """Whether ``fr``'s sender senses the frames ``air`` (on the air now) by the
        energy threshold: their summed power over the links' frozen shadowing."""
        t, slot = self.env.now, fr.slot
        others = np.array([g.slot for g in air], dtype=np.int64)
        d2 = sq_dists(self.fleet, t, np.array([slot]), others)[0]
        keys = link_key(np.full(len(air), fr.uid, dtype=np.int64),
                        np.array([g.uid for g in air], dtype=np.int64))
        return float(dbm_to_mw(self.link.rx_dbm(d2, keys)).sum()) >= self._cs_mw

    def _sender_ok(self, slot: int) -> bool:
        """Whether the head frame's sender can still send; if not, drop its frames."""
        f = self.fleet
        fr = self._queues[slot][0]
        if f.alive[slot] and f.ids[slot] == fr.uid and not f.failed[slot]:
            return True
        self._purge(slot, fr.uid)
        return False

    def _purge(self, slot: int, uid: int) -> None:
        """Drop (``failed``) the frames of UAV ``uid`` at the head of ``slot``'s queue,
        cutting the one on the air; go on with the frames after them (another UAV's)."""
        q = self._queues[slot]
        now = self._now_ns()
        while q and q[0].uid == uid:
            g = q.popleft()
            if g.start >= 0 and g.end > now:  # on the air: it stops now
                self._on_air = [h for h in self._on_air if h is not g]
                if self._air.get(slot) is g:
                    del self._air[slot]
                self.airtime -= (g.end - now) / _NS
                g.overlaps = []
            self.n_dropped += 1
            self.drops["failed"] += 1
            self._row("drop", g, _REASON_JSON[1])
            if self._pending.get((slot, int(g.copy.msg))) is g:
                del self._pending[slot, int(g.copy.msg)]
        if q:
            self._begin(slot)
        else:
            del self._queues[slot]
            self._cw.pop(slot, None)

    def _on_failure(self, uav: int, slot: int) -> None:
        """UAV ``uav`` (fleet slot ``slot``) failed now: cut its frame, drop its queue."""
        q = self._queues.get(slot)
        if q and q[0].uid == uav:
            self._purge(slot, uav)

    def _start(self, fr: Frame, *, checked: bool = False) -> None:
        """Put ``fr`` on the air now (``checked``: its sender was found able to send
        at this instant already)."""
        slot = fr.slot
        if not checked and not self._sender_ok(slot):
            return
        if self._pending and self._pending.pop((slot, int(fr.copy.msg)), None) is fr \
                and fr.heard >= self.counter:
            self.n_suppressed += 1
            self.drops["suppressed"] += 1
            self._row("drop", fr, encode({"reason": "suppressed", "scheme": "counter",
                                          "heard": fr.heard}))
            q = self._queues[slot]
            q.popleft()
            if q:
                self._begin(slot)
            else:
                del self._queues[slot]
            return
        now = self._now_ns()
        fr.start = now
        airtime = self._airtime_ns.get(fr.nbytes)
        if airtime is None:
            airtime = self._airtime_ns[fr.nbytes] = max(1, round(8 * fr.nbytes / self.bitrate
                                                                 * _NS))
        fr.end = end = now + airtime
        on_air = [g for g in self._on_air if g.end > now]
        for g in on_air:
            g.overlaps.append(fr)
        fr.overlaps = on_air.copy()
        on_air.append(fr)
        self._on_air = on_air
        self._air[slot] = fr
        self.n_frames += 1
        self.airtime += airtime / _NS
        if self.trace is not None:  # encode's text, written out (an int, a finite float)
            self._row("transmit", fr, f'{{"bytes":{fr.nbytes},"end":{end / _NS!r}}}')
        self._at(end, self._end, fr)

    def _end(self, fr: Frame) -> None:
        if fr in self._on_air:  # a frame that started at this instant may have let it go
            self._on_air.remove(fr)
        q = self._queues[fr.slot]
        q.popleft()
        self._receive(fr)
        fr.overlaps = []
        if q:
            self._begin(fr.slot)
        else:
            del self._queues[fr.slot]

    def hop_delays(self) -> np.ndarray:
        """The hop delay of every copy received so far, in the order of the ``recv``
        rows: the time from its sender queuing the frame to the frame's end (the
        backoffs, the queueing behind the sender's earlier frames, the airtime), s.
        What :func:`desim.analysis.hop_delays` reads back from the trace."""
        return np.repeat(np.array(self._delays, dtype=np.float64),
                         np.array(self._delay_copies, dtype=np.int64))

    # -- reception --------------------------------------------------------------
    def _receive(self, fr: Frame) -> None:
        """Decide every copy of frame ``fr`` at its end (module notes, rules 1-5).

        A frame has a few receivers, so the rules run over Python lists; the
        geometry takes one compiled call (:mod:`desim.network.offsets`): with the
        unit disk, the neighbour query with rules 1, 3 and 4 together
        (``receivers``); with a path-loss model, the neighbour query, then the
        interference.
        """
        t = self.env.now
        f = self.fleet
        s = fr.slot
        d2 = None
        link = self.link
        sending = bool(f.alive[s]) and int(f.ids[s]) == fr.uid
        if self.limited and link is None and sending:  # the unit disk: rules 1, 3, 4 at once
            st = self.static
            if st is not None and st.current():  # a fleet at rest: the links kept
                nbrs, d2 = st.neighbours(s)
                if not len(nbrs):
                    return
                codes = st.codes(nbrs, {g.slot for g in fr.overlaps}, f.alive, f.failed)
                self._decide(fr, t, nbrs, f.ids[nbrs], codes, d2, None)
                return
            over = np.array([g.slot for g in fr.overlaps], dtype=np.int64)
            nbrs, d2, codes = receivers(f, t, s, self.index.candidates(s, t), self.comm_range,
                                        over)
            if not len(nbrs):
                return
            self._decide(fr, t, nbrs, f.ids[nbrs], codes.tolist(), d2, None)
            return
        if self.limited:  # the neighbours and their squared distances at the frame's end
            nbrs, d2 = self.index.query_one(s, t)
        else:
            nbrs, _bounds = self.neighbours_many(np.array([s]), t)
        n = len(nbrs)
        if n == 0:
            return
        ids = f.ids[nbrs]
        keys = None if link is None else link_key(ids, np.full(n, fr.uid, dtype=np.int64))
        if sending:  # rule 1
            present = f.alive[nbrs].tolist()
            failed = f.failed[nbrs].tolist()
            if link is None or not self.limited:  # the query kept those within range
                linked = [True] * n
            else:  # rule 2
                linked = link.decodable(d2, keys).tolist()
            status = [(_FAILED if fl else _OK if lk else _OUT) if p else _OUT
                      for p, fl, lk in zip(present, failed, linked, strict=True)]
        else:  # the sender left the fleet with its frame on the air
            present = [False] * n
            status = [_OUT] * n
        captured: list[int] = []
        sinr = None
        if fr.overlaps and _OK in status:  # rules 3 and 4
            captured, sinr = self._overlapped(fr, nbrs, ids, d2, keys, status)
        self._decide(fr, t, nbrs, ids, status, d2, sinr, captured, present)

    def _decide(self, fr: Frame, t: float, nbrs: np.ndarray, ids: np.ndarray,
                status: list[int], d2: np.ndarray | None, sinr: dict[int, float] | None,
                captured: Sequence[int] = (), present: list[bool] | None = None) -> None:
        """Rule 5 and the outcome of frame ``fr``'s copies (``status``: their codes by
        rules 1-4; ``present``: whether each receiver flies, by default unless its
        code says it does not): counters, rows, and the copies handed over."""
        n = len(status)
        if self.faults.loss > 0.0:  # rule 5
            idx = [i for i, code in enumerate(status) if code == _OK]
            for i, lost in zip(idx, self.faults.lost(len(idx)).tolist(), strict=True):
                if lost:
                    status[i] = _LOST
        n_ok = status.count(_OK)
        if n_ok == n:  # every copy received (None: all of them)
            ok, n_col = None, 0
        else:
            ok = [i for i, code in enumerate(status) if code == _OK]
            n_col = status.count(_COLLIDED)
        if captured:
            captured = [i for i in captured if status[i] == _OK]
        if self._pending and n_ok:
            pending, msg = self._pending, int(fr.copy.msg)
            for r in (nbrs if ok is None else nbrs[ok]).tolist():
                waiting = pending.get((r, msg))
                if waiting is not None:
                    waiting.heard += 1
        if n_ok:
            self._delays.append(t - fr.queued)
            self._delay_copies.append(n_ok)
        self.n_received += n_ok
        self.n_collisions += n_col
        self.n_captures += len(captured)
        self.n_dropped += n - n_ok - n_col
        if n_ok + n_col < n:
            for code in (_FAILED, _OUT, _LOST, _HALF):
                count = status.count(code)
                if count:
                    self.drops[_REASONS[code]] += count
        if self.trace is not None:
            self._trace(fr, t, ids, status, set(captured), present, d2, sinr)
        if n_ok and self.on_receive is not None:
            if ok is not None:
                nbrs, ids = nbrs[ok], ids[ok]
            if n_ok > len(self._zeros):
                self._zeros = np.zeros(2 * n_ok, dtype=np.int64)
                self._zeros.setflags(write=False)
            senders = np.empty(n_ok, dtype=np.int64)
            senders.fill(fr.slot)
            self.on_receive(Reception(t, [fr.copy], [fr.uid], self._zeros[:n_ok], nbrs, ids,
                                      senders))

    def _overlapped(self, fr: Frame, nbrs: np.ndarray, ids: np.ndarray,
                    d2: np.ndarray | None, keys: np.ndarray | None, status: list[int],
                    ) -> tuple[list[int], dict[int, float] | None]:
        """Rules 3 and 4 for the receivers of ``fr`` still ``_OK`` in ``status``
        (updated in place); the receivers whose copy captured, and the SINRs (dB)."""
        rest = [i for i, code in enumerate(status) if code == _OK]
        sending = {g.slot for g in fr.overlaps}
        nbr_slots = nbrs.tolist()
        for i in rest:  # rule 3: itself on the air
            if nbr_slots[i] in sending:
                status[i] = _HALF
        rest = [i for i in rest if status[i] == _OK]
        if not rest:
            return [], None
        collided, captured, sinr = self._interference(fr, nbrs, ids, d2, keys, rest)
        for i in collided:  # rule 4
            status[i] = _COLLIDED
        return captured, sinr

    def _interference(self, fr: Frame, nbrs: np.ndarray, ids: np.ndarray,
                      d2: np.ndarray | None, keys: np.ndarray | None, rest: list[int],
                      ) -> tuple[list[int], list[int], dict[int, float] | None]:
        """Of the receivers ``rest`` (indices into ``nbrs``), those whose copy collided
        and those whose copy captured (module notes, rule 4), and their SINRs (dB)."""
        if not self.limited:  # everyone hears everyone
            return rest, [], None
        link = self.link
        assert link is not None and keys is not None and d2 is not None  # unit disk: _receive
        r = np.array(rest, dtype=np.int64)
        g_slots = np.array([g.slot for g in fr.overlaps], dtype=np.int64)
        dg2 = sq_dists(self.fleet, self.env.now, nbrs[r], g_slots)  # receivers x senders
        g_ids = np.array([g.uid for g in fr.overlaps], dtype=np.int64)
        p_g = link.rx_dbm(dg2, link_key(ids[r][:, None], g_ids[None, :]))
        audible = (p_g - link.noise_dbm >= link.snr_threshold_db).any(axis=1)
        p_s = dbm_to_mw(link.rx_dbm(d2[r], keys[r]))
        sinr_r = mw_to_db(p_s / (dbm_to_mw(link.noise_dbm) + dbm_to_mw(p_g).sum(axis=1)))
        survive = np.where(audible, sinr_r >= self.capture_db,
                           sinr_r >= link.snr_threshold_db)
        collided = [i for i, v in zip(rest, survive.tolist(), strict=True) if not v]
        captured = [i for i, v in zip(rest, (survive & audible).tolist(), strict=True) if v]
        return collided, captured, dict(zip(rest, sinr_r.tolist(), strict=True))

    def _trace(self, fr: Frame, t: float, ids: np.ndarray, status: list[int],
               captured: set[int], present: list[bool] | None, d2: np.ndarray | None,
               sinr: dict[int, float] | None) -> None:
        n_over = len(fr.overlaps)
        t = float(t)
        if sinr is None and not (present and _OUT in status and d2 is not None):
            # no SINR, no distance to give: each code's row is one kind and one text
            msg, origin, mtype, hl = fr.tail
            texts = [*_CODE_TEXT[:_COLLIDED], _overlaps_json(n_over)]
            s = fr.uid
            self.trace.extend([(t, _CODE_KIND[code], uid, s, -1, msg, origin, mtype, hl,
                                texts[code]) for uid, code in zip(ids.tolist(), status,
                                                                  strict=True)])
            return
        msg, origin, mtype, hl = fr.tail
        rows = []
        for i, (uid, code) in enumerate(zip(ids.tolist(), status, strict=True)):
            if code == _OK:
                if i in captured:
                    assert sinr is not None
                    rows.append((t, "capture", uid, fr.uid, -1, msg, origin, mtype, hl,
                                 encode({"overlaps": n_over, "sinr_db": sinr[i]})))
                rows.append((t, "recv", uid, fr.uid, -1, msg, origin, mtype, hl, "{}"))
                continue
            if code == _COLLIDED:
                if sinr is None:
                    text = _overlaps_json(n_over)
                else:
                    text = encode({"overlaps": n_over, "sinr_db": sinr[i]})
                rows.append((t, "collision", uid, fr.uid, -1, msg, origin, mtype, hl, text))
                continue
            if code == _OUT and present is not None and present[i] and d2 is not None:
                text = encode({"reason": "out_of_range", "distance": math.sqrt(d2[i])})
            elif code == _HALF:
                text = _HALF_JSON
            else:
                text = _REASON_JSON[code]
            rows.append((t, "drop", uid, fr.uid, -1, msg, origin, mtype, hl, text))
        self.trace.extend(rows)


__all__ = ["ContentionChannel", "Frame"]
