"""The random-flights test case (thesis 2.5.1, Fig. 2.9).

UAVs enter at uniformly random points of an outer circle, one every
``spawn_interval`` seconds until ``count`` fly, each bound for a uniformly
random point of an inner circle and heading straight at it. A UAV within
``arrival_radius`` of its destination (checked at every tick) arrives: it is
removed and a new one enters at once, so the density stays ``count``. The
distance is measured in space, or with ``arrival = "horizontal"`` in the
horizontal plane only (the thesis does not say which; docs/MODEL.md). The
metrics are collected for ``measure`` seconds from the moment the density is
first reached (the ``count``-th spawn).

Entries are drawn independently of the traffic, as in the thesis, so a UAV
can enter next to another one: at 60 aircraft most of the near misses of
RCA-2D are of that kind (docs/RESULTS.md). ``spawn_clearance`` redraws such
entries, and every entry notes which UAVs were within its sensor range, so
that near misses of pairs that met at an entry can be told apart
(:meth:`RandomFlights.entered_close`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from desim.metrics import pair_keys

if TYPE_CHECKING:  # pragma: no cover
    from desim.world import World


#: Arrival rules of :class:`RandomFlights`: distance in space, or in the horizontal plane.
ARRIVAL_RULES = ("sphere", "horizontal")


@dataclass
class UAVTemplate:
    """Properties given to every spawned UAV.

    Attributes
    ----------
    speed : float or tuple of float, m/s
        One airspeed, or a list to draw from uniformly per spawned UAV
        (heterogeneous fleets, 3.6.5).
    turn_rate_max : float or tuple of float, rad/s
        One limit, or one per entry of ``speed`` (the matching limit).
    sensor_range : float, m
    """

    speed: float | tuple[float, ...]
    turn_rate_max: float | tuple[float, ...]
    sensor_range: float

    def draw(self, rng: np.random.Generator) -> tuple[float, float]:
        """Speed and turn-rate limit of the next UAV (no draw for a single speed)."""
        if isinstance(self.speed, tuple):
            k = int(rng.integers(len(self.speed)))
            w = self.turn_rate_max[k] if isinstance(self.turn_rate_max, tuple) else \
                self.turn_rate_max
            return float(self.speed[k]), float(w)
        return float(self.speed), float(self.turn_rate_max)  # type: ignore[arg-type]

    @property
    def fastest(self) -> float:
        """Highest airspeed of the template, m/s."""
        return max(self.speed) if isinstance(self.speed, tuple) else float(self.speed)


@dataclass
class Arrival:
    """One arrival: ``t`` (s), the UAV id, ideal and actual flight times (s)."""

    t: float
    uav: int
    ideal: float
    ideal_distance: float
    actual: float


@dataclass
class RandomFlights:
    """Spawns, replaces and times the UAVs of the random-flights test case.

    Parameters
    ----------
    count : int
        Aircraft density (UAVs flying at once).
    r_outer, r_inner : float, m
        Radii of the entry and destination circles (120 and 100 mi in Ch. 2).
    spawn_interval : float, s
        Time between entries while the density builds up (5 s).
    measure : float, s
        Length of the measurement window (50 min in Ch. 2).
    arrival_radius : float, m
        Distance to the destination that counts as arrival.
    uav : UAVTemplate
    altitude_band : float, m
        Entry and destination altitudes are uniform in ``[0, altitude_band]``
        (perturbed random flights, Table 2.7); 0 keeps the flights planar.
    h : float, m
        The destinations lie on a plane ``h`` above the entry plane (modified
        random flights, Fig. 2.17).
    arrival : {"sphere", "horizontal"}
        ``"sphere"``: arrival within ``arrival_radius`` of the destination in
        space. ``"horizontal"``: within ``arrival_radius`` of it in the
        horizontal plane, at any altitude (a cylinder about the destination).
    spawn_clearance : float, m
        An entry point closer than this to a flying UAV is drawn again (with
        its destination), up to ``CLEARANCE_DRAWS`` times; if none is clear, the
        draw farthest from the traffic is taken and counted in
        :attr:`crowded`. 0 (the thesis' test case) draws each entry once.

    Notes
    -----
    The ideal flight time of a UAV is the time the same arrival rule would
    record on the straight path: ``ceil((d - arrival_radius) / (V dt)) * dt``
    for a start-to-destination distance ``d``, so that a UAV that never
    deviates has efficiency exactly 100 %. Judged horizontally, the straight
    path comes within ``arrival_radius`` of the destination after ``d (1 -
    arrival_radius / d_h)`` of travel (``d_h`` the horizontal part of ``d``),
    which is ``d - arrival_radius`` for level flights. ``ideal_distance`` keeps ``d / V``
    too (see ``efficiency_distance`` in the summary).
    """

    count: int
    r_outer: float
    r_inner: float
    spawn_interval: float
    measure: float
    arrival_radius: float
    uav: UAVTemplate
    altitude_band: float = 0.0
    h: float = 0.0
    spawn_clearance: float = 0.0
    arrival: str = "sphere"
    arrivals: list[Arrival] = field(default_factory=list)
    spawned: int = 0
    crowded: int = 0
    _close: list[np.ndarray] = field(default_factory=list, repr=False)

    #: Draws of an entry before the least crowded one is taken (``spawn_clearance``).
    CLEARANCE_DRAWS = 100

    def __post_init__(self) -> None:
        if not 0 < self.r_inner < self.r_outer:
            raise ValueError("need 0 < r_inner < r_outer")
        if self.count < 1:
            raise ValueError("count must be at least 1")
        if self.spawn_clearance < 0:
            raise ValueError("spawn_clearance must not be negative")
        if self.arrival not in ARRIVAL_RULES:
            raise ValueError(f"arrival must be one of {ARRIVAL_RULES}, not {self.arrival!r}")

    @property
    def t_density(self) -> float:
        """Time the density is first reached (the ``count``-th entry), s."""
        return (self.count - 1) * self.spawn_interval

    @property
    def t_end(self) -> float:
        """End of the measurement window, s."""
        return self.t_density + self.measure

    def attach(self, world: World) -> None:
        """Register the ideal-time column, the entry process and the arrival hook."""
        world.fleet.add_column("t_ideal", (), np.float64, np.nan)
        world.fleet.add_column("d_ideal", (), np.float64, np.nan)
        self._rng = world.rng.get("spawn")
        world.env.process(self._entries(world))
        world.add_hook(self._arrivals)

    def _draw(self) -> tuple[np.ndarray, np.ndarray]:
        """Entry point and destination, m."""
        a_out, a_in = self._rng.uniform(0.0, 2.0 * math.pi, size=2)
        z0 = z1 = 0.0
        if self.altitude_band > 0:
            z0, z1 = self._rng.uniform(0.0, self.altitude_band, size=2)
        start = np.array([self.r_outer * math.cos(a_out), self.r_outer * math.sin(a_out), z0])
        dest = np.array([self.r_inner * math.cos(a_in), self.r_inner * math.sin(a_in),
                         z1 + self.h])
        return start, dest

    def _spawn_one(self, world: World) -> None:
        f = world.fleet
        live = f.live()
        others = f.positions_at(world.now, live)
        start, dest = self._draw()
        gaps = np.sqrt(((others - start) ** 2).sum(axis=1))
        if self.spawn_clearance > 0 and live.size:
            best = (float(gaps.min()), start, dest, gaps)
            for _ in range(self.CLEARANCE_DRAWS - 1):
                if best[0] >= self.spawn_clearance:
                    break
                start, dest = self._draw()
                gaps = np.sqrt(((others - start) ** 2).sum(axis=1))
                if gaps.min() > best[0]:
                    best = (float(gaps.min()), start, dest, gaps)
            gap, start, dest, gaps = best
            self.crowded += gap < self.spawn_clearance
        e = dest - start
        d = float(np.sqrt(np.add.reduce(e * e)))  # not linalg.norm: its dot is BLAS, by CPU
        v, w = self.uav.draw(self._rng)
        steps = max(0, math.ceil(self._straight(start, dest, d) / (v * world.dt) - 1e-9))
        slot = world.spawn(
            pos=start,
            dest=dest,
            heading=math.atan2(dest[1] - start[1], dest[0] - start[0]),
            vel=v * (dest - start) / d,
            speed=v,
            turn_rate_max=w,
            sensor_range=self.uav.sensor_range,
            t_ideal=steps * world.dt,
            d_ideal=d / v,
        )
        self.spawned += 1
        near = f.ids[live[gaps <= self.uav.sensor_range]]
        if near.size:
            new = np.full(near.size, f.ids[slot])
            self._close.append(pair_keys(np.minimum(near, new), np.maximum(near, new)))

    def _straight(self, start: np.ndarray, dest: np.ndarray, d: float) -> float:
        """Travel along the straight path of length ``d`` (m) from ``start`` until the
        arrival rule holds, m."""
        if self.arrival == "sphere":
            return d - self.arrival_radius
        d_h = math.hypot(dest[0] - start[0], dest[1] - start[1])
        return d * (1.0 - self.arrival_radius / d_h) if d_h > self.arrival_radius else 0.0

    def _entries(self, world: World):
        for k in range(self.count):
            self._spawn_one(world)
            if k + 1 < self.count:
                yield world.env.timeout(self.spawn_interval)

    def _arrivals(self, world: World, t: float) -> None:
        f = world.fleet
        done = f.at_destination(self.arrival_radius, horizontal=self.arrival == "horizontal")
        for s in done.tolist():
            actual = t - float(f.t_spawn[s])
            uid = int(f.ids[s])
            self.arrivals.append(
                Arrival(t, uid, float(f.t_ideal[s]), float(f.d_ideal[s]), actual)
            )
            world.trace.event(
                t, "arrive", uav=uid,
                data={"flight_time": actual, "ideal_time": float(f.t_ideal[s])},
            )
        if done.size:
            world.remove(done)
            if t < self.t_end:
                for _ in range(done.size):
                    self._spawn_one(world)

    def entered_close(self) -> np.ndarray:
        """Pairs that met at an entry, as sorted keys of :func:`desim.metrics.pair_keys`.

        A pair is listed when one of its UAVs entered within its own sensor
        range of the other (the other was already flying).
        """
        if not self._close:
            return np.empty(0, np.int64)
        return np.unique(np.concatenate(self._close))

    def measured(self) -> list[Arrival]:
        """Arrivals inside the measurement window."""
        return [a for a in self.arrivals if self.t_density <= a.t <= self.t_end]
