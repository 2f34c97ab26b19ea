"""Targets of a search-and-prosecute mission (thesis 4.1, 5.1.2, 5.5.2).

Struct-of-arrays like the fleet; all motion is vectorised. Three kinds of
motion:

* ``stationary``;
* ``constant``: constant velocity; at the region's boundary the target turns
  back in (its velocity component across the boundary is reversed);
* ``manoeuvring`` (5.1.2, 5.5.2): straight at its speed for a random time up to
  ``straight_max`` (5 s), then a turn of radius ``turn_radius`` (100 m), left or
  right at random, for a random time up to ``turn_max`` (3 s); repeat. At the
  boundary it turns back in as above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from desim.jit import kernel

STATIONARY, CONSTANT, MANOEUVRING = 0, 1, 2
MOTIONS = {"stationary": STATIONARY, "constant": CONSTANT, "manoeuvring": MANOEUVRING}


@dataclass
class Region:
    """Axis-aligned rectangle ``[x_min, x_max] x [y_min, y_max]``, m."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)``."""
        return (self.x_min, self.y_min, self.x_max, self.y_max)

    @property
    def centre(self) -> np.ndarray:
        return np.array([(self.x_min + self.x_max) / 2, (self.y_min + self.y_max) / 2])

    def inside(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Which points lie at least ``margin`` m inside the region."""
        xy = np.atleast_2d(xy)
        return ((xy[:, 0] >= self.x_min + margin) & (xy[:, 0] <= self.x_max - margin)
                & (xy[:, 1] >= self.y_min + margin) & (xy[:, 1] <= self.y_max - margin))


class Targets:
    """All targets of a mission.

    Parameters
    ----------
    ids : sequence of int
    pos : array_like, shape (n, 2), m
    motion : sequence of int
        ``STATIONARY``, ``CONSTANT`` or ``MANOEUVRING`` per target.
    speed : array_like, m/s
    heading : array_like, rad
    requires : array_like, shape (n, k)
        Resource requirement vectors ``R^Tj`` (Eq. 4.2).
    region : Region
    straight_max, turn_max : float, s
        Bounds of the random straight and turning intervals of a manoeuvring target.
    turn_radius : float, m
        Radius of a manoeuvring target's turns.
    rng : numpy.random.Generator
        The ``targets`` stream.
    """

    def __init__(self, ids, pos, motion, speed, heading, requires, region: Region, *,
                 rng: np.random.Generator, straight_max: float = 5.0, turn_max: float = 3.0,
                 turn_radius: float = 100.0) -> None:
        self.ids = np.asarray(ids, dtype=np.int64)
        n = self.ids.size
        self.pos = np.asarray(pos, dtype=float).reshape(n, 2).copy()
        self.motion = np.asarray(motion, dtype=np.int8).reshape(n)
        self.speed = np.asarray(speed, dtype=float).reshape(n).copy()
        self.heading = np.asarray(heading, dtype=float).reshape(n).copy()
        self.requires = np.asarray(requires, dtype=float).reshape(n, -1).copy()
        self.remaining = self.requires.copy()
        self.alive = np.ones(n, dtype=bool)
        self.t_destroyed = np.full(n, np.nan)
        self.region = region
        self.rng = rng
        self.straight_max, self.turn_max, self.turn_radius = straight_max, turn_max, turn_radius
        self.turning = np.zeros(n, dtype=bool)
        self.turn_sign = np.ones(n)
        self.timer = np.where(self.motion == MANOEUVRING,
                              rng.uniform(0.0, straight_max, size=n), np.inf)
        self._index = {int(t): k for k, t in enumerate(self.ids)}
        self._vel_key: tuple[bytes, bytes, bytes] | None = None
        self._vel = np.zeros((n, 2))
        self._moving = self.motion != STATIONARY
        self._manoeuvring = self.motion == MANOEUVRING
        self._any_manoeuvring = bool(self._manoeuvring.any())
        self._any_moving = bool(self._moving.any())

    def __len__(self) -> int:
        return int(self.ids.size)

    def index(self, target_id: int) -> int:
        """Row of target ``target_id``."""
        return self._index[int(target_id)]

    @property
    def vel(self) -> np.ndarray:
        """Velocities, shape (n, 2), m/s (zero for stationary and destroyed targets)."""
        key = (self.heading.tobytes(), self.speed.tobytes(), self.alive.tobytes())
        if self._vel_key != key:
            v = self.speed * self.alive * (self.motion != STATIONARY)
            self._vel = np.stack([v * np.cos(self.heading), v * np.sin(self.heading)], axis=1)
            self._vel_key = key
        return self._vel

    def step(self, dt: float) -> None:
        """Advance every live target by ``dt`` s."""
        if self._any_manoeuvring:
            man = self._manoeuvring & self.alive
            self.timer[man] -= dt
            flip = man & (self.timer <= 0.0)
            if flip.any():
                k = np.flatnonzero(flip)
                start_turn = ~self.turning[k]
                self.turning[k] = start_turn
                self.turn_sign[k] = np.where(self.rng.random(k.size) < 0.5, 1.0, -1.0)
                self.timer[k] = np.where(start_turn,
                                         self.rng.uniform(0.0, self.turn_max, k.size),
                                         self.rng.uniform(0.0, self.straight_max, k.size))
            turn = man & self.turning
            self.heading[turn] += (self.turn_sign[turn] * self.speed[turn]
                                   / self.turn_radius * dt)
        if self._any_moving:
            r = self.region
            _advance(self.pos, self.heading, self.speed, self.alive, self._moving, float(dt),
                     r.x_min, r.y_min, r.x_max, r.y_max)

    def hit(self, k: int, resources: np.ndarray) -> bool:
        """Apply a strike with ``resources`` to target row ``k``; True when destroyed."""
        self.remaining[k] = np.maximum(self.remaining[k] - resources[: self.remaining.shape[1]],
                                       0.0)
        if self.motion[k] == MANOEUVRING and self.alive[k]:
            # 5.5.2: a hit target slows down by a random amount and turns at random
            self.speed[k] *= self.rng.uniform(0.5, 1.0)
            self.heading[k] += self.rng.uniform(-np.pi, np.pi)
        return not np.any(self.remaining[k] > 1e-9)


@kernel
def _advance(pos, heading, speed, alive, moving, dt, x_min, y_min, x_max, y_max):
    """Move the live moving targets along their headings for ``dt`` s, then turn back
    in every target past the boundary and heading out (its velocity component across
    that edge reversed). In place (compiled; see :mod:`desim.jit`)."""  # pragma: no cover
    for k in range(heading.size):
        c, s = math.cos(heading[k]), math.sin(heading[k])
        if alive[k] and moving[k]:
            pos[k, 0] += speed[k] * c * dt
            pos[k, 1] += speed[k] * s * dt
        x, y = pos[k, 0], pos[k, 1]
        out_x = (x < x_min and c < 0) or (x > x_max and c > 0)
        out_y = (y < y_min and s < 0) or (y > y_max and s > 0)
        if out_x or out_y:
            heading[k] = math.atan2(-s if out_y else s, -c if out_x else c)
