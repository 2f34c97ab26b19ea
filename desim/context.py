"""What behaviours see during one tick."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from desim.fleet import Fleet
from desim.sensing import DENSE_MAX, Sensed, sense


@dataclass
class TickContext:
    """One tick's consistent view of the fleet.

    Attributes
    ----------
    t : float, s
    dt : float, s
    fleet : Fleet
    slots : ndarray of int
        Live slots at the start of the tick; behaviours address UAVs by row
        in this array.
    sensor_rng : numpy.random.Generator
        Stream for measurement noise.
    sigma_pos : float, m
    sigma_heading : float, rad
    sensing_wall : float, s
        Wall time the neighbour search took (0 until :meth:`sensed` runs).
    """

    t: float
    dt: float
    fleet: Fleet
    slots: np.ndarray
    sensor_rng: np.random.Generator | None = None
    sigma_pos: float = 0.0
    sigma_heading: float = 0.0
    sensing_wall: float = 0.0
    _sensed: Sensed | None = field(default=None, repr=False)
    _r_min: np.ndarray | None = field(default=None, repr=False)

    @property
    def r_min(self) -> np.ndarray:
        """Minimum turn radius per fleet slot, m (:attr:`desim.fleet.Fleet.r_min`).

        Computed once per tick: speeds and turn rates change between ticks (in
        the hooks), not while the behaviours decide.
        """
        if self._r_min is None:
            self._r_min = self.fleet.r_min
        return self._r_min

    @property
    def pos(self) -> np.ndarray:
        """True positions of ``slots``, shape (n, 3), m."""
        return self.fleet.pos[self.slots]

    @property
    def vel(self) -> np.ndarray:
        """True velocities of ``slots``, shape (n, 3), m/s."""
        return self.fleet.vel[self.slots]

    def sensed(self) -> Sensed:
        """Perceived neighbour pairs (computed once per tick, with noise)."""
        if self._sensed is None:
            t0 = time.perf_counter()
            f, s = self.fleet, self.slots
            ranges = f.sensor_range[s]
            pairs = None
            if s.size > DENSE_MAX:  # a small fleet is searched without a tree
                live, found = f.live_pairs(float(ranges.max()))  # the tick's shared search
                if live is s or np.array_equal(live, s):
                    pairs = found
            self._sensed = sense(
                f.pos[s], f.vel[s], ranges,
                sigma_pos=self.sigma_pos, sigma_heading=self.sigma_heading,
                rng=self.sensor_rng, pairs=pairs,
            )
            self.sensing_wall = time.perf_counter() - t0
        return self._sensed
