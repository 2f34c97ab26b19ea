"""Rendezvous by consensus on the estimated times of arrival (thesis 6.1-6.2).

A group of UAVs must reach one point together. Each member estimates its time
of arrival, ``ETA_i = L_i / V_i`` with ``L_i`` the length of its
turn-then-straight path to the point (Eqs. 6.7-6.12,
:func:`desim.agents.geometry.dubins.turn_straight_length`), steers along that path
(Algorithm 2.2) and changes its speed by the consensus protocol
(Eqs. 6.4-6.5, or 6.13)::

    dV_i/dt = k f_i,   f_i = ETA_i - mean_{j in N_i} ETA_j          (average)
                       f_i = ETA_i - (min_{N_i} ETA + max_{N_i} ETA) / 2   (midrange)

``N_i`` is the group (global communication) or the members within radio range
of ``i`` (limited), ``i`` itself included. A late member (``f_i > 0``) speeds
up, an early one slows down. Speeds stay in ``[v_min, v_max]`` (Eq. 6.6):
a member at a bound stays there until the protocol moves it back inside
(Rule 1, Rule 2 of 6.1.3), and a member held at ``v_min`` that should slow
down further makes the *wandering manoeuvre* of Rule 2, a full-rate turn away
from the point, which lengthens its path. The turn radius stays ``r_min``
whatever the speed (6.1.2), so the turn-rate limit follows the speed.

A member within ``radius`` of the point has arrived: its arrival is traced
and it leaves the simulation (the split manoeuvre of 6.1, not modelled).
The point may move (Fig. 6.5): at constant speed along a heading that turns
at a constant rate.

Members do not avoid one another (6.1, 6.2.1); they set the fleet column
``group``, which :class:`desim.agents.behaviours.avoidance.Avoidance` reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from desim.agents.behaviours.homing import dubins_heading_change
from desim.agents.behaviours.priority import PRIORITY
from desim.agents.geometry.dubins import turn_straight_length
from desim.context import TickContext
from desim.fleet import MODE_RENDEZVOUS

if TYPE_CHECKING:  # pragma: no cover
    from desim.world import World

PROTOCOLS = ("average", "midrange")
#: How a member flies to the point, and so what its ETA measures.
PATHS = ("shortest", "algorithm_2_2")


def consensus_update(eta: np.ndarray, pairs: np.ndarray | None, protocol: str) -> np.ndarray:
    """``f_i`` of Eq. (6.5) (``average``) or Eq. (6.13) (``midrange``), s.

    Parameters
    ----------
    eta : ndarray, shape (n,), s
        ETAs of the members.
    pairs : ndarray of int, shape (m, 2), or None
        Undirected links between members (rows of ``eta``); None: every member
        hears every other (global communication). Each member counts itself.
    protocol : {"average", "midrange"}

    Returns
    -------
    ndarray, shape (n,), s
        ``ETA_i`` minus the protocol's value over ``N_i``.
    """
    eta = np.asarray(eta, dtype=float)
    n = eta.size
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {PROTOCOLS}")
    if pairs is None:
        if protocol == "average":
            return eta - eta.mean() if n else eta
        return eta - 0.5 * (eta.min() + eta.max()) if n else eta
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    i = np.concatenate([np.arange(n), pairs[:, 0], pairs[:, 1]])
    j = np.concatenate([np.arange(n), pairs[:, 1], pairs[:, 0]])
    if protocol == "average":
        total = np.bincount(i, weights=eta[j], minlength=n)
        count = np.bincount(i, minlength=n)
        return eta - total / count
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    np.minimum.at(lo, i, eta[j])
    np.maximum.at(hi, i, eta[j])
    return eta - 0.5 * (lo + hi)


@dataclass
class MovingPoint:
    """The rendezvous point: fixed, or moving at ``speed`` along a heading turning at ``turn_rate``.

    Parameters
    ----------
    pos : ndarray, shape (2,), m
        Position at t = 0.
    speed : float, m/s
    heading : float, rad
    turn_rate : float, rad/s
    """

    pos: np.ndarray
    speed: float = 0.0
    heading: float = 0.0
    turn_rate: float = 0.0

    def at(self, t: float) -> np.ndarray:
        """Position at time ``t`` (closed form: a line or a circular arc), m."""
        p = np.asarray(self.pos, dtype=float)
        if self.speed == 0.0:
            return p.copy()
        psi, w, V = self.heading, self.turn_rate, self.speed
        if abs(w) < 1e-12:
            return p + V * t * np.array([math.cos(psi), math.sin(psi)])
        return p + (V / w) * np.array([math.sin(psi + w * t) - math.sin(psi),
                                       math.cos(psi) - math.cos(psi + w * t)])


@dataclass
class RendezvousArrival:
    """A member's arrival: time (s) and id."""

    t: float
    uav: int


