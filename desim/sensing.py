"""What each UAV perceives of its neighbours (thesis 2.1.1, 2.5.1 noise studies).

Neighbours are found with one :class:`scipy.spatial.cKDTree` per tick; a fleet
of at most :data:`DENSE_MAX` UAVs, for which building the tree costs more than
the search, by one compiled pass over its pairs, which finds the same pairs
(:func:`close_pairs`). Avoidance laws receive *perceived* relative states (with the
optional measurement noise of Tables 2.3-2.4); metrics use the truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from scipy.spatial import cKDTree

from desim.jit import kernel
from desim.vectors import sq_norms


@dataclass(frozen=True)
class Sensed:
    """Directed neighbour pairs ``i -> j`` (``j`` within ``i``'s sensor range).

    All arrays have one entry per pair, sorted by ``i`` then ``j``; ``i`` and
    ``j`` index the ``slots`` array the pairs were computed for (local rows,
    not fleet slots).

    Attributes
    ----------
    i, j : ndarray of int64
        Local row of the observer and of the observed UAV.
    dp : ndarray, shape (n_pairs, 3), m
        Perceived ``p_j - p_i``.
    vj : ndarray, shape (n_pairs, 3), m/s
        Perceived velocity of ``j``.
    """

    i: np.ndarray
    j: np.ndarray
    dp: np.ndarray
    vj: np.ndarray

    def __len__(self) -> int:
        return int(self.i.size)


#: Fleets of at most this many UAVs are searched by a compiled pass over all pairs
#: instead of a k-d tree: at that size building the tree costs more than the pass.
DENSE_MAX = 64


def close_pairs(pos: np.ndarray, r: float, tree: cKDTree | None = None) -> np.ndarray:
    """All pairs ``(a, b)``, ``a < b``, of rows of ``pos`` with ``|p_a - p_b| <= r``.

    The pairs of :meth:`scipy.spatial.cKDTree.query_pairs` (in its order, which
    is no particular one); for at most :data:`DENSE_MAX` rows the same pairs
    from one compiled pass, in lexicographic order. Both test the squared
    distance, summed over the components in order, against ``r**2``.

    Parameters
    ----------
    pos : ndarray, shape (n, d), m
    r : float, m
    tree : cKDTree, optional
        A tree already built on ``pos`` (used above :data:`DENSE_MAX` rows).

    Returns
    -------
    ndarray of int, shape (k, 2)
    """
    if pos.shape[0] <= DENSE_MAX:
        out = np.empty((pos.shape[0] * (pos.shape[0] - 1) // 2, 2), np.int64)
        return out[: _all_pairs_within(np.ascontiguousarray(pos, dtype=np.float64),
                                        float(r), out)]
    if tree is None:
        from scipy.spatial import cKDTree

        tree = cKDTree(pos)
    return tree.query_pairs(r, output_type="ndarray")


@kernel
def _all_pairs_within(pos, r, out):  # pragma: no cover - compiled
    """Pairs ``a < b`` with ``sum_c (p_a,c - p_b,c)^2 <= r^2``, into ``out``; their count."""
    n, dim = pos.shape
    r2 = r * r
    k = 0
    for a in range(n):
        for b in range(a + 1, n):
            d2 = 0.0
            for c in range(dim):
                e = pos[a, c] - pos[b, c]
                d2 += e * e
            if d2 <= r2:
                out[k, 0] = a
                out[k, 1] = b
                k += 1
    return k


@kernel
def pairs_within(pos, slots, pairs, r2, out):  # pragma: no cover - compiled
    """The pairs (rows of ``slots``) with ``sum_c (p_a,c - p_b,c)^2 <= r2``, into ``out``.

    The squares are summed over the components in order, as the k-d tree does
    (:func:`close_pairs`); returns how many pairs were kept.
    """
    k = 0
    for q in range(pairs.shape[0]):
        a = slots[pairs[q, 0]]
        b = slots[pairs[q, 1]]
        d2 = 0.0
        for c in range(pos.shape[1]):
            e = pos[a, c] - pos[b, c]
            d2 += e * e
        if d2 <= r2:
            out[k, 0] = pairs[q, 0]
            out[k, 1] = pairs[q, 1]
            k += 1
    return k


def directed_pairs(
    pos: np.ndarray, ranges: np.ndarray, tree: cKDTree | None = None,
    pairs: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """All ordered pairs ``(i, j)``, ``i != j``, with ``|p_i - p_j| <= ranges[i]``.

    Parameters
    ----------
    pos : ndarray, shape (n, d), m
    ranges : ndarray, shape (n,), m
        Sensor range of each observer.
    tree : cKDTree, optional
        A tree already built on ``pos`` (see :meth:`desim.fleet.Fleet.live_tree`);
        fleets of at most :data:`DENSE_MAX` UAVs do without (:func:`close_pairs`).
    pairs : ndarray of int, shape (k, 2), optional
        The pairs :func:`close_pairs` gives at ``ranges.max()``, already found
        (:meth:`desim.fleet.Fleet.live_pairs`), in any order.

    Returns
    -------
    i, j : ndarray of int64
        Sorted by ``i`` then ``j``.
    """
    n = pos.shape[0]
    if n < 2:
        empty = np.empty(0, dtype=np.int64)
        return empty, empty.copy()
    ranges = np.asarray(ranges)
    rmax = float(ranges.max())
    if pairs is None:
        pairs = close_pairs(pos, rmax, tree)
    if pairs.size == 0:
        empty = np.empty(0, dtype=np.int64)
        return empty, empty.copy()
    if (ranges == rmax).all():
        i = np.empty(2 * pairs.shape[0], np.int64)
        j = np.empty_like(i)
        _both_ways_sorted(pairs, n, i, j)
        return i, j
    a, b = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    i = np.concatenate([a, b])
    j = np.concatenate([b, a])
    d = pos[i] - pos[j]
    keep = sq_norms(d) <= ranges[i] ** 2  # in the tree's order (desim/vectors.py)
    i, j = i[keep], j[keep]
    order = np.lexsort((j, i))
    return i[order], j[order]


@kernel
def _both_ways_sorted(pairs, n, i, j):  # pragma: no cover - compiled
    """Both directions of each unordered pair, sorted by ``i`` then ``j``, into ``i``, ``j``.

    A counting sort on ``i`` (rows ``0..n-1``), then an insertion sort of each
    row's neighbours (a handful per UAV): the order ``lexsort((j, i))`` gives.
    """
    start = np.zeros(n + 1, np.int64)
    for q in range(pairs.shape[0]):
        start[pairs[q, 0] + 1] += 1
        start[pairs[q, 1] + 1] += 1
    for r in range(n):
        start[r + 1] += start[r]
    fill = start[:n].copy()
    for q in range(pairs.shape[0]):
        a = pairs[q, 0]
        b = pairs[q, 1]
        j[fill[a]] = b
        fill[a] += 1
        j[fill[b]] = a
        fill[b] += 1
    for r in range(n):
        lo = start[r]
        hi = start[r + 1]
        for k in range(lo, hi):
            i[k] = r
        for k in range(lo + 1, hi):
            v = j[k]
            m = k - 1
            while m >= lo and j[m] > v:
                j[m + 1] = j[m]
                m -= 1
            j[m + 1] = v


def sense(
    pos: np.ndarray,
    vel: np.ndarray,
    ranges: np.ndarray,
    *,
    sigma_pos: float = 0.0,
    sigma_heading: float = 0.0,
    rng: np.random.Generator | None = None,
    tree: cKDTree | None = None,
    pairs: np.ndarray | None = None,
) -> Sensed:
    """Perceived neighbour states of every UAV.

    Parameters
    ----------
    pos : ndarray, shape (n, 3), m
        True positions.
    vel : ndarray, shape (n, 3), m/s
        True velocities.
    ranges : ndarray, shape (n,), m
        Sensor range of each UAV.
    sigma_pos : float, m
        Standard deviation of the Gaussian error on each horizontal coordinate
        of a sensed neighbour's position (Table 2.3). 0 gives the truth.
    sigma_heading : float, rad
        Standard deviation of the Gaussian error on a sensed neighbour's
        heading (Table 2.4); the velocity is rotated about the vertical.
    rng : numpy.random.Generator, optional
        Noise stream; required when a sigma is positive.
    tree : cKDTree, optional
        A tree already built on ``pos``.
    pairs : ndarray of int, shape (k, 2), optional
        The close pairs at the largest range, already found (:func:`directed_pairs`).

    Returns
    -------
    Sensed
    """
    k = -1
    if pos.shape[0] <= DENSE_MAX:
        k, i, j, dp, vj = _dense_sensed(np.ascontiguousarray(pos, dtype=np.float64),
                                        np.ascontiguousarray(vel, dtype=np.float64),
                                        np.ascontiguousarray(ranges, dtype=np.float64))
    if k >= 0:  # one sensor range: the pairs, their order and values of the lines below
        i, j, dp, vj = i[:k], j[:k], dp[:k], vj[:k]
    else:
        i, j = directed_pairs(pos, ranges, tree, pairs)
        dp, vj = np.empty((i.size, pos.shape[1])), np.empty((i.size, vel.shape[1]))
        _gather_pairs(np.ascontiguousarray(pos, dtype=np.float64),
                      np.ascontiguousarray(vel, dtype=np.float64), i, j, dp, vj)
    if (sigma_pos > 0 or sigma_heading > 0) and i.size:
        if rng is None:
            raise ValueError("sensing noise needs an rng")
        if sigma_pos > 0:
            dp = dp.copy()
            dp[:, :2] += rng.normal(0.0, sigma_pos, size=(i.size, 2))
        if sigma_heading > 0:
            e = rng.normal(0.0, sigma_heading, size=i.size)
            c, s = np.cos(e), np.sin(e)
            vj = vj.copy()
            vx, vy = vj[:, 0].copy(), vj[:, 1].copy()
            vj[:, 0] = c * vx - s * vy
            vj[:, 1] = s * vx + c * vy
    return Sensed(i=i, j=j, dp=dp, vj=vj)


@kernel
def _gather_pairs(pos, vel, i, j, dp, vj):  # pragma: no cover - compiled
    """``dp = pos[j] - pos[i]`` and ``vj = vel[j]``, row by row, into ``dp``, ``vj``."""
    for q in range(i.size):
        a = i[q]
        b = j[q]
        for c in range(pos.shape[1]):
            dp[q, c] = pos[b, c] - pos[a, c]
        for c in range(vel.shape[1]):
            vj[q, c] = vel[b, c]


@kernel
def _dense_sensed(pos, vel, ranges):  # pragma: no cover - compiled
    """The sensed pairs of a small fleet with one sensor range, in one pass.

    Returns ``(k, i, j, dp, vj)``: the first ``k`` rows are the directed pairs
    ``i -> j``, ``i != j``, with ``sum_c (p_i,c - p_j,c)^2 <= r^2`` (the test of
    :func:`close_pairs`), sorted by ``i`` then ``j``, with ``dp = p_j - p_i`` and
    ``vj = v_j``. ``k = -1`` when the ranges differ (the caller then uses
    :func:`directed_pairs`).
    """
    n, dim = pos.shape
    m = n * (n - 1)
    i = np.empty(m, np.int64)
    j = np.empty(m, np.int64)
    dp = np.empty((m, dim))
    vj = np.empty((m, vel.shape[1]))
    for a in range(1, n):
        if ranges[a] != ranges[0]:
            return -1, i, j, dp, vj
    if n < 2:
        return 0, i, j, dp, vj
    r2 = ranges[0] * ranges[0]
    k = 0
    for a in range(n):
        for b in range(n):
            if b == a:
                continue
            d2 = 0.0
            lo = min(a, b)
            hi = max(a, b)
            for c in range(dim):
                e = pos[lo, c] - pos[hi, c]
                d2 += e * e
            if d2 <= r2:
                i[k] = a
                j[k] = b
                for c in range(dim):
                    dp[k, c] = pos[b, c] - pos[a, c]
                for c in range(vel.shape[1]):
                    vj[k, c] = vel[b, c]
                k += 1
    return k, i, j, dp, vj
