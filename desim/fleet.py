"""Fleet state as struct-of-arrays: every per-UAV quantity lives here, once.

Rows are *slots*. A spawned UAV takes a free slot (the lowest one); a removed
UAV frees its slot. Behaviours and models work on index arrays of live slots
(``fleet.live()``), never on Python lists of UAV objects.

Other modules register extra per-UAV columns with :meth:`Fleet.add_column`
(resources, coalition membership, ...), so spawning and removal cascade to
them without this module knowing about them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from desim.jit import kernel
from desim.sensing import pairs_within
from desim.vectors import sq_norms

#: Behaviour modes, stored in ``Fleet.mode`` (int8).
MODE_IDLE = 0
MODE_HOMING = 1
MODE_AVOIDING = 2
MODE_SEARCH = 3
MODE_PROSECUTE = 4
MODE_RENDEZVOUS = 5
MODE_NAMES = {
    MODE_IDLE: "idle",
    MODE_HOMING: "homing",
    MODE_AVOIDING: "avoiding",
    MODE_SEARCH: "search",
    MODE_PROSECUTE: "prosecute",
    MODE_RENDEZVOUS: "rendezvous",
}


@dataclass(frozen=True)
class _Column:
    shape: tuple[int, ...]
    dtype: Any
    fill: Any


class Fleet:
    """Per-UAV state arrays, indexed by slot.

    Attributes
    ----------
    pos : ndarray, shape (cap, 3), m
        Position at the last tick ``t_tick``.
    vel : ndarray, shape (cap, 3), m/s
        Velocity at the last tick.
    heading : ndarray, shape (cap,), rad
        Heading in the horizontal plane, counter-clockwise from +x.
    speed : ndarray, shape (cap,), m/s
        Airspeed magnitude.
    turn_rate_max : ndarray, shape (cap,), rad/s
        Maximum turn rate; the minimum turn radius is ``speed / turn_rate_max``.
    sensor_range : ndarray, shape (cap,), m
    dest : ndarray, shape (cap, 3), m
        Destination (NaN when the UAV has none).
    cooperative : ndarray of bool
        A non-cooperating UAV never deviates to avoid others.
    alive : ndarray of bool
        Slot holds a flying UAV.
    mode : ndarray of int8
        Last applied behaviour (``MODE_*``).
    ids : ndarray of int64
        The UAV's id as the scenario gives it (-1 for a free slot).
    t_spawn : ndarray, s
        Time the UAV entered.
    """

    # the built-in columns (arrays set by add_column), declared for type checkers
    pos: np.ndarray
    vel: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    turn_rate_max: np.ndarray
    sensor_range: np.ndarray
    dest: np.ndarray
    cooperative: np.ndarray
    alive: np.ndarray
    mode: np.ndarray
    ids: np.ndarray
    t_spawn: np.ndarray

    if TYPE_CHECKING:  # pragma: no cover
        def __getattr__(self, name: str) -> np.ndarray:
            """A column registered by another module (``cmd``, ``resources``, ...)."""
            ...

    def __init__(self, capacity: int = 16) -> None:
        self._columns: dict[str, _Column] = {}
        self._cap = max(int(capacity), 1)
        self.t_tick = 0.0
        self._next_id = 1
        self._slot_of: dict[int, int] = {}
        self._changes = 0  # spawns and removals, for the cached k-d tree
        self._tree: tuple[tuple[Any, ...], np.ndarray, Any] | None = None
        # the tick's close pairs: (state key, radius searched, pairs), and the
        # largest radius asked for at this state and at the one before
        self._pairs: tuple[tuple[Any, ...], float, np.ndarray] | None = None
        self._asked: tuple[Any, float, float] = (None, 0.0, 0.0)
        self._live: tuple[tuple[int, int], np.ndarray] | None = None
        self.add_column("pos", (3,), np.float64, 0.0)
        self.add_column("vel", (3,), np.float64, 0.0)
        self.add_column("heading", (), np.float64, 0.0)
        self.add_column("speed", (), np.float64, 0.0)
        self.add_column("turn_rate_max", (), np.float64, 0.0)
        self.add_column("sensor_range", (), np.float64, 0.0)
        self.add_column("dest", (3,), np.float64, np.nan)
        self.add_column("cooperative", (), np.bool_, True)
        self.add_column("alive", (), np.bool_, False)
        self.add_column("mode", (), np.int8, MODE_IDLE)
        self.add_column("ids", (), np.int64, -1)
        self.add_column("t_spawn", (), np.float64, np.nan)

    # -- columns -----------------------------------------------------------
    def add_column(self, name: str, shape: tuple[int, ...], dtype: Any, fill: Any) -> None:
        """Register a per-UAV column ``name`` of trailing ``shape``.

        Parameters
        ----------
        name : str
            Attribute name on the fleet.
        shape : tuple of int
            Shape of one UAV's entry (``()`` for a scalar).
        dtype : numpy dtype
        fill : scalar
            Value of free slots and the default for new UAVs.
        """
        if name in self._columns:
            raise ValueError(f"fleet column {name!r} exists already")
        self._columns[name] = _Column(tuple(shape), dtype, fill)
        setattr(self, name, np.full((self._cap, *shape), fill, dtype=dtype))

    @property
    def columns(self) -> tuple[str, ...]:
        """Names of all per-UAV columns."""
        return tuple(self._columns)

    @property
    def capacity(self) -> int:
        return self._cap

    def _grow(self, need: int) -> None:
        cap = self._cap
        while cap < need:
            cap *= 2
        if cap == self._cap:
            return
        for name, col in self._columns.items():
            old = getattr(self, name)
            new = np.full((cap, *col.shape), col.fill, dtype=col.dtype)
            new[: self._cap] = old
            setattr(self, name, new)
        self._cap = cap

    # -- membership --------------------------------------------------------
    def live(self) -> np.ndarray:
        """Slots of the UAVs flying now, ascending (int64 array, read-only).

        Cached until the next spawn or removal: the tick path asks for it many
        times per tick.
        """
        key = (self._changes, id(self.alive))
        if self._live is None or self._live[0] != key:
            slots = np.flatnonzero(self.alive)
            slots.setflags(write=False)
            self._live = (key, slots)
        return self._live[1]

    def __len__(self) -> int:
        return int(np.count_nonzero(self.alive))

    @property
    def changes(self) -> int:
        """Number of spawns and removals so far (what caches of the live set key on)."""
        return self._changes

    def slot(self, uav_id: int) -> int:
        """Slot of the live UAV with scenario id ``uav_id``."""
        try:
            return self._slot_of[int(uav_id)]
        except KeyError:
            raise KeyError(f"no live UAV with id {uav_id}") from None

    def spawn(self, t: float, **values: Any) -> int:
        """Add one UAV and return its slot.

        Parameters
        ----------
        t : float, s
            Spawn time.
        **values
            Column values; ``id`` sets the UAV id (default: next free number,
            starting at 1). ``heading`` and ``speed`` set ``vel`` when ``vel``
            is not given.

        Returns
        -------
        int
            The slot.
        """
        uav_id = values.pop("id", None)
        if uav_id is None:
            while self._next_id in self._slot_of:
                self._next_id += 1
            uav_id = self._next_id
            self._next_id += 1
        uav_id = int(uav_id)
        if uav_id in self._slot_of:
            raise ValueError(f"UAV id {uav_id} is flying already")
        free = np.flatnonzero(~self.alive)
        if free.size == 0:
            self._grow(self._cap + 1)
            free = np.flatnonzero(~self.alive)
        s = int(free[0])
        for name, col in self._columns.items():
            getattr(self, name)[s] = col.fill
        unknown = set(values) - set(self._columns)
        if unknown:
            raise KeyError(f"unknown fleet columns: {sorted(unknown)}")
        for name, v in values.items():
            getattr(self, name)[s] = v
        if "vel" not in values:
            h, v = self.heading[s], self.speed[s]
            self.vel[s] = (v * np.cos(h), v * np.sin(h), 0.0)
        self.ids[s] = uav_id
        self._changes += 1
        self.alive[s] = True
        self.t_spawn[s] = t
        self._slot_of[uav_id] = s
        return s

    def remove(self, slots: np.ndarray | int) -> None:
        """Remove the UAVs in ``slots``; their slots become free."""
        for s in np.atleast_1d(np.asarray(slots, dtype=np.int64)):
            if self.alive[s]:
                self._changes += 1
                self._slot_of.pop(int(self.ids[s]), None)
                self.alive[s] = False
                self.ids[s] = -1

    def at_destination(self, radius: float | np.ndarray, *,
                       horizontal: bool = False) -> np.ndarray:
        """Live slots within ``radius`` (m; a scalar or one per slot) of their destination.

        ``horizontal``: the distance in the horizontal plane (x, y) only, so a
        UAV directly above or below its destination is at it.
        """
        slots = self.live()
        if slots.size == 0:
            return slots
        if isinstance(radius, float | int):  # one compiled pass while every gap is level
            out = np.empty(slots.size, np.int64)
            k = _level_within(self.pos, self.dest, slots, float(radius), horizontal, out)
            if k >= 0:
                return out[:k]
        gap = self.pos[slots] - self.dest[slots]
        if horizontal:
            gap[:, 2] = 0.0
        r = np.asarray(radius, dtype=float)
        r = r[slots] if r.ndim else r
        return slots[sq_norms(gap) <= r**2]

    def live_tree(self) -> tuple[np.ndarray, Any]:
        """Live slots and a :class:`scipy.spatial.cKDTree` of their positions at the tick.

        Built once per fleet state and shared by everything that searches
        neighbours at a tick (sensing, near misses, separation), so no tick
        builds the same tree twice. The state is identified by the tick time and
        the count of spawns and removals (positions change only when the model
        integrates to a new tick, or on a spawn).
        """
        from scipy.spatial import cKDTree

        key = self._state_key()
        if self._tree is None or self._tree[0] != key:
            slots = self.live()
            self._tree = (key, slots, cKDTree(self.pos[slots]))
        return self._tree[1], self._tree[2]

    def _state_key(self) -> tuple[Any, ...]:
        """What identifies the fleet's positions at a tick (see :meth:`live_tree`)."""
        return (self.t_tick, self._changes, id(self.pos))

    def live_pairs(self, r: float) -> tuple[np.ndarray, np.ndarray]:
        """Live slots and the pairs of them within ``r`` (m) of each other at the tick.

        The pairs ``(a, b)``, ``a < b``, index the slots (as
        :func:`desim.sensing.close_pairs` on :meth:`live_tree`, in no particular
        order), with the squared distance, summed over the components in order,
        at most ``r**2``. Everything that asks at one fleet state shares one
        search of the tree: it is made at the largest radius asked for at the
        state before (the near-miss metric asks before sensing does, at a
        smaller radius), and the pairs of a smaller radius are filtered from it.
        """
        slots, tree = self.live_tree()
        key = self._state_key()
        r = float(r)
        state, asked, before = self._asked
        if state != key:
            state, asked, before = key, 0.0, asked
        self._asked = (state, max(asked, r), before)
        cached = self._pairs
        if cached is None or cached[0] != key or cached[1] < r:
            radius = max(r, before)
            cached = self._pairs = (key, radius, tree.query_pairs(radius, output_type="ndarray"))
        pairs = cached[2]
        if cached[1] > r and pairs.size:
            out = np.empty_like(pairs, dtype=np.int64)
            pairs = out[:pairs_within(self.pos, slots, pairs, r * r, out)]
        return slots, pairs

    # -- geometry ----------------------------------------------------------
    def positions_at(self, t: float, slots: np.ndarray | None = None) -> np.ndarray:
        """Positions extrapolated from the last tick with the current velocity.

        Parameters
        ----------
        t : float, s
            Time of interest (normally between two ticks).
        slots : ndarray of int, optional
            Which UAVs; all slots when omitted.

        Returns
        -------
        ndarray, shape (n, 3), m
        """
        h = t - self.t_tick
        if slots is None:
            return self.pos.copy() if h == 0.0 else self.pos + self.vel * h
        return self.pos[slots] if h == 0.0 else self.pos[slots] + self.vel[slots] * h

    def offsets_at(self, t: float, slot: int, slots: np.ndarray) -> np.ndarray:
        """Positions of ``slots`` relative to ``slot`` at ``t``, from one lookup.

        The same values as ``positions_at(t, slots) - positions_at(t, slot)``.

        Returns
        -------
        ndarray, shape (len(slots), 3), m
        """
        at = np.empty(len(slots) + 1, dtype=np.int64)  # ``slot`` first, then ``slots``
        at[0] = slot
        at[1:] = slots
        p = self.positions_at(t, at)
        return p[1:] - p[0]

    @property
    def r_min(self) -> np.ndarray:
        """Minimum turn radius per slot, m (``speed / turn_rate_max``)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.speed / self.turn_rate_max


@kernel
def _level_within(pos, dest, slots, r, horizontal, out):  # pragma: no cover - compiled
    """The slots within ``r`` of their destination, into ``out``; their count.

    -1 (nothing decided) as soon as a gap has a vertical part and
    ``horizontal`` is False: the array code then decides, with
    :func:`desim.vectors.sq_norms`. A level gap's two squares have one sum, so
    the test is the one of the array code.
    """
    r2 = r * r
    k = 0
    for q in range(slots.size):
        s = slots[q]
        if not horizontal and pos[s, 2] - dest[s, 2] != 0.0:
            return -1
        g0 = pos[s, 0] - dest[s, 0]
        g1 = pos[s, 1] - dest[s, 1]
        if g0 * g0 + g1 * g1 <= r2:
            out[k] = s
            k += 1
    return k