@dataclass
class Rendezvous:
    """ETA consensus of one group: the speed update (a tick hook) and the steering behaviour.

    Parameters
    ----------
    members : sequence of int
        UAV ids of the group.
    point : MovingPoint
    protocol : {"average", "midrange"}
    gain : float, (m/s^2)/s
        ``k``: the speed changes by ``k f_i`` per second (the thesis: 1).
    v_min, v_max : float, m/s
        Speed bounds of Eq. (6.6).
    r_min : float, m
        Turn radius of the members.
    radius : float, m
        Distance to the point that counts as arrival.
    comm_range : float or None, m
        Radio range between members; None: global communication.
    homing_gain : float, 1/s
        Proportional gain of the homing law near the desired heading.
    group : int
        Value of the fleet column ``group`` for the members.
    sample_every : float, s
        Interval of the ``eta`` trace rows (data: ``eta``, ``speed``,
        ``wander``; one row per flying member); 0: none.
    path : {"shortest", "algorithm_2_2"}
        ``algorithm_2_2``: steer by Algorithm 2.2 (turn toward the point, away
        when the point is strictly inside that circle) and take the ETA of
        Eqs. 6.7-6.12 (the path on the point's side). ``shortest``: steer
        along, and time, the shorter of the two turn-then-straight paths,
        committed to (see :meth:`_committed`). The two differ only close to the point;
        there Algorithm 2.2 has a sliding orbit (the point on the boundary of
        the near circle: the choice flips every step and the UAV circles the
        point at twice its turn radius, docs/RESULTS.md), which the committed
        shortest path does not.
    converged_within : float, s
        :attr:`converged_at` is the first tick at which the ETAs of the whole
        group (no member arrived yet) lie within this of one another.
    """

    members: tuple[int, ...]
    point: MovingPoint
    protocol: str = "average"
    gain: float = 1.0
    v_min: float = 10.0
    v_max: float = 20.0
    r_min: float = 100.0
    radius: float = 20.0
    comm_range: float | None = None
    homing_gain: float = 1.0
    group: int = 0
    sample_every: float = 1.0
    path: str = "shortest"
    converged_within: float = 1.0
    converged_at: float = math.nan
    arrivals: list[RendezvousArrival] = field(default_factory=list)
    eta0: dict[int, float] = field(default_factory=dict)
    wandered: set[int] = field(default_factory=set)

    name = "rendezvous"
    priority = PRIORITY["rendezvous"]
    mode = MODE_RENDEZVOUS

    def __post_init__(self) -> None:
        if self.protocol not in PROTOCOLS:
            raise ValueError(f"protocol must be one of {PROTOCOLS}")
        if not 0 < self.v_min <= self.v_max:
            raise ValueError("need 0 < v_min <= v_max")
        if self.path not in PATHS:
            raise ValueError(f"path must be one of {PATHS}")
        self.members = tuple(int(m) for m in self.members)
        self._ids = np.array(self.members, dtype=np.int64)
        self._wander = np.zeros(0, bool)
        self._slots = np.zeros(0, np.int64)
        self._slot_ids = np.zeros(0, np.int64)
        self._eta = np.zeros(0)
        self._turn = np.zeros(0, np.int64)
        self._next_sample = 0.0

    # -- set-up ------------------------------------------------------------
    def attach(self, fleet) -> None:
        """Register the ``group`` column (called by :meth:`desim.world.World.add_behaviour`)."""
        if "group" not in fleet.columns:
            fleet.add_column("group", (), np.int64, -1)
        if "rv_turn" not in fleet.columns:  # sense of the last turn of the path (+1 left)
            fleet.add_column("rv_turn", (), np.int64, 0)

    def install(self, world: World) -> None:
        """Add the steering behaviour and the per-tick speed update to ``world``."""
        world.add_behaviour(self)
        world.add_hook(self._tick)

    def join(self, world: World) -> None:
        """Mark the members (already spawned) and record their first ETAs."""
        f = world.fleet
        slots = np.array([f.slot(m) for m in self.members], dtype=np.int64)
        f.group[slots] = self.group
        f.turn_rate_max[slots] = f.speed[slots] / self.r_min
        eta = self._etas(world, slots, world.now)
        self.eta0 = {int(m): float(e) for m, e in zip(self.members, eta, strict=True)}

    # -- per tick ----------------------------------------------------------
    def _etas(self, world: World, slots: np.ndarray, t: float) -> np.ndarray:
        f = world.fleet
        if self.path == "shortest":
            length, self._turn = self._committed(f, slots, self.point.at(t))
        else:
            length, self._turn = turn_straight_length(f.pos[slots], f.heading[slots],
                                                      self.point.at(t), self.r_min)
        return length / f.speed[slots]

    def _committed(self, f, slots: np.ndarray, target: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Length and turn of each member's path, keeping the turn it chose before.

        The shorter of the two turn-then-straight paths, with a point less
        than half the arrival radius inside a circle counted as on it, except
        that a member keeps the sense of its last turn while that path exists
        (the point less than the arrival radius inside its circle) and is at
        most ``r_min`` longer than the other. Without that
        commitment the discrete-time step drifts the point across the
        boundary of the near circle and back, and the member circles the
        point at about ``2 r_min`` (a sliding orbit) instead of closing in.
        """
        pos, psi = f.pos[slots], f.heading[slots]
        n = slots.size
        prev = f.rv_turn[slots]
        # a new choice needs the point half the radius clear of the circle; a kept one, all of it
        half, full = 0.5 * self.radius, self.radius
        left, t_left = turn_straight_length(pos, psi, target, self.r_min, side=np.ones(n, np.int64),
                                            tolerance=np.where(prev > 0, full, half))
        right, t_right = turn_straight_length(pos, psi, target, self.r_min,
                                              side=-np.ones(n, np.int64),
                                              tolerance=np.where(prev < 0, full, half))
        keep_left = (prev > 0) & np.isfinite(left) & (left <= right + self.r_min)
        keep_right = (prev < 0) & np.isfinite(right) & (right <= left + self.r_min)
        take_left = keep_left | (~keep_right & (left <= right))
        length = np.where(take_left, left, right)
        turn = np.where(take_left, t_left, t_right)
        f.rv_turn[slots] = np.where(turn != 0, turn, prev)
        return length, turn

    def _live_slots(self, world: World) -> np.ndarray:
        f = world.fleet
        live = f.live()
        return live[np.isin(f.ids[live], self._ids)]

    def _tick(self, world: World, t: float) -> None:
        f = world.fleet
        slots = self._live_slots(world)
        target = self.point.at(t)
        if slots.size:  # arrivals first: they leave before the update
            gap = np.hypot(f.pos[slots, 0] - target[0], f.pos[slots, 1] - target[1])
            done = slots[gap <= self.radius]
            for s in done.tolist():
                uid = int(f.ids[s])
                self.arrivals.append(RendezvousArrival(t, uid))
                world.trace.event(t, "rendezvous_arrive", uav=uid,
                                  data={"speed": float(f.speed[s])})
            if done.size:
                world.remove(done)
                slots = slots[gap > self.radius]
        self._slots = slots
        self._slot_ids = f.ids[slots]
        if slots.size == 0:
            self._wander = np.zeros(0, bool)
            self._eta = np.zeros(0)
            return
        eta = self._etas(world, slots, t)
        pairs = None
        if self.comm_range is not None:
            from scipy.spatial import cKDTree

            pairs = cKDTree(f.pos[slots, :2]).query_pairs(self.comm_range, output_type="ndarray")
        if (math.isnan(self.converged_at) and slots.size == len(self.members)
                and float(eta.max() - eta.min()) <= self.converged_within):
            self.converged_at = t
        fi = consensus_update(eta, pairs, self.protocol)
        speed = np.clip(f.speed[slots] + self.gain * fi * world.dt, self.v_min, self.v_max)
        wander = (speed <= self.v_min) & (fi < 0)  # Rule 2: held at v_min, still early
        self.wandered.update(f.ids[slots[wander]].tolist())
        f.speed[slots] = speed
        f.turn_rate_max[slots] = speed / self.r_min
        f.vel[slots, 0] = speed * np.cos(f.heading[slots])
        f.vel[slots, 1] = speed * np.sin(f.heading[slots])
        self._wander, self._eta = wander, eta
        if self.sample_every > 0 and t >= self._next_sample - 1e-9:
            self._next_sample = t + self.sample_every
            world.trace.events(t, "eta", self._slot_ids, fields={
                "eta": eta, "speed": speed, "wander": wander.astype(np.int64)})

    def command(self, ctx: TickContext, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Steer the members not taken by a higher behaviour to the point (or away: Rule 2)."""
        f = ctx.fleet
        s = ctx.slots[rows]
        accel = np.zeros((s.size, 3))
        where = np.full(f.capacity, -1, np.int64)
        where[self._slots] = np.arange(self._slots.size)
        k = where[s]
        active = k >= 0
        if not active.any():
            return accel, active
        m, k = s[active], k[active]
        target = np.broadcast_to(self.point.at(ctx.t), (m.size, 2))
        if self.path == "algorithm_2_2":
            dpsi = dubins_heading_change(f.pos[m], f.heading[m], target,
                                         np.full(m.size, self.r_min), f.turn_rate_max[m],
                                         ctx.dt, self.homing_gain)
        else:  # the turn of the shortest path; proportional within one step of the bearing
            step = f.turn_rate_max[m] * ctx.dt
            psi = f.heading[m]
            bearing = np.arctan2(target[:, 1] - f.pos[m, 1], target[:, 0] - f.pos[m, 0])
            err = np.mod(bearing - psi + np.pi, 2 * np.pi) - np.pi
            near = (np.abs(err) <= step) | (self._turn[k] == 0)
            dpsi = np.where(near, np.clip(self.homing_gain * err * ctx.dt, -step, step),
                            self._turn[k] * step)
        # Rule 2: a full-rate turn opposite to the one that heads for the point (left
        # when that one flies straight on)
        step = f.turn_rate_max[m] * ctx.dt
        dpsi = np.where(self._wander[k], np.where(dpsi > 0, -step, step), dpsi)
        a = f.speed[m] * dpsi / ctx.dt
        psi = f.heading[m]
        accel[active, 0] = -np.sin(psi) * a
        accel[active, 1] = np.cos(psi) * a
        return accel, active

    # -- results -----------------------------------------------------------
    @property
    def spread(self) -> float:
        """Spread of the arrival times (last minus first), s; NaN before two arrivals."""
        t = [a.t for a in self.arrivals]
        return max(t) - min(t) if len(t) > 1 else math.nan
