"""The time-varying radio graph: the current links, and their change log
(Section 5.1.1, 5.2).

At every fleet tick :meth:`DynamicGraph.update` computes the link set of the
UAVs whose radio works (flying, not failed) -- the unit-disk graph of the
tick's positions, found with :func:`desim.network.links.fleet_link_keys` -- and
appends only the differences to the previous tick: one record ``(t, link,
up)`` per link that came up or went down, and one ``(t, uav, up)`` per UAV
that joined or left. Memory grows with the number of changes, not of ticks.
A fleet too large for the dense table whose positions and ids are those of
the last tick, bit for bit (a hovering or static fleet), keeps its links
without a new KD-tree: they are a function of those alone.
The current link set (sets of link keys and of node ids, rebuilt on the ticks
that change them, which are few) answers :meth:`DynamicGraph.linked`, on
which the invariance monitor checks each flood's relay tree
(:mod:`desim.network.monitor`); :attr:`DynamicGraph.now` gives it as a
:class:`networkx.Graph`. The graph between two ticks is the one of the
earlier tick.

:meth:`DynamicGraph.graph_at` replays the log to give the graph at any time.
In global mode every pair of nodes is linked: only node changes are logged,
and :attr:`DynamicGraph.now` holds the nodes with their edges implied
(:meth:`DynamicGraph.linked`). NetworkX and pandas are imported only by the
methods that return their objects.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from desim.jit import kernel
from desim.network.channel import MODES
from desim.network.links import _DENSE_MAX, fleet_link_keys, link_key, split_key

if TYPE_CHECKING:  # pragma: no cover
    import networkx as nx
    import pandas as pd

_ID_LIMIT = 1 << 31


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """``np.array_equal`` of two 1-d arrays, in two C calls."""
    return a.shape == b.shape and not np.count_nonzero(a != b)


@kernel(interpret_first=True)
def _sorted_diff(a, b):  # pragma: no cover - compiled
    """``(a - b, b - a)`` of two ascending arrays of unique keys, in one merge pass
    (what ``np.setdiff1d(..., assume_unique=True)`` gives both ways)."""
    only_a = np.empty(a.size, dtype=a.dtype)
    only_b = np.empty(b.size, dtype=b.dtype)
    i = j = na = nb = 0
    while i < a.size and j < b.size:
        if a[i] == b[j]:
            i += 1
            j += 1
        elif a[i] < b[j]:
            only_a[na] = a[i]
            na += 1
            i += 1
        else:
            only_b[nb] = b[j]
            nb += 1
            j += 1
    while i < a.size:
        only_a[na] = a[i]
        na += 1
        i += 1
    while j < b.size:
        only_b[nb] = b[j]
        nb += 1
        j += 1
    return only_a[:na].copy(), only_b[:nb].copy()


class ChangeLog:
    """Growable columns ``t`` (float64, s), ``key`` (int64), ``up`` (bool)."""

    def __init__(self, capacity: int = 256) -> None:
        self.size = 0
        self.t = np.empty(capacity, dtype=np.float64)
        self.key = np.empty(capacity, dtype=np.int64)
        self.up = np.empty(capacity, dtype=np.bool_)

    def append(self, t: float, keys: np.ndarray, up: bool) -> None:
        """Append one record per key, all at time ``t``."""
        n = len(keys)
        if n == 0:
            return
        need = self.size + n
        if need > len(self.t):
            cap = max(need, 2 * len(self.t))
            for name in ("t", "key", "up"):
                old = getattr(self, name)
                new = np.empty(cap, dtype=old.dtype)
                new[: self.size] = old[: self.size]
                setattr(self, name, new)
        self.t[self.size : need] = t
        self.key[self.size : need] = keys
        self.up[self.size : need] = up
        self.size = need

    def __len__(self) -> int:
        return self.size

    def state_at(self, t: float) -> np.ndarray:
        """Keys whose last record at or before ``t`` is *up*, ascending."""
        n = int(np.searchsorted(self.t[: self.size], t, side="right"))
        if n == 0:
            return np.empty(0, dtype=np.int64)
        keys = self.key[:n][::-1]
        ups = self.up[:n][::-1]
        uniq, first = np.unique(keys, return_index=True)
        return uniq[ups[first]]

    @property
    def nbytes(self) -> int:
        """Bytes held by the columns (allocated, including spare capacity)."""
        return self.t.nbytes + self.key.nbytes + self.up.nbytes

    @property
    def nbytes_used(self) -> int:
        """Bytes of the records written."""
        return self.size * (self.t.itemsize + self.key.itemsize + self.up.itemsize)


class DynamicGraph:
    """Change log of the radio links of a fleet.

    Parameters
    ----------
    fleet : desim.fleet.Fleet
    comm_range : float, m
    mode : {"limited", "global"}

    Attributes
    ----------
    edges : ChangeLog
        Link records; keys from :func:`desim.network.links.link_key`.
    nodes : ChangeLog
        Node records; keys are UAV ids.
    n_ticks : int
        Number of updates.
    """

    def __init__(self, fleet: Any, *, comm_range: float, mode: str = "limited") -> None:
        if mode not in MODES:
            raise ValueError(f"network mode must be one of {MODES}, got {mode!r}")
        self.fleet = fleet
        self.comm_range = float(comm_range)
        self.limited = mode == "limited"
        self.edges = ChangeLog()
        self.nodes = ChangeLog(64)
        self.n_ticks = 0
        self.t_last = -np.inf
        self._ids = np.empty(0, dtype=np.int64)
        self._keys = np.empty(0, dtype=np.int64)
        #: The positions and range ``_keys`` were computed from (a fleet beyond the
        #: dense table's size).
        self._placed: tuple[np.ndarray, float] | None = None
        self._nodes: tuple[Any, np.ndarray, np.ndarray] | None = None
        # the links and the nodes now, as Python sets for membership tests
        self._link_set: set[int] = set()
        self._node_set: set[int] = set()

    @property
    def now(self) -> nx.Graph:
        """The links now (nodes: UAV ids with a working radio), as a new graph."""
        import networkx as nx

        g = nx.Graph()
        g.add_nodes_from(sorted(self._node_set))
        if self.limited:
            u, v = split_key(self._keys)
            g.add_edges_from(zip(u.tolist(), v.tolist(), strict=True))
        return g

    def _radio_nodes(self) -> tuple[np.ndarray, np.ndarray]:
        """Slots and ids of the UAVs whose radio works, in ascending id order."""
        f = self.fleet
        live = f.live()
        failed = f.failed[live].tobytes() if "failed" in f.columns else b""
        key = (f.changes, id(f.alive), failed)
        if self._nodes is None or self._nodes[0] != key:
            if failed:
                live = live[~f.failed[live]]
            ids = f.ids[live]
            order = np.argsort(ids, kind="stable")
            live, ids = live[order], ids[order]
            if len(ids) and (ids[0] < 0 or ids[-1] >= _ID_LIMIT):
                raise ValueError(
                    f"UAV ids must lie in [0, 2**31) for link keys, got {ids[[0, -1]]}")
            self._nodes = (key, live, ids)
        return self._nodes[1], self._nodes[2]

    def update(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Record the link set at tick time ``t`` (s, non-decreasing).

        Returns
        -------
        up, down : ndarray of int64
            Keys of the links that came up and went down since the last update
            (ascending). In global mode ``up`` is empty and ``down`` holds the
            links of the nodes that left.
        """
        t = float(t)
        if t < self.t_last:
            raise ValueError(f"update at {t} s is before the last one ({self.t_last} s)")
        live, ids = self._radio_nodes()
        old_ids = self._ids
        empty = np.empty(0, dtype=np.int64)
        same_nodes = ids is old_ids or _same(ids, old_ids)
        if same_nodes:  # the common tick: nobody joined or left
            joined = left = empty
        else:
            joined = np.setdiff1d(ids, old_ids, assume_unique=True)
            left = np.setdiff1d(old_ids, ids, assume_unique=True)
        self.nodes.append(t, left, False)
        self.nodes.append(t, joined, True)
        if len(left) or len(joined):
            self._node_set = set(ids.tolist())
        if self.limited:
            f = self.fleet
            h = t - f.t_tick
            placed = None
            if len(live) > _DENSE_MAX:  # a KD-tree's worth: not again if nobody moved
                placed = f.pos[live] + f.vel[live] * h  # the positions fleet_link_keys uses
            last = self._placed
            if (placed is not None and same_nodes and last is not None
                    and last[1] == self.comm_range and np.array_equal(placed, last[0])):
                keys = self._keys  # the same positions, ids and range: the same links
            else:
                keys = fleet_link_keys(f.pos, f.vel, h, live, ids, self.comm_range)
            self._placed = None if placed is None else (placed, self.comm_range)
            if _same(keys, self._keys):  # no link changed (most ticks)
                up = down = empty
            else:
                up, down = _sorted_diff(keys, self._keys)
            self.edges.append(t, down, False)
            self.edges.append(t, up, True)
            self._keys = keys
            if len(down) or len(up):
                self._link_set = set(keys.tolist())
        else:
            up = np.empty(0, dtype=np.int64)
            if len(left):
                a, b = np.meshgrid(left, old_ids, indexing="ij")
                a, b = a.ravel(), b.ravel()
                down = np.unique(link_key(a[a != b], b[a != b]))
            else:
                down = np.empty(0, dtype=np.int64)
        self._ids = ids
        self.t_last = t
        self.n_ticks += 1
        return up, down

    # -- queries -----------------------------------------------------------
    def linked(self, u: int, v: int) -> bool:
        """Whether ``u`` and ``v`` are linked now (at the last update)."""
        if self.limited:
            return u != v and link_key(int(u), int(v)) in self._link_set
        return u != v and u in self._node_set and v in self._node_set

    def nodes_at(self, t: float) -> np.ndarray:
        """UAV ids with a working radio at time ``t`` (s), ascending."""
        return self.nodes.state_at(t)

    def edges_at(self, t: float) -> np.ndarray:
        """Links at time ``t`` (s) as an ``(k, 2)`` int64 array of ids, rows ascending."""
        if self.limited:
            u, v = split_key(self.edges.state_at(t))
            return np.stack([u, v], axis=1)
        ids = self.nodes_at(t)
        i, j = np.triu_indices(len(ids), k=1)
        return np.stack([ids[i], ids[j]], axis=1)

    def graph_at(self, t: float) -> nx.Graph:
        """The radio graph at time ``t`` (s): nodes are UAV ids."""
        import networkx as nx

        g = nx.Graph()
        g.add_nodes_from(self.nodes_at(t).tolist())
        g.add_edges_from(self.edges_at(t).tolist())
        return g

    def link_up(self, u: int, v: int, t: float) -> bool:
        """Whether UAVs ``u`` and ``v`` were linked at time ``t`` (s)."""
        if not self.limited:
            nodes = self.nodes_at(t)
            return bool(np.isin([u, v], nodes).all()) and u != v
        key = link_key(int(u), int(v))
        log = self.edges
        n = int(np.searchsorted(log.t[: log.size], t, side="right"))
        hits = np.flatnonzero(log.key[:n] == key)
        return bool(hits.size and log.up[hits[-1]])

    @property
    def n_links(self) -> int:
        """Number of links at the last update (limited mode)."""
        return len(self._keys)

    @property
    def n_changes(self) -> int:
        """Number of link records (ups and downs)."""
        return len(self.edges)

    @property
    def nbytes(self) -> int:
        """Bytes held by both logs and the current link set."""
        return self.edges.nbytes + self.nodes.nbytes + self._keys.nbytes + self._ids.nbytes

    def changes(self) -> pd.DataFrame:
        """The link log as a DataFrame with columns ``t, u, v, up`` (``u < v``)."""
        import pandas as pd

        e = self.edges
        u, v = split_key(e.key[: e.size])
        n = e.size
        return pd.DataFrame({"t": e.t[:n].copy(), "u": u, "v": v, "up": e.up[:n].copy()})

    to_pandas = changes


__all__ = ["ChangeLog", "DynamicGraph"]
