"""Squared distances between a few fleet slots between ticks, compiled.

The contending channel decides each frame on its own: its sender's
neighbours, the senders of the frames it overlapped, the senders on the air
when a node senses the carrier, the invariance of each accepted copy's link.
Each is a handful of UAVs, where a NumPy expression costs its fixed overhead
per call (a dozen calls, some 13 us) and the arithmetic nothing. These
kernels compute the same values in one call (about 2 us).

**The same bits as the array paths.** Positions are extrapolated as
:meth:`desim.fleet.Fleet.positions_at` does (``pos`` at the tick, else
``pos + vel * h``), offsets are the same differences, and the link test is
:func:`desim.network.links.within`. The array paths sum the squares with
``np.einsum``, whose order is not the coordinate order in 3-D (see
:mod:`desim.network.links`); for an offset whose vertical part is exactly 0
every order gives ``x^2 + y^2``. So each kernel reports whether all its
offsets were level, and when one was not the caller takes its array path.
Every shipped radio scenario is planar. NumPy's products and sums are not
fused (measured: ``einsum`` equals ``x * x + y * y`` bit for bit on level
offsets), nor are the kernels' (no fast-math).

The functions return ``None`` when an offset was not level; the caller then
computes with arrays. The kernels are short loops of exact arithmetic, so a
process that has not loaded Numba runs their Python source, with the same
bits, until the interpreted budget of :mod:`desim.jit` is spent (a long
contended run then loads Numba, a short one never pays for it).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from desim.jit import kernel, numba_loaded


@kernel(interpret_first=True)
def _at(pos, vel, h, s):  # pragma: no cover - compiled
    """Slot ``s``'s position ``h`` s after the tick, as ``Fleet.positions_at``."""
    if h == 0.0:
        return pos[s, 0], pos[s, 1], pos[s, 2]
    return pos[s, 0] + vel[s, 0] * h, pos[s, 1] + vel[s, 1] * h, pos[s, 2] + vel[s, 2] * h


@kernel(interpret_first=True)
def _sq_dists(pos, vel, h, a, b):  # pragma: no cover - compiled
    """``|p[b[j]] - p[a[i]]|^2`` for every ``i, j`` at ``h`` s after the tick, and
    whether every offset was level (when not, the table is incomplete)."""
    d2 = np.empty((a.size, b.size))
    q = np.empty((b.size, 3))
    for j in range(b.size):
        q[j, 0], q[j, 1], q[j, 2] = _at(pos, vel, h, b[j])
    for i in range(a.size):
        px, py, pz = _at(pos, vel, h, a[i])
        for j in range(b.size):
            if q[j, 2] - pz != 0.0:
                return False, d2
            dx = q[j, 0] - px
            dy = q[j, 1] - py
            d2[i, j] = dx * dx + dy * dy
    return True, d2


@kernel(interpret_first=True)
def _hits(pos, vel, h, a, b, r):  # pragma: no cover - compiled
    """Whether each ``a[i]`` is within ``r`` of any ``b[j]`` at ``h`` s after the
    tick (:func:`~desim.network.links.within`), and whether every offset was level."""
    hit = np.zeros(a.size, dtype=np.bool_)
    level, d2 = _sq_dists(pos, vel, h, a, b)
    if not level:
        return False, hit
    r2 = r * r
    for i in range(a.size):
        for j in range(b.size):
            if d2[i, j] <= r2:
                hit[i] = True
                break
    return True, hit


@kernel(interpret_first=True)
def _meets(pos, vel, h, a, b, r):  # pragma: no cover - compiled
    """Per slot of ``a``: 1 when it is one of ``b``, else 2 when it is within ``r`` of
    one of them at ``h`` s after the tick, else 0; and whether every offset was
    level."""
    out = np.zeros(a.size, dtype=np.int64)
    level, hit = _hits(pos, vel, h, a, b, r)
    if not level:
        return False, out
    for i in range(a.size):
        for j in range(b.size):
            if a[i] == b[j]:
                out[i] = 1
                break
        if out[i] == 0 and hit[i]:
            out[i] = 2
    return True, out


@kernel(interpret_first=True)
def _near(pos, vel, h, slot, cand, r):  # pragma: no cover - compiled
    """The slots of ``cand`` within ``r`` of ``slot`` (in order), their squared
    distances, and whether every offset was level."""
    one = np.empty(1, dtype=np.int64)
    one[0] = slot
    level, d2 = _sq_dists(pos, vel, h, one, cand)
    keep = np.empty(cand.size, dtype=np.int64)
    kept = np.empty(cand.size)
    if not level:
        return False, keep[:0], kept[:0]
    r2 = r * r
    m = 0
    for j in range(cand.size):
        if d2[0, j] <= r2:
            keep[m] = cand[j]
            kept[m] = d2[0, j]
            m += 1
    return True, keep[:m], kept[:m]


