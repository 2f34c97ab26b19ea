"""Streams of UAVs: the perpendicular-flow and array-flow test cases.

Perpendicular flow (2.5.2, Figs. 2.16 and 3.15): streams of UAVs cross at an
angle; with RCA-3D-O one stream climbs over the other. Array flow (3.6.4,
Figs. 3.16-3.18): rows of UAVs flying abreast meet head-on, some of them not
cooperating (they never deviate).

A stream enters rows of ``abreast`` UAVs on its *entry line*, the line through
``origin`` normal to its heading, ``spacing`` apart and centred on the origin,
one row every ``interval`` seconds from ``start``. Every UAV flies to its own
destination ``length`` ahead of its entry point along the stream heading, at
the entry altitude, and is removed when it arrives (no replacement).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from desim.world import World


@dataclass(frozen=True)
class Stream:
    """One stream of UAVs.

    Parameters
    ----------
    origin : ndarray, shape (3,), m
        Centre of the entry line.
    heading : float, rad
        Direction of flight, counter-clockwise from +x.
    length : float, m
        Distance each UAV flies to its destination.
    count : int
        Number of rows.
    speed, turn_rate_max, sensor_range : float
        m/s, rad/s, m.
    abreast : int
        UAVs side by side in a row.
    spacing : float, m
        Lateral distance between neighbours in a row.
    interval : float, s
        Time between rows.
    start : float, s
        Entry time of the first row.
    cooperative : bool
        False: the stream's UAVs never deviate to avoid others.
    arrival_radius : float, m, optional
        Distance to the destination that counts as arrival for this stream's
        UAVs (default: that of :class:`StreamFlights`).
    """

    origin: np.ndarray
    heading: float
    length: float
    count: int
    speed: float
    turn_rate_max: float
    sensor_range: float
    abreast: int = 1
    spacing: float = 0.0
    interval: float = 0.0
    start: float = 0.0
    cooperative: bool = True
    arrival_radius: float | None = None

    def __post_init__(self) -> None:
        if self.count < 1 or self.abreast < 1:
            raise ValueError("count and abreast must be at least 1")
        if not (self.length > 0 and self.speed > 0):
            raise ValueError("length and speed must be positive")

    @property
    def direction(self) -> np.ndarray:
        """Unit vector of flight (horizontal)."""
        return np.array([math.cos(self.heading), math.sin(self.heading), 0.0])

    def entry_points(self) -> np.ndarray:
        """Entry points of one row, shape (abreast, 3), m.

        Lane ``j`` sits ``(j - (abreast - 1) / 2) * spacing`` along the left
        normal of the heading: lane 0 is the rightmost.
        """
        left = np.array([-math.sin(self.heading), math.cos(self.heading), 0.0])
        offsets = (np.arange(self.abreast) - 0.5 * (self.abreast - 1)) * self.spacing
        return np.asarray(self.origin, dtype=float) + offsets[:, None] * left

    def row_times(self) -> np.ndarray:
        """Entry time of every row, s."""
        return self.start + self.interval * np.arange(self.count)


def ideal_flight_time(
    distance: float, arrival_radius: float, speed: float, dt: float, t_spawn: float
) -> float:
    """Flight time the arrival rule records for a UAV that never deviates, s.

    Arrival is checked at the ticks ``k * dt``; flying straight, the UAV is
    within ``arrival_radius`` from ``t_spawn + (distance - arrival_radius) / speed``
    on, so it arrives at the first tick at or after that. For a spawn on a
    tick this is the random-flights rule ``ceil((d - r) / (V dt)) * dt``.

    Parameters
    ----------
    distance, arrival_radius : float, m
    speed : float, m/s
    dt : float, s
    t_spawn : float, s

    Returns
    -------
    float, s

    Examples
    --------
    >>> ideal_flight_time(100.0, 10.0, 10.0, 1.0, 0.0)
    9.0
    >>> ideal_flight_time(100.0, 10.0, 10.0, 1.0, 0.5)
    9.5
    """
    due = t_spawn + max(0.0, distance - arrival_radius) / speed
    k = math.ceil(due / dt - 1e-9)
    return max(k * dt, t_spawn) - t_spawn


@dataclass
class StreamArrival:
    """One arrival: ``t`` (s), UAV id, stream, ideal and actual flight times (s), altitude (m)."""

    t: float
    uav: int
    stream: int
    ideal: float
    actual: float
    z: float
    dz_peak: float


@dataclass
class StreamFlights:
    """Enters, times and removes the UAVs of a set of streams.

    Parameters
    ----------
    streams : list of Stream
    arrival_radius : float, m, optional
        Distance to the destination that counts as arrival; default one step
        of travel of each UAV (``speed * dt``), as in random flights.

    Attributes
    ----------
    arrivals : list of StreamArrival
    spawned : int
    stream_of : dict of int to int
        Stream index of every UAV id entered.
    """

    streams: list[Stream]
    arrival_radius: float | None = None
    arrivals: list[StreamArrival] = field(default_factory=list)
    spawned: int = 0
    stream_of: dict[int, int] = field(default_factory=dict)

    def attach(self, world: World) -> None:
        """Register the per-UAV columns, one entry process per stream and the hooks."""
        f = world.fleet
        f.add_column("t_ideal", (), np.float64, np.nan)
        f.add_column("d_ideal", (), np.float64, np.nan)
        f.add_column("stream", (), np.int64, -1)
        f.add_column("arrival_radius", (), np.float64, np.nan)
        f.add_column("z_entry", (), np.float64, np.nan)
        f.add_column("dz_peak", (), np.float64, 0.0)
        for k, st in enumerate(self.streams):
            world.env.process(self._entries(world, k, st))
        world.add_hook(self._peaks)
        world.add_hook(self._arrivals)

    def _entries(self, world: World, k: int, st: Stream):
        points = st.entry_points()
        u = st.direction
        radius = st.arrival_radius or self.arrival_radius or st.speed * world.dt
        for row, t_row in enumerate(st.row_times().tolist()):
            if t_row > world.now:
                yield world.env.timeout(t_row - world.now)
            t = world.now
            ideal = ideal_flight_time(st.length, radius, st.speed, world.dt, t)
            for lane, p in enumerate(points):
                s = world.spawn(
                    pos=p, dest=p + st.length * u, heading=st.heading, vel=st.speed * u,
                    speed=st.speed, turn_rate_max=st.turn_rate_max,
                    sensor_range=st.sensor_range, cooperative=st.cooperative,
                    t_ideal=ideal, d_ideal=st.length / st.speed, stream=k,
                    arrival_radius=radius, z_entry=p[2],
                    trace_data={"stream": k, "row": row, "lane": lane},
                )
                self.stream_of[int(world.fleet.ids[s])] = k
                self.spawned += 1

    def _peaks(self, world: World, t: float) -> None:
        f = world.fleet
        s = f.live()
        dz = f.pos[s, 2] - f.z_entry[s]
        f.dz_peak[s] = np.where(np.abs(dz) > np.abs(f.dz_peak[s]), dz, f.dz_peak[s])

    def _arrivals(self, world: World, t: float) -> None:
        f = world.fleet
        done = f.at_destination(f.arrival_radius)
        for s in done.tolist():
            actual = t - float(f.t_spawn[s])
            uid, k = int(f.ids[s]), int(f.stream[s])
            self.arrivals.append(StreamArrival(
                t, uid, k, float(f.t_ideal[s]), actual, float(f.pos[s, 2]),
                float(f.dz_peak[s]),
            ))
            world.trace.event(
                t, "arrive", uav=uid,
                data={"flight_time": actual, "ideal_time": float(f.t_ideal[s]), "stream": k},
            )
        if done.size:
            world.remove(done)

    def altitudes(self, world: World) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per entered UAV: stream, final altitude and signed peak climb, m.

        Final altitude is the altitude at arrival, or now for a UAV still
        flying; the peak climb is the altitude change from entry of largest
        magnitude over its flight.
        """
        f = world.fleet
        s = f.live()
        stream = np.concatenate([[a.stream for a in self.arrivals], f.stream[s]])
        z = np.concatenate([[a.z for a in self.arrivals], f.pos[s, 2]])
        peak = np.concatenate([[a.dz_peak for a in self.arrivals], f.dz_peak[s]])
        return stream.astype(np.int64), z.astype(float), peak.astype(float)
