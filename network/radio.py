"""The radio: one object giving protocol code and the world the whole network.

It composes the broadcast channel (:mod:`desim.network.channel`), flooding with
TTL and relay logs (:mod:`desim.network.flooding`), faults (:mod:`desim.network.faults`),
the dynamic graph (:mod:`desim.network.dyngraph`) and the invariance monitor
(:mod:`desim.network.monitor`), all on the world's one SimPy clock.

The world calls :meth:`Radio.on_tick` once per fleet tick, after integrating
positions. Protocol processes call :meth:`Radio.broadcast`, wait on
:meth:`Radio.inbox` (or register :meth:`Radio.subscribe`) and ask
:meth:`Radio.predicts_in_range` before answering (Section 5.2.2).

Examples
--------
>>> import simpy
>>> from desim.fleet import Fleet
>>> from desim.network.messages import Request
>>> env, fleet = simpy.Environment(), Fleet()
>>> for i in range(4):
...     _ = fleet.spawn(0.0, id=i + 1, pos=[100.0 * i, 0, 0])
>>> radio = Radio(env, fleet, comm_range=150.0, hop_delay=0.1, hmax=2)
>>> got = []
>>> radio.subscribe(None, lambda d: got.append((d.uav, d.t)))
>>> radio.broadcast(1, Request(origin=1, target=7, go_ahead=5.0))
1
>>> env.run()
>>> got
[(2, 0.1), (3, 0.2)]
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
import simpy

from desim.network.channel import Channel
from desim.network.dyngraph import DynamicGraph
from desim.network.faults import Faults, SeedLike
from desim.network.flooding import Flooding
from desim.network.messages import Delivery, Message
from desim.network.monitor import InvarianceMonitor, Violation
from desim.network.relaylog import RelayLog


class Radio:
    """Range-limited broadcast network of a fleet (Section 5.2).

    Parameters
    ----------
    env : simpy.Environment
        The only clock.
    fleet : desim.fleet.Fleet
    mode : {"limited", "global"}
        ``limited``: unit-disk links of radius ``comm_range``; ``global``: every
        pair linked, one hop (Chapter 4).
    comm_range : float, m
        ``R_comm``.
    hop_delay : float, s
        ``Delta_hop`` per hop, >= 0 (0 delivers at the same instant, still
        through SimPy events in a fixed order).
    hmax : int
        Default hop limit ``H_max`` of a flood.
    loss : float
        Drop probability of each delivered copy.
    failures : iterable, optional
        ``(uav, t)`` pairs or ``{"uav", "t"}`` mappings: UAV failure times, s.
    seed : None, int or numpy.random.Generator
        The network-loss random stream.
    trace : desim.trace.Trace, optional
        Receives ``send``, ``recv``, ``relay``, ``drop``, ``failure`` and
        ``invariance_violation`` events.
    trace_copies : bool
        False: leave out the rows written per copy (``send``, ``recv``,
        ``relay``, ``drop``, and the MAC's ``transmit``, ``backoff``,
        ``collision``, ``capture``) and keep ``failure`` and
        ``invariance_violation``; :meth:`stats` and :meth:`drops` count the
        copies either way.
    link : desim.network.pathloss.UnitDisk or LogDistance, optional
        Link model (default: the unit disk of ``comm_range``); with a model,
        ``comm_range`` is the model's :attr:`range` (:mod:`desim.network.pathloss`).
    access : desim.network.mac.Csma or desim.network.mac.Aloha, optional
        Channel access; ``None`` is the thesis' fixed hop delay. With one, copies
        take the time the frames' contention gives (:mod:`desim.network.contention`)
        and ``hop_delay`` only sets the protocol's deadlines.
    bitrate : float, bit/s
        Channel bit rate (with ``access``).
    capture_db : float, dB
        Capture threshold (with ``access`` and a power-based link model).
    cs_threshold_dbm : float, dBm, optional
        Carrier sense by the summed power of the frames on the air (CSMA with a
        power-based link model; :class:`~desim.network.contention.ContentionChannel`);
        ``None``: a sender within the link's range.
    mac_seed : None, int or numpy.random.Generator
        The MAC's random stream (with ``access``).
    relay_p : float
        Rebroadcast probability of the probabilistic scheme (1: plain flooding;
        :class:`~desim.network.flooding.Flooding`).
    relay_counter : int, optional
        Threshold of the counter-based scheme (with ``access``;
        :class:`~desim.network.contention.ContentionChannel`).
    relay_seed : None, int or numpy.random.Generator
        The draws of ``relay_p``.
    static : bool
        The fleet does not move during the run (every velocity zero, nothing to
        change one): the channel computes its links once
        (:class:`~desim.network.adjacency.StaticLinks`) and :meth:`on_tick` checks
        that every velocity is still zero. The answers, and so the trace, are those
        without it.
    """

    def __init__(
        self,
        env: simpy.Environment,
        fleet: Any,
        *,
        mode: str = "limited",
        comm_range: float = float("inf"),
        hop_delay: float = 0.0,
        hmax: int = 1,
        loss: float = 0.0,
        failures: Iterable[Any] = (),
        seed: SeedLike = None,
        trace: Any = None,
        trace_copies: bool = True,
        link: Any = None,
        access: Any = None,
        bitrate: float = 1e6,
        capture_db: float = 10.0,
        cs_threshold_dbm: float | None = None,
        mac_seed: SeedLike = None,
        relay_p: float = 1.0,
        relay_counter: int | None = None,
        relay_seed: SeedLike = None,
        static: bool = False,
    ) -> None:
        self.env = env
        self.fleet = fleet
        self.mode = mode
        self.trace = trace
        self.faults = Faults(env, fleet, loss=loss, failures=failures, seed=seed, trace=trace)
        copies = trace if trace_copies else None
        if relay_counter is not None and access is None:
            raise ValueError("the counter-based scheme needs a contending MAC (access)")
        if access is None:
            self.channel = Channel(env, fleet, comm_range=comm_range, mode=mode,
                                   faults=self.faults, trace=copies, link=link,
                                   static=static)
        else:
            from desim.network.contention import ContentionChannel

            self.channel = ContentionChannel(
                env, fleet, comm_range=comm_range, mode=mode, faults=self.faults,
                trace=copies, link=link, access=access, bitrate=bitrate,
                capture_db=capture_db, seed=mac_seed, counter=relay_counter,
                cs_threshold_dbm=cs_threshold_dbm, static=static)
        self.graph = DynamicGraph(fleet, comm_range=self.channel.comm_range, mode=mode)
        self.monitor = InvarianceMonitor(env, graph=self.graph, trace=trace)
        self.log = RelayLog(env)
        self.flooding = Flooding(env, self.channel, hmax=hmax, hop_delay=hop_delay, log=self.log,
                                 monitor=self.monitor, trace=copies, relay_p=relay_p,
                                 seed=relay_seed)

    # -- parameters ----------------------------------------------------------
    @property
    def comm_range(self) -> float:
        """``R_comm``, m."""
        return self.channel.comm_range

    @property
    def hop_delay(self) -> float:
        """``Delta_hop``, s."""
        return self.flooding.hop_delay

    @property
    def hmax(self) -> int:
        """Default ``H_max``."""
        return self.flooding.hmax

    # -- world hook ------------------------------------------------------------
    def on_tick(self, t: float | None = None) -> list[Violation]:
        """Record the link set of tick ``t`` and check running floods against it.

        Call once per fleet tick, after positions were integrated (so
        ``fleet.pos`` is the state at ``t`` and ``fleet.t_tick == t``). Appends
        the links that came up or went down to :attr:`graph` and traces an
        ``invariance_violation`` for each link of a running flood that went
        down (:class:`~desim.network.monitor.InvarianceMonitor`).

        Parameters
        ----------
        t : float, s, optional
            Tick time; default ``env.now``.

        Returns
        -------
        list of Violation
            Violations found at this tick.
        """
        t = self.env.now if t is None else float(t)
        if self.channel.static is not None:
            self.channel.static.check_at_rest(t)
        _up, down = self.graph.update(t)
        return self.monitor.check(t, down)

    # -- protocol-facing ---------------------------------------------------------
    def broadcast(self, uav: int, message: Message, *, hmax: int | None = None) -> int:
        """Flood ``message`` from UAV ``uav`` now; returns its id ``msg``.

        See :meth:`desim.network.flooding.Flooding.broadcast`.
        """
        return self.flooding.broadcast(uav, message, hmax=hmax)

    def inbox(self, uav: int) -> simpy.Store:
        """SimPy store of the messages UAV ``uav`` accepts (``yield inbox.get()``)."""
        return self.flooding.inbox(uav)

    def subscribe(self, uav: int | None, callback: Callable[[Delivery], None]) -> None:
        """Call ``callback(delivery)`` when UAV ``uav`` (every UAV: ``None``) accepts a message."""
        self.flooding.subscribe(uav, callback)

    def neighbours(self, uav: int, t: float | None = None) -> np.ndarray:
        """Ids of the UAVs linked to ``uav`` at ``t`` (s, default now), ascending slot order."""
        t = self.env.now if t is None else float(t)
        f = self.fleet
        return f.ids[self.channel.neighbours(f.slot(uav), t)]

    def in_range(self, u: int, v: int, t: float | None = None) -> bool:
        """Whether UAVs ``u`` and ``v`` are linked at ``t`` (s, default now)."""
        t = self.env.now if t is None else float(t)
        f = self.fleet
        return bool(self.channel.in_range(f.slot(u), np.array([f.slot(v)]), t)[0])

    def predicts_in_range(self, u: int, v: int, until: float, t: float | None = None) -> bool:
        """Whether ``u`` predicts staying within range of ``v`` from ``t`` to ``until``.

        The invariant sub-network rule (Section 5.2.2): a member answers a
        request only under this prediction. Straight-line extrapolation of the
        fleet state; the squared distance is convex in time, so the two end
        points decide (:func:`desim.network.links.stays_in_range`). Always true in
        global mode.

        Parameters
        ----------
        u, v : int
            UAV ids.
        until : float, s
            End of the interval, normally the go-ahead time.
        t : float, s, optional
            Start; default now.
        """
        return bool(self.predicts_in_range_many(u, [v], until, t)[0])

    def predicts_in_range_many(
        self, u: int, others: Iterable[int], until: float, t: float | None = None
    ) -> np.ndarray:
        """Vector form of :meth:`predicts_in_range` over UAV ids ``others``."""
        t = self.env.now if t is None else float(t)
        f = self.fleet
        slots = np.array([f.slot(v) for v in others], dtype=np.int64)
        return self.channel.stays_in_range(f.slot(u), slots, t, max(float(until), t))

    def fail(self, uav: int) -> None:
        """Fail UAV ``uav`` now (it neither sends nor receives from now on)."""
        self.faults.fail(uav)

    def schedule_failure(self, uav: int, t: float) -> None:
        """Fail UAV ``uav`` at time ``t`` (s)."""
        self.faults.schedule(uav, t)

    def is_failed(self, uav: int) -> bool:
        return self.faults.is_failed(uav)

    # -- counters ----------------------------------------------------------------
    def drops(self) -> dict[str, int]:
        """Copies dropped so far, by reason (the ``data.reason`` of ``drop`` rows).

        Counted whether or not a trace is kept.
        """
        out = dict(self.channel.drops)
        for reason, n in self.flooding.drops.items():
            out[reason] = out.get(reason, 0) + n
        return out

    def stats(self) -> dict[str, int]:
        """Counters: messages, transmissions, copies received / dropped, accepted, relays."""
        c, fl = self.channel, self.flooding
        return {
            "messages": fl.n_messages,
            "transmissions": c.n_sent,
            "origin_transmissions": c.n_origin_sent,
            "received": c.n_received,
            "dropped": c.n_dropped,
            "accepted": fl.n_accepted,
            "relays": fl.n_relays,
            "link_changes": self.graph.n_changes,
            "violations": len(self.monitor.violations),
        }

    def mac_stats(self) -> dict[str, float]:
        """Counters of a contending MAC (empty with the fixed hop delay): frames on
        the air, backoffs drawn, carrier sensed busy, copies lost to collisions,
        copies that captured, total airtime (s), relay frames the counter-based
        scheme cancelled; and the hop delays of the copies received (from the
        sender queuing the frame to its end), mean, 90th percentile and largest,
        s (``nan`` when no copy was received)."""
        c = self.channel
        if not hasattr(c, "n_frames"):
            return {}
        d = c.hop_delays()
        return {"frames": c.n_frames, "backoffs": c.n_backoffs, "busy": c.n_busy,
                "collisions": c.n_collisions, "captures": c.n_captures,
                "airtime_s": c.airtime, "suppressed": c.n_suppressed,
                "hop_delay_mean_s": float(d.mean()) if len(d) else float("nan"),
                "hop_delay_p90_s": float(np.quantile(d, 0.9)) if len(d) else float("nan"),
                "hop_delay_max_s": float(d.max()) if len(d) else float("nan")}


__all__ = ["Radio"]
