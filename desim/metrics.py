"""Safety and efficiency metrics measured on the true state (thesis 2.5.1)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from desim.jit import kernel
from desim.sensing import DENSE_MAX, close_pairs

if TYPE_CHECKING:  # pragma: no cover
    from desim.world import World


def pair_keys(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """One int64 key per UAV pair: ``lo << 32 | hi`` for ids ``lo < hi``."""
    return (np.asarray(lo, dtype=np.int64) << 32) | np.asarray(hi, dtype=np.int64)


class NearMissMonitor:
    """Counts entries of UAV pairs into the near-miss ball (Rnm, 5 mi in Ch. 2).

    A pair counts once each time it comes inside the radius, not once per
    step it stays inside (docs/MODEL.md). Every entry is traced as ``near_miss``
    (``uav`` < ``other``; data: ``distance`` and the pair's midpoint ``x, y, z``,
    m); only entries inside the measurement
    window count in :attr:`count`.

    Parameters
    ----------
    radius : float, m
        Near-miss radius (a ball in 3-D, a disc for planar fleets).
    window : (float, float), s
        Measurement window ``[start, end]``.
    kind : str
        Trace event kind of an entry (``collision`` for a collision ball).
    select : callable, optional
        ``select(world, slot_a, slot_b) -> bool array``: which pairs (by fleet
        slot) to watch; the others are neither traced nor counted. Default: all.
    """

    def __init__(
        self, radius: float, window: tuple[float, float] = (0.0, np.inf), *,
        kind: str = "near_miss", select=None,
    ) -> None:
        self.select = select
        self.radius = float(radius)
        self.kind = str(kind)
        self.window = (float(window[0]), float(window[1]))
        self.count = 0
        self.total = 0
        self._inside = np.empty(0, np.int64)
        self._window: list[np.ndarray] = []

    def __call__(self, world: World, t: float) -> None:
        f = world.fleet
        slots = f.live()
        if slots.size < 2:
            self._inside = np.empty(0, np.int64)
            return
        if slots.size > DENSE_MAX:  # the tick's shared search of the live positions
            slots, pairs = f.live_pairs(self.radius)
            pos = f.pos[slots]
        else:
            pos = f.pos[slots]
            pairs = close_pairs(pos, self.radius)
        if pairs.size == 0:
            self._inside = np.empty(0, np.int64)
            return
        ids = f.ids[slots]
        if self.select is None:  # keys, their order and the entries in one compiled pass
            keys, order = np.empty(pairs.shape[0], np.int64), np.empty(pairs.shape[0], np.int64)
            k = _entries(np.ascontiguousarray(pairs, dtype=np.int64), ids, self._inside, keys,
                         order)
            self._inside = keys
            if k:
                self._record(world, t, pos, pairs, ids, order[:k])
            return
        a, b = ids[pairs[:, 0]], ids[pairs[:, 1]]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        watch = np.asarray(self.select(world, slots[pairs[:, 0]], slots[pairs[:, 1]]),
                           dtype=bool)
        pairs, lo, hi = pairs[watch], lo[watch], hi[watch]
        if pairs.size == 0:
            self._inside = np.empty(0, np.int64)
            return
        keys = pair_keys(lo, hi)
        new = _absent(keys, self._inside)
        self._inside = np.sort(keys)
        if not new.any():
            return
        self._record(world, t, pos, pairs, ids, np.flatnonzero(new)[np.argsort(keys[new])])

    def _record(self, world: World, t: float, pos: np.ndarray, pairs: np.ndarray,
                ids: np.ndarray, order: np.ndarray) -> None:
        """Trace and count the entries ``pairs[order]`` (in the order of their keys)."""
        a, b = ids[pairs[order, 0]], ids[pairs[order, 1]]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        pa, pb = pos[pairs[order, 0]], pos[pairs[order, 1]]
        mid = 0.5 * (pa + pb)
        world.trace.events(
            t, self.kind, lo, hi,
            fields={"distance": np.linalg.norm(pa - pb, axis=1),
                    "x": mid[:, 0], "y": mid[:, 1], "z": mid[:, 2]},
        )
        self.total += order.size
        if self.window[0] <= t <= self.window[1]:
            self.count += order.size
            self._window.append(pair_keys(lo, hi))

    def window_keys(self) -> np.ndarray:
        """The pair (:func:`pair_keys`) of every entry counted in :attr:`count`, in order."""
        return np.concatenate(self._window) if self._window else np.empty(0, np.int64)


@kernel
def _entries(pairs, ids, inside, keys, order):  # pragma: no cover - compiled
    """Sorted pair keys into ``keys``; the pairs not in ``inside``, by key, into ``order``.

    ``pairs`` are rows of ``ids`` (distinct), ``inside`` the sorted keys of the
    last tick (:func:`pair_keys`); returns how many pairs entered.
    """
    m = pairs.shape[0]
    raw = np.empty(m, np.int64)
    for q in range(m):
        a = ids[pairs[q, 0]]
        b = ids[pairs[q, 1]]
        raw[q] = (min(a, b) << 32) | max(a, b)
    by_key = np.argsort(raw)
    k = 0
    for r in range(m):
        q = by_key[r]
        key = raw[q]
        keys[r] = key
        at = np.searchsorted(inside, key)
        if at == inside.size or inside[at] != key:
            order[k] = q
            k += 1
    return k


def _absent(keys: np.ndarray, sorted_keys: np.ndarray) -> np.ndarray:
    """``~np.isin(keys, sorted_keys)`` for sorted, distinct ``sorted_keys``, by bisection."""
    if sorted_keys.size == 0:
        return np.ones(keys.size, dtype=bool)
    at = np.minimum(np.searchsorted(sorted_keys, keys), sorted_keys.size - 1)
    return sorted_keys[at] != keys


@kernel
def _closest(pos, slots):  # pragma: no cover - compiled
    """The nearest pair of the rows ``slots`` of ``pos``, as a k-d tree's query for
    two neighbours names it (:class:`MinSeparation`): for each row the distance to
    its nearest other row, ``sqrt`` of the squares added in coordinate order (the
    tree's sum); the first row with the least such distance, and its nearest row.

    Returns ``(distance, row, other, unique)``: ``unique`` is False when that row
    has two nearest rows at the same distance, the distance is 0, or no distance
    is a number, where the tree's choice is its own and the caller asks the tree.
    """
    n = slots.size
    best = np.inf
    row = -1
    other = -1
    unique = True
    for a in range(n):
        pa = slots[a]
        near = np.inf
        nb = -1
        tie = False
        for b in range(n):
            if b == a:
                continue
            pb = slots[b]
            d2 = 0.0
            for c in range(pos.shape[1]):
                e = pos[pb, c] - pos[pa, c]
                d2 += e * e
            d = np.sqrt(d2)
            if d < near:
                near = d
                nb = b
                tie = False
            elif d == near:
                tie = True
        if near < best:
            best = near
            row = a
            other = nb
            unique = not tie
    return best, row, other, unique and best > 0.0 and row >= 0


class MinSeparation:
    """The least distance between any two UAVs over a run (at the ticks).

    One :class:`scipy.spatial.cKDTree` nearest-neighbour query per tick, no
    pairwise loop; a fleet of at most :data:`~desim.sensing.DENSE_MAX` UAVs
    takes one compiled pass over its pairs instead (:func:`_closest`), which
    names the tree's pair and distance (tested), and asks the tree only where
    its choice is its own (two nearest at one distance, or UAVs at one point).

    Attributes
    ----------
    distance : float, m
        Least separation seen (inf while fewer than two UAVs flew together).
    t : float, s
        Tick at which it was seen (NaN if never).
    pair : (int, int)
        The two UAV ids, lower first ((-1, -1) if never).
    """

    def __init__(self) -> None:
        self.distance = float("inf")
        self.t = float("nan")
        self.pair = (-1, -1)

    def __call__(self, world: World, t: float) -> None:
        f = world.fleet
        slots = f.live()
        if slots.size < 2:
            return
        if slots.size <= DENSE_MAX:
            dist, i, k, unique = _closest(f.pos, slots)
            if unique:
                self._seen(f, t, float(dist), slots[i], slots[k])
                return
        slots, tree = f.live_tree()
        pos = f.pos[slots]
        d, j = tree.query(pos, k=2)
        i = int(np.argmin(d[:, 1]))
        self._seen(f, t, float(d[i, 1]), slots[i], slots[j[i, 1]])

    def _seen(self, f: Any, t: float, distance: float, a: int, b: int) -> None:
        """Keep slots ``a`` and ``b`` at ``distance`` (m) at ``t`` if nearer than before."""
        if distance < self.distance:
            a, b = int(f.ids[a]), int(f.ids[b])
            self.distance = distance
            self.t = float(t)
            self.pair = (min(a, b), max(a, b))


def efficiency(ideal: np.ndarray, actual: np.ndarray) -> float:
    """Efficiency in percent, Eq. (2.17): ``100 * mean(T_ideal / T_actual)``.

    Parameters
    ----------
    ideal, actual : array_like, s
        Ideal and actual flight times of the UAVs that arrived.

    Returns
    -------
    float
        NaN when no UAV arrived.
    """
    ideal = np.asarray(ideal, dtype=float)
    actual = np.asarray(actual, dtype=float)
    if ideal.size == 0:
        return float("nan")
    return float(100.0 * np.mean(ideal / actual))
