"""Radio links as pure functions of positions and velocities (Section 5.1.1).

Two UAVs are linked while their distance is at most ``comm_range`` (a unit-disk
graph). One predicate, :func:`within` (``d2 <= comm_range**2`` on the squared
distance), decides every link in the package -- the compiled loops of the
dense cases write out the same comparison -- so the radio, the dynamic graph
and the invariance prediction agree at the boundary (tested against brute
force, boundary included).

One sum, too: every squared distance of the package is
:func:`desim.vectors.sq_norms` (imported here), the squares added in coordinate
order, ``(x^2 + y^2) + z^2``, as the compiled loops add them.
(``np.einsum("ij,ij->i")``, used before, adds ``(x^2 + z^2) + y^2`` on the
development machines, so in 3-D exactly at the boundary two paths could
disagree about one link.)
"""

from __future__ import annotations

import numpy as np

from desim.jit import kernel
from desim.vectors import sq_norms

#: Relative slack of KD-tree range queries; candidates are then checked exactly.
_SLACK = 1e-9


def within(d2: np.ndarray | float, comm_range: float) -> np.ndarray | bool:
    """Link predicate on squared distances: ``d2 <= comm_range**2``.

    Parameters
    ----------
    d2 : array_like, m^2
        Squared distances.
    comm_range : float, m

    Returns
    -------
    ndarray of bool (or bool)
    """
    return d2 <= comm_range * comm_range


#: Up to this many nodes the pairs come from a dense table (at most 2016 pairs).
_DENSE_MAX = 64

#: Beyond this many cell widths from the origin, a coordinate's rounding (half an
#: ulp of it, 7e-12 cells here) could approach the cells' slack of 1e-9 of their
#: side: :func:`cell_pairs` leaves such a fleet to the KD-tree.
_CELLS_MAX = 1e5

