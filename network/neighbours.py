"""Neighbour lists for the unit-disk radio, kept valid between fleet ticks.

A Verlet list (as in molecular dynamics): the pairs within ``comm_range +
skin`` of the positions at a reference time (from a grid of cells, or from a
dense table of all pairs for a small fleet), stored as CSR arrays. It stays a
superset of the true links while no UAV has moved more than ``skin / 2``
from its reference position (two UAVs within range now
were within ``comm_range + skin`` then), so a query takes the candidates
from the list and keeps those the exact link predicate accepts. The list is
rebuilt when a UAV moved farther, or when the set of live slots changed (a
spawn or a removal).
The check first bounds the displacement by the largest one at the last tick
plus the fleet's top speed times the time since (one reduction over the
velocities per query); only when that bound exceeds ``skin / 2`` does it
take one pass over the fleet's positions (compiled, and stopping at the
first UAV that moved too far, once Numba is loaded). It is robust to
velocities changed between ticks. Which test decides changes when the list
is rebuilt, never what a query returns.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from desim.jit import kernel, numba_loaded
from desim.network.links import _DENSE_MAX, unit_disk_pairs, within
from desim.network.offsets import abs_max, near
from desim.vectors import sq_norms

#: Skin of the list as a fraction of ``comm_range``.
SKIN = 0.25


def _gather(indptr: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Concatenated CSR ranges of ``rows``: (positions in the index array, owner row number)."""
    starts, ends = indptr[rows], indptr[rows + 1]
    counts = ends - starts
    total = int(counts.sum())
    owner = np.repeat(np.arange(len(rows)), counts)
    offsets = np.cumsum(counts) - counts
    pos = np.arange(total) - np.repeat(offsets, counts) + np.repeat(starts, counts)
    return pos, owner


def _pairs_within(ref: np.ndarray, r: float) -> np.ndarray:
    """Candidate pairs ``(i, j)``, ``i < j``, of rows of ``ref`` within ``r`` (any order).

    A dense table of all pairs for up to ``_DENSE_MAX`` rows (as arrays, so a list
    built before Numba loads costs no interpreted loop), beyond them the radio's
    own :func:`~desim.network.links.unit_disk_pairs`. Both hold every pair within
    ``r``; ``r`` carries a slack over the range the
    list must cover, so a pair at the very boundary, where the two may
    disagree, is never one the exact predicate of a query accepts.
    """
    n = len(ref)
    if n <= _DENSE_MAX:
        i, j = np.triu_indices(n, k=1)
        d = ref[i] - ref[j]
        keep = sq_norms(d) <= r * r
        return np.stack([i[keep], j[keep]], axis=1).astype(np.int64)
    return unit_disk_pairs(ref, r)


@kernel
def _moved_within(pos, vel, h, live, ref, limit2):  # pragma: no cover - compiled
    """Whether every slot of ``live`` is, ``h`` s after the fleet's tick (positions
    ``pos + vel * h``, as :meth:`desim.fleet.Fleet.positions_at`), within
    ``sqrt(limit2)`` of its row of ``ref``; stops at the first that is not."""
    for k in range(live.shape[0]):
        s = live[k]
        d2 = 0.0
        for c in range(ref.shape[1]):
            p = pos[s, c] if h == 0.0 else pos[s, c] + vel[s, c] * h
            e = p - ref[k, c]
            d2 += e * e
        if d2 > limit2:
            return False
    return True


