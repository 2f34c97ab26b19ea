"""The links of a fleet at rest, computed once for the whole run.

A broadcast study over a hovering fleet (every speed zero, no behaviour that
could move a UAV) keeps its geometry for the whole run. Each query the
contending channel makes per frame -- a frame's receivers, carrier sense by
range, a link's invariance until the go-ahead time -- then has the same answer
at every instant, and :class:`StaticLinks` answers it from links computed once,
with Python sets and kept arrays instead of a compiled call per query.

**The same answers, to the bit.** The links are those of
:func:`~desim.network.links.within` on :func:`~desim.vectors.sq_norms` of the
offsets of the fleet's positions: what the kernels of
:mod:`desim.network.offsets` compute at any instant of a fleet at rest
(``pos + vel * h`` is ``pos`` when ``vel`` is zero, and the squares are added in
the same order, so the squared distances are the same floats). The
prediction of :func:`~desim.network.links.stays_in_range` reduces to the link
test, as the offsets stay what they are.

**At rest, checked.** The radio that keeps these links checks at each fleet
tick that every velocity is zero (:meth:`StaticLinks.check_at_rest`; a UAV
that moves is a :class:`RuntimeError`, the caller having promised otherwise),
and the links are used only while the fleet's membership is the one they were
computed for: after a spawn or a removal the channel goes back to the general
queries for the rest of the run.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from desim.network.links import unit_disk_pairs
from desim.vectors import sq_norms


class StaticLinks:
    """The unit-disk links of the fleet's live UAVs, for a fleet that does not move.

    Parameters
    ----------
    fleet : desim.fleet.Fleet
        Its live UAVs and their positions when the links are first asked for.
    comm_range : float, m
        The range of the link test (the channel's ``comm_range``).
    """

    def __init__(self, fleet: Any, comm_range: float) -> None:
        self.fleet = fleet
        self.comm_range = float(comm_range)
        #: The fleet's membership the links were computed for (its count of spawns
        #: and removals and its ``alive`` array; None: not yet).
        self._changes: int | None = None
        self._alive: Any = None
        self._nbrs: list[np.ndarray] = []
        self._lists: list[list[int]] = []
        self._d2: list[np.ndarray] = []
        self._sets: list[frozenset[int]] = []
        self._none = np.empty(0, dtype=np.int64)
        self._none_d2 = np.empty(0)

    def current(self) -> bool:
        """Whether the links hold now: computed for this membership (computing them at
        the first call). False after a spawn or a removal, and from then on."""
        f = self.fleet
        if f.changes == self._changes and f.alive is self._alive:
            return True
        if self._changes is not None:
            return False
        self._build()
        self._changes, self._alive = f.changes, f.alive
        return True

    def _build(self) -> None:
        f = self.fleet
        live = f.live()
        pos = np.asarray(f.pos[live], dtype=np.float64)
        n_slots = len(f.alive)
        pairs = unit_disk_pairs(pos, self.comm_range)  # the radio's own link test
        d2 = sq_norms(pos[pairs[:, 1]] - pos[pairs[:, 0]])
        src = live[np.concatenate([pairs[:, 0], pairs[:, 1]])]
        dst = live[np.concatenate([pairs[:, 1], pairs[:, 0]])]
        both = np.concatenate([d2, d2])
        order = np.lexsort((dst, src))
        src, dst, both = src[order], dst[order], both[order]
        bounds = np.searchsorted(src, np.arange(n_slots + 1))
        self._nbrs = [dst[bounds[s]:bounds[s + 1]] for s in range(n_slots)]
        self._d2 = [both[bounds[s]:bounds[s + 1]] for s in range(n_slots)]
        self._lists = [a.tolist() for a in self._nbrs]
        self._sets = [frozenset(a) for a in self._lists]

    def neighbours(self, slot: int) -> tuple[np.ndarray, np.ndarray]:
        """The slots linked to ``slot`` (ascending, without it) and their squared
        distances, m^2, as :func:`desim.network.offsets.near` gives them."""
        if 0 <= slot < len(self._nbrs):
            return self._nbrs[slot], self._d2[slot]
        return self._none, self._none_d2

    def neighbour_list(self, slot: int) -> list[int]:
        """The slots linked to ``slot``, ascending, as a list."""
        return self._lists[slot] if 0 <= slot < len(self._lists) else []

    def any_linked(self, slot: int, others: list[int]) -> bool:
        """Whether one of ``others`` (slots) is linked to ``slot``."""
        return 0 <= slot < len(self._sets) and not self._sets[slot].isdisjoint(others)

    def linked(self, slot: int, others: np.ndarray) -> np.ndarray:
        """Whether each of ``others`` (slots) is linked to ``slot`` (bool array; ``slot``
        itself is, at distance zero)."""
        links = self._sets[slot] if 0 <= slot < len(self._sets) else frozenset()
        return np.array([q in links or q == slot for q in others.tolist()], dtype=bool)

    def codes(self, nbrs: np.ndarray, over: set[int], alive: np.ndarray,
              failed: np.ndarray) -> list[int]:
        """The reception codes of a unit-disk frame's receivers ``nbrs`` against the
        senders ``over`` of the frames it overlapped, as
        :func:`desim.network.offsets.receivers` gives them: 2 not flying, 1 failed,
        4 itself one of ``over``, 5 linked to one of them, else 0."""
        sets = self._sets
        return [2 if not alive[q] else 1 if failed[q] else 4 if q in over
                else 5 if not sets[q].isdisjoint(over) else 0 for q in nbrs.tolist()]

    def check_at_rest(self, t: float) -> None:
        """Raise :class:`RuntimeError` if a live UAV has a velocity other than zero."""
        f = self.fleet
        live = f.live()
        moving = live[np.abs(f.vel[live]).max(axis=1) != 0] if len(live) else live
        if len(moving):
            raise RuntimeError(f"a radio kept for a fleet at rest, but UAV "
                               f"{int(f.ids[moving[0]])} moves at t = {t:g} s")


__all__ = ["StaticLinks"]