@kernel(interpret_first=True)
def _stays(pos, vel, h, slot, b, duration, r):  # pragma: no cover - compiled
    """:func:`desim.network.links.stays_in_range` of the links ``slot``--``b[j]``
    over ``duration`` s, and whether every offset (now and at the end) was level."""
    out = np.empty(b.size, dtype=np.bool_)
    r2 = r * r
    px, py, pz = _at(pos, vel, h, slot)
    for j in range(b.size):
        q = b[j]
        qx, qy, qz = _at(pos, vel, h, q)
        dx, dy, dz = qx - px, qy - py, qz - pz
        ex = dx + (vel[q, 0] - vel[slot, 0]) * duration
        ey = dy + (vel[q, 1] - vel[slot, 1]) * duration
        ez = dz + (vel[q, 2] - vel[slot, 2]) * duration
        if dz != 0.0 or ez != 0.0:
            return False, out
        out[j] = dx * dx + dy * dy <= r2 and ex * ex + ey * ey <= r2
    return True, out


@kernel
def _abs_max(a):  # pragma: no cover - compiled
    """``np.abs(a).max()`` of a 2-D array (``nan`` if any element is)."""
    m = 0.0
    for i in range(a.shape[0]):
        for c in range(a.shape[1]):
            v = abs(a[i, c])
            if v != v:
                return v
            if v > m:
                m = v
    return m


def sq_dists(fleet: Any, t: float, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """Squared distances between slots ``a[i]`` and ``b[j]`` at ``t`` (s), m^2.

    Shape ``(len(a), len(b))``; the values of the array path (``positions_at``,
    differences, ``einsum``). ``None``: take the array path (module notes).
    """
    level, d2 = _sq_dists(fleet.pos, fleet.vel, float(t - fleet.t_tick), a, b)
    return d2 if level else None


def hits(fleet: Any, t: float, a: np.ndarray, b: np.ndarray, comm_range: float,
         ) -> np.ndarray | None:
    """Whether each slot of ``a`` is linked at ``t`` (s) to any slot of ``b``, by
    :func:`~desim.network.links.within`. ``None``: take the array path."""
    level, hit = _hits(fleet.pos, fleet.vel, float(t - fleet.t_tick), a, b, comm_range)
    return hit if level else None


def meets(fleet: Any, t: float, a: np.ndarray, b: np.ndarray, comm_range: float,
          ) -> np.ndarray | None:
    """Per slot of ``a``: 1 when it is one of ``b``, 2 when it is not but is linked at
    ``t`` (s) to one of them (:func:`~desim.network.links.within`), else 0.
    ``None``: take the array path."""
    level, out = _meets(fleet.pos, fleet.vel, float(t - fleet.t_tick), a, b, comm_range)
    return out if level else None


def near(fleet: Any, t: float, slot: int, cand: np.ndarray, comm_range: float,
         ) -> tuple[np.ndarray, np.ndarray] | None:
    """The slots of ``cand`` linked to ``slot`` at ``t`` (s) by
    :func:`~desim.network.links.within`, in order, and their squared distances,
    m^2. ``None``: take the array path (module notes)."""
    level, keep, d2 = _near(fleet.pos, fleet.vel, float(t - fleet.t_tick), slot, cand,
                            comm_range)
    return (keep, d2) if level else None


def stays(fleet: Any, t: float, slot: int, b: np.ndarray, duration: float,
          comm_range: float) -> np.ndarray | None:
    """:func:`~desim.network.links.stays_in_range` of the links ``slot``--``b`` from
    ``t`` (s) for ``duration`` s (not negative). ``None``: take the array path."""
    level, out = _stays(fleet.pos, fleet.vel, float(t - fleet.t_tick), slot, b,
                        float(duration), comm_range)
    return out if level else None


def abs_max(a: np.ndarray) -> float:
    """``float(np.abs(a).max())`` of a non-empty 2-D array, one call once Numba is loaded."""
    if numba_loaded():
        return float(_abs_max(a))
    return float(np.abs(a).max())


__all__ = ["abs_max", "hits", "meets", "near", "sq_dists", "stays"]