#: The cells a cell's pairs are sought in: itself and half of its neighbours (those
#: after it in the order of the cell keys), so that each pair of neighbouring cells
#: is visited once; on a plane (dx, dy), in space (dx, dy, dz).
_HALF_SHELL = {
    2: [(0, 0), (0, 1), (1, -1), (1, 0), (1, 1)],
    3: [(dx, dy, dz) for dx in (0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
        if (dx, dy, dz) >= (0, 0, 0)],
}


def cell_pairs(pos: np.ndarray, r: float) -> np.ndarray | None:
    """Candidate pairs ``(i, j)``, ``i < j``, of rows of ``pos``: all within ``r``.

    The rows are binned in cells a little wider than ``r`` (squares of the
    horizontal plane, or cubes when the rows spread over more than one cell's
    height); two rows within ``r`` (whatever the order of the sum) lie in the
    same or neighbouring cells, so the pairs of each cell with itself and half
    of its neighbours hold them all. Array code (a sort and binary searches):
    no KD-tree, whose import alone costs about 0.3 s. The candidates are not
    filtered.

    Returns
    -------
    ndarray of int64, shape (k, 2), or None
        In no particular order. ``None`` when a coordinate is not finite or lies
        more than ``_CELLS_MAX`` cells from the origin (then use a KD-tree).
    """
    n = len(pos)
    side = r * (1 + _SLACK) + _SLACK
    scaled = pos / side
    if not (np.isfinite(scaled).all() and side > 0.0):
        return None
    if float(np.abs(scaled).max()) > _CELLS_MAX:
        return None
    cell = np.floor(scaled).astype(np.int64)
    cell -= cell.min(axis=0)
    top = cell.max(axis=0)
    dim = 3 if cell.shape[1] > 2 and top[2] > 0 else 2
    # keys with a free row of cells either side in every dimension after the first
    widths = [1] * dim
    for c in range(dim - 2, -1, -1):
        widths[c] = widths[c + 1] * (int(top[c + 1]) + 3)
    key = cell[:, 0] * widths[0]
    for c in range(1, dim):
        key = key + (cell[:, c] + 1) * widths[c]
    order = np.argsort(key, kind="stable")
    skey = key[order]
    at = np.arange(n)
    first, second = [], []
    for offset in _HALF_SHELL[dim]:
        step = sum(o * w for o, w in zip(offset, widths, strict=True))
        target = skey + step
        start = at + 1 if step == 0 else np.searchsorted(skey, target, "left")
        counts = np.maximum(np.searchsorted(skey, target, "right") - start, 0)
        total = int(counts.sum())
        if not total:
            continue
        a = np.repeat(at, counts)
        b = np.arange(total) - np.repeat(np.cumsum(counts) - counts - start, counts)
        first.append(order[a])
        second.append(order[b])
    if not first:
        return np.empty((0, 2), dtype=np.int64)
    i, j = np.concatenate(first), np.concatenate(second)
    return np.stack([np.minimum(i, j), np.maximum(i, j)], axis=1)


def candidate_pairs(pos: np.ndarray, r: float) -> np.ndarray:
    """Candidate pairs ``(i, j)``, ``i < j``, of rows of ``pos``, all within ``r`` among
    them: :func:`cell_pairs`, or for coordinates a grid of cells cannot hold,
    :meth:`scipy.spatial.cKDTree.query_pairs` a slack beyond ``r``. Not filtered
    (follow with :func:`within`), in no particular order.
    """
    pairs = cell_pairs(pos, r)
    if pairs is None:  # coordinates a grid of cells cannot hold
        from scipy.spatial import cKDTree

        pairs = cKDTree(pos).query_pairs(r * (1 + _SLACK) + _SLACK, output_type="ndarray")
        pairs = np.sort(pairs.astype(np.int64, copy=False), axis=1)
    return pairs


def unit_disk_pairs(pos: np.ndarray, comm_range: float) -> np.ndarray:
    """All pairs ``(i, j)``, ``i < j``, of rows of ``pos`` within ``comm_range``.

    Takes the candidates of :func:`candidate_pairs` (a grid of cells, or a
    KD-tree for coordinates it cannot bin), then the exact predicate
    :func:`within`; fleets of at most ``_DENSE_MAX`` nodes use a
    dense table of all pairs instead, which is faster at that size. All three
    give the same pairs.

    Parameters
    ----------
    pos : ndarray, shape (n, d), m
    comm_range : float, m

    Returns
    -------
    ndarray of int64, shape (k, 2)
        Row indices, sorted lexicographically.

    Examples
    --------
    >>> unit_disk_pairs(np.array([[0.0, 0], [1, 0], [3, 0]]), 2.0).tolist()
    [[0, 1], [1, 2]]
    """
    pos = np.asarray(pos, dtype=np.float64)
    n = len(pos)
    if n < 2:
        return np.empty((0, 2), dtype=np.int64)
    if n <= _DENSE_MAX:  # a small fleet: one pass over all pairs beats building a tree
        return _dense_pairs(np.ascontiguousarray(pos), float(comm_range))
    pairs = candidate_pairs(pos, comm_range)
    d = pos[pairs[:, 0]] - pos[pairs[:, 1]]
    pairs = pairs[within(sq_norms(d), comm_range)]
    if len(pairs):
        pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    return pairs


@kernel(interpret_first=True)
def _dense_pairs(pos, comm_range):  # pragma: no cover - compiled
    """All pairs ``i < j`` with :func:`within`, lexicographic (compiled loop)."""
    n, dim = pos.shape
    r2 = comm_range * comm_range
    out = np.empty((n * (n - 1) // 2, 2), dtype=np.int64)
    k = 0
    for i in range(n):
        for j in range(i + 1, n):
            d2 = 0.0
            for c in range(dim):
                e = pos[i, c] - pos[j, c]
                d2 += e * e
            if d2 <= r2:
                out[k, 0] = i
                out[k, 1] = j
                k += 1
    return out[:k].copy()


def unit_disk_keys(pos: np.ndarray, ids: np.ndarray, comm_range: float) -> np.ndarray:
    """Sorted :func:`link_key` of the pairs of :func:`unit_disk_pairs`.

    Parameters
    ----------
    pos : ndarray, shape (n, d), m
    ids : ndarray of int64, shape (n,)
        Id of each row, ascending and in ``[0, 2**31)``.
    comm_range : float, m

    Returns
    -------
    ndarray of int64
        One key per link, ascending.
    """
    pos = np.asarray(pos, dtype=np.float64)
    if 2 <= len(pos) <= _DENSE_MAX:  # ids ascending: lexicographic pairs give sorted keys
        return _dense_keys(np.ascontiguousarray(pos), np.ascontiguousarray(ids, dtype=np.int64),
                           float(comm_range))
    pairs = unit_disk_pairs(pos, comm_range)
    return np.sort(link_key(ids[pairs[:, 0]], ids[pairs[:, 1]]))


@kernel(interpret_first=True)
def _dense_keys(pos, ids, comm_range):  # pragma: no cover - compiled
    """:func:`unit_disk_keys` over all pairs (compiled loop)."""
    pairs = _dense_pairs(pos, comm_range)
    keys = np.empty(pairs.shape[0], dtype=np.int64)
    for k in range(pairs.shape[0]):
        keys[k] = (ids[pairs[k, 0]] << 32) | ids[pairs[k, 1]]
    return keys


def fleet_link_keys(pos: np.ndarray, vel: np.ndarray, h: float, slots: np.ndarray,
                    ids: np.ndarray, comm_range: float) -> np.ndarray:
    """:func:`unit_disk_keys` of fleet slots at ``h`` s after their last tick.

    The positions are ``pos[slots] + vel[slots] * h`` (the fleet's straight-line
    extrapolation); ``ids`` are the slots' ids, ascending. One compiled call for
    fleets of up to ``_DENSE_MAX`` nodes (the radio graph's per-tick update).
    """
    if 2 <= len(slots) <= _DENSE_MAX:
        return _fleet_keys(pos, vel, float(h), slots, ids, float(comm_range))
    return unit_disk_keys(pos[slots] + vel[slots] * h, ids, comm_range)


@kernel(interpret_first=True)
def _fleet_keys(pos, vel, h, slots, ids, comm_range):  # pragma: no cover - compiled
    n, dim = slots.size, pos.shape[1]
    p = np.empty((n, dim))
    for i in range(n):
        for c in range(dim):
            p[i, c] = pos[slots[i], c] + vel[slots[i], c] * h
    return _dense_keys(p, ids, comm_range)


def stays_in_range(
    dp: np.ndarray, dv: np.ndarray, comm_range: float, duration: float
) -> np.ndarray:
    """Whether straight-line motion keeps two UAVs within range for ``duration``.

    The invariant sub-network rule of Section 5.2.2: a UAV relays (or answers)
    a message only if it predicts staying within ``comm_range`` of the UAV it
    heard it from until the go-ahead time. With relative position ``dp`` and
    constant relative velocity ``dv`` the squared distance

    ``f(s) = |dp + dv s|^2 = |dp|^2 + 2 s dp.dv + s^2 |dv|^2``

    has ``f''(s) = 2 |dv|^2 >= 0``: it is convex, so its maximum over
    ``[0, duration]`` is at an end point and checking both ends is exact.

    Parameters
    ----------
    dp : ndarray, shape (..., d), m
        Relative positions now.
    dv : ndarray, shape (..., d), m/s
        Relative velocities.
    comm_range : float, m
    duration : float or ndarray, shape (...), s
        Look-ahead (negative values count as 0).

    Returns
    -------
    ndarray of bool, shape (...)
    """
    dp = np.asarray(dp, dtype=np.float64)
    if isinstance(duration, float):  # one look-ahead for all: the same products
        end = dp + np.asarray(dv, dtype=np.float64) * max(duration, 0.0)
    else:
        duration = np.maximum(np.asarray(duration, dtype=np.float64), 0.0)
        end = dp + np.asarray(dv, dtype=np.float64) * duration[..., None]
    return within(sq_norms(dp), comm_range) & within(sq_norms(end), comm_range)


def link_key(a: np.ndarray | int, b: np.ndarray | int) -> np.ndarray | int:
    """Encode the undirected link between UAV ids ``a`` and ``b`` as one int64.

    ``min(a, b) << 32 | max(a, b)``; ids must lie in ``[0, 2**31)``.
    """
    if isinstance(a, int | np.integer) and isinstance(b, int | np.integer):
        a, b = int(a), int(b)
        return (a << 32) | b if a < b else (b << 32) | a
    lo = np.minimum(a, b).astype(np.int64)
    hi = np.maximum(a, b).astype(np.int64)
    return (lo << 32) | hi


def split_key(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`link_key`: the two UAV ids, smaller first."""
    key = np.asarray(key, dtype=np.int64)
    return key >> 32, key & 0xFFFFFFFF


__all__ = [
    "candidate_pairs",
    "cell_pairs",
    "fleet_link_keys",
    "link_key",
    "split_key",
    "stays_in_range",
    "unit_disk_keys",
    "unit_disk_pairs",
    "within",
]
