"""Crossing traffic in a square airspace (thesis 6.2.2, Fig. 6.12).

``count`` UAVs fly at once, each from a uniformly random point of one edge
(chosen uniformly) of a square of side ``side`` to a uniformly random point of
the opposite edge, and never deviate (``cooperative = False``). At the start
the tracks are already flown a uniformly random part of the way, so that the
airspace holds ``count`` UAVs from the first tick; a UAV that reaches its
destination (within one step of travel) is replaced at once by a new one on an
edge, so the number stays ``count``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from desim.world import World


@dataclass
class CrossTraffic:
    """Non-cooperating UAVs crossing a square.

    Parameters
    ----------
    count : int
        UAVs in the airspace at once.
    centre : ndarray, shape (2,), m
    side : float, m
    speed, turn_rate_max, sensor_range : float
        m/s, rad/s, m.
    """

    count: int
    centre: np.ndarray
    side: float
    speed: float
    turn_rate_max: float
    sensor_range: float
    spawned: int = 0

    def attach(self, world: World) -> None:
        """Fill the airspace and register the replacement hook."""
        self._rng = world.rng.get("traffic")
        self._ids: set[int] = set()
        for _ in range(self.count):
            self._spawn(world, float(self._rng.uniform(0.0, 1.0)))
        world.add_hook(self._arrivals)

    def _track(self) -> tuple[np.ndarray, np.ndarray]:
        h = 0.5 * self.side
        edge = int(self._rng.integers(4))
        a, b = self._rng.uniform(-h, h, size=2)
        # edges: 0 west, 1 east, 2 south, 3 north; fly to the opposite one
        start, end = {0: ((-h, a), (h, b)), 1: ((h, a), (-h, b)),
                      2: ((a, -h), (b, h)), 3: ((a, h), (b, -h))}[edge]
        c = np.asarray(self.centre, dtype=float)
        return c + np.array(start), c + np.array(end)

    def _spawn(self, world: World, progress: float = 0.0) -> None:
        start, end = self._track()
        d = end - start
        pos = start + progress * d
        s = world.spawn(
            pos=np.array([pos[0], pos[1], 0.0]), dest=np.array([end[0], end[1], 0.0]),
            heading=math.atan2(d[1], d[0]), speed=self.speed,
            turn_rate_max=self.turn_rate_max, sensor_range=self.sensor_range,
            cooperative=False,
        )
        self._ids.add(int(world.fleet.ids[s]))
        self.spawned += 1

    def _arrivals(self, world: World, t: float) -> None:
        f = world.fleet
        done = f.at_destination(self.speed * world.dt)
        if done.size == 0:
            return
        done = np.array([s for s in done.tolist() if int(f.ids[s]) in self._ids], np.int64)
        if done.size == 0:
            return
        for s in done.tolist():
            self._ids.discard(int(f.ids[s]))
            world.trace.event(t, "arrive", uav=int(f.ids[s]))
        world.remove(done)
        for _ in range(done.size):
            self._spawn(world)