class NeighbourIndex:
    """Unit-disk neighbours of fleet slots at any time, from a Verlet list.

    Parameters
    ----------
    fleet : desim.fleet.Fleet
    comm_range : float, m
    skin : float, m, optional
        Default ``SKIN * comm_range``.
    """

    def __init__(self, fleet: Any, comm_range: float, skin: float | None = None) -> None:
        self.fleet = fleet
        self.comm_range = float(comm_range)
        self.skin = SKIN * self.comm_range if skin is None else float(skin)
        if not np.isfinite(self.skin):
            self.skin = np.inf
        #: The fleet's membership (spawns and removals so far, its ``alive`` array) at
        #: the last build, as :meth:`desim.fleet.Fleet.live` keys its cache.
        self._members: tuple[int, int] | None = None
        self._live = np.empty(0, dtype=np.int64)
        self._ref = np.empty((0, 3))
        self._row = np.empty(0, dtype=np.int64)
        self._indptr = np.zeros(1, dtype=np.int64)
        self._nbr = np.empty(0, dtype=np.int64)
        #: (fleet tick state, list build) -> the farthest any UAV was from its
        #: reference position at that tick, m (see :meth:`_valid`).
        self._at_tick: tuple[Any, float] | None = None
        #: Number of list rebuilds.
        self.builds = 0

    def _valid(self, t: float) -> bool:
        f = self.fleet
        if self._members != (f.changes, id(f.alive)):  # the live slots changed
            return False
        if not len(self._live) or self.skin == np.inf:
            return True
        if self._moved_at_most(t) <= 0.5 * self.skin:
            return True
        limit2 = 0.25 * self.skin * self.skin
        if numba_loaded():  # one pass, stopping at the first UAV that moved too far
            return bool(_moved_within(f.pos, f.vel, float(t - f.t_tick), self._live,
                                      self._ref, limit2))
        d = f.positions_at(t, self._live) - self._ref  # the same test as arrays
        return float(sq_norms(d).max()) <= limit2  # summed in the kernel's order

    def _moved_at_most(self, t: float) -> float:
        """An upper bound of how far a UAV is at ``t`` from its reference position, m.

        The largest distance at the fleet's last tick (computed once per tick
        and list) plus ``|t - t_tick|`` times a bound of every UAV's speed (the
        largest velocity component, times the square root of the dimension),
        with a relative and an absolute slack over the rounding of the exact
        test. When it is within ``skin / 2`` the list is valid without a pass
        over the fleet's positions (the exact test would say so too); when not,
        the exact test decides. A static or slow fleet needs no pass per query.
        """
        f = self.fleet
        key = (f.t_tick, f.changes, id(f.pos), id(self._ref))
        if self._at_tick is None or self._at_tick[0] != key:
            d = f.pos[self._live] - self._ref
            self._at_tick = (key, math.sqrt(float(sq_norms(d).max())))
        moved = self._at_tick[1]
        h = abs(t - f.t_tick)
        if h:
            moved += h * math.sqrt(f.vel.shape[1]) * abs_max(f.vel)
        return moved * (1.0 + 1e-9) + 1e-6  # nan (a nan velocity) fails the test

    def _build(self, t: float) -> None:
        f = self.fleet
        live = f.live()
        ref = f.positions_at(t, live)
        n = len(live)
        if n >= 2 and np.isfinite(self.comm_range + self.skin):
            r = (self.comm_range + self.skin) * (1 + 1e-9) + 1e-9
            pairs = _pairs_within(ref, r)
        elif n >= 2:
            i, j = np.triu_indices(n, k=1)
            pairs = np.stack([i, j], axis=1).astype(np.int64)
        else:
            pairs = np.empty((0, 2), dtype=np.int64)
        src = np.concatenate([pairs[:, 0], pairs[:, 1]])
        dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
        order = np.lexsort((dst, src))
        src, dst = src[order], dst[order]
        self._indptr = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=n))])
        self._nbr = live[dst]
        row = np.full(len(f.alive), -1, dtype=np.int64)
        row[live] = np.arange(n)
        self._row = row
        self._live, self._ref = live, ref
        self._members = (f.changes, id(f.alive))
        self.builds += 1

    def query(self, senders: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Neighbours of several slots at time ``t`` (s).

        Parameters
        ----------
        senders : ndarray of int
            Fleet slots (a slot that is not flying has no neighbours).
        t : float, s

        Returns
        -------
        nbrs : ndarray of int64
            Neighbour slots, grouped by sender in the order of ``senders``,
            ascending within a group.
        bounds : ndarray of int64, shape (len(senders) + 1,)
            Group ``k`` is ``nbrs[bounds[k]:bounds[k + 1]]``.
        """
        senders = np.asarray(senders, dtype=np.int64)
        if not self._valid(t):
            self._build(t)
        rows = self._row[senders] if len(self._row) else np.full(len(senders), -1)
        rows = np.where(rows >= 0, rows, len(self._live))  # unknown slot -> empty range
        indptr = np.concatenate([self._indptr, self._indptr[-1:]])
        at, owner = _gather(indptr, rows)
        cand = self._nbr[at]
        f = self.fleet
        d = f.positions_at(t, cand) - f.positions_at(t, senders)[owner]
        keep = within(sq_norms(d), self.comm_range)
        nbrs, owner = cand[keep], owner[keep]
        bounds = np.searchsorted(owner, np.arange(len(senders) + 1))
        return nbrs, bounds

    def query_one(self, slot: int, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Neighbours of one slot at time ``t`` (s), with their squared distances.

        Returns
        -------
        nbrs : ndarray of int64
            As :meth:`query` of ``[slot]``: ascending, without ``slot``.
        d2 : ndarray of float64, m^2
            Their squared distances to ``slot`` at ``t``, as the link predicate
            saw them.
        """
        cand = self.candidates(slot, t)
        if not len(cand):
            return cand, np.empty(0)
        return near(self.fleet, t, slot, cand, self.comm_range)  # one compiled call

    def candidates(self, slot: int, t: float) -> np.ndarray:
        """The list's candidates of one slot at ``t`` (s): every UAV within range of
        it then, and others (ascending; empty for a slot that is not flying)."""
        if not self._valid(t):
            self._build(t)
        row = int(self._row[slot]) if 0 <= slot < len(self._row) else -1
        if row < 0:
            return self._nbr[:0]
        return self._nbr[self._indptr[row]:self._indptr[row + 1]]


__all__ = ["SKIN", "NeighbourIndex"]
